"""SCRATCH: the issue-11 comparison table on simulated 30 s cheetah_runs, train and held-out.

Tuning (filter noise, contact windows, deflection profile) used only the training seeds 0–3;
seeds 4–7 are held out. Rows: the legged EKF per input set (commanded, commanded with the
calibrated deflection profile, encoders, encoders + touch), kinematics-only odometry, the
report's integration (gravity-free acceleration integrated), the attitude EKF's angles; at
50 and 200 Hz.

    PYTHONPATH=. python -m scratch.legged_table --out /tmp/legged_table.json

The robot is ``TROTLAB_LEGGED_VARIANT`` (default rigid, :mod:`scratch.legged_data`).
``legged_table_results.json`` is the rigid robot, ``legged_table_results_velcro.json`` the
Velcro-mounted one (the ``cheetah_run`` default; same training seeds, the rigid-fitted
profile: a profile fitted on the Velcro training seeds did not help, forward 0.077 vs 0.074
m/s held out). Both measured 2026-12-18 with the defaults of that afternoon.
``legged_table_results_drift.json``: the rigid robot at 50 Hz with the stance-drift test on
(``drift_gate`` 9, the default since the evening of 2026-12-18; ``--rates 50``).
``legged_table_results_velcro_soft.json``: the Velcro robot with the row
``commanded+profile+soft_mount`` (``LeggedEkfParams.soft_mount``, the night of 2026-12-18).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from estimation.legged.contact import ContactParams
from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams

from .fit_deflection import OUT as PROFILE_PATH
from .fit_deflection import TRAIN_SEEDS
from .legged_data import simulate
from .legged_eval import (
    attitude_baseline,
    body_quat,
    kinematics_only,
    prepare,
    report_integration,
    score,
)

HELD_OUT_SEEDS = (4, 5, 6, 7, 8, 9, 10, 11)
METRICS = (
    "forward_speed_rmse_mps",
    "forward_speed_bias_mps",
    "up_speed_rmse_mps",
    "forward_speed_error_slope_mps_per_s",
    "distance_error_pct",
    "body_roll_rmse_deg",
    "body_pitch_rmse_deg",
    "roll_rmse_deg",
    "pitch_rmse_deg",
    "nees_in_band_share",
    "nees_mean",
    "nees_above_share",
)
INPUT_SETS = {
    "commanded": dict(inputs="commanded", touch=False, profile=False),
    "commanded+profile": dict(inputs="commanded", touch=False, profile=True),
    "commanded+profile+soft_mount": dict(inputs="commanded", touch=False, profile=True, soft=True),
    "encoders": dict(inputs="encoders", touch=False, profile=False),
    "encoders+touch": dict(inputs="encoders", touch=True, profile=False),
}


def rows_for_seed(seed: int, rate_hz: float, profile: DeflectionProfile, run=None) -> dict:
    run = run if run is not None else simulate(seed, 30.0)
    out: dict[str, dict[str, float]] = {}
    att_done = False
    for name, cfg in INPUT_SETS.items():
        enc = cfg["inputs"] == "encoders"
        contact = ContactParams.for_encoders() if enc else ContactParams()
        params = LeggedEkfParams.encoders() if enc else LeggedEkfParams()
        if cfg.get("soft"):
            params = LeggedEkfParams.soft_mount()
        inp = prepare(
            run,
            inputs=cfg["inputs"],
            touch=cfg["touch"],
            rate_hz=rate_hz,
            profile=profile if cfg["profile"] else None,
            contact=contact,
        )
        res = LeggedEkf(params).run(inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust, t_s=inp.t_s)
        # Each row describes its own instant (stamp − the estimated accelerometer age).
        own = dataclasses.replace(inp, t_true_s=np.where(np.isfinite(res.t_s), res.t_s, inp.t_s))
        out[f"legged/{name}"] = score(own, run, res.v_w_mps, res.q_wb, res.q_ws, res.cov_v)
        att = attitude_baseline(inp)
        q_wb_att = body_quat(att.q_ws, run_q_bs(inp))
        if name in ("commanded+profile", "encoders"):
            v_kin = kinematics_only(inp, att.q_ws)
            out[f"kinematics_only/{name}"] = score(inp, run, v_kin, q_wb_att, att.q_ws)
        if not att_done:
            v_int = report_integration(inp, att.q_ws, run_q_bs(inp))
            out["report_integration"] = score(inp, run, v_int, q_wb_att, att.q_ws)
            att_done = True
    return out


def run_q_bs(inp) -> np.ndarray:
    from estimation.legged.description import load_robot_description

    return load_robot_description().q_bs


def aggregate(per_seed: dict[int, dict], seeds) -> dict[str, dict[str, float]]:
    names = per_seed[seeds[0]].keys()
    agg = {}
    for n in names:
        agg[n] = {}
        for m in METRICS:
            vals = [per_seed[s][n].get(m) for s in seeds]
            if all(v is not None for v in vals):
                agg[n][m] = float(np.mean(vals))
                agg[n][m + "_worst"] = float(
                    np.min(vals) if m == "nees_in_band_share" else np.max(np.abs(vals))
                )
    return agg


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="/tmp/legged_table.json")
    ap.add_argument("--rates", type=float, nargs="+", default=[50.0, 200.0])
    args = ap.parse_args()
    profile = DeflectionProfile.load(str(PROFILE_PATH))
    t0 = time.time()
    result: dict = {"train_seeds": list(TRAIN_SEEDS), "held_out_seeds": list(HELD_OUT_SEEDS)}
    runs = {s: simulate(s, 30.0) for s in TRAIN_SEEDS + HELD_OUT_SEEDS}
    for rate in args.rates:
        per_seed = {s: rows_for_seed(s, rate, profile, runs[s]) for s in runs}
        result[f"{rate:g}Hz"] = {
            "train": aggregate(per_seed, TRAIN_SEEDS),
            "held_out": aggregate(per_seed, HELD_OUT_SEEDS),
            "per_seed": {str(k): v for k, v in per_seed.items()},
        }
    result["wall_s"] = time.time() - t0
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1)
    for rate in args.rates:
        for split in ("train", "held_out"):
            print(f"\n== {rate:g} Hz, {split} ==")
            for name, row in result[f"{rate:g}Hz"][split].items():
                cells = " ".join(f"{row.get(m, float('nan')):8.4f}" for m in METRICS)
                print(f"{name:32s} {cells}")


if __name__ == "__main__":
    main()
