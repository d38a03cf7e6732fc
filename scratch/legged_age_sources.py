"""SCRATCH: which part of the commanded-angle error biases the legged filter's sample ages?

The filter gets the true joint angles (no noise) plus the commanded-angle model's residual
(commanded + profile − true) on a subset of joints: none, hips, knees, all (= commanded).
Commanded-angle parameters and contact windows throughout. Training seeds only.

    TROTLAB_LEGGED_CACHE=/tmp/c PYTHONPATH=. python -m scratch.legged_age_sources --seeds 1 2 3
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams, lowpass_group_delay_s

from .fit_deflection import OUT as PROFILE_PATH
from .legged_age_probe import true_ages
from .legged_data import simulate
from .legged_eval import prepare, score

MASKS = {
    "none": [],
    "hips": [0, 1, 2, 3],
    "knees": [4, 5, 6, 7],
    "all": list(range(8)),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--shift-ms", type=float, nargs="*", default=[])
    ap.add_argument("--set", nargs="*", default=[])
    args = ap.parse_args()
    desc = load_robot_description()
    prof = DeflectionProfile.load(str(PROFILE_PATH))
    prm = LeggedEkfParams().replace(**{k: float(v) for k, v in (a.split("=") for a in args.set)})
    for seed in args.seeds:
        run = simulate(seed)
        inp = prepare(run, profile=prof)
        tr = run.truth
        names = list(tr.joint_names)
        cols = [names.index(n) for n in desc.servo_order]
        q_true = np.stack([np.interp(inp.t_s, tr.t_s, tr.joint_pos_rad[:, j]) for j in cols], 1)
        resid = inp.joints - q_true
        ag, aa = true_ages(run)
        k = inp.t_s > 5.0
        g_ms, a_ms = np.median(ag[k]) * 1e3, np.median(aa[k]) * 1e3
        line = [f"seed {seed} (true gyro {g_ms:.1f} accel {a_ms:.1f} ms):"]
        for name, m in MASKS.items():
            j = q_true.copy()
            j[:, m] += resid[:, m]
            res = LeggedEkf(prm).run(inp.gyro, inp.accel, inp.dt, j, inp.trust, t_s=inp.t_s)
            own = dataclasses.replace(
                inp, t_true_s=np.where(np.isfinite(res.t_s), res.t_s, inp.t_s)
            )
            s = score(own, run, res.v_w_mps, res.q_wb, res.q_ws, res.cov_v)
            eg = np.nanmedian((res.gyro_delay_s - lowpass_group_delay_s(256.0))[k]) * 1e3
            ea = np.nanmedian((res.age_s - lowpass_group_delay_s(37.0))[k]) * 1e3
            line.append(
                f"{name}: g {eg:.1f} a {ea:.1f} ms pitch {s['body_pitch_rmse_deg']:.3f} "
                f"fwd {s['forward_speed_rmse_mps']:.3f};"
            )
        print("  ".join(line), flush=True)


if __name__ == "__main__":
    main()
