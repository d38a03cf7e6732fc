"""Tests of the estimator interface and registry (estimation.estimators)."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from estimation import conventions as cv
from estimation.ekf_attitude import AttitudeEkf, AttitudeEkfParams
from estimation.errors import InputError
from estimation.estimators.base import (
    Estimate,
    EstimateInfo,
    Estimator,
    EstimatorConfig,
    StreamingEstimator,
    StreamingFilter,
    prepare_imu,
)
from estimation.estimators.ekf import RAIL_MARGIN
from estimation.estimators.registry import (
    ALIASES,
    ESTIMATORS,
    canonical_name,
    create,
    get_spec,
    names,
    resolve_names,
)
from estimation.types import ImuSeries

DT_S = 0.005


def _imu(n: int = 2000, seed: int = 4) -> tuple[ImuSeries, np.ndarray]:
    """Tilted, still IMU (seed ``seed``) with one invalid and one saturated sample."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT_S
    q = cv.euler_to_quat([0.3, 0.1, -0.2], "zyx")
    accel = np.tile(cv.quat_rotate_inverse(q, -cv.GRAVITY_W), (n, 1))
    accel += 0.05 * rng.standard_normal((n, 3))
    gyro = 0.01 * rng.standard_normal((n, 3))
    valid = np.ones(n, dtype=bool)
    valid[700] = False
    saturated = np.zeros(n, dtype=bool)
    saturated[900] = True
    return ImuSeries(t, gyro, accel, valid=valid, saturated=saturated), q


def test_registry_names_are_topic_names_and_written_out() -> None:
    assert names() == (
        "ekf", "ekf_smoother", "gyro", "vqf", "vqf_offline", "imufusion", "legged",
        "legged_soft_mount",
    )  # fmt: skip
    assert len({s.name for s in ESTIMATORS}) == len(ESTIMATORS)
    for spec in ESTIMATORS:
        assert re.fullmatch(r"[a-z][a-z0-9_]*", spec.name), spec.name
        assert spec.summary and "\n" not in spec.summary
    assert {s.name for s in ESTIMATORS if s.streaming} == {"ekf", "vqf"}
    assert {s.name for s in ESTIMATORS if s.uses_param_set} == {"ekf", "ekf_smoother"}
    assert {s.name for s in ESTIMATORS if s.needs_control} == {"legged", "legged_soft_mount"}
    assert dict(ALIASES) == {"ekf-smoother": "ekf_smoother", "vqf-offline": "vqf_offline"}
    assert canonical_name("vqf-offline") == "vqf_offline" and get_spec("ekf-smoother").name == (
        "ekf_smoother"
    )


def test_name_errors_are_one_line_and_name_no_cli_flag() -> None:
    with pytest.raises(InputError, match="unknown estimator 'kalman'") as exc:
        get_spec("kalman")
    assert "--" not in str(exc.value)
    assert resolve_names("ekf, gyro,vqf-offline") == ("ekf", "gyro", "vqf_offline")
    for bad, what in (("ekf,ekf_smoother,ekf-smoother", "repeated"), (" , ", "no estimator")):
        with pytest.raises(InputError, match=what) as exc:
            resolve_names(bad)
        assert "--" not in str(exc.value)
    with pytest.raises(InputError, match="EstimatorConfig.param_set"):
        EstimatorConfig(param_set="fast")


def test_every_built_in_follows_its_protocol() -> None:
    for spec in ESTIMATORS:
        if not spec.available() or spec.needs_control:
            continue  # the legged filter's protocol: tests/test_legged_estimator.py
        est = spec.create(EstimatorConfig(rate_hz=200.0))
        assert isinstance(est, Estimator) and est.name == spec.name
        assert est.streaming == spec.streaming
        assert isinstance(est, StreamingEstimator) == spec.streaming
        assert isinstance(est.params_dict(), dict)


def test_prepare_imu_applies_flags_and_time_steps() -> None:
    imu, _ = _imu()
    x = prepare_imu(imu)
    assert np.all(np.isnan(x.gyro_rad_s[700])) and np.all(np.isnan(x.accel_mps2[700]))
    assert np.all(np.isnan(x.accel_mps2[900])) and np.all(np.isfinite(x.gyro_rad_s[900]))
    np.testing.assert_array_equal(x.dt_s[1:], np.diff(imu.t_s))
    assert x.dt_s[0] == x.period_s == np.median(np.diff(imu.t_s))
    assert not np.isnan(imu.gyro_rad_s[700]).any()  # the series itself is not modified
    g, a = x.held()
    np.testing.assert_array_equal(g[700], x.gyro_rad_s[699])
    np.testing.assert_array_equal(g[900], x.gyro_rad_s[899])  # whole samples are held
    np.testing.assert_array_equal(a[900], x.accel_mps2[899])
    with pytest.raises(InputError, match="at least 2"):
        prepare_imu(ImuSeries(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3))))


def test_ekf_estimator_is_the_filter_on_prepared_samples() -> None:
    imu, q = _imu()
    est = create("ekf").run(imu)
    x = prepare_imu(imu)
    ref = AttitudeEkf().run(x.gyro_rad_s, x.accel_mps2, x.dt_s)
    np.testing.assert_array_equal(est.q_ws, ref.q_ws)
    np.testing.assert_array_equal(est.omega_s_rad_s, x.gyro_rad_s - ref.gyro_bias_rad_s)
    assert est.info.skipped_samples == 1 and est.info.param_set == {"set": "broad"}
    assert est.info.to_dict()["params"] == AttitudeEkfParams().to_dict()
    assert np.degrees(cv.inclination_error_rad(est.q_ws[-1], q)) < 1.0


def test_rm_g146_parameter_set_from_chip_settings() -> None:
    config = EstimatorConfig(
        param_set="rm-g146", rate_hz=100.0, chip_settings={"gyro_range_dps": 500.0}
    )
    est = create("ekf", config)
    # The gyro range is the recorded chip's rail (32767 counts at 65.5 LSB/(°/s)) less the
    # calibration margin; everything else is the preset's.
    rail_rad_s = np.radians(1.0 / 65.5) * 32767
    expected = replace(
        AttitudeEkfParams.rm_g146(100.0, 500.0, 256.0, 2.0),
        gyro_range_rad_s=RAIL_MARGIN * rail_rad_s,
    )
    assert est.params == expected
    assert est._param_set["chip_limits"]["gyro_range_rad_s"] == expected.gyro_range_rad_s
    assert create("ekf_smoother", config).params == est.params
    assert create("ekf", EstimatorConfig(param_set="report")).params == AttitudeEkfParams.report()
    with pytest.raises(InputError, match="EstimatorConfig.rate_hz"):
        create("ekf", EstimatorConfig(param_set="rm-g146"))


@pytest.mark.parametrize("name", ["ekf", "vqf"])
def test_streaming_equals_batch_and_state_resumes(name: str) -> None:
    """update() per sample == run(); a state snapshot restored into a new one resumes
    bit for bit (VQF's held sample included: sample 700 is invalid, 900 saturated)."""
    spec = get_spec(name)
    if not spec.available():
        pytest.skip(f"{spec.requires} not installed")
    imu, _ = _imu()
    batch = spec.create().run(imu)
    x = prepare_imu(imu)
    stream = spec.create()
    assert isinstance(stream, StreamingFilter)
    q = [stream.update(x.gyro_rad_s[k], x.accel_mps2[k], x.dt_s[k]).q_ws for k in range(800)]
    snap = stream.state
    resumed = spec.create()
    resumed.state = snap
    q += [
        resumed.update(x.gyro_rad_s[k], x.accel_mps2[k], x.dt_s[k]).q_ws for k in range(800, 2000)
    ]
    np.testing.assert_array_equal(np.array(q), batch.q_ws)
    resumed.reset()
    assert not np.array_equal(resumed.update(x.gyro_rad_s[0], x.accel_mps2[0], DT_S).q_ws, q[-1])


@pytest.mark.parametrize("name", ["vqf", "vqf_offline", "imufusion"])
def test_baseline_survives_an_invalid_first_sample(name: str) -> None:
    """Baselines take no flags: bad first rows take the first good one, not poison the run."""
    spec = get_spec(name)
    if not spec.available():
        pytest.skip(f"{spec.requires} not installed")
    n = 2400
    q_true = cv.euler_to_quat([0.0, -0.1, 0.2], "zyx")
    acc = np.tile(cv.quat_rotate_inverse(q_true, -cv.GRAVITY_W), (n, 1))
    valid = np.ones(n, dtype=bool)
    valid[:2] = False  # the first two reads failed
    imu = ImuSeries(np.arange(n) * DT_S, np.zeros((n, 3)), acc, valid=valid)
    est = spec.create().run(imu)
    assert np.all(np.isfinite(est.q_ws)) and est.info.period_s == pytest.approx(DT_S)
    assert np.degrees(cv.inclination_error_rad(est.q_ws[-1], q_true)) < 1.0


class _LevelFromAccel:
    """A third-party estimator: tilt from each accelerometer sample (no registry entry)."""

    name = "accel_tilt"
    streaming = False

    def params_dict(self) -> dict[str, float]:
        return {}

    def run(self, imu: ImuSeries) -> Estimate:
        x = prepare_imu(imu)
        rp = cv.roll_pitch_from_accel(x.accel_mps2)
        q = cv.euler_to_quat(np.stack([np.zeros(len(x)), rp[:, 1], rp[:, 0]], axis=1), "zyx")
        return Estimate(self.name, x.t_s, q, info=EstimateInfo(details={"method": "accel"}))


def test_a_class_from_elsewhere_fits_the_interface() -> None:
    est = _LevelFromAccel()
    assert isinstance(est, Estimator) and not isinstance(est, StreamingEstimator)
    imu, q = _imu()
    out = est.run(imu)
    assert out.info.to_dict() == {"method": "accel"}
    assert np.degrees(cv.inclination_error_rad(out.q_ws[0], q)) < 2.0
