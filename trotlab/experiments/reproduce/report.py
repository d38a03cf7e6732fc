"""Write ``DIR/report.md``, ``DIR/report.html``, ``DIR/summary.json`` and the figures of a
reproduction.

The report is built once as a list of blocks (:mod:`~trotlab.experiments.document`) from the
typed summary and rendered to markdown and HTML. The "qualitative claims" (:mod:`.claims`) and
"what differs from the report and why" (:mod:`.differs`) sections are generated from the
measured values; every published number comes from :mod:`.published`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from estimation.conventions import GRAVITY_MPS2
from estimation.evaluation import MOCAP_LOWPASS_HZ, MOCAP_LOWPASS_ORDER

from .. import figures
from ..document import Block, write_report, write_text_atomic
from ..figures_mount import plot_mount_spectrum
from . import published, tables
from .ablation_tables import ablation_accel_table, ablation_table, gyro_error_sources_table
from .beyond_tables import beyond_table
from .claims import evaluate_claims
from .differs import what_differs
from .mount_tables import alignment_table, mount_table
from .pipeline import Reproduction
from .results import AblationMetrics, AblationRow, SensorAssumptions
from .summary import ReproductionSummary, summary_json
from .verdicts import finite

__all__ = [
    "ablation_findings",
    "build_blocks",
    "make_figures",
    "simulation_assumptions",
    "write_reproduction",
]

_ALL_TERMS = frozenset(
    "turn_on_bias bias_instability bias_random_walk noise scale misalignment mounting "
    "temperature lowpass quantisation saturation jitter drops latency".split()
)


def _vec(x: Sequence[float], scale: float = 1.0, digits: int = 3) -> str:
    return "(" + ", ".join(f"{scale * float(v):.{digits}f}" for v in x) + ")"


def simulation_assumptions(s: SensorAssumptions) -> list[str]:
    """What the simulated sensors assume, with where each number comes from.

    Sources: *digest* = the RM-G146 register digest (``shared/hardware/RM-G146.md``),
    *report* = the 2012 report, *J* = our judgement.
    """
    off = sorted(_ALL_TERMS - set(s.enabled))
    spread_2000 = published.GYRO_BIAS_SPREAD_DEG_S["2000"]
    return [
        f"Read rate {s.rate_hz:g} Hz (report); gyro ±{s.gyro_range_dps} °/s with DLPF "
        f"{s.gyro_dlpf_hz:g} Hz at {s.gyro_internal_rate_hz:g} Hz internal (the report's "
        f"driver setting, register values from the digest); accelerometer ±{s.accel_range_g} g, "
        f"its own output low-pass {s.accel_lowpass_hz:g} Hz (digest).",
        f"Accelerometer: fixed bias {_vec(s.accel_bias_mps2)} m/s² for this device (drawn "
        "once per reproduction at the report's §3.2 size, "
        f"±{published.ACCEL_INITIAL_BIAS_TEXT_MPS2:g} m/s²), noise density "
        f"{1e6 * s.accel_noise_mps2_rthz / GRAVITY_MPS2:.0f} µg/√Hz (digest, LIS331DLH-family "
        f"figure), scale errors {_vec(s.accel_scale_error, 100.0, 2)} % and cross-axis σ "
        f"{1e3 * s.accel_misalignment_std_rad:.1f} mrad (J).",
        f"Gyro: fixed bias {_vec(s.gyro_bias_deg_s)} °/s (J: a single part well inside the "
        f"datasheet's ±20 °/s), drifting as a Gauss–Markov process (τ = {s.gyro_bias_tau_s:g} "
        f"s, J) sized so that {published.GYRO_STILL_RECORDINGS} still recordings spread "
        f"{s.gyro_bias_spread_deg_s:.2f} °/s (report §3.2: {spread_2000:g} °/s at ±2000 °/s); "
        f"noise {s.gyro_noise_deg_s_rthz:.3f} °/s/√Hz (digest); scale errors "
        f"{_vec(s.gyro_scale_error, 100.0, 2)} % and cross-axis σ "
        f"{1e3 * s.gyro_misalignment_std_rad:.1f} mrad (J, inside the datasheet's ±6 % and "
        "±2 % bounds).",
        f"Chip mounted {s.mounting_error_deg:.1f}° off its nominal orientation (J); driver "
        f"timing jitter {s.jitter_std_ms:.1f} ms, latency {s.latency_ms:.1f} ms, "
        f"{100 * s.drop_probability:.1f} % dropped reads (J). "
        + (f"Switched off: {', '.join(off)}." if off else "Every error term is switched on."),
        "Estimated by the pipeline (never read from the simulator): accelerometer calibration "
        "(methods A/B/C), gyro bias (mean of the still recordings), MoCap time offset and "
        "relative rotation, attitude, forward acceleration and speed. The simulator's truth "
        "is used only to score them and, in ablations marked so, to replace one step.",
        f"MoCap: {published.MOCAP_RATE_HZ:g} Hz marker positions with about "
        f"{1e3 * published.MOCAP_PRECISION_M:g} mm noise and occlusions (report §6.1), "
        f"low-passed at {MOCAP_LOWPASS_HZ:g} Hz like the report (Butterworth, order "
        f"{MOCAP_LOWPASS_ORDER}, zero phase; the report gives no order); the robot is the "
        "project's Cheetah-cub MuJoCo model trotting at the report's "
        f"{published.GAIT_FREQ_HZ:g} Hz.",
    ]


_FINDING_METRICS = (
    ("gyro_only_rmse_deg", "gyro-only RMSE", "°"),
    ("gyro_only_end_deg", "gyro-only end error", "°"),
    ("pitch_rmse_deg", "pitch RMSE", "°"),
    ("kalman_corr", "forward-acc corr", ""),
    ("z_rmse", "Z RMSE", " m/s²"),
    ("speed_drift_mps", "speed error", " m/s"),
)
_FINDING_CHANGE = 0.1  # A metric is named when it changes by 10 % and beyond the run spread.


def _changes(r: AblationMetrics, ref: AblationMetrics, spread: AblationMetrics) -> list[str]:
    parts = []
    for key, label, unit in _FINDING_METRICS:
        new, old, sd = getattr(r, key), getattr(ref, key), getattr(spread, key)
        if not (finite(new) and finite(old)) or (finite(sd) and abs(new - old) <= sd):
            continue  # missing, or within the run-to-run spread of the reference row
        rel = (new - old) / abs(old) if old != 0 else 0.0
        if abs(rel) >= _FINDING_CHANGE:
            word = "up" if rel > 0 else "down"
            parts.append(f"{label} {word} {abs(rel) * 100:.0f} % ({old:.2f} → {new:.2f}{unit})")
    return parts


def ablation_findings(rows: Sequence[AblationRow]) -> list[str]:
    """One sentence per ablation row comparing it with the baseline (the error-free rows with
    the error-free 50 Hz row), chosen by the numbers."""
    base = next((r for r in rows if r.name == "baseline"), None)
    if base is None:
        return []
    ideal = next((r for r in rows if r.name == "ideal_50"), None)
    out = []
    for r in rows:
        if r is base:
            continue
        ref = ideal if ideal is not None and r.name.startswith("ideal_") else base
        if r is ref:
            ref = base
        parts = _changes(r.mean, ref.mean, ref.std)
        text = (
            f"vs `{ref.name}`: " + "; ".join(parts)
            if parts
            else f"no metric changes by 10 % and by more than `{ref.name}`'s run-to-run spread"
        )
        out.append(f"`{r.name}` ({r.description}): {text}.")
    return out


def _fmt_s(seconds: float) -> str:
    return f"{seconds:.1f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def make_figures(rep: Reproduction, fig_dir: Path) -> dict[str, Path]:
    """Draw every figure of the reproduction into ``fig_dir``; returns ``{key: path}``."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    tr, c1, o = rep.traces, rep.traces.cheetah, rep.traces.orient
    name = rep.summary.table_6_3_per_run[0].name
    slopes = {k: getattr(c1.slopes, k) for k in c1.angles_deg}
    out = {
        "calibration": figures.plot_calibration(
            fig_dir / "fig3_5_calibration.png", tr.calibration_residuals
        ),
        "drift": figures.plot_drift(
            fig_dir / "fig6_3_drift.png", c1.t_s, c1.angles_deg, slopes,
            f"Drift with and without Kalman filter and bias correction — {name}",
        ),
    }  # fmt: skip
    if c1.q_variants_pitch_deg:
        out["q_tuning"] = figures.plot_q_tuning(
            fig_dir / "fig6_4_q_tuning.png", c1.t_s, c1.mocap_deg[:, 1], c1.q_variants_pitch_deg
        )
    out["orient_run"] = figures.plot_orient_run(
        fig_dir / "fig6_5_orient_run.png", o.t_s, o.ref_deg, o.ekf_deg, o.gyro_deg, o.truth_deg
    )
    out["relative_rotation"] = figures.plot_relative_rotation(
        fig_dir / "fig6_6_relative_rotation.png", c1.t_s,
        c1.angles_deg["kalman_bias_corrected"], c1.mocap_before_deg, c1.mocap_deg,
    )  # fmt: skip
    labels = {"lowpass": "low-pass", "median": "median", "kalman": "Kalman"}
    signals = {"unfiltered": c1.fwd_raw, **{labels[k]: v for k, v in c1.filtered.items()}}
    out["accel_filters"] = figures.plot_accel_filters(
        fig_dir / "fig6_7_accel_filters.png", c1.t_s, c1.a_ref[:, 0], signals, c1.a_true[:, 0]
    )
    out["accel_axes"] = figures.plot_accel_axes(
        fig_dir / "fig6_8_accel_axes.png", c1.t_s, c1.a_ref, c1.lin_fwd_up, c1.a_true
    )
    out["speed"] = figures.plot_speed(
        fig_dir / "fig6_9_speed.png", c1.t_s, c1.v_int, c1.v_ref, c1.v_true
    )
    if tr.beyond is not None:
        bt = tr.beyond
        out["beyond_speed"] = figures.plot_speed_beyond(
            fig_dir / "beyond_speed.png",
            bt.t_s,
            bt.integrated_mps,
            (bt.truth_t_s, bt.truth_mps),
            bt.legged,
        )
    if tr.mount.spectra:
        out["mount"] = plot_mount_spectrum(
            fig_dir / "mount_spectrum.png", tr.mount.spectra, tr.mount.transients,
            0.5 * rep.summary.sensor.rate_hz, rep.summary.meta.model_variant,
        )  # fmt: skip
    return out


def _img(blocks: list[Block], fig_rel: Mapping[str, str], key: str, caption: str) -> None:
    """Append figure ``key`` with its caption when it was drawn."""
    if key in fig_rel:
        blocks.append(Block("img", caption, src=fig_rel[key]))


def _intro(s: ReproductionSummary) -> list[Block]:
    m = s.meta
    b = [
        Block("h1", "Reproduction of the 2012 Cheetah-cub IMU report in simulation"),
        Block(
            "p",
            f"Seed {m.seed}, {'--quick' if m.quick else 'full'} run, IMU preset "
            f"`{m.imu_preset}`, robot model `{m.model_variant}` (the model variants of "
            "`models/cheetah_cub/README.md`; `velcro`: the IMU board on a Velcro pad, hard "
            f"feet, hip gear play); {m.n_cheetah_runs} cheetah_runs of {m.cheetah_duration_s} s, "
            f"calib_run {m.calib_duration_s} s, orient_run {m.orient_duration_s} s, "
            f"{m.static_recordings} still recordings. Wall time {_fmt_s(m.runtime_s)}. The "
            "report's methodology (its Figure 6.2) is followed step by step; every table puts "
            "our simulated value beside the report's published one.",
        ),
        Block("h2", "Simulation assumptions"),
        Block("ul", items=tuple(simulation_assumptions(s.sensor))),
        Block("h2", "Qualitative claims of the report, checked with numbers"),
    ]
    claims = evaluate_claims(s)
    b.append(
        Block(
            "ul",
            items=tuple(f"**{c.verdict}** — {c.claim} {c.evidence.rstrip('.')}." for c in claims),
        )
    )
    b.append(Block("h2", "What differs from the report and why"))
    b.append(Block("ul", items=tuple(what_differs(s))))
    return b


def _calibration(s: ReproductionSummary, fig_rel: Mapping[str, str]) -> list[Block]:
    cal = s.calibration
    b = [
        Block("h2", "1. Accelerometer and gyro calibration (chapter 3)"),
        Block("table", table=tables.table_3_1(s.table_3_1)),
        Block(
            "p",
            f"Methods A and B use the {cal.n_static_readings} six_position readings; "
            f"method C the calib_run (sphere coverage {cal.coverage_c:.2f}"
            f"{', below the fit warning threshold' if cal.coverage_warning else ''}). "
            "Method B is fitted on the same 18 readings it is scored on, so its mean is zero by "
            "construction (the report's B column is not, which suggests its evaluation data "
            "differed from its fit data).",
        ),
    ]
    _img(b, fig_rel, "calibration", "Remaining bias per reading and method (cf. Fig. 3.5)")
    b.append(Block("table", table=tables.gyro_bias_table(s.gyro_bias)))
    return b


def _orient(s: ReproductionSummary, fig_rel: Mapping[str, str]) -> list[Block]:
    al = s.orient_run.alignment
    b = [
        Block("h2", "2. orient_run: relative rotation and attitude accuracy (§4.2, §6.3.1)"),
        Block("table", table=tables.orient_run_table(s.orient_run)),
        Block(
            "p",
            "Relative rotation MoCap→IMU recovered within "
            f"{al.rotation_error_deg:.2f}° of the simulated one. Time "
            "offset found by cross-correlation (the report aligned by hand); its error against "
            "the MoCap clock offset plus the IMU's own lag: "
            f"{al.time_offset_error_ms:.1f} ms on orient_run and "
            + ", ".join(f"{x:.1f}" for x in s.time_offset_error_ms)
            + " ms on the cheetah_runs.",
        ),
    ]
    _img(b, fig_rel, "orient_run", "orient_run roll/pitch: EKF, MoCap, gyro alone (cf. Fig. 6.5)")
    if s.gyro_error_sources:
        b.append(Block("table", table=gyro_error_sources_table(s.gyro_error_sources)))
    return b


def _cheetah(s: ReproductionSummary, fig_rel: Mapping[str, str]) -> list[Block]:
    b = [Block("h2", "3. Drift on the cheetah_runs (Table 6.2)")]
    b.append(Block("table", table=tables.table_6_2(s.table_6_2)))
    for key, cap in (
        ("drift", "Drift of three processing chains (cf. Fig. 6.3)"),
        ("q_tuning", "Small vs large gyro process noise Q (cf. Fig. 6.4)"),
        ("relative_rotation", "BEFORE/AFTER the relative rotation (cf. Fig. 6.6)"),
    ):
        _img(b, fig_rel, key, cap)
    b.append(Block("h2", "4. Forward acceleration: second Kalman filter vs baselines (Table 6.3)"))
    b += [Block("table", table=t) for t in tables.table_6_3(s.table_6_3_mocap, s.table_6_3_truth)]
    b.append(
        Block(
            "p",
            "Low-pass: Butterworth 10th order, 6 Hz, causal; median: 5 samples; Kalman: the "
            "locomotion-model filter (sine at twice the gait frequency), causal, amplitude prior "
            "from the MoCap peaks as in the report. Scored from the gait start to the end.",
        )
    )
    _img(b, fig_rel, "accel_filters", "Forward acceleration with each filter (cf. Fig. 6.7)")
    b.append(Block("h2", "5. Y vs Z axis, unfiltered (Table 6.4)"))
    b.append(Block("table", table=tables.table_6_4(s.table_6_4_mocap, s.table_6_4_truth)))
    _img(b, fig_rel, "accel_axes", "Reference vs unfiltered IMU per axis (cf. Fig. 6.8)")
    b.append(Block("h2", "6. Speed by integration (Figure 6.9)"))
    b.append(Block("table", table=tables.speed_table(s.speed)))
    _img(b, fig_rel, "speed", "Integrated speed vs MoCap (cf. Fig. 6.9)")
    return b


def _mount(s: ReproductionSummary, fig_rel: Mapping[str, str]) -> list[Block]:
    """The IMU mount (default model vs rigid) and the MoCap alignment's weight in the scores."""
    b = [Block("h2", "7. The IMU mount and the MoCap alignment")]
    if s.mount is not None:
        b.append(Block("table", table=mount_table(s.mount)))
        _img(b, fig_rel, "mount", "Raw forward accelerometer spectrum (physics rate and as "
             "sampled), rigid vs the default model, and the touchdown transients")  # fmt: skip
    if s.alignment_shifts:
        t = s.table_6_3_mocap
        b.append(Block("table", table=alignment_table(
            s.table_6_4_mocap.y, (t.lowpass, t.median, t.kalman), s.alignment_shifts)))  # fmt: skip
    return b


def _ablations(s: ReproductionSummary) -> list[Block]:
    if not s.ablations:
        return []
    return [
        Block("h2", "8. Ablations: the report's further work"),
        Block("table", table=ablation_table(s.ablations)),
        Block("table", table=ablation_accel_table(s.ablations)),
        Block("ul", items=tuple(ablation_findings(s.ablations))),
    ]


def _beyond(s: ReproductionSummary, fig_rel: Mapping[str, str]) -> list[Block]:
    """The legged-inertial filter beside the report's chain (issue 11)."""
    if not s.beyond:
        return []
    b = [
        Block("h2", "9. Beyond the report: instantaneous attitude and speed"),
        Block(
            "p",
            "The report's goal was the instantaneous roll, pitch, forward and upward speed of "
            "the trotting robot (§1). Its integrated speed drifts (section 6). The legged-"
            "inertial filter adds what the robot already knows — the servo commands, the CPG "
            "phase and the leg geometry — to the same IMU samples. `legged_soft_mount` is its "
            "tuning for an IMU on a compliant pad (the default robot's Velcro mount). It needs "
            "the IMU's true sample times: stamped by sample index (`--imu report_2012`), the "
            "IMU's clock drifts against the controller's and the legged rows lose most of "
            "their advantage.",
        ),
        Block("table", table=beyond_table(s.beyond)),
    ]
    _img(b, fig_rel, "beyond_speed", "Forward speed with the legged filters (cf. Fig. 6.9)")
    return b


def build_blocks(summary: ReproductionSummary, fig_rel: Mapping[str, str]) -> list[Block]:
    """The report's blocks from the summary and the relative figure paths."""
    return [
        *_intro(summary),
        *_calibration(summary, fig_rel),
        *_orient(summary, fig_rel),
        *_cheetah(summary, fig_rel),
        *_mount(summary, fig_rel),
        *_ablations(summary),
        *_beyond(summary, fig_rel),
        Block("h2", "Reproducibility"),
        Block(
            "p",
            "All randomness comes from one seed through `numpy.random.SeedSequence.spawn`; "
            "scenario seeds and the EKF tuning are in `summary.json` next to this report.",
        ),
    ]


def write_reproduction(rep: Reproduction, out_dir: str | Path) -> dict[str, Path]:
    """Figures, ``report.md``, ``report.html`` and ``summary.json`` of a reproduction.

    Returns:
        Paths: ``report_md``, ``report_html``, ``summary_json`` and one per figure.
    """
    out = Path(out_dir)
    figs = make_figures(rep, out / "figures")
    rel = {k: str(p.relative_to(out)) for k, p in figs.items()}
    md, page = write_report(
        out, build_blocks(rep.summary, rel), "trotlab reproduction of the 2012 report"
    )
    js = write_text_atomic(out / "summary.json", summary_json(rep.summary))
    return {"report_md": md, "report_html": page, "summary_json": js, **figs}
