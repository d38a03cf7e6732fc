"""EXPERIMENT SCRIPT (issue #10, not project code): in-band (timing) vs out-of-band error.

For each variant and seed: ``cheetah_run`` 6 s, the log as ``trotlab simulate -o`` writes it,
``trotlab estimate --filter ekf`` (kept in ``results3/logs/<variant>/est_<seed>.mcap``; reused
when present), then :func:`estimation.evaluation.evaluate_log` against MoCap with the
IMU-MoCap clock offset shifted by each of SHIFTS ms (``EvaluationOptions.mocap_shift_s``: what a
hand alignment that far off costs; 0 = the fitted offset, what ``trotlab evaluate`` scores).

Besides each filter's correlation it prints the report-style decomposition est = g·ref + e
solved from (corr, SNR, RMSE): the in-phase gain g and the RMS of the uncorrelated error.
The report's Table 6.3/6.4 numbers give raw g 0.53 / e 2.82, median 0.44 / 1.86, KF 0.49 / 1.69.

Usage: python scratch/realism3_shift.py SEEDS SHIFTS_MS VARIANT [VARIANT ...]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from realism2_scan import _cli, parse_seeds
from realism3_candidates import candidate

from estimation.evaluation import EvaluationOptions, evaluate_log
from estimation.logio import read_log
from sim.scenarios import run_scenario
from trotlab.commands.simulate import write_mcap_output

FILTERS = ("raw", "lowpass", "median", "kalman")
LOGS = Path(__file__).parent / "results3" / "logs"


def decompose(s) -> tuple[float, float]:
    """(g, RMS of e) of est = g·ref + e from corr, SNR (dB) and RMSE."""
    r = 10 ** (-s.snr_db / 10)
    k = 1 / s.corr**2 - 1
    g = (2 + math.sqrt(max(4 - 4 * (1 + k) * (1 - r), 0.0))) / (2 * (1 + k))
    return g, math.sqrt(k) * g * s.rmse / math.sqrt(r)


def mean_line(rows: list[list[float]]) -> str:
    """Mean ± std of each filter's corr, mean (g, e) of raw and KF, and the order count, of
    rows ``[raw, lowpass, median, kalman, g_raw, e_raw, g_kf, e_kf]``."""
    a = np.array(rows)
    order = int(np.sum((a[:, 0] < a[:, 2]) & (a[:, 2] < a[:, 3])))
    m, sd = a.mean(0), a.std(0)
    corr = " ".join(f"{k} {m[i]:.3f}±{sd[i]:.2f}" for i, k in enumerate(FILTERS))
    g = " | raw g {:.2f} e {:.2f} | KF g {:.2f} e {:.2f}".format(*m[4:])
    return corr + g + f" | order {order}/{len(rows)}"


def est_log(seed: int, text: str) -> Path:
    folder = LOGS / text
    folder.mkdir(parents=True, exist_ok=True)
    est = folder / f"est_{seed}.mcap"
    if not est.exists():
        run = folder / f"run_{seed}.mcap"
        run.unlink(missing_ok=True)
        res = run_scenario("cheetah_run", seed=seed, duration_s=6.0, variant=candidate(text))
        write_mcap_output(res, run)
        _cli(["estimate", str(run), "-o", str(est), "--filter", "ekf"])
        run.unlink()
    return est


def main() -> None:
    seeds = parse_seeds(sys.argv[1])
    shifts = [float(x) for x in sys.argv[2].split(",")]
    for text in sys.argv[3:]:
        logs = [read_log(est_log(s, text)) for s in seeds]
        for sh in shifts:
            rows = []
            for s, log in zip(seeds, logs, strict=True):
                opts = EvaluationOptions(reference="mocap", mocap_shift_s=sh * 1e-3)
                fa = evaluate_log(log, opts).estimates["ekf"].forward_accel.filters
                rows.append([fa[k].corr for k in FILTERS] + [*decompose(fa["raw"]),
                            *decompose(fa["kalman"])])  # fmt: skip
                print(f"{text:22} shift {sh:5.1f} seed {s:4d} " + " ".join(
                    f"{k} {fa[k].corr:.3f}" for k in FILTERS) + " | raw g {:.2f} e {:.2f} | "
                    "KF g {:.2f} e {:.2f}".format(*tuple(rows[-1][4:])), flush=True)  # fmt: skip
            print(f"{text:22} shift {sh:5.1f} MEAN " + mean_line(rows), flush=True)


if __name__ == "__main__":
    main()
