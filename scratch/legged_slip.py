"""SCRATCH: the slip measurement of issue 11 on ``cheetah_slip`` (a 0.4 m sheet of μ 0.1).

Per seed: the legged filter (commanded angles + profile, contact from the CPG phase,
seed_2012 IMU at 50 Hz) on the slip run; which standing feet slid on the patch (the true foot
speed from the leg kinematics on the true joint angles and trunk pose) and how many of those
leg samples the filter's χ² gate rejected, against the rejection rate off the patch; the
forward speed error on the patch and 1 s after it (RMS over the next second, and the largest
|error| of a one-stride (0.4 s) moving mean), with and without the gate (``gate_nis=0``).

    TROTLAB_LEGGED_VARIANT=rigid PYTHONPATH=. python -m scratch.legged_slip --seeds 4 5 6 7
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os

import numpy as np

from estimation.conventions import quat_to_mat
from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.kinematics import LegKinematics
from estimation.legged.params import LeggedEkfParams
from sim.control_replay import replay_controller
from sim.scenarios import run_scenario

from .fit_deflection import OUT as PROFILE_PATH
from .legged_data import Run
from .legged_eval import prepare, score

_SLIDE_MPS = 0.05  # a standing foot faster than this (horizontal) slides
_STRIDE_S = 0.4  # one gait period at 2.5 Hz


def simulate_slip(seed: int, duration_s: float) -> tuple[Run, dict]:
    variant = os.environ.get("TROTLAB_LEGGED_VARIANT", "rigid")
    res = run_scenario("cheetah_slip", seed=seed, duration_s=duration_s, variant=variant)
    log = replay_controller(seed, res.preset, duration_s, res.world.dt_s)
    return Run(seed, duration_s, res.truth, log, res.world, res), res.summary


def true_feet_w(truth, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """True foot centres in the world (N, 4, 3) and trunk rotations (N, 3, 3) at ``t_s``
    (the leg kinematics on the true joint angles and trunk pose)."""
    desc = load_robot_description()
    kin = LegKinematics(desc)
    names = list(truth.joint_names)
    cols = [names.index(n) for n in desc.servo_order]
    q = np.stack([np.interp(t_s, truth.t_s, truth.joint_pos_rad[:, j]) for j in cols], 1)
    idx = np.clip(np.searchsorted(truth.t_s, t_s), 0, len(truth.t_s) - 1)
    R = quat_to_mat(truth.q_wb[idx])
    p = np.stack([np.interp(t_s, truth.t_s, truth.p_wb_m[:, i]) for i in range(3)], 1)
    return np.einsum("nij,nlj->nli", R, kin.foot_positions_b(q[:, :4], q[:, 4:])) + p[:, None], R


def parse_overrides(items: list[str]) -> dict[str, float]:
    """``["name=value", ...]`` → LeggedEkfParams overrides."""
    return {k: float(v) for k, v in (kv.split("=") for kv in items)}


def foot_speeds(run: Run, t_s: np.ndarray) -> np.ndarray:
    """(N, 4) true horizontal foot-centre speeds at ``t_s`` (kinematics on true angles)."""
    pw, _ = true_feet_w(run.truth, t_s)
    dt = np.diff(t_s, prepend=t_s[0] - 1.0)
    v = np.diff(pw, axis=0, prepend=pw[:1]) / np.where(dt > 0, dt, np.nan)[:, None, None]
    return np.linalg.norm(v[..., :2], axis=2)


def measure(seed: int, duration_s: float, overrides: dict[str, float] | None = None) -> dict:
    run, summary = simulate_slip(seed, duration_s)
    t0, t1 = summary["patch_start_s"], summary["patch_end_s"]
    prof = DeflectionProfile.load(str(PROFILE_PATH))
    inp = prepare(run, profile=prof)
    out: dict = {"seed": seed, "patch_s": [t0, t1]}
    cases = [("gate", LeggedEkfParams()), ("no_gate", LeggedEkfParams(gate_nis=0))]
    if overrides:
        cases = [("default", LeggedEkfParams()), ("candidate", LeggedEkfParams(**overrides))]
    for name, params in cases:
        res = LeggedEkf(params).run(inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust, t_s=inp.t_s)
        t = np.where(np.isfinite(res.t_s), res.t_s, inp.t_s)
        own = dataclasses.replace(inp, t_true_s=t)
        whole = score(own, run, res.v_w_mps, res.q_wb)
        # Forward error per row, as score() computes it.
        tr = run.truth
        v_t = np.stack([np.interp(t, tr.t_s, tr.v_w_mps[:, i]) for i in range(3)], 1)
        h_e = quat_to_mat(res.q_wb)[:, :2, 0]
        h_t = quat_to_mat(tr.q_wb[np.clip(np.searchsorted(tr.t_s, t), 0, len(tr) - 1)])[:, :2, 0]
        h_e /= np.linalg.norm(h_e, axis=1, keepdims=True)
        h_t /= np.linalg.norm(h_t, axis=1, keepdims=True)
        err = np.sum(res.v_w_mps[:, :2] * h_e, 1) - np.sum(v_t[:, :2] * h_t, 1)
        k = max(1, round(_STRIDE_S * inp.rate_hz))
        mean_err = np.convolve(err, np.ones(k) / k, mode="same")
        on = (t >= t0) & (t <= t1)
        after = (t >= t1 + 1.0) & (t <= t1 + 2.0)
        before = (t >= 2.0) & (t < t0)
        standing = (inp.trust > params.trust_min) & (np.roll(inp.trust, 1, 0) > params.trust_min)
        slides = foot_speeds(run, t) > _SLIDE_MPS
        rej = np.stack([(res.legs_rejected >> leg) & 1 for leg in range(4)], 1).astype(bool)
        sl_on = standing & slides & on[:, None]
        st_off = standing & ~slides & ~on[:, None] & (t >= 2.0)[:, None]
        out[name] = {
            "forward_rmse_whole_mps": whole["forward_speed_rmse_mps"],
            "distance_error_pct": whole["distance_error_pct"],
            "forward_rmse_before_mps": float(np.sqrt(np.mean(err[before] ** 2))),
            "forward_rmse_on_patch_mps": float(np.sqrt(np.mean(err[on] ** 2))),
            "forward_rmse_1_to_2s_after_mps": float(np.sqrt(np.mean(err[after] ** 2))),
            "max_abs_stride_mean_error_1_to_2s_after_mps": float(np.max(np.abs(mean_err[after]))),
            "max_abs_stride_mean_error_on_patch_mps": float(np.max(np.abs(mean_err[on]))),
            "sliding_standing_leg_samples_on_patch": int(np.sum(sl_on)),
            "rejected_share_of_sliding_on_patch": float(np.mean(rej[sl_on]))
            if sl_on.any()
            else float("nan"),
            "rejected_share_still_feet_off_patch": float(np.mean(rej[st_off])),
            "median_slide_speed_on_patch_mps": float(
                np.median(foot_speeds(run, t)[sl_on]) if sl_on.any() else float("nan")
            ),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[4, 5, 6, 7])
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument(
        "--set", nargs="*", default=[], help="candidate parameters, name=value (LeggedEkfParams)"
    )
    args = ap.parse_args()
    overrides = parse_overrides(args.set)
    for seed in args.seeds:
        print(json.dumps(measure(seed, args.duration, overrides)), flush=True)


if __name__ == "__main__":
    main()
