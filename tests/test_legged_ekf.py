"""Legged-inertial EKF: streaming = batch, robustness, consistency gate, a simulated trot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from estimation.conventions import (
    GRAVITY_W,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_rotate_inverse,
    quat_to_euler,
    quat_to_mat,
    quat_to_rotvec,
)
from estimation.errors import InputError
from estimation.legged.contact import ContactParams
from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.inputs import (
    leg_inputs_from_commands,
    leg_inputs_from_encoders,
    run_legged,
)
from estimation.legged.joints import DeflectionProfile
from estimation.legged.layout import (
    FLAG_ACC_MISSING,
    FLAG_GAP_RESET,
    FLAG_NOT_INITIALISED,
    FLAG_SKIPPED,
)
from estimation.legged.params import LeggedEkfParams
from models import CHEETAH_CUB_DIR
from sim.control_replay import replay_controller
from sim.scenarios import run_scenario
from sim.sensors import simulate_sensors

_DESC = load_robot_description()
_PROFILE = CHEETAH_CUB_DIR / "robot_description.deflection_trot_2p5hz.toml"


def _standing(n: int, rate_hz: float = 50.0, mounting=(0.0, 0.0), bias=(0.004, -0.003, 0.002)):
    """A robot standing still at home on level ground (IMU samples, joints, trust).

    ``mounting``: the chip's tilt error (rotation vector about the sensor x, y axes, rad) on
    top of the description's nominal mounting.
    """
    q_sn_sa = quat_from_rotvec([mounting[0], mounting[1], 0.0])
    q_ws = quat_mul(_DESC.q_bs, q_sn_sa)  # q_wb = identity
    f_s = quat_rotate_inverse(q_ws, -GRAVITY_W)
    # A real chip's noise (small): exactly repeated reads are what a chip without a new
    # sample gives, and the filter treats them as stale.
    rng = np.random.default_rng(11)
    gyro = np.tile(np.asarray(bias, dtype=float), (n, 1)) + rng.normal(0.0, 1e-5, (n, 3))
    acc = np.tile(f_s, (n, 1)) + rng.normal(0.0, 1e-4, (n, 3))
    return gyro, acc, np.full(n, 1.0 / rate_hz), np.zeros((n, 8)), np.ones((n, 4))


def test_standing_still_levels_and_finds_the_mounting() -> None:
    """Standing on four feet: speed 0, trunk level, the chip's 1° mounting tilt and the
    roll/pitch gyro bias found (their yaw parts are unobservable)."""
    mounting = (0.01, -0.015)
    gyro, acc, dt, joints, trust = _standing(1000, mounting=mounting)
    res = LeggedEkf(LeggedEkfParams(flat_ground_standing_m=0.002)).run(gyro, acc, dt, joints, trust)
    assert np.max(np.abs(res.v_w_mps[500:])) < 2e-3
    e = quat_to_euler(res.q_wb[-1])
    assert abs(e[1]) < math.radians(0.1) and abs(e[2]) < math.radians(0.1)
    # Standing still, a mounting tilt and an accelerometer bias of g times it look alike; the
    # priors (0.015 rad, 0.05 m/s² ≙ 0.005 rad) put ≈ 90 % of it into the mounting.
    mu = quat_to_rotvec(quat_mul(quat_conj(_DESC.q_bs), res.q_bs[-1]))
    np.testing.assert_allclose(mu[:2], 0.9 * np.asarray(mounting), atol=1e-3)
    R_bs = quat_to_mat(_DESC.q_bs)
    np.testing.assert_allclose(
        (R_bs @ res.gyro_bias_rad_s[-1])[:2], (R_bs @ gyro[0])[:2], atol=3e-4
    )
    assert np.all(res.legs_used[2:] == 0b1111)  # from the first step after the start


def test_streaming_equals_batch_bit_for_bit_with_bad_samples() -> None:
    gyro, acc, dt, joints, trust = _standing(300)
    rng = np.random.default_rng(1)
    gyro = gyro + rng.normal(0, 0.01, gyro.shape)
    acc = acc + rng.normal(0, 0.3, acc.shape)
    joints = joints + rng.normal(0, 0.01, joints.shape)
    trust = rng.uniform(0, 1, trust.shape)
    acc[:3] = np.nan  # not levelled yet
    gyro[40] = np.nan  # skipped, its dt carried over
    acc[60] = [0.0, 0.0, 50.0]  # saturated
    joints[80, 2] = np.nan  # one leg unusable
    trust[90, 1] = np.nan
    dt[120] = 0.5  # a gap
    dt[130] = -0.01
    batch = LeggedEkf().run(gyro, acc, dt, joints, trust)
    ekf = LeggedEkf()
    for k in range(len(dt)):
        est = ekf.update(gyro[k], acc[k], dt[k], joints[k], trust[k])
        for name in ("q_ws", "q_wb", "v_w_mps", "p_w_m", "gyro_bias_rad_s", "cov_diag", "nis"):
            np.testing.assert_array_equal(getattr(est, name), getattr(batch, name)[k], err_msg=name)
        assert est.flags == batch.flags[k] and est.legs_used == batch.legs_used[k]
    assert batch.flags[0] & FLAG_NOT_INITIALISED and np.all(np.isnan(batch.v_w_mps[:3]))
    assert batch.flags[40] & FLAG_SKIPPED
    assert batch.flags[60] & FLAG_ACC_MISSING
    assert not (batch.legs_used[80] & 0b0100) and not (batch.legs_used[90] & 0b0010)
    assert batch.flags[120] & FLAG_GAP_RESET and batch.flags[130] & FLAG_SKIPPED
    assert np.all(np.isfinite(batch.v_w_mps[3:]))


def test_gate_rejects_a_foot_that_slides() -> None:
    """Standing robot; the FL foot's kinematics say it slides at ≈ 1 m/s (its hip turns; the
    rear feet scuff at up to 0.8 m/s in a trot): the consistency check rejects it and the
    speed stays near zero, where without the gate it leaks into the estimate."""
    n = 400
    gyro, acc, dt, joints, trust = _standing(n)
    lever = float(np.linalg.norm(LegKinematicsJ()[:, 0]))
    slide = np.arange(150, 175)  # half a second of sliding, then it stands again
    joints[slide, 0] = -1.0 / lever * (slide - 149) * dt[0]
    joints[175:, 0] = joints[174, 0]
    # Encoder tuning: with commanded angles the hip's deflection-rate noise (1 rad/s) makes a
    # slide along the hip's direction look like deflection, and the gate cannot see it.
    # The χ² 99.9 % gate (3 dof); slides below ≈ 0.7 m/s stay inside the noise tuned on the
    # trot's kinematic errors.
    params = LeggedEkfParams.encoders(gate_nis=16.27)
    gated = LeggedEkf(params).run(gyro, acc, dt, joints, trust)
    open_ = LeggedEkf(LeggedEkfParams.encoders(gate_nis=0.0)).run(gyro, acc, dt, joints, trust)
    assert np.mean(gated.legs_rejected[151:175] & 1) > 0.9
    assert np.all(gated.legs_used[200:] & 1)  # standing again: used again
    assert np.max(np.abs(gated.v_w_mps[150:, :2])) < 0.01
    assert np.max(np.abs(open_.v_w_mps[150:, :2])) > 0.1  # without the gate it leaks in


def LegKinematicsJ() -> np.ndarray:
    from estimation.legged.kinematics import LegKinematics

    return LegKinematics(_DESC).jacobians_b(np.zeros((1, 4)), np.zeros((1, 4)))[0, 0]


def test_bad_inputs_are_one_line_errors() -> None:
    gyro, acc, dt, joints, trust = _standing(10)
    with pytest.raises(InputError, match="joints_rad"):
        LeggedEkf().run(gyro, acc, dt, joints[:, :4], trust)
    with pytest.raises(InputError, match="trust"):
        LeggedEkf().run(gyro, acc, dt, joints, trust[:5])
    with pytest.raises(InputError, match="gate_nis"):
        LeggedEkfParams(gate_nis=-1.0)


def _held_out_trot(variant: str):
    """Seed 9, 12 s: a held-out seed (not among the training seeds 0–3 the defaults were
    chosen on), with its IMU and controller log."""
    res = run_scenario("cheetah_run", seed=9, duration_s=12.0, variant=variant)
    sens = simulate_sensors(res, mocap=False)
    log = replay_controller(9, res.preset, 12.0, res.world.dt_s)
    return res, sens, log


@pytest.fixture(scope="module")
def trot_run():
    """On the rigid mount the filter's defaults and deflection profile were measured on
    (cheetah_run defaults to the Velcro mount since issue 10)."""
    return _held_out_trot("rigid")


def test_replayed_controller_is_the_simulators(trot_run) -> None:
    res, _, log = trot_run
    np.testing.assert_array_equal(log.servo_rad[-1], res.world.data.ctrl[:8])


def _scores(res, sens, est, skip_s: float = 0.5) -> dict[str, float]:
    imu = sens.imu.imu
    # Each row describes its own instant (the accelerometer sample's, ``age_s`` before the
    # stamp): the truth is taken there.
    t = np.where(np.isfinite(est.t_s), est.t_s, imu.t_s)
    tr = res.truth
    v_t = np.stack([np.interp(t, tr.t_s, tr.v_w_mps[:, i]) for i in range(3)], 1)
    q_t = tr.q_wb[np.clip(np.searchsorted(tr.t_s, t), 0, len(tr) - 1)]

    def fwd(v, q):
        h = quat_to_mat(q)[:, :2, 0]
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        return np.sum(v[:, :2] * h, 1)

    keep = (t >= t[0] + skip_s) & np.all(np.isfinite(est.v_w_mps), 1)
    ef = fwd(est.v_w_mps, est.q_wb)[keep] - fwd(v_t, q_t)[keep]
    dist = float(np.sum(fwd(v_t, q_t)[keep]) * np.median(np.diff(t)))
    e = np.degrees(quat_to_euler(est.q_wb[keep]) - quat_to_euler(q_t[keep]))
    return {
        "fwd_rmse": float(np.sqrt(np.mean(ef**2))),
        "dist_pct": 100 * abs(float(np.sum(ef) * np.median(np.diff(t)))) / dist,
        "up_rmse": float(np.sqrt(np.mean((est.v_w_mps[keep, 2] - v_t[keep, 2]) ** 2))),
        "pitch_rmse": float(np.sqrt(np.mean(e[:, 1] ** 2))),
    }


def test_simulated_trot_commanded_angles(trot_run) -> None:
    """Commanded angles + calibrated deflection profile, contact from the CPG phase.

    Measured (delay-aware filter, scored at each row's own instant, the defaults of
    2026-12-18 pm: flat ground 10 mm, standing 2 mm, mounting σ 0.03 rad) on 12 s runs,
    seed_2012 IMU at 50 Hz, seeds 8–13: forward RMSE 0.040–0.053 m/s (seed 9: 0.049), distance
    2.3–9.8 % (9.8; 12 s runs are dominated by the start, 30 s runs reach ≈ 3 %), up
    0.019–0.037 m/s (0.029), pitch 0.37–0.65° (0.54). The spread follows the IMU's random chip
    clock phases; the bounds sit ≈ 15 % above the worst seed.
    """
    res, sens, log = trot_run
    imu = sens.imu.imu
    legs = leg_inputs_from_commands(
        imu.t_s, log.t_s, log.command_rad, log.phase_rad, log.amplitude, _DESC,
        profile=DeflectionProfile.load(str(_PROFILE)),
    )  # fmt: skip
    s = _scores(res, sens, run_legged(imu, legs))
    assert s["fwd_rmse"] < 0.062 and s["dist_pct"] < 11.3 and s["up_rmse"] < 0.043
    assert s["pitch_rmse"] < 0.76


def test_simulated_trot_encoders_beat_commanded(trot_run) -> None:
    """Encoders (truth + 0.5° noise) and touch sensors. Measured as above, seeds 8–13:
    forward RMSE 0.014–0.021 m/s (seed 9: 0.017), distance 0.6–2.5 % (1.7), up 0.012–0.020
    m/s (0.017) (delay-aware filter, own instants, defaults of 2026-12-18 pm; the bounds are
    the earlier ones, above both); and never worse than commanded angles
    on the same run."""
    res, sens, log = trot_run
    imu = sens.imu.imu
    tr = res.truth
    names = list(tr.joint_names)
    cols = [names.index(n) for n in _DESC.servo_order]
    rng = np.random.default_rng(7)
    q = tr.joint_pos_rad[:, cols] + rng.normal(0.0, math.radians(0.5), (len(tr), 8))
    legs = leg_inputs_from_encoders(
        imu.t_s, tr.t_s, q, log.t_s, log.phase_rad, log.amplitude, _DESC,
        contact=ContactParams.for_encoders(), touch=(tr.t_s, tr.contacts),
    )  # fmt: skip
    s = _scores(res, sens, run_legged(imu, legs, LeggedEkfParams.encoders()))
    assert s["fwd_rmse"] < 0.029 and s["dist_pct"] < 5.2 and s["up_rmse"] < 0.022
    cmd = leg_inputs_from_commands(
        imu.t_s, log.t_s, log.command_rad, log.phase_rad, log.amplitude, _DESC,
        profile=DeflectionProfile.load(str(_PROFILE)),
    )  # fmt: skip
    assert s["fwd_rmse"] < _scores(res, sens, run_legged(imu, cmd))["fwd_rmse"]


@pytest.fixture(scope="module")
def velcro_trot_run():
    """The same held-out seed on the Velcro mount (the ``cheetah_run`` default)."""
    return _held_out_trot("velcro")


def test_soft_mount_tuning_beats_the_defaults_on_the_velcro_robot(velcro_trot_run) -> None:
    """``LeggedEkfParams.soft_mount`` on the Velcro robot, commanded angles + profile.

    Measured on 12 s runs, seed_2012 IMU at 50 Hz, seeds 8–13 (2026-12-18 night): forward
    RMSE 0.057–0.072 m/s (seed 9: 0.061), up 0.060–0.070 (0.069), pitch 0.89–1.19° (1.05),
    against the rigid-mount defaults' 0.065–0.107, 0.085–0.186 and 1.22–3.08° (seed 9: 0.067,
    0.145, 1.46°). The bounds sit ≈ 15 % above the worst seed.
    """
    res, sens, log = velcro_trot_run
    imu = sens.imu.imu
    legs = leg_inputs_from_commands(
        imu.t_s, log.t_s, log.command_rad, log.phase_rad, log.amplitude, _DESC,
        profile=DeflectionProfile.load(str(_PROFILE)),
    )  # fmt: skip
    soft = _scores(res, sens, run_legged(imu, legs, LeggedEkfParams.soft_mount()))
    base = _scores(res, sens, run_legged(imu, legs))
    assert soft["fwd_rmse"] < 0.083 and soft["up_rmse"] < 0.080 and soft["pitch_rmse"] < 1.37
    assert soft["up_rmse"] < base["up_rmse"] and soft["pitch_rmse"] < base["pitch_rmse"]
