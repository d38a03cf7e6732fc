"""SCRATCH: where the in-loop legged filter's forward-speed bias on speed_steps comes from.

On a truth-fed ``speed_steps`` run, offline with the same IMU draws and controller frames:
the filter's forward-speed bias on the flat start, the 6° section and the flat payload part
(after 8.5 s), with commanded angles (+ profile), with the true joint angles (no noise,
commanded tuning), and with candidate parameters (``--set``).

    PYTHONPATH=. python -m scratch.speed_steps_bias_probe --seeds 0 1
"""

from __future__ import annotations

import argparse

import numpy as np

from estimation.estimators.legged import DEFAULT_PROFILE
from estimation.legged.contact import ContactParams
from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.inputs import leg_inputs_from_commands
from estimation.legged.joints import DeflectionProfile
from sim.closed_loop.run import run_closed_loop
from sim.closed_loop.sensing import unknown_terrain_params
from sim.imu import simulate_imu
from sim.imu_params import preset

from .legged_slip import parse_overrides
from .legged_slope_probe import heading_speed

PAYLOAD_T_S = 8.5


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--set", nargs="*", default=[])
    ap.add_argument("--mode", default="truth")
    args = ap.parse_args()
    over = parse_overrides(args.set)
    desc = load_robot_description()
    prof = DeflectionProfile.load(str(DEFAULT_PROFILE))
    for seed in args.seeds:
        res = run_closed_loop("speed_steps", args.mode, seed)
        tr, tc = res.truth, res.trace
        imu = simulate_imu(tr, preset("seed_2012"), np.random.default_rng([seed, 1])).imu
        t = imu.t_s
        gyro = imu.gyro_rad_s.copy()
        acc = imu.accel_mps2.copy()
        gyro[~imu.valid] = np.nan
        acc[~imu.valid] = np.nan
        dt = np.diff(t, prepend=t[0] - 0.02)
        x = np.interp(t, tr.t_s, tr.p_wb_m[:, 0])
        fell_t = res.scores.fall_time_s if res.scores.fell else np.inf
        ok = (t > 1.5) & (t < fell_t)
        slope = ok & (x > 0.3) & (x < 1.6)
        payload = ok & ~slope & (t > PAYLOAD_T_S)
        flat = ok & ~slope & ~payload
        legs = leg_inputs_from_commands(
            t, tc.t_s, tc.command_rad, tc.phase_rad, tc.amplitude, desc,
            profile=prof, contact=ContactParams(),
        )  # fmt: skip
        names = list(tr.joint_names)
        q_true = np.stack(
            [np.interp(t, tr.t_s, tr.joint_pos_rad[:, names.index(n)]) for n in desc.servo_order],
            1,
        )
        cases = {
            "commanded": ({}, legs.joints_rad),
            "true_angles": ({}, q_true),
            "candidate": (over, legs.joints_rad),
        }
        line = [f"seed {seed} ({args.mode}, fell {res.scores.fell}):"]
        for name, (o, joints) in cases.items():
            p = unknown_terrain_params().replace(**o)
            out = LeggedEkf(p).run(gyro, acc, dt, joints, legs.trust, t_s=t)
            t_own = np.where(np.isfinite(out.t_s), out.t_s, t)
            v_ref = np.interp(t_own, tr.t_s, heading_speed(tr.q_wb, tr.v_w_mps))
            e = heading_speed(out.q_wb, out.v_w_mps) - v_ref
            cells = " ".join(
                f"{lab} {np.nanmean(e[m]):+.3f}" if m.any() else f"{lab} -"
                for lab, m in (("flat", flat), ("slope", slope), ("payload", payload))
            )
            line.append(f"{name}: {cells};")
        print("  ".join(line), flush=True)


if __name__ == "__main__":
    main()
