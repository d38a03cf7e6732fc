"""EXPERIMENT SCRIPT (issue #10, not project code): an IMU time base that runs off 50 Hz.

The report treated its IMU file as 50 Hz samples (§6.1, §6.2: MoCap interpolated "from 250 to
50 Hz" and offset by hand); a chip clock a fraction ε off makes the IMU's sample times drift
against the (crystal-locked) MoCap by ε·t. Measured here without re-simulating: the kept
estimate logs of ``realism3_shift.py`` with the MoCap clock stretched by (1 + ε) about the
run's middle (the relative drift is what matters), then :func:`evaluate_log` against MoCap,
which fits one clock offset as ``trotlab evaluate`` does. Prints corr per filter and the
report-style decomposition (g, e) of raw and KF.

Usage: python scratch/realism3_drift.py SEEDS EPS_PERCENT VARIANT [VARIANT ...]
"""

from __future__ import annotations

import sys
from dataclasses import replace

from realism2_scan import parse_seeds
from realism3_shift import FILTERS, decompose, est_log, mean_line

from estimation.evaluation import EvaluationOptions, evaluate_log
from estimation.logio import read_log


def main() -> None:
    seeds = parse_seeds(sys.argv[1])
    eps = [float(x) * 1e-2 for x in sys.argv[2].split(",")]
    for text in sys.argv[3:]:
        logs = [read_log(est_log(s, text)) for s in seeds]
        for e in eps:
            rows = []
            for seed, log in zip(seeds, logs, strict=True):
                t = log.mocap.t_s
                mid = 0.5 * (t[0] + t[-1])
                mocap = replace(log.mocap, t_s=mid + (t - mid) * (1.0 + e))
                lg = replace(log, mocap=mocap)
                fa = evaluate_log(lg, EvaluationOptions(reference="mocap")).estimates["ekf"]
                f = fa.forward_accel.filters
                rows.append([f[k].corr for k in FILTERS] + [*decompose(f["raw"]),
                            *decompose(f["kalman"])])  # fmt: skip
                print(f"{text:22} eps {100 * e:4.1f}% seed {seed:4d} " + " ".join(
                    f"{k} {f[k].corr:.3f}" for k in FILTERS), flush=True)  # fmt: skip
            print(f"{text:22} eps {100 * e:4.1f}% MEAN " + mean_line(rows), flush=True)


if __name__ == "__main__":
    main()
