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
    [("rigid", 1, "seed_2012"), ("velcro", 3, "seed_2012"), ("rigid", 2, "ideal")],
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
