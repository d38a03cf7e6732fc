"""SCRATCH: how well the stance-drift statistic separates sliding from still standing feet on
``cheetah_slip`` (test computed but never rejecting: ``drift_gate`` huge).

    TROTLAB_LEGGED_VARIANT=rigid PYTHONPATH=. python -m scratch.legged_drift_probe --seeds 0 1
"""

from __future__ import annotations

import argparse

import numpy as np

from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams

from .fit_deflection import OUT as PROFILE_PATH
from .legged_eval import prepare
from .legged_slip import _SLIDE_MPS, foot_speeds, parse_overrides, simulate_slip


def stance_index(stat: np.ndarray) -> np.ndarray:
    """(N, 4) stance sample index of each tested sample (−1 where not tested)."""
    k = np.full(stat.shape, -1)
    run = np.zeros(stat.shape[1], dtype=int)
    for i in range(stat.shape[0]):
        f = np.isfinite(stat[i])
        run = np.where(f, run + 1, 0)
        k[i] = run - 1
    return k


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--set", nargs="*", default=[])
    args = ap.parse_args()
    over = parse_overrides(args.set)
    prof = DeflectionProfile.load(str(PROFILE_PATH))
    for seed in args.seeds:
        run, summary = simulate_slip(seed, 12.0)
        t0, t1 = summary["patch_start_s"], summary["patch_end_s"]
        inp = prepare(run, profile=prof)
        for floor in (0.001, 0.002):
            for mem in (20.0,):
                p = LeggedEkfParams(
                    **{
                        "drift_gate": 1e12,
                        "drift_floor_m": floor,
                        "drift_memory_strides": mem,
                        **over,
                    }
                )
                res = LeggedEkf(p).run(inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust)
                t = inp.t_s
                st = res.drift_stat
                slides = foot_speeds(run, t) > _SLIDE_MPS
                tested = np.isfinite(st)
                on = ((t >= t0) & (t <= t1))[:, None]
                sl = tested & slides & on
                still = tested & ~slides & ~on & (t >= 3.0)[:, None]
                qs = (50, 90, 99)
                print(
                    f"seed {seed} floor {floor} mem {mem}: sliding n={sl.sum()} "
                    f"pct {np.percentile(st[sl], qs).round(1)}; still n={still.sum()} "
                    f"pct {np.percentile(st[still], qs).round(1)}"
                )
                kk = stance_index(st)
                for k in range(8):
                    a, b = sl & (kk == k), still & (kk == k)
                    if a.any() and b.any():
                        print(
                            f"   k={k}: sliding n={a.sum()} med {np.median(st[a]):.1f}; "
                            f"still n={b.sum()} med {np.median(st[b]):.1f} "
                            f"p90 {np.percentile(st[b], 90):.1f}"
                        )


if __name__ == "__main__":
    main()
