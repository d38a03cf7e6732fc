"""SCRATCH: where the in-loop legged filter's uphill speed bias comes from (issue 12).

On a truth-fed ``speed_steps`` run (the estimate-fed loop's own inputs: the same IMU draws, the
controller's frames), offline: the filter's forward-speed bias on the 6° section and off it with
contact from the CPG windows, with the true contacts, and with candidate parameters; and the
true forward velocity of the feet the windows trust, per leg pair and phase bin.

    PYTHONPATH=. python -m scratch.legged_slope_probe --seeds 0 1 --set drift_gate=6
"""

from __future__ import annotations

import argparse

import numpy as np

from estimation.conventions import quat_to_mat
from estimation.estimators.legged import DEFAULT_PROFILE
from estimation.legged.contact import ContactParams
from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.inputs import leg_inputs_from_commands
from estimation.legged.joints import DeflectionProfile
from estimation.legged.kinematics import LegKinematics
from sim.closed_loop.run import run_closed_loop
from sim.closed_loop.sensing import unknown_terrain_params
from sim.imu import simulate_imu
from sim.imu_params import preset

from .legged_slip import parse_overrides, true_feet_w


def heading_speed(q_wb: np.ndarray, v_w: np.ndarray) -> np.ndarray:
    h = quat_to_mat(q_wb)[:, :2, 0]
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    return np.sum(v_w[:, :2] * h, 1)


def true_foot_forward(truth, t: np.ndarray) -> np.ndarray:
    """(N, 4) true forward (heading-frame) velocity of each foot centre at ``t``."""
    pw, R = true_feet_w(truth, t)
    v = np.gradient(pw, t, axis=0)
    h = R[:, :2, 0] / np.linalg.norm(R[:, :2, 0], axis=1, keepdims=True)
    return np.einsum("nlk,nk->nl", v[..., :2], h)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--set", nargs="*", default=[])
    args = ap.parse_args()
    over = parse_overrides(args.set)
    desc = load_robot_description()
    prof = DeflectionProfile.load(str(DEFAULT_PROFILE))
    for seed in args.seeds:
        res = run_closed_loop("speed_steps", "truth", seed)
        tr, tc = res.truth, res.trace
        imu = simulate_imu(tr, preset("seed_2012"), np.random.default_rng([seed, 1])).imu
        t = imu.t_s
        gyro = imu.gyro_rad_s.copy()
        acc = imu.accel_mps2.copy()
        gyro[~imu.valid] = np.nan
        acc[~imu.valid] = np.nan
        dt = np.diff(t, prepend=t[0] - 0.02)
        x = np.interp(t, tr.t_s, tr.p_wb_m[:, 0])
        v_true = np.interp(t, tr.t_s, heading_speed(tr.q_wb, tr.v_w_mps))
        slope = (x > 0.3) & (x < 1.6) & (t > 1.5)
        flat = ~slope & (t > 1.5)
        touch = (tr.t_s, tr.contacts)
        cases = {
            "windows": ({}, None),
            "true_contacts": ({}, touch),
            "candidate": (over, None),
        }
        line = [f"seed {seed}:"]
        for name, (o, tch) in cases.items():
            legs = leg_inputs_from_commands(
                t, tc.t_s, tc.command_rad, tc.phase_rad, tc.amplitude, desc,
                profile=prof, contact=ContactParams(), touch=tch,
            )  # fmt: skip
            p = unknown_terrain_params().replace(**o)
            out = LeggedEkf(p).run(gyro, acc, dt, legs.joints_rad, legs.trust, t_s=t)
            t_own = np.where(np.isfinite(out.t_s), out.t_s, t)
            v_ref = np.interp(t_own, tr.t_s, heading_speed(tr.q_wb, tr.v_w_mps))
            e = heading_speed(out.q_wb, out.v_w_mps) - v_ref
            q_ref = tr.q_wb[np.clip(np.searchsorted(tr.t_s, t_own), 0, len(tr.t_s) - 1)]
            pitch_err = np.degrees(
                np.arcsin(-quat_to_mat(out.q_wb)[:, 2, 0]) - np.arcsin(-quat_to_mat(q_ref)[:, 2, 0])
            )
            line.append(
                f"{name}: bias slope {np.nanmean(e[slope]):+.3f} flat {np.nanmean(e[flat]):+.3f}"
                f" (pitch error on the slope {np.nanmean(pitch_err[slope]):+.2f}°);"
            )
        print("  ".join(line), flush=True)
        legs = leg_inputs_from_commands(
            t, tc.t_s, tc.command_rad, tc.phase_rad, tc.amplitude, desc, profile=prof
        )
        vf = true_foot_forward(tr, t)
        ph = np.degrees(legs.phase_rad)
        for pair, cols in (("front", [0, 1]), ("rear", [2, 3])):
            for lo in range(0, 360, 30):
                cells = []
                for name, sel in (("flat", flat), ("slope", slope)):
                    m = sel[:, None] & (ph[:, cols] >= lo) & (ph[:, cols] < lo + 30)
                    w = legs.trust[:, cols][m]
                    v = vf[:, cols][m]
                    cells.append(
                        f"{name} trust {w.mean():.2f} v_foot {np.median(v):+.3f}"
                        if m.any()
                        else f"{name} -"
                    )
                print(f"   {pair} {lo:3d}-{lo + 30:3d}: " + " | ".join(cells))
        # The joint model's kinematic speed error in the trusted windows (commanded+profile
        # against the true angles), and with the feet's own motion.
        names = list(tr.joint_names)
        q_true = np.stack(
            [np.interp(t, tr.t_s, tr.joint_pos_rad[:, names.index(n)]) for n in desc.servo_order],
            1,
        )
        kin = LegKinematics(desc)
        idx = np.clip(np.searchsorted(tr.t_s, t), 0, len(tr.t_s) - 1)
        R = quat_to_mat(tr.q_wb[idx])
        dp = kin.foot_positions_b(legs.joints_rad[:, :4], legs.joints_rad[:, 4:]) - (
            kin.foot_positions_b(q_true[:, :4], q_true[:, 4:])
        )
        dv = -np.gradient(np.einsum("nij,nlj->nli", R, dp), t, axis=0)  # kinematic speed error
        h = R[:, :2, 0] / np.linalg.norm(R[:, :2, 0], axis=1, keepdims=True)
        dv_fwd = np.einsum("nlk,nk->nl", dv[..., :2], h)
        for name, sel in (("flat", flat), ("slope", slope)):
            w = legs.trust * sel[:, None]
            per_pair = [
                float(np.sum((dv_fwd * w)[:, c]) / np.sum(w[:, c])) for c in ([0, 1], [2, 3])
            ]
            tot = dv_fwd - vf  # joint model's error less the foot's own motion
            total = float(np.sum(tot * w) / np.sum(w))
            print(
                f"   {name}: trust-weighted forward speed error of the joint model "
                f"front {per_pair[0]:+.3f} rear {per_pair[1]:+.3f} m/s; with the feet's "
                f"motion, all legs {total:+.3f} m/s"
            )
        print(f"   mean true speed slope {v_true[slope].mean():.3f} flat {v_true[flat].mean():.3f}")


if __name__ == "__main__":
    main()
