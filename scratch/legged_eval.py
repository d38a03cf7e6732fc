"""SCRATCH (not part of the package): run the legged-inertial filter on simulated runs and score.

For the integrator to reuse while wiring ``trotlab estimate --filter legged`` / ``evaluate``:
``prepare()`` builds the filter inputs from a run (what the log will hold), ``score()`` the
issue-11 metrics, ``baselines()`` the comparison estimators.

    PYTHONPATH=. python -m scratch.legged_eval --seeds 0 1 2 3 --inputs commanded
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from dataclasses import dataclass

import numpy as np

from estimation.alignment import estimate_time_offset
from estimation.conventions import quat_mul, quat_to_euler, quat_to_mat
from estimation.ekf_attitude import AttitudeEkf, AttitudeEkfParams
from estimation.evaluation.attitude import score_attitude
from estimation.gravity import gravity_free_accel_w
from estimation.legged.contact import ContactParams
from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.inputs import leg_inputs_from_commands, leg_inputs_from_encoders
from estimation.legged.joints import DeflectionProfile
from estimation.legged.kinematics import LegKinematics
from estimation.legged.params import LeggedEkfParams
from estimation.metrics import drift_slope
from sim.imu_params import preset as imu_preset

from .legged_data import Run, sensors, simulate

_SKIP_S = 0.5  # scoring starts here (as trotlab evaluate's default skip)
_ENCODER_NOISE_RAD = math.radians(0.5)


@dataclass
class Inputs:
    t_s: np.ndarray  # reported IMU times
    t_true_s: np.ndarray  # true read times
    gyro: np.ndarray
    accel: np.ndarray
    dt: np.ndarray
    joints: np.ndarray  # (N, 8)
    trust: np.ndarray  # (N, 4)
    phase: np.ndarray
    amp: np.ndarray
    q_bs_true: np.ndarray
    rate_hz: float
    truth_offset_s: float  # lag of the IMU data behind its stamps (gyro vs truth), s


def imu_params(rate_hz: float):
    p = imu_preset("seed_2012")
    if rate_hz != p.rate_hz:
        p = dataclasses.replace(
            p,
            rate_hz=rate_hz,
            accel=dataclasses.replace(p.accel, odr_hz=400.0 if rate_hz > 100 else p.accel.odr_hz),
            gyro=dataclasses.replace(p.gyro, odr_hz=rate_hz),
        )
    return p


def prepare(
    run: Run,
    *,
    inputs: str = "commanded",
    touch: bool = False,
    rate_hz: float = 50.0,
    profile: DeflectionProfile | None = None,
    contact: ContactParams | None = None,
    joint_lag_s: float = 0.0,
    align_truth: bool = False,
) -> Inputs:
    """Filter inputs at the IMU stamps (joint angles and phase ``joint_lag_s`` before each).

    Scores compare the estimate at each stamp with the truth at that instant: the controller
    wants the speed *now*, and the legs' data carry the controller's clock. ``align_truth``
    instead shifts the truth by the IMU's lag behind its stamps (estimated from the gyro, as
    ``trotlab evaluate`` does for IMU-only filters).
    """
    desc = load_robot_description()
    sr = sensors(run, imu_params(rate_hz))
    imu = sr.imu.imu
    t_stamp = imu.t_s
    off = estimate_time_offset(
        imu.t_s, np.nan_to_num(imu.gyro_rad_s), run.truth.t_s, run.truth.q_ws
    ).offset_s
    t = t_stamp - joint_lag_s  # instants the joint data must describe
    t_true = sr.imu.state.t_s - joint_lag_s
    c = run.control
    touch_arg = None
    if touch:
        touch_arg = (run.truth.t_s, run.truth.contacts)
    if inputs == "commanded":
        legs = leg_inputs_from_commands(
            t, c.t_s, c.command_rad, c.phase_rad, c.amplitude, desc,
            profile=profile, contact=contact, touch=touch_arg,
        )  # fmt: skip
    elif inputs == "encoders":
        tr = run.truth
        names = list(tr.joint_names)
        cols = [names.index(n) for n in desc.servo_order]
        # Encoders read at the IMU's true read times, 0.5° white noise (seeded per run).
        q = np.stack([np.interp(t_true, tr.t_s, tr.joint_pos_rad[:, j]) for j in cols], 1)
        rng = np.random.default_rng([run.seed, 3])
        q = q + rng.normal(0.0, _ENCODER_NOISE_RAD, q.shape)
        legs = leg_inputs_from_encoders(
            t, t, q, c.t_s, c.phase_rad, c.amplitude, desc, contact=contact, touch=touch_arg
        )
    else:
        raise ValueError(inputs)
    joints, trust, phase, amp = legs.joints_rad, legs.trust, legs.phase_rad, legs.amplitude
    gyro = imu.gyro_rad_s.copy()
    accel = imu.accel_mps2.copy()
    if imu.valid is not None:
        gyro[~imu.valid] = np.nan
        accel[~imu.valid] = np.nan
    t_ref = t_stamp - (off if align_truth else 0.0)
    q_bs = sr.imu.state.q_bs
    dt = np.diff(t_stamp, prepend=t_stamp[0] - 1.0 / rate_hz)
    return Inputs(t_stamp, t_ref, gyro, accel, dt, joints, trust, phase, amp, q_bs, rate_hz, off)


def _heading(q_wb: np.ndarray) -> np.ndarray:
    R = quat_to_mat(q_wb)
    h = R[:, :2, 0]
    return h / np.linalg.norm(h, axis=1, keepdims=True)


def truth_at(run: Run, t_true: np.ndarray) -> dict[str, np.ndarray]:
    tr = run.truth
    v = np.stack([np.interp(t_true, tr.t_s, tr.v_w_mps[:, i]) for i in range(3)], 1)
    idx = np.clip(np.searchsorted(tr.t_s, t_true), 0, len(tr.t_s) - 1)
    q = tr.q_wb[idx]
    return {"v_w": v, "q_wb": q}


def score(
    inp: Inputs,
    run: Run,
    v_w: np.ndarray,
    q_wb: np.ndarray,
    q_ws: np.ndarray | None = None,
    cov_v: np.ndarray | None = None,
) -> dict[str, float]:
    """Issue-11 metrics in each estimate's own heading frame (forward = body x on the ground)."""
    ref = truth_at(run, inp.t_true_s)
    keep = (inp.t_s >= inp.t_s[0] + _SKIP_S) & np.all(np.isfinite(v_w), 1)
    h_e = _heading(q_wb)
    h_t = _heading(ref["q_wb"])
    fwd_e = np.sum(v_w[:, :2] * h_e, 1)
    fwd_t = np.sum(ref["v_w"][:, :2] * h_t, 1)
    lat_e = h_e[:, 0] * v_w[:, 1] - h_e[:, 1] * v_w[:, 0]
    lat_t = h_t[:, 0] * ref["v_w"][:, 1] - h_t[:, 1] * ref["v_w"][:, 0]
    err_f = fwd_e - fwd_t
    err_u = v_w[:, 2] - ref["v_w"][:, 2]
    t = inp.t_s
    dt = np.diff(t, prepend=t[0])
    dist_t = float(np.sum((fwd_t * dt)[keep]))
    dist_e = float(np.sum((fwd_e * dt)[keep]))
    out = {
        "forward_speed_rmse_mps": float(np.sqrt(np.mean(err_f[keep] ** 2))),
        "forward_speed_bias_mps": float(np.mean(err_f[keep])),
        "up_speed_rmse_mps": float(np.sqrt(np.mean(err_u[keep] ** 2))),
        "forward_speed_error_slope_mps_per_s": float(drift_slope(t[keep], err_f[keep])),
        "distance_error_pct": 100.0 * abs(dist_e - dist_t) / dist_t,
        "distance_true_m": dist_t,
    }
    if q_ws is not None:
        q_ref = quat_mul(ref["q_wb"], inp.q_bs_true)
        att = score_attitude(t, q_ws, q_ref, q_bs=inp.q_bs_true, mask=keep).scores
        out["roll_rmse_deg"] = att.roll_rmse_deg
        out["pitch_rmse_deg"] = att.pitch_rmse_deg
        # The body attitude as the estimator states it (its q_wb, i.e. with the nominal
        # mounting) against the true trunk: what a controller would use.
        e_b = quat_to_euler(q_wb[keep]) - quat_to_euler(ref["q_wb"][keep])
        e_b = np.degrees((e_b + np.pi) % (2 * np.pi) - np.pi)
        out["body_roll_rmse_deg"] = float(np.sqrt(np.mean(e_b[:, 2] ** 2)))
        out["body_pitch_rmse_deg"] = float(np.sqrt(np.mean(e_b[:, 1] ** 2)))
    if cov_v is not None:
        # Error and covariance in the estimate's heading frame.
        c, s = h_e[:, 0], h_e[:, 1]
        Rh = np.zeros((len(t), 3, 3))
        Rh[:, 0, 0], Rh[:, 0, 1], Rh[:, 1, 0], Rh[:, 1, 1], Rh[:, 2, 2] = c, s, -s, c, 1.0
        e = np.stack([err_f, lat_e - lat_t, err_u], 1)
        Ph = Rh @ cov_v @ np.transpose(Rh, (0, 2, 1))
        nees = np.einsum("ni,ni->n", e, np.linalg.solve(Ph, e[..., None])[..., 0])
        lo, hi = 0.2158, 9.348  # χ²(3) 2.5 % and 97.5 %
        ok = keep & np.isfinite(nees)
        out["nees_mean"] = float(np.mean(nees[ok]))
        out["nees_in_band_share"] = float(np.mean((nees[ok] >= lo) & (nees[ok] <= hi)))
        out["nees_above_share"] = float(np.mean(nees[ok] > hi))
    return out


def run_filter(inp: Inputs, params: LeggedEkfParams) -> tuple[object, float]:
    ekf = LeggedEkf(params)
    t0 = time.perf_counter()
    res = ekf.run(inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust)
    return res, time.perf_counter() - t0


def attitude_baseline(inp: Inputs):
    p = AttitudeEkfParams.rm_g146(inp.rate_hz)
    return AttitudeEkf(p).run(inp.gyro, inp.accel, inp.dt)


def report_integration(inp: Inputs, q_ws: np.ndarray, q_bs: np.ndarray) -> np.ndarray:
    """The report's speed: gravity-free acceleration integrated (here in the world frame)."""
    acc = np.nan_to_num(inp.accel)
    a_w = gravity_free_accel_w(acc, q_ws)
    v = np.zeros_like(a_w)
    for k in range(1, len(v)):
        v[k] = v[k - 1] + 0.5 * (a_w[k] + a_w[k - 1]) * inp.dt[k]
    return v


def kinematics_only(inp: Inputs, q_ws: np.ndarray) -> np.ndarray:
    """Leg odometry without IMU fusion: trust-weighted stance-foot displacement velocity,
    rotated with an IMU-only attitude (held when no foot stands)."""
    desc = load_robot_description()
    kin = LegKinematics(desc)
    j = inp.joints
    p_b = kin.foot_positions_b(j[:, :4], j[:, 4:])
    q_wb = body_quat(q_ws, desc.q_bs)
    R = quat_to_mat(q_wb)
    u = np.einsum("nij,nlj->nli", R, p_b - desc.imu_pos_b_m)
    v = np.zeros((len(j), 3))
    for k in range(1, len(j)):
        w = np.minimum(inp.trust[k], inp.trust[k - 1])
        w = np.where(np.isfinite(w), w, 0.0)
        if w.sum() < 0.05 or not np.isfinite(inp.dt[k]):
            v[k] = v[k - 1]
            continue
        vk = -(u[k] - u[k - 1]) / inp.dt[k]
        ok = np.all(np.isfinite(vk), 1) & (w > 0)
        if not np.any(ok):
            v[k] = v[k - 1]
            continue
        v[k] = np.sum(vk[ok] * w[ok, None], 0) / w[ok].sum()
    # Trunk-origin velocity from the IMU-site one is a small lever arm term; ignored here.
    return v


def quat_conj_const(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def body_quat(q_ws: np.ndarray, q_bs: np.ndarray) -> np.ndarray:
    return quat_mul(q_ws, quat_conj_const(q_bs))


def evaluate_seed(
    seed: int,
    *,
    inputs: str = "commanded",
    touch: bool = False,
    rate_hz: float = 50.0,
    params: LeggedEkfParams | None = None,
    profile: DeflectionProfile | None = None,
    contact: ContactParams | None = None,
    duration_s: float = 30.0,
    with_baselines: bool = False,
    run: Run | None = None,
) -> dict[str, dict[str, float]]:
    run = run if run is not None else simulate(seed, duration_s)
    inp = prepare(
        run, inputs=inputs, touch=touch, rate_hz=rate_hz, profile=profile, contact=contact
    )
    if params is None:
        params = LeggedEkfParams() if inputs == "commanded" else LeggedEkfParams.encoders()
    res, wall = run_filter(inp, params)
    out = {"legged": score(inp, run, res.v_w_mps, res.q_wb, res.q_ws, res.cov_v)}
    out["legged"]["batch_samples_per_s"] = len(inp.t_s) / wall
    out["legged"]["legs_rejected_share"] = float(np.mean(res.legs_rejected != 0))
    if with_baselines:
        desc = load_robot_description()
        att = attitude_baseline(inp)
        q_wb_att = body_quat(att.q_ws, desc.q_bs)
        v_int = report_integration(inp, att.q_ws, desc.q_bs)
        out["report_integration"] = score(inp, run, v_int, q_wb_att, att.q_ws)
        v_kin = kinematics_only(inp, att.q_ws)
        out["kinematics_only"] = score(inp, run, v_kin, q_wb_att, att.q_ws)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--inputs", default="commanded")
    ap.add_argument("--touch", action="store_true")
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--baselines", action="store_true")
    ap.add_argument("--duration", type=float, default=30.0)
    args = ap.parse_args()
    for seed in args.seeds:
        r = evaluate_seed(
            seed,
            inputs=args.inputs,
            touch=args.touch,
            rate_hz=args.rate,
            with_baselines=args.baselines,
            duration_s=args.duration,
        )
        print(json.dumps({"seed": seed, **r}, indent=None, default=float))


if __name__ == "__main__":
    main()
