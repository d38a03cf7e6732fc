"""The legged filter behind the estimator interface: the control channel in a log, the
registry entry, ``trotlab estimate --filter legged`` and its bad-input error."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from estimation.errors import InputError
from estimation.estimators.base import Estimator, EstimatorConfig
from estimation.estimators.registry import create
from estimation.legged.params import LeggedEkfParams
from estimation.logio import read_log, write_log
from estimation.types import ControlSeries
from trotlab.cli import main


def test_control_channel_round_trips(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    m = 250
    names = tuple(f"s{i}" for i in range(8))
    control = ControlSeries(
        t_s=np.arange(m) * 0.01,
        command_rad=rng.normal(size=(m, 8)),
        phase_rad=rng.uniform(0, 2 * np.pi, (m, 4)),
        amplitude=rng.uniform(0, 1, (m, 4)),
        servo_names=names,
    )
    path = write_log(tmp_path / "c.mcap", control=control)
    back = read_log(path).control
    assert back is not None and back.servo_names == names
    for f in ("t_s", "command_rad", "phase_rad", "amplitude"):
        np.testing.assert_array_equal(getattr(back, f), getattr(control, f), err_msg=f)
    assert read_log(path).channels["/control/block"].rate_hz == pytest.approx(100.0)
    with pytest.raises(InputError, match="command_rad"):
        ControlSeries(control.t_s, control.command_rad[:, :6], control.phase_rad,
                      control.amplitude, names).validate()  # fmt: skip


def test_simulated_log_carries_the_controller(cheetah_run, cheetah_log) -> None:
    """``trotlab simulate`` logs of a trot hold the replayed commands (100 Hz servo frames)."""
    from sim.control_replay import replay_controller

    log = read_log(cheetah_log)
    assert log.control is not None
    ref = replay_controller(
        cheetah_run.seed, cheetah_run.preset, cheetah_run.duration_s, cheetah_run.world.dt_s
    )
    np.testing.assert_array_equal(log.control.command_rad, ref.command_rad)
    np.testing.assert_array_equal(log.control.phase_rad, ref.phase_rad)
    assert log.channels["/control/block"].rate_hz == pytest.approx(100.0)


def test_registry_legged_needs_the_control_channel() -> None:
    for name in ("legged", "legged_soft_mount"):
        with pytest.raises(InputError, match="/control/block") as exc:
            create(name, EstimatorConfig(rate_hz=50.0))
        assert "\n" not in str(exc.value) and "trotlab simulate" in str(exc.value)
        assert name in str(exc.value)


def test_soft_mount_preset_is_the_defaults_with_its_three_changes() -> None:
    soft = LeggedEkfParams.soft_mount().to_dict()
    base = LeggedEkfParams().to_dict()
    changed = {k for k in base if soft[k] != base[k]}
    assert changed == {"accel_bias_rw_mps2_sqrt_s", "accel_noise_mps2_sqrt_hz", "flat_ground_m"}
    assert soft["accel_bias_rw_mps2_sqrt_s"] > 100 * base["accel_bias_rw_mps2_sqrt_s"]
    assert LeggedEkfParams.soft_mount(flat_ground_m=0.0).flat_ground_m == 0.0
    with pytest.raises(InputError, match="accel_noise_mps2_sqrt_hz"):
        LeggedEkfParams.soft_mount(accel_noise_mps2_sqrt_hz=-1.0)


def test_estimate_legged_writes_pose_and_twist(cheetah_run, cheetah_log, tmp_path: Path) -> None:
    src = tmp_path / "in.mcap"
    shutil.copy(cheetah_log, src)
    out = tmp_path / "out.mcap"
    assert main(["estimate", str(src), "-o", str(out), "--filter", "legged,legged_soft_mount"]) == 0
    log = read_log(out)
    est = log.estimates["legged"]
    soft_est = log.estimates["legged_soft_mount"]
    assert soft_est.v_w_mps is not None and soft_est.v_w_mps.shape == est.v_w_mps.shape
    assert est.v_w_mps is not None and est.p_w_m is not None
    assert log.control is not None  # the input's channels are kept
    # Rows describe the accelerometer samples' instants, a few ms before the stamps.
    lag = log.imu.t_s - est.t_s
    assert np.all((lag >= 0.0) & (lag < 0.05))
    assert isinstance(create("legged", EstimatorConfig(control=log.control)), Estimator)
    soft = create("legged_soft_mount", EstimatorConfig(control=log.control))
    assert soft.params_dict() == LeggedEkfParams.soft_mount().to_dict()
    # The trot's forward speed (3 s from standing): the estimate follows the truth.
    tr = cheetah_run.truth
    keep = est.t_s > 1.0
    v_true = np.interp(est.t_s[keep], tr.t_s, tr.v_w_mps[:, 0])
    assert np.sqrt(np.mean((est.v_w_mps[keep, 0] - v_true) ** 2)) < 0.1


def test_estimate_legged_on_a_log_without_commands_is_one_line(
    tmp_path: Path, cheetah_log, capsys
) -> None:
    log = read_log(cheetah_log)
    src = write_log(tmp_path / "imu_only.mcap", imu=log.imu, raw=log.raw)
    out = tmp_path / "o.mcap"
    assert main(["estimate", str(src), "-o", str(out), "--filter", "ekf,legged"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "/control/block" in err and str(src) in err
    assert "trotlab simulate" in err
    assert not out.exists() and not Path(str(out) + ".partial").exists()


def test_evaluate_scores_the_legged_rows_at_their_own_instants(cheetah_log, tmp_path: Path) -> None:
    """The legged filter's rows describe their own instants (stamp − estimated age), so the
    evaluation does not shift its reference by the IMU's lag again; other estimates keep the
    lag (issue 11: the double shift read the pitch 0.86° instead of 0.57° on seed 5)."""
    from estimation.evaluation import EvaluationOptions, evaluate_log
    from estimation.evaluation.log import own_instants

    src = tmp_path / "in.mcap"
    shutil.copy(cheetah_log, src)
    out = tmp_path / "out.mcap"
    assert main(["estimate", str(src), "-o", str(out), "--filter", "legged,ekf"]) == 0
    log = read_log(out)
    assert own_instants(log, "legged") and not own_instants(log, "ekf")
    aligned = evaluate_log(log)
    plain = evaluate_log(log, EvaluationOptions(align=False))
    assert aligned.reference.alignment is not None and aligned.reference.alignment.offset_s > 0
    legged = [e.attitude.scores for e in (aligned.estimates["legged"], plain.estimates["legged"])]
    assert legged[0] == legged[1]  # the lag is not applied to the legged rows
    ekf = [e.attitude.scores for e in (aligned.estimates["ekf"], plain.estimates["ekf"])]
    assert ekf[0] != ekf[1]  # but still to the EKF's
