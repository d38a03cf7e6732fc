"""Tests of the simulated RM-G146 (sim.imu, sim.imu_params).

Statistical tolerances are stated next to each assertion; every run is seeded.
"""

from __future__ import annotations

import numpy as np
import pytest

from estimation.chips.rm_g146 import gyro_bias_spread_rad_s
from estimation.conventions import GRAVITY_MPS2, quat_from_axis_angle, quat_rotate_inverse
from estimation.errors import InputError
from estimation.sensor_model import apply_calibration
from estimation.types import SampleFlag, TruthSeries
from sim.imu import simulate_imu
from sim.imu_params import (
    AccelParams,
    GyroParams,
    ImuParams,
    MagParams,
    TemperatureParams,
    preset,
)
from sim.scenarios import static_bias

DEG = np.pi / 180.0


def _still_truth(
    duration_s: float,
    rate_hz: float = 100.0,
    q_ws: np.ndarray | None = None,
    gyro_s: np.ndarray | None = None,
    f_s: np.ndarray | None = None,
) -> TruthSeries:
    """A truth whose sensor never moves (or spins/accelerates at a constant rate)."""
    n = int(round(duration_s * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    q = np.tile(np.array([1.0, 0.0, 0.0, 0.0]) if q_ws is None else q_ws, (n, 1))
    f = quat_rotate_inverse(q, np.array([0.0, 0.0, GRAVITY_MPS2])) if f_s is None else f_s
    z = np.zeros((n, 3))
    return TruthSeries(
        t_s=t,
        p_wb_m=z,
        q_wb=q,
        v_w_mps=z,
        omega_b_rad_s=z,
        q_ws=q,
        imu_gyro_s_rad_s=np.tile(np.zeros(3) if gyro_s is None else gyro_s, (n, 1)),
        imu_specific_force_s_mps2=np.broadcast_to(f, (n, 3)).copy(),
        imu_accel_w_mps2=z,
    )


def _adev(x: np.ndarray, fs_hz: float, taus_s: np.ndarray) -> np.ndarray:
    """Overlapping Allan deviation of a rate signal x (N,) at the given τ."""
    theta = np.concatenate([[0.0], np.cumsum(x) / fs_hz])
    out = []
    for tau in taus_s:
        m = int(round(tau * fs_hz))
        d = theta[2 * m :] - 2.0 * theta[m:-m] + theta[: -2 * m]
        out.append(np.sqrt(np.mean(d**2) / (2.0 * (m / fs_hz) ** 2)))
    return np.asarray(out)


def test_at_rest_up_axis_reads_plus_g() -> None:
    """Specific force: z up at rest reads +g on z (ideal chip, exactly; seed chip, ~bias)."""
    truth = _still_truth(5.0)
    ideal = simulate_imu(truth, preset("ideal"), np.random.default_rng(0)).imu
    np.testing.assert_allclose(ideal.accel_mps2, np.tile([0, 0, GRAVITY_MPS2], (len(ideal), 1)))
    seed = simulate_imu(truth, preset("seed_2012"), np.random.default_rng(0)).imu
    mean = np.nanmean(seed.accel_mps2, axis=0)
    # Turn-on bias σ 0.02 m/s², scale σ 1 %, misalignment 5 mrad, mounting ~1.5° → < 0.3 m/s².
    assert abs(mean[2] - GRAVITY_MPS2) < 0.3
    assert np.all(np.abs(mean[:2]) < 0.4)
    # Sensor Y forward / Z up on the robot: pitching the nose up by 30° puts +g·sin on Y.
    q = quat_from_axis_angle([1.0, 0.0, 0.0], 30 * DEG)  # about sensor X = right axis
    tilted = simulate_imu(_still_truth(2.0, q_ws=q), preset("ideal"), np.random.default_rng(0))
    np.testing.assert_allclose(
        tilted.imu.accel_mps2[0], [0.0, GRAVITY_MPS2 * 0.5, GRAVITY_MPS2 * np.cos(30 * DEG)]
    )


def test_static_bias_mean_and_noise_density_allan_slope() -> None:
    """On static_bias: mean = configured bias; ADEV ∝ τ^−½ with level N (white noise)."""
    bias_g = (0.5 * DEG, -0.3 * DEG, 0.2 * DEG)
    bias_a = (0.03, -0.02, 0.05)
    params = ImuParams(
        gyro=GyroParams(range_dps=500, bias_rad_s=bias_g, turn_on_bias_std_rad_s=0.0),
        accel=AccelParams(bias_mps2=bias_a, turn_on_bias_std_mps2=0.0),
    ).only("turn_on_bias", "noise", "quantisation", "saturation")
    run = static_bias(np.random.default_rng(3))
    res = simulate_imu(run.truth, params, np.random.default_rng(4))
    imu = res.imu
    assert len(run.segments) == 11
    f_true = run.truth.imu_specific_force_s_mps2[0]
    n_g = params.gyro.noise_density_rad_s_rthz
    n_a = params.accel.noise_density_mps2_rthz
    fs = params.rate_hz
    for seg in run.segments:
        sel = (imu.t_s >= seg["t0_s"]) & (imu.t_s < seg["t1_s"])
        k = int(sel.sum())
        # Mean of a 20 s recording: within 5 σ/√k of the bias (plus half an LSB).
        tol_g = 5 * n_g * np.sqrt(fs) / np.sqrt(k) + 0.5 * params.gyro.rad_s_per_count
        np.testing.assert_allclose(imu.gyro_rad_s[sel].mean(0), bias_g, atol=tol_g)
        tol_a = 5 * n_a * np.sqrt(fs) / np.sqrt(k) + 0.5 * params.accel.mps2_per_count
        np.testing.assert_allclose(imu.accel_mps2[sel].mean(0) - f_true, bias_a, atol=tol_a)
    taus = np.array([0.1, 0.3, 1.0, 3.0])
    for x, n_conf in ((imu.gyro_rad_s, n_g), (imu.accel_mps2 - f_true, n_a)):
        for axis in range(3):
            ad = _adev(x[:, axis], fs, taus)
            slope = np.polyfit(np.log(taus), np.log(ad), 1)[0]
            assert abs(slope + 0.5) < 0.06  # white noise: −½
            n_est = ad[2] * np.sqrt(taus[2])  # σ(1 s) = N
            # 620 s of data: ADEV(1 s) is known to ~4 %; quantisation adds < 2 %.
            assert n_est == pytest.approx(n_conf, rel=0.10)
            # Variance per sample = N² f_s.
            assert np.var(x[:, axis]) == pytest.approx(n_conf**2 * fs, rel=0.08)


def test_bias_random_walk_allan_slope() -> None:
    """Rate random walk: ADEV ∝ τ^+½ with σ(τ) = K √(τ/3)."""
    k_g = 0.05 * DEG  # rad/s per √s
    k_a = 0.01  # m/s² per √s
    params = ImuParams(
        gyro=GyroParams(range_dps=500, bias_random_walk_rad_s_rts=k_g),
        accel=AccelParams(bias_random_walk_mps2_rts=k_a),
    ).only("bias_random_walk", "noise")
    truth = _still_truth(3000.0, rate_hz=20.0)
    res = simulate_imu(truth, params, np.random.default_rng(5))
    f_true = truth.imu_specific_force_s_mps2[0]
    taus = np.array([2.0, 5.0, 10.0, 20.0])
    for x, k_conf in ((res.imu.gyro_rad_s, k_g), (res.imu.accel_mps2 - f_true, k_a)):
        slopes, ks = [], []
        for axis in range(3):
            ad = _adev(x[:, axis], params.rate_hz, taus)
            slopes.append(np.polyfit(np.log(taus), np.log(ad), 1)[0])
            ks.append(np.exp(np.mean(np.log(ad / np.sqrt(taus / 3.0)))))
        # 3000 s: each ADEV point to ≲ 8 %; averaged over axes.
        assert np.mean(slopes) == pytest.approx(0.5, abs=0.1)
        assert np.mean(ks) == pytest.approx(k_conf, rel=0.2)
    # The returned state is the bias the output carries.
    drift = res.imu.gyro_rad_s - res.state.gyro_bias_rad_s
    assert np.std(drift) == pytest.approx(
        params.gyro.noise_density_rad_s_rthz * np.sqrt(params.rate_hz), rel=0.05
    )


def test_full_scale_dependent_bias_drift_matches_report() -> None:
    """11 recordings: max–min spread ≈ 0.6 °/s at ±2000 °/s and ≈ 0.12 °/s at ±500 °/s."""
    assert gyro_bias_spread_rad_s(2000) == pytest.approx(0.6 * DEG)
    assert gyro_bias_spread_rad_s(500) == pytest.approx(0.12 * DEG)
    spreads = {}
    for rng_dps in (2000, 500):
        params = ImuParams(gyro=GyroParams(range_dps=rng_dps)).only("bias_instability")
        vals = []
        for seed in range(12):
            run = static_bias(np.random.default_rng(seed))
            imu = simulate_imu(run.truth, params, np.random.default_rng(100 + seed)).imu
            means = np.array(
                [
                    imu.gyro_rad_s[(imu.t_s >= s["t0_s"]) & (imu.t_s < s["t1_s"])].mean(0)
                    for s in run.segments
                ]
            )
            vals.append(np.ptp(means, axis=0))
        spreads[rng_dps] = float(np.mean(vals))
    # 36 spreads per range, each ±25 % → mean within ±15 %.
    assert spreads[2000] == pytest.approx(0.6 * DEG, rel=0.15)
    assert spreads[500] == pytest.approx(0.12 * DEG, rel=0.15)
    assert spreads[2000] / spreads[500] == pytest.approx(5.0, rel=0.25)


def test_quantisation_step_and_saturation_visible() -> None:
    # Noise on, quantisation on: every value is an integer number of counts.
    params = ImuParams(gyro=GyroParams(range_dps=2000)).only("noise", "quantisation", "saturation")
    res = simulate_imu(_still_truth(20.0), params, np.random.default_rng(1))
    lsb_g = params.gyro.rad_s_per_count
    counts = res.imu.gyro_rad_s / lsb_g
    np.testing.assert_allclose(counts, np.rint(counts), atol=1e-9)
    steps = np.diff(np.unique(res.imu.gyro_rad_s[:, 0]))
    assert steps.min() == pytest.approx(lsb_g)  # one count = 1/16.4 °/s
    np.testing.assert_array_equal(res.raw.gyro_counts, np.rint(counts).astype(np.int16))
    lsb_a = params.accel.mps2_per_count
    assert np.diff(np.unique(res.imu.accel_mps2[:, 2])).min() == pytest.approx(lsb_a)
    # Saturation at the configured range: 3000 °/s about z and 3 g on x.
    spin = np.array([0.0, 0.0, 3000.0 * DEG])
    force = np.array([3.0 * GRAVITY_MPS2, 0.0, 0.0])
    sat = simulate_imu(
        _still_truth(2.0, gyro_s=spin, f_s=force),
        ImuParams().only("quantisation", "saturation"),
        np.random.default_rng(0),
    )
    assert np.all(sat.raw.gyro_counts[:, 2] == 32767)
    assert np.all(sat.raw.accel_counts[:, 0] == 2047)  # 12-bit positive limit
    assert sat.imu.gyro_rad_s[0, 2] == pytest.approx(32767 * lsb_g)  # ≈ 1998 °/s
    assert sat.imu.accel_mps2[0, 0] == pytest.approx(2047 * 1e-3 * GRAVITY_MPS2)
    assert np.all(sat.imu.saturated)
    assert np.all(sat.raw.flags & SampleFlag.GYRO_SATURATED)
    assert np.all(sat.raw.flags & SampleFlag.ACCEL_SATURATED)
    # ±500 °/s has four times finer counts and clips at ≈ 500 °/s.
    p500 = ImuParams(gyro=GyroParams(range_dps=500)).only("quantisation", "saturation")
    sat500 = simulate_imu(_still_truth(1.0, gyro_s=spin), p500, np.random.default_rng(0))
    assert sat500.imu.gyro_rad_s[0, 2] == pytest.approx(32767 / 65.5 * DEG)


def test_mag_gains_and_overflow() -> None:
    params = ImuParams(mag=MagParams(range_gauss=1.3)).only("quantisation", "saturation")
    res = simulate_imu(_still_truth(2.0), params, np.random.default_rng(0))
    field = np.asarray(params.mag.field_w_T)
    # X/Y 1055 counts/gauss, Z 950 counts/gauss (separate Z gain).
    np.testing.assert_array_equal(
        res.raw.mag_counts[0], np.rint(field * 1e4 * np.array([1055, 1055, 950]))
    )
    hot = ImuParams(mag=MagParams(range_gauss=1.3, hard_iron_T=(0.0, 0.0, 300e-6))).only(
        "quantisation", "saturation", "hard_iron"
    )
    over = simulate_imu(_still_truth(2.0), hot, np.random.default_rng(0))
    assert np.all(over.raw.mag_counts[:, 2] == -4096)
    assert np.all(np.isnan(over.imu.mag_T))
    assert np.all(over.raw.flags & SampleFlag.MAG_OVERFLOW)


def test_calibration_model_is_the_exact_inverse(calib_truth: TruthSeries) -> None:
    params = preset().only("turn_on_bias", "scale", "misalignment")
    res = simulate_imu(calib_truth, params, np.random.default_rng(7))
    st = res.state
    np.testing.assert_allclose(
        apply_calibration(res.imu.gyro_rad_s, st.gyro_calibration), st.gyro_true_s_rad_s, atol=1e-12
    )
    np.testing.assert_allclose(
        apply_calibration(res.imu.accel_mps2, st.accel_calibration),
        st.accel_true_s_mps2,
        atol=1e-12,
    )
    assert not np.allclose(res.imu.gyro_rad_s, st.gyro_true_s_rad_s)


def test_timing_drops_offset_and_stale_flags() -> None:
    truth = _still_truth(20.0, rate_hz=1000.0)
    params = ImuParams(
        rate_hz=200.0,
        accel=AccelParams(odr_hz=100.0),
        gyro=GyroParams(odr_hz=200.0, dlpf_cfg=3),
        drop_probability=0.1,
        time_offset_s=0.25,
    )
    res = simulate_imu(truth, params, np.random.default_rng(3))
    imu, raw = res.imu, res.raw
    assert imu.rate_hz == pytest.approx(200.0, rel=0.01)
    np.testing.assert_allclose(imu.t_s - res.state.t_s, 0.25)
    dropped = ~imu.valid
    assert dropped.mean() == pytest.approx(0.1, abs=0.02)
    assert np.all(np.isnan(imu.gyro_rad_s[dropped]))
    assert np.all(raw.flags[dropped] == SampleFlag.MISSING)
    ok = ~dropped
    stale_a = (raw.flags[ok] & SampleFlag.ACCEL_STALE) != 0
    assert stale_a.mean() == pytest.approx(0.5, abs=0.05)  # 100 Hz chip read at 200 Hz
    jitter = np.diff(res.state.t_s) - 1.0 / 200.0
    assert np.std(jitter) == pytest.approx(np.sqrt(2) * params.jitter_std_s, rel=0.1)
    # Temperature counts follow the MPU-3050 formula T = 35 + (raw + 13200) / 280.
    t_from_counts = 35.0 + (raw.temp_counts[ok].astype(float) + 13200.0) / 280.0
    np.testing.assert_allclose(t_from_counts, imu.temp_C[ok])


def test_index_stamped_time_base_falls_behind_the_reads() -> None:
    """``stamp_period_error`` ε: the reads come (1 + ε) periods apart on the true clock while
    the stamps count nominal periods, so the stamps lag the reads by ε·t; the chip samples
    still follow the true read times."""
    truth = _still_truth(10.0, rate_hz=1000.0)
    eps = 0.015
    seed = preset("seed_2012")
    slow = seed.replace(stamp_period_error=eps)
    a = simulate_imu(truth, seed, np.random.default_rng(4))
    b = simulate_imu(truth, slow, np.random.default_rng(4))
    np.testing.assert_array_equal(a.imu.t_s, a.state.t_s)  # default: stamps are the reads
    k = np.arange(1, len(b.imu) + 1)
    np.testing.assert_allclose(b.imu.t_s, k / 50.0, atol=1e-12)  # the sample index
    lag = b.state.t_s - b.imu.t_s
    np.testing.assert_allclose(lag, eps * k / 50.0, atol=5 * seed.jitter_std_s)
    assert len(b.imu) == int(10.0 * 50.0 / (1.0 + eps))  # fewer reads in the same 10 s
    # The term switches off like any other: the stamps are the read times again.
    c = simulate_imu(truth, slow.without("timebase"), np.random.default_rng(4))
    np.testing.assert_array_equal(c.imu.t_s, c.state.t_s)
    assert preset("report_2012").stamp_period_error == pytest.approx(0.015)


def test_deterministic_and_terms_independent(calib_truth: TruthSeries) -> None:
    a = simulate_imu(calib_truth, preset(), np.random.default_rng(11))
    b = simulate_imu(calib_truth, preset(), np.random.default_rng(11))
    c = simulate_imu(calib_truth, preset(), np.random.default_rng(12))
    np.testing.assert_array_equal(a.imu.gyro_rad_s, b.imu.gyro_rad_s)
    np.testing.assert_array_equal(a.raw.accel_counts, b.raw.accel_counts)
    assert not np.array_equal(np.nan_to_num(a.imu.gyro_rad_s), np.nan_to_num(c.imu.gyro_rad_s))
    # Switching the gyro temperature term off leaves the accelerometer untouched.
    d = simulate_imu(calib_truth, preset().without("temperature"), np.random.default_rng(11))
    np.testing.assert_array_equal(a.imu.accel_mps2, d.imu.accel_mps2)
    assert not np.array_equal(np.nan_to_num(a.imu.gyro_rad_s), np.nan_to_num(d.imu.gyro_rad_s))


def test_presets() -> None:
    seed = preset("seed_2012")
    assert (seed.rate_hz, seed.accel.range_g, seed.gyro.range_dps) == (50.0, 2, 2000)
    better = preset("better")
    assert (better.rate_hz, better.gyro.range_dps) == (200.0, 500)
    assert preset("ideal").enabled == frozenset()
    for rate in (50.0, 1000.0):
        p = seed.replace(rate_hz=rate, gyro__odr_hz=rate)
        res = simulate_imu(_still_truth(1.0, rate_hz=2000.0), p, np.random.default_rng(0))
        assert res.imu.rate_hz == pytest.approx(rate, rel=0.02)
    with pytest.raises(InputError, match="unknown IMU preset"):
        preset("nope")


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: GyroParams(noise_density_rad_s_rthz=-1.0), "gyro.noise_density_rad_s_rthz"),
        (lambda: AccelParams(noise_density_mps2_rthz=-0.1), "accel.noise_density_mps2_rthz"),
        (lambda: AccelParams(odr_hz=1600.0), "accel.odr_hz"),
        (lambda: GyroParams(odr_hz=9000.0), "gyro.odr_hz"),
        (lambda: GyroParams(odr_hz=2000.0, dlpf_cfg=3), "gyro.odr_hz"),
        (lambda: MagParams(odr_hz=220.0), "mag.odr_hz"),
        (lambda: GyroParams(range_dps=300), "gyro.range_dps"),
        (lambda: AccelParams(range_g=16), "accel.range_g"),
        (lambda: MagParams(range_gauss=1.0), "mag.range_gauss"),
        (lambda: ImuParams(rate_hz=2000.0), "imu.rate_hz"),
        (lambda: ImuParams(rate_hz=20.0), "imu.rate_hz"),
        (lambda: ImuParams(drop_probability=1.5), "imu.drop_probability"),
        (lambda: ImuParams(stamp_period_error=-0.01), "imu.stamp_period_error"),
        (lambda: ImuParams(stamp_period_error=0.7), "imu.stamp_period_error"),
        (lambda: ImuParams(enabled=frozenset({"nosie"})), "imu.enabled"),
        (lambda: TemperatureParams(ambient_C=120.0), "temperature.ambient_C"),
        (lambda: ImuParams.from_dict({"gyro": {"bogus": 1}}), "imu.gyro"),
        (lambda: GyroParams(bias_rad_s=("a", 0.0, 0.0)), "gyro.bias_rad_s"),  # type: ignore[arg-type]
        (lambda: MagParams(soft_iron=(("x", 0, 0), (0, 1, 0), (0, 0, 1))), "mag.soft_iron"),  # type: ignore[arg-type]
    ],
)
def test_bad_parameters_name_the_field(make, field: str) -> None:
    with pytest.raises(InputError) as info:
        make()
    assert field in str(info.value)
    assert "\n" not in str(info.value)


def test_params_round_trip_through_json() -> None:
    import json

    for name in ("seed_2012", "report_2012", "better", "ideal"):
        p = preset(name)
        assert ImuParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p


def test_standing_robot_reads_plus_g_on_the_sensor_z_axis(cheetah_run) -> None:
    """On the MuJoCo Cheetah-cub standing still, the RM-G146 (Y forward, Z up) reads +g on Z."""
    imu = simulate_imu(cheetah_run.truth, preset("ideal"), np.random.default_rng(0)).imu
    # After the drop onto the legs has settled, before the gait starts (stand_s = 0.5 s).
    late = (imu.t_s > 0.3) & (imu.t_s < 0.5)
    mean = imu.accel_mps2[late].mean(axis=0)
    assert mean[2] == pytest.approx(GRAVITY_MPS2, abs=0.3)
    assert np.all(np.abs(mean[:2]) < 0.5)


def test_mag_overflow_is_not_an_accel_or_gyro_saturation() -> None:
    """A magnetometer overflow (hard iron near the motors) leaves gyro and accel usable: only
    the mag flag is set, so consumers that drop ``saturated`` samples keep them (as the
    hardware reader does, ``hardware.reader.readings_to_series``)."""
    hot = ImuParams(mag=MagParams(range_gauss=1.3, hard_iron_T=(0.0, 0.0, 300e-6))).only(
        "quantisation", "saturation", "hard_iron"
    )
    over = simulate_imu(_still_truth(2.0), hot, np.random.default_rng(0))
    assert np.all(over.raw.flags & SampleFlag.MAG_OVERFLOW)
    assert not np.any(over.imu.saturated)
    assert np.all(np.isfinite(over.imu.accel_mps2)) and np.all(np.isfinite(over.imu.gyro_rad_s))


def test_mag_count_minus_2048_is_in_range() -> None:
    """The 12-bit mag range is −2048 … +2047 (digest §3, as in ``hardware.registers``):
    −2048 is a valid reading, only beyond it is the −4096 overflow marker used."""
    from hardware.codec import mag_tesla_to_counts

    lsb_x = 1e-4 / 1055.0  # ±1.3 G: tesla per X count
    for counts_x, overflow in ((-2048, False), (2047, False), (-2049, True), (2048, True)):
        params = ImuParams(
            mag=MagParams(range_gauss=1.3, field_w_T=(counts_x * lsb_x, 0.0, 0.0))
        ).only("quantisation", "saturation")
        res = simulate_imu(_still_truth(0.5), params, np.random.default_rng(0))
        hw = mag_tesla_to_counts([counts_x * lsb_x, 0.0, 0.0], 1055.0, 950.0)
        assert res.raw.mag_counts[0, 0] == hw[0] == (-4096 if overflow else counts_x)
        assert bool(res.raw.flags[0] & SampleFlag.MAG_OVERFLOW) is overflow
        assert bool(np.isnan(res.imu.mag_T[0, 0])) is overflow


def test_no_read_returns_a_chip_sample_from_its_future() -> None:
    """Causality of the sample-and-hold: a read returns the newest chip sample at least
    ``latency_s`` old. Before a chip's first sample (its clock phase puts it after the first
    read) there is nothing to return: the read is missing, never a later sample."""
    rate, latency = 50.0, 0.01  # half a period, so about half of the phases are affected
    t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
    ramp = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)  # gyro x = time
    truth = _still_truth(2.0, rate_hz=1000.0)
    truth = TruthSeries(**{**vars(truth), "imu_gyro_s_rad_s": ramp})
    params = ImuParams(rate_hz=rate, latency_s=latency, with_mag=False).only("latency")
    early_seen = 0
    for seed in range(12):
        res = simulate_imu(truth, params, np.random.default_rng(seed))
        st, valid = res.state, res.imu.valid
        t_avail = st.t_s - latency
        # Every returned sample was taken no later than the read could have seen it.
        assert np.all(st.gyro_true_s_rad_s[valid, 0] <= t_avail[valid] + 1e-9)
        np.testing.assert_allclose(
            res.imu.gyro_rad_s[valid], st.gyro_true_s_rad_s[valid], rtol=0, atol=1e-12
        )
        early = ~valid
        early_seen += int(early.sum())
        assert not np.any(early[1:])  # only the first read can precede a chip's first sample
        assert np.all(res.raw.flags[early] == SampleFlag.MISSING)
        assert np.all(np.isnan(res.imu.gyro_rad_s[early]))
        if early[0]:  # the first real sample is new to the driver, not a stale repeat
            assert not res.raw.flags[1] & SampleFlag.GYRO_STALE
    assert early_seen > 0  # the case was exercised


# simulate_imu on calib_run (trajectory seed 2, 10 s) with the "better" preset and rng seed 11,
# measured on the commit that split simulate_imu into stages; the same numbers come out of the
# unsplit function (its outputs were compared bit for bit before and after the split). Counts
# are integers and compared exactly; the means to 1e-9 (float noise of other CPUs only: another
# rng seed moves the gyro mean by ~1e-3 rad/s).
_GOLDEN_BETTER_CALIB = {
    "n": 2000,
    "missing": 2,
    "mag_stale": 1248,
    "gyro_counts_sum": [371308, -5352496, -262699],
    "accel_counts_sum": [68016, 620658, 321245],
    "mag_counts_sum": [67951, -273356, -90154],
    "temp_counts_sum": -32517186,
    "gyro_mean_rad_s": [0.04951934483334566, -0.7138335159573791, -0.035034748425498745],
    "accel_mean_mps2": [0.6676767831831839, 6.092668444144172, 3.1534907700200048],
}


def test_seeded_run_matches_its_golden_values(calib_truth: TruthSeries) -> None:
    g = _GOLDEN_BETTER_CALIB
    res = simulate_imu(calib_truth, preset("better"), np.random.default_rng(11))
    raw, imu = res.raw, res.imu
    assert raw.mag_counts is not None and raw.temp_counts is not None and raw.flags is not None
    assert len(imu) == g["n"]
    assert int(np.count_nonzero(raw.flags & SampleFlag.MISSING)) == g["missing"]
    assert int(np.count_nonzero(raw.flags & SampleFlag.MAG_STALE)) == g["mag_stale"]
    for name in ("gyro", "accel", "mag"):
        counts = getattr(raw, f"{name}_counts").astype(np.int64)
        assert counts.sum(axis=0).tolist() == g[f"{name}_counts_sum"], name
    assert int(raw.temp_counts.astype(np.int64).sum()) == g["temp_counts_sum"]
    np.testing.assert_allclose(np.nanmean(imu.gyro_rad_s, axis=0), g["gyro_mean_rad_s"], rtol=1e-9)
    np.testing.assert_allclose(np.nanmean(imu.accel_mps2, axis=0), g["accel_mean_mps2"], rtol=1e-9)
