"""Joint encoders and foot touch sensors (issue 11): the simulated sensors, their log channel
``/legs/block``, and the legged filter using them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from estimation.errors import InputError
from estimation.estimators.base import EstimatorConfig
from estimation.estimators.registry import create
from estimation.evaluation.speed import score_speed, truth_speed_reference
from estimation.legged.description import load_robot_description
from estimation.legged.params import LeggedEkfParams
from estimation.logio import read_log, write_log
from estimation.types import LegSensorSeries
from sim.leg_sensors import LegSensorParams, simulate_leg_sensors
from sim.scenarios import run_scenario
from sim.sensors import simulate_sensors, write_run_log
from trotlab.cli import main

_SERVOS = tuple(load_robot_description().servo_order)


@pytest.fixture(scope="module")
def rigid_trot():
    """A held-out seed on the rigid mount, 8 s."""
    res = run_scenario("cheetah_run", seed=9, duration_s=8.0, variant="rigid")
    return res, simulate_sensors(res, mocap=False)


def test_encoders_are_the_true_angles_with_their_noise_and_counts(rigid_trot) -> None:
    res, _ = rigid_trot
    params = LegSensorParams(encoder_noise_rad=math.radians(0.5), touch=True)
    legs = simulate_leg_sensors(res.truth, _SERVOS, params, np.random.default_rng(1))
    tr = res.truth
    assert legs.t_s[1] - legs.t_s[0] == pytest.approx(0.01)
    cols = [list(tr.joint_names).index(n) for n in _SERVOS]
    q_true = np.stack([np.interp(legs.t_s, tr.t_s, tr.joint_pos_rad[:, j]) for j in cols], 1)
    err = legs.joint_pos_rad - q_true
    # 0.5° white noise and 12-bit counts (0.088°, uniform error of σ 0.025°).
    assert np.degrees(err.std()) == pytest.approx(math.hypot(0.5, 0.088 / math.sqrt(12)), rel=0.05)
    counts = legs.joint_pos_rad / params.encoder_resolution_rad
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    idx = np.searchsorted(tr.t_s, legs.t_s, side="right") - 1
    np.testing.assert_array_equal(legs.touch, tr.contacts[idx].astype(float))
    again = simulate_leg_sensors(res.truth, _SERVOS, params, np.random.default_rng(1))
    np.testing.assert_array_equal(again.joint_pos_rad, legs.joint_pos_rad)


def test_bad_leg_sensor_settings_are_one_line_errors() -> None:
    with pytest.raises(InputError, match="encoder_noise_rad"):
        LegSensorParams(encoder_noise_rad=-1.0)
    with pytest.raises(InputError, match="rate_hz"):
        LegSensorParams(touch=True, rate_hz=0.0)


def test_legs_block_round_trips_with_either_sensor(tmp_path: Path) -> None:
    t = np.arange(5) * 0.01
    both = LegSensorSeries(
        t, np.arange(40.0).reshape(5, 8), np.eye(5, 4), _SERVOS, ("FL", "FR", "RL", "RR")
    )
    for i, legs in enumerate(
        (both, LegSensorSeries(t, touch=both.touch, leg_names=both.leg_names),
         LegSensorSeries(t, both.joint_pos_rad, joint_names=_SERVOS))
    ):  # fmt: skip
        path = write_log(tmp_path / f"l{i}.mcap", legs=legs)
        back = read_log(path).legs
        assert back is not None
        for name in ("t_s", "joint_pos_rad", "touch"):
            a, b = getattr(legs, name), getattr(back, name)
            assert (a is None) == (b is None)
            if a is not None:
                np.testing.assert_array_equal(a, b)
        assert back.joint_names == legs.joint_names and back.leg_names == legs.leg_names


def _forward_rmse(est, truth) -> float:
    ref = truth_speed_reference(truth)
    v_ref, q_ref = ref.at(est.t_s)
    keep = est.t_s > 1.0
    return score_speed(
        est.t_s, est.v_w_mps, est.q_wb, v_ref, q_ref, mask=keep
    ).forward_speed_rmse_mps


def test_legged_filter_uses_the_encoders_and_touch_sensors(rigid_trot, tmp_path: Path) -> None:
    """The same run logged without and with leg sensors: with them the filter runs on the
    measured angles (encoder tuning, ``inputs`` recorded) and tracks the speed better
    (seed 9, 12 s: 0.017 against 0.049 m/s, tests/test_legged_ekf.py)."""
    res, sens = rigid_trot
    params = LegSensorParams(encoder_noise_rad=math.radians(0.5), touch=True)
    plain = read_log(write_run_log(tmp_path / "plain.mcap", res, sens))
    full = read_log(write_run_log(tmp_path / "legs.mcap", res, sens, leg_sensors=params))
    assert plain.legs is None and full.legs is not None
    assert full.metadata["trotlab.run"]["leg_sensors"]["touch"] is True
    rmse = {}
    for name, log in (("commanded", plain), ("encoders+touch", full)):
        est = create("legged", EstimatorConfig(control=log.control, legs=log.legs))
        out = est.run(log.imu)
        assert out.info.details["inputs"] == name
        res_rows = est.run_results(log.imu)
        rmse[name] = _forward_rmse(res_rows, res.truth)
    assert est.params_dict() == LeggedEkfParams.encoders().to_dict()
    assert rmse["encoders+touch"] < 0.7 * rmse["commanded"]


def test_simulate_and_estimate_carry_the_leg_sensors(tmp_path: Path, capsys) -> None:
    log = tmp_path / "run.mcap"
    argv = ["simulate", "cheetah_run", "--duration", "2", "--encoders", "0.5", "--touch"]
    assert main([*argv, "-o", str(log)]) == 0
    out = tmp_path / "est.mcap"
    assert main(["estimate", str(log), "-o", str(out), "--filter", "legged"]) == 0
    back = read_log(out)
    assert back.legs is not None and back.legs.touch is not None  # the input's channel kept
    assert back.run["estimates"]["legged"]["inputs"] == "encoders+touch"
    capsys.readouterr()
    bad = ["simulate", "cheetah_run", "--duration", "1", "--encoders", "-1"]
    assert main([*bad, "-o", str(tmp_path / "b.mcap")]) == 2
    err = capsys.readouterr().err
    assert "--encoders" in err and len(err.strip().splitlines()) == 1
    assert main(["simulate", "cheetah_run", "--duration", "1", "--touch"]) == 2
    assert "-o LOG.mcap" in capsys.readouterr().err
