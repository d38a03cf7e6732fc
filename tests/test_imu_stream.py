"""The in-loop IMU (sim.imu_stream) gives the offline chain's reads to the last bit (issue 12)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.cpg import Cpg, load_preset, preset_path
from sim.imu import simulate_imu
from sim.imu_params import preset
from sim.imu_stream import ImuStream, planned_times
from sim.scenarios.trot import trot_loop, trot_world
from sim.servo import ServoBank
from sim.truth import TruthRecorder
from sim.world import SERVO_ACTUATORS


def _run(variant: str, duration_s: float, chunk: int, imu_preset: str, seed: int):
    """A trot whose truth rows go to an ImuStream ``chunk`` control periods at a time."""
    gait = load_preset(preset_path("trot_2p5hz"))
    world = trot_world(gait, variant)
    rng = np.random.default_rng(seed)
    cpg = Cpg(gait.cpg, rng)
    servos = ServoBank(gait.servo, np.zeros(len(SERVO_ACTUATORS)))
    nstep = round(duration_s / world.dt_s)
    per = round(servos.dt_s / world.dt_s) * chunk
    stream = ImuStream(
        planned_times(world.data.time, world.dt_s, nstep),
        preset(imu_preset),
        np.random.default_rng([seed, 1]),
    )
    rec = TruthRecorder(world, nstep)
    cols = [world.sensor_slice(n) for n in ("imu_gyro", "imu_accel", "imu_quat")]
    reads = []
    done = 0
    while done < nstep:
        k = min(per, nstep - done)
        trot_loop(world, cpg, servos, rec, k)
        rows = rec.rows[done : done + k]
        reads.append(stream.push(*(rows[:, c] for c in cols), float(world.data.time)))
        done += k
    return rec.truth(), stream, reads


@pytest.mark.parametrize(
    ("variant", "chunk", "imu_preset"),
    [
        ("rigid", 1, "seed_2012"),
        ("velcro", 3, "seed_2012"),
        ("rigid", 2, "ideal"),
        ("velcro", 2, "report_2012"),
    ],
)
def test_in_loop_reads_equal_the_offline_chain(variant: str, chunk: int, imu_preset: str) -> None:
    truth, stream, reads = _run(variant, 2.0, chunk, imu_preset, seed=5)
    # The times the stream planned are the recorder's, bit for bit.
    assert np.array_equal(stream.plan.t_s, truth.t_s)
    offline = simulate_imu(truth, preset(imu_preset), np.random.default_rng([5, 1]))
    idx = np.concatenate([r.index for r in reads])
    assert np.array_equal(idx, np.arange(len(offline.imu)))  # each read once, in order
    for name, got in (
        ("gyro_rad_s", np.concatenate([r.gyro_rad_s for r in reads])),
        ("accel_mps2", np.concatenate([r.accel_mps2 for r in reads])),
        ("t_s", np.concatenate([r.t_s for r in reads])),
        ("valid", np.concatenate([r.valid for r in reads])),
        ("saturated", np.concatenate([r.saturated for r in reads])),
    ):
        np.testing.assert_array_equal(got, getattr(offline.imu, name), err_msg=name)
    # The whole run, as simulate_imu returns it (raw counts, mag, flags, error state).
    full = stream.finish()
    for name in ("accel_counts", "gyro_counts", "mag_counts", "temp_counts", "flags"):
        np.testing.assert_array_equal(getattr(full.raw, name), getattr(offline.raw, name), name)
    np.testing.assert_array_equal(full.imu.mag_T, offline.imu.mag_T)
    np.testing.assert_array_equal(full.state.gyro_bias_rad_s, offline.state.gyro_bias_rad_s)


def test_reads_come_only_after_their_time() -> None:
    _truth, _stream, reads = _run("rigid", 1.0, 1, "seed_2012", seed=2)
    t_end = 0.0
    for r in reads:
        t_end += 0.01  # one control period per push
        assert np.all(r.t_read_s <= t_end + 1e-12)


def test_compiled_chip_rows_do_numpys_arithmetic() -> None:
    """sim.imu_kernels.chip_rows against its NumPy description, bit for bit (interpolation with
    row-time hits and both ends, saturation on, quantisation on and off)."""
    from scipy import signal

    from sim.imu_chain import filter_start, sos_filter
    from sim.imu_kernels import chip_rows

    rng = np.random.default_rng(4)
    t_src = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 400))
    x = rng.normal(0.0, 3000.0, (400, 3))
    t_chip = np.concatenate([[t_src[0] - 1.0, t_src[10]], rng.uniform(t_src[0], t_src[-1], 50)])
    t_chip = np.sort(np.concatenate([t_chip, [t_src[-1], t_src[-1] + 1.0]]))
    m = np.eye(3) + rng.normal(0.0, 0.05, (3, 3))
    bias_c, bias_t, noise = (
        rng.normal(size=3),
        rng.normal(size=(len(t_chip), 3)),
        rng.normal(size=(len(t_chip), 3)),
    )
    lsb, max_counts = 0.7, 2047
    want_true = np.stack([np.interp(t_chip, t_src, x[:, i]) for i in range(3)], axis=1)
    raw = want_true[:, 0:1] * m[0] + want_true[:, 1:2] * m[1] + want_true[:, 2:3] * m[2]
    raw = raw + bias_c + bias_t + noise
    exact = raw / lsb
    counts_f = np.clip(np.rint(exact), -max_counts - 1, max_counts)
    want_sat = np.any((counts_f >= max_counts) | (counts_f <= -max_counts - 1), axis=1)
    assert want_sat.any() and not want_sat.all()
    for quant in (True, False):
        out = [np.empty((len(t_chip), 3)), np.empty((len(t_chip), 3))]
        counts = np.empty((len(t_chip), 3), dtype=np.int16)
        sat = np.empty(len(t_chip), dtype=bool)
        chip_rows(t_src, x, t_chip, m, bias_c, bias_t, noise, lsb, max_counts, True, quant,
                  out[0], out[1], counts, sat)  # fmt: skip
        np.testing.assert_array_equal(out[0], want_true)
        want_si = (counts_f if quant else np.clip(exact, -max_counts - 1, max_counts)) * lsb
        np.testing.assert_array_equal(out[1], want_si)
        np.testing.assert_array_equal(counts, counts_f.astype(np.int16))
        np.testing.assert_array_equal(sat, want_sat)
    # The section filter is scipy's, to the bit.
    sos = signal.butter(2, 42.0, fs=1000.0, output="sos")
    zi = filter_start(sos, x[0])
    want = signal.sosfilt(sos, x, axis=0, zi=zi.copy())[0]
    np.testing.assert_array_equal(sos_filter(sos, x, zi.copy()), want)
