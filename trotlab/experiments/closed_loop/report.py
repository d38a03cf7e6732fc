"""``trotlab closed-loop report``: every scenario × feedback mode over seeds, side by side.

One Dask task per run (scenario, mode, seed; :func:`trotlab.experiments.sweep.engine.connect`:
a local cluster or a scheduler), each returning the run's small JSON record
(:meth:`sim.closed_loop.run.ClosedLoopResult.document`); the driver keeps only those. Per cell
(scenario, mode): mean and 95 % CI (:func:`trotlab.experiments.sweep.stats.mean_ci`) of the
speed tracking RMSE and the trunk tilt RMS, and the falls out of the seeds with their 95 %
Wilson interval (:func:`falls_ci`); the comparisons give Fisher's exact test of the falls of
each fed mode against open loop (:func:`falls_p_value`). Written to DIR
(atomically): ``closed_loop.json`` (cells and every run), ``closed_loop.md`` (the table, the
issue's comparisons) and PNG figures (the cells as bars with their CIs; the speed of seed
``min(seeds)`` of ``speed_steps`` against its target per mode, computed in the driver).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy import stats

from estimation.outputs import atomic_folder
from estimation.serialization import dumps_json
from sim.closed_loop.metrics import window_average
from sim.closed_loop.run import run_closed_loop
from sim.closed_loop.scenarios import get_cl_scenario
from sim.closed_loop.truth_feedback import trunk_speeds
from trotlab.experiments.sweep.stats import MeanCI, mean_ci

__all__ = ["Cell", "cells_of", "falls_ci", "falls_p_value", "run_cells", "write_report"]


def _one_run(scenario: str, mode: str, seed: int, duration_s: float | None) -> dict[str, Any]:
    return run_closed_loop(scenario, mode, seed, duration_s=duration_s).document()


def run_cells(
    client: Any,
    scenarios: Sequence[str],
    modes: Sequence[str],
    seeds: Sequence[int],
    on_progress: Callable[[int, int], None] | None = None,
    duration_s: float | None = None,
) -> list[dict[str, Any]]:
    """Every run's record, one Dask task each, taken as they complete (then sorted);
    ``duration_s`` shortens every run (None: each scenario's own)."""
    from distributed import as_completed

    futures = [
        client.submit(_one_run, sc, m, s, duration_s, pure=False, key=f"closed-loop-{sc}-{m}-{s}")
        for sc in scenarios
        for m in modes
        for s in seeds
    ]
    out: list[dict[str, Any]] = []
    for fut in as_completed(futures):
        out.append(fut.result())
        fut.release()
        if on_progress is not None:
            on_progress(len(out), len(futures))
    order = {(sc, m): i for i, (sc, m) in enumerate((a, b) for a in scenarios for b in modes)}
    return sorted(out, key=lambda r: (order[(r["scenario"], r["feedback"])], r["seed"]))


def falls_ci(falls: int, runs: int) -> tuple[float, float]:
    """95 % Wilson interval of a fall rate ``falls / runs`` (NaNs without runs)."""
    if runs == 0:
        return math.nan, math.nan
    ci = stats.binomtest(falls, runs).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def falls_p_value(a: Cell, b: Cell) -> float:
    """Two-sided p-value of Fisher's exact test that two cells fall equally often."""
    table = [[a.falls, a.runs - a.falls], [b.falls, b.runs - b.falls]]
    return float(stats.fisher_exact(table).pvalue)


@dataclass(frozen=True)
class Cell:
    """One scenario × mode over the seeds."""

    scenario: str
    feedback: str
    speed_rmse_mps: MeanCI
    tilt_rms_deg: MeanCI
    falls: int
    runs: int

    def as_dict(self) -> dict[str, Any]:
        def stats(m: MeanCI) -> dict[str, float]:
            return {"mean": m.mean, "ci_low": m.low, "ci_high": m.high, "n": m.n}

        return {
            "scenario": self.scenario,
            "feedback": self.feedback,
            "speed_tracking_rmse_mps": stats(self.speed_rmse_mps),
            "trunk_tilt_rms_deg": stats(self.tilt_rms_deg),
            "falls": self.falls,
            "falls_ci": list(falls_ci(self.falls, self.runs)),
            "runs": self.runs,
        }


def cells_of(records: Sequence[dict[str, Any]]) -> list[Cell]:
    """The cells of a report, in the order their runs come."""
    keys: list[tuple[str, str]] = []
    for r in records:
        if (r["scenario"], r["feedback"]) not in keys:
            keys.append((r["scenario"], r["feedback"]))
    out = []
    for sc, m in keys:
        rs = [r for r in records if r["scenario"] == sc and r["feedback"] == m]
        out.append(
            Cell(
                sc,
                m,
                mean_ci([r["speed_tracking_rmse_mps"] for r in rs]),
                mean_ci([r["trunk_tilt_rms_deg"] for r in rs]),
                sum(bool(r["fell"]) for r in rs),
                len(rs),
            )
        )
    return out


def _fmt(m: MeanCI, digits: int) -> str:
    if m.n == 0 or not math.isfinite(m.mean):
        return "—"
    ci = f" [{m.low:.{digits}f}, {m.high:.{digits}f}]" if math.isfinite(m.low) else ""
    return f"{m.mean:.{digits}f}{ci}"


def _ratio(a: MeanCI, b: MeanCI) -> float:
    return a.mean / b.mean if b.mean else math.nan


def _change_pct(a: MeanCI, b: MeanCI) -> float:
    return 100.0 * (a.mean / b.mean - 1.0) if b.mean else math.nan


def _comparisons(cells: Sequence[Cell]) -> list[str]:
    """The issue's comparisons (estimate vs truth vs open), where the cells exist."""
    by = {(c.scenario, c.feedback): c for c in cells}
    lines = []
    for sc in dict.fromkeys(c.scenario for c in cells):
        o, t, e = by.get((sc, "open")), by.get((sc, "truth")), by.get((sc, "estimate"))
        parts = []
        if o and t:
            parts.append(
                f"open/truth speed RMSE {_ratio(o.speed_rmse_mps, t.speed_rmse_mps):.2f}×, "
                f"tilt RMS truth vs open {_change_pct(t.tilt_rms_deg, o.tilt_rms_deg):+.0f} %, "
                f"falls open {o.falls}/{o.runs}, truth {t.falls}/{t.runs} "
                f"(Fisher p {falls_p_value(t, o):.2g})"
            )
        if e and t:
            parts.append(
                f"estimate/truth speed RMSE {_ratio(e.speed_rmse_mps, t.speed_rmse_mps):.2f}×, "
                f"falls estimate {e.falls}/{e.runs}"
            )
        if e and o:
            parts.append(
                f"open/estimate speed RMSE {_ratio(o.speed_rmse_mps, e.speed_rmse_mps):.2f}×, "
                f"tilt RMS estimate vs open {_change_pct(e.tilt_rms_deg, o.tilt_rms_deg):+.0f} %, "
                f"falls estimate vs open Fisher p {falls_p_value(e, o):.2g}"
            )
        if parts:
            lines.append(f"- **{sc}**: " + "; ".join(parts) + ".")
    return lines


def _falls(c: Cell) -> str:
    low, high = falls_ci(c.falls, c.runs)
    return f"{c.falls}/{c.runs} [{low:.2f}, {high:.2f}]" if c.runs else "—"


def _markdown(cells: Sequence[Cell], seeds: Sequence[int], speed_figure: bool = True) -> str:
    lines = [
        f"# Closed loop: scenarios × feedback over seeds {min(seeds)}–{max(seeds)} "
        f"({len(seeds)} runs per cell)",
        "",
        "| scenario | feedback | speed tracking RMSE (m/s) mean [95 % CI] | "
        "trunk tilt RMS (°) mean [95 % CI] | falls [95 % CI of the rate] |",
        "|---|---|---|---|---|",
    ]
    for c in cells:
        lines.append(
            f"| {c.scenario} | {c.feedback} | {_fmt(c.speed_rmse_mps, 3)} | "
            f"{_fmt(c.tilt_rms_deg, 2)} | {_falls(c)} |"
        )
    lines += ["", *_comparisons(cells), ""]
    lines += [
        "Speed and tilt are scored from the end of the gait's ramp-in (1.5 s) up to a fall; the "
        "speed is averaged over 1 s and compared with the target, leaving out 0.8 s after each "
        "target step (sim/closed_loop/metrics.py). Every run uses the speed hold and the "
        "attitude reflex, `push_run` also the push reflex (stand on four crouched legs, "
        "sim/closed_loop/controllers.py); `open` gives them no feedback (feed-forward speed "
        "map only).",
        "",
        "![cells](cells.png)",
        "",
    ]
    if speed_figure:
        lines += ["![speed_steps](speed_steps_seed.png)", ""]
    return "\n".join(lines)


def _save(fig: Figure, path: Path) -> None:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=90)


def _cells_figure(cells: Sequence[Cell], path: Path) -> None:
    scenarios = list(dict.fromkeys(c.scenario for c in cells))
    modes = list(dict.fromkeys(c.feedback for c in cells))
    fig = Figure(figsize=(11, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    width = 0.8 / max(1, len(modes))
    x = np.arange(len(scenarios))
    by = {(c.scenario, c.feedback): c for c in cells}
    for k, m in enumerate(modes):
        xs = x + (k - 0.5 * (len(modes) - 1)) * width
        for ax, get in zip(
            axes[:2], (lambda c: c.speed_rmse_mps, lambda c: c.tilt_rms_deg), strict=True
        ):
            vals = [
                get(by[(s, m)]) if (s, m) in by else MeanCI(math.nan, 0, 0, 0) for s in scenarios
            ]
            mean = np.array([v.mean for v in vals])
            err = np.array([[v.mean - v.low, v.high - v.mean] for v in vals]).T
            ax.bar(xs, mean, width, yerr=np.nan_to_num(err), capsize=3, label=m)
        falls = [
            by[(s, m)].falls / by[(s, m)].runs if (s, m) in by else math.nan for s in scenarios
        ]
        axes[2].bar(xs, falls, width, label=m)
    axes[0].set_ylabel("speed RMSE (m/s)")
    axes[1].set_ylabel("tilt RMS (°)")
    axes[2].set_ylabel("share of runs fallen")
    axes[2].set_ylim(0, 1)
    axes[2].set_xticks(x, scenarios)
    for ax in axes:
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(title="feedback")
    axes[0].set_title("mean and 95 % CI over seeds")
    fig.tight_layout()
    _save(fig, path)


def _speed_figure(modes: Sequence[str], seed: int, path: Path, duration_s: float | None) -> None:
    spec = get_cl_scenario("speed_steps")
    fig = Figure(figsize=(11, 4.5))
    ax = fig.subplots()
    t = None
    for m in modes:
        r = run_closed_loop(spec, m, seed, duration_s=duration_s)
        t = r.truth.t_s
        fwd, _ = trunk_speeds(r.truth.q_wb, r.truth.v_w_mps)
        dt = float(np.median(np.diff(t)))
        fell = ", fell" if r.scores.fell else ""
        label = f"{m} (RMSE {r.scores.speed_tracking_rmse_mps:.3f} m/s{fell})"
        ax.plot(t, window_average(fwd, dt), label=label)
    if t is not None:
        ax.plot(t, spec.profile.over(t), "k--", label="target")
    for drop in spec.payloads:
        ax.axvline(drop.t_s, color="grey", lw=0.8)
        ax.text(drop.t_s, ax.get_ylim()[1], f" +{drop.payload.mass_kg:g} kg", va="top", fontsize=8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forward speed, 1 s mean (m/s)")
    ax.set_title(f"speed_steps, seed {seed}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def write_report(
    out: Path,
    records: Sequence[dict[str, Any]],
    seeds: Sequence[int],
    modes: Sequence[str],
    *,
    overwrite: bool,
    speed_figure: bool = True,
    duration_s: float | None = None,
) -> tuple[Path, list[Cell]]:
    """Write the report folder ``out``; returns the markdown path and the cells."""
    cells = cells_of(records)
    doc = {
        "seeds": list(seeds),
        "duration_s": duration_s,
        "cells": [c.as_dict() for c in cells],
        "runs": list(records),
    }
    with atomic_folder(out, overwrite=overwrite) as stage:
        (stage / "closed_loop.json").write_text(dumps_json(doc, indent=2))
        (stage / "closed_loop.md").write_text(_markdown(cells, seeds, speed_figure))
        _cells_figure(cells, stage / "cells.png")
        if speed_figure:
            _speed_figure(modes, min(seeds), stage / "speed_steps_seed.png", duration_s)
    return out / "closed_loop.md", cells
