"""Speed scores (issue 11): forward/up speed in each estimate's own heading frame, drift slope,
distance error; and their place in ``trotlab evaluate --json``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from estimation.conventions import GRAVITY_W, Q_BS_NOMINAL, euler_to_quat, quat_mul, quat_rotate
from estimation.evaluation.speed import MIN_DISTANCE_M, forward_up_speed, score_speed
from estimation.logio import write_log
from estimation.types import TruthSeries
from trotlab.cli import main

_FS = 100.0


def _walk(duration_s: float = 10.0, speed_mps: float = 0.4):
    """A body turning slowly (yaw), pitching with the gait, walking forward at ``speed``."""
    t = np.arange(int(duration_s * _FS)) / _FS
    yaw = 0.4 * np.sin(2 * np.pi * 0.1 * t)
    pitch = np.radians(4.0) * np.sin(2 * np.pi * 2.5 * t)
    q_wb = euler_to_quat(np.stack([yaw, pitch, np.zeros_like(t)], 1), "zyx")
    heading = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(t)], 1)
    up = 0.05 * np.sin(2 * np.pi * 5.0 * t)
    v_w = speed_mps * heading + up[:, None] * [0.0, 0.0, 1.0]
    return t, q_wb, v_w


def _in_other_world(q_wb: np.ndarray, v_w: np.ndarray, yaw_rad: float):
    """The same motion stated in a world turned by ``yaw_rad`` (an estimator's own world)."""
    q_z = euler_to_quat([yaw_rad, 0.0, 0.0], "zyx")
    return quat_mul(np.broadcast_to(q_z, q_wb.shape), q_wb), quat_rotate(q_z, v_w)


def test_forward_is_body_x_on_the_ground_and_up_is_world_z() -> None:
    t, q_wb, v_w = _walk()
    fwd, up = forward_up_speed(v_w, q_wb)
    np.testing.assert_allclose(fwd, 0.4, atol=1e-12)  # pitch does not shorten it
    np.testing.assert_allclose(up, v_w[:, 2], atol=1e-12)


def test_scores_of_a_biased_drifting_estimate_in_its_own_world() -> None:
    t, q_wb, v_w = _walk()
    bias, drift = 0.02, 0.003  # m/s, m/s per s
    err_f = bias + drift * (t - t.mean())
    err_u = 0.01 * np.cos(2 * np.pi * 3.0 * t)
    heading = quat_rotate(q_wb, [1.0, 0.0, 0.0])
    heading[:, 2] = 0.0
    heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    v_est = v_w + err_f[:, None] * heading + err_u[:, None] * [0.0, 0.0, 1.0]
    q_e, v_e = _in_other_world(q_wb, v_est, math.radians(70.0))
    s = score_speed(t, v_e, q_e, v_w, q_wb)
    assert s.speed_samples == len(t)
    assert s.forward_speed_bias_mps == pytest.approx(bias, abs=1e-9)
    assert s.forward_speed_rmse_mps == pytest.approx(np.sqrt(np.mean(err_f**2)), rel=1e-9)
    assert s.forward_speed_error_slope_mps_per_s == pytest.approx(drift, rel=1e-6)
    assert s.up_speed_rmse_mps == pytest.approx(0.01 / math.sqrt(2), rel=0.01)
    dt = 1.0 / _FS
    dist = 0.4 * dt * (len(t) - 1)  # the first row stands for no time
    assert s.distance_m == pytest.approx(dist, rel=1e-9)
    assert s.distance_error_pct == pytest.approx(100 * np.sum(err_f[1:]) * dt / dist, rel=1e-6)


def test_mask_and_standing_robot() -> None:
    t, q_wb, v_w = _walk(speed_mps=0.0)
    v_e = v_w + [0.03, 0.0, 0.0]
    s = score_speed(t, v_e, q_wb, v_w, q_wb)
    assert abs(s.distance_m) < MIN_DISTANCE_M and math.isnan(s.distance_error_pct)
    assert s.forward_speed_rmse_mps > 0.0
    keep = t >= 5.0
    v_e[~keep] = np.nan  # rows outside the mask may be anything
    s2 = score_speed(t, v_e, q_wb, v_w, q_wb, mask=keep)
    assert s2.speed_samples == np.count_nonzero(keep)


def test_evaluate_json_gives_speed_scores_to_estimates_with_a_velocity(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t, q_wb, v_w = _walk()
    n = len(t)
    q_ws = quat_mul(q_wb, Q_BS_NOMINAL)
    zeros = np.zeros((n, 3))
    truth = TruthSeries(
        t_s=t,
        p_wb_m=np.cumsum(v_w, 0) / _FS,
        q_wb=q_wb,
        v_w_mps=v_w,
        omega_b_rad_s=zeros,
        q_ws=q_ws,
        imu_gyro_s_rad_s=zeros,
        imu_specific_force_s_mps2=np.broadcast_to(-GRAVITY_W, (n, 3)).copy(),
        imu_accel_w_mps2=zeros,
    )
    idx = np.arange(0, n, 2)  # 50 Hz estimates
    q_e, v_e = _in_other_world(q_wb[idx], v_w[idx] + [0.0, 0.0, 0.02], math.radians(-30.0))
    path = write_log(
        tmp_path / "run.mcap",
        truth=truth,
        estimates={
            "with_v": {"t_s": t[idx], "q": quat_mul(q_e, Q_BS_NOMINAL), "v_w_mps": v_e},
            "attitude_only": {"t_s": t[idx], "q": q_ws[idx]},
        },
    )
    assert main(["evaluate", str(path), "--json", "--no-time-align"]) == 0
    doc = json.loads(capsys.readouterr().out)["estimates"]
    w = doc["with_v"]
    assert w["forward_speed_rmse_mps"] < 1e-3  # the same motion in another world frame
    assert w["up_speed_rmse_mps"] == pytest.approx(0.02, rel=1e-3)
    assert w["distance_error_pct"] < 0.1 and w["distance_m"] > 3.0
    assert "forward_speed_error_slope_mps_per_s" in w
    assert w["n_samples"] == w["speed_samples"]  # the attitude's count is not overwritten
    assert "forward_speed_rmse_mps" not in doc["attitude_only"]
