"""The ``estimate`` feedback source (sim.closed_loop.sensing) and the live legged filter
(estimation.legged.stream) against the offline estimator on the same run (issue 12)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from estimation.conventions import quat_to_euler
from estimation.errors import InputError
from estimation.estimators.legged import LeggedEstimator
from estimation.legged.params import LeggedEkfParams
from estimation.legged.stream import LeggedStream
from estimation.types import ControlSeries
from sim.closed_loop.sensing import EstimateFeedback
from sim.cpg import Cpg, load_preset, preset_path
from sim.scenarios.trot import trot_world
from sim.servo import ServoBank
from sim.truth import TruthRecorder
from sim.world import SERVO_ACTUATORS


def _open_loop_with_estimate(seed: int, nstep: int):
    gait = load_preset(preset_path("trot_2p5hz"))
    world = trot_world(gait, "rigid")
    cpg = Cpg(gait.cpg, np.random.default_rng(seed))
    servos = ServoBank(gait.servo, np.zeros(len(SERVO_ACTUATORS)))
    # The offline estimator's tuning (the in-loop default leaves out the flat ground).
    fb = EstimateFeedback(world, seed=seed, nstep=nstep, filter_params=LeggedEkfParams())
    rec = TruthRecorder(world, nstep)
    per = round(servos.dt_s / world.dt_s)
    frames: list[tuple] = []
    observed = []
    live = []
    inner = fb.filter.on_imu

    def keep(t, g, a, joints=None):  # record what the controller's source got from the filter
        est = inner(t, g, a, joints)
        if est is not None:
            live.append(np.concatenate([est.q_wb, est.v_w_mps]))
        return est

    fb.filter.on_imu = keep  # type: ignore[method-assign]
    for _ in range(nstep // per):
        t = float(world.data.time)
        observed.append(fb.observe(t))
        sp = cpg.step(servos.dt_s)
        cmd = sp.copy()
        world.set_servo_targets(servos.update(sp))
        fb.on_command(t, cmd, cpg.warped_phase_rad(), cpg.amp)
        frames.append((t, cmd, cpg.warped_phase_rad(), cpg.amp.copy()))
        for _ in range(per):
            mujoco.mj_step(world.model, world.data)
            rec.rows[rec.count] = world.sensordata
            rec.count += 1
        fb.after_physics(rec.rows[rec.count - per : rec.count])
    control = ControlSeries(
        np.array([f[0] for f in frames]),
        np.stack([f[1] for f in frames]),
        np.stack([f[2] for f in frames]),
        np.stack([f[3] for f in frames]),
        SERVO_ACTUATORS,
    )
    return fb, control, observed, np.array(live)


def test_the_live_filter_follows_the_offline_estimator() -> None:
    fb, control, observed, live = _open_loop_with_estimate(seed=3, nstep=4000)
    imu = fb.imu_result().imu
    off = LeggedEstimator(control).run_results(imu)
    assert live.shape[0] == len(imu)  # every read (the first comes after two frames)
    q_off, v_off = off.q_wb, off.v_w_mps
    late = slice(len(live) // 4, None)  # after the start-up
    rp = lambda q: np.degrees(quat_to_euler(q, "zyx")[:, 1:])  # noqa: E731
    # Live and offline differ only in how the CPG phase is known between frames (carried on
    # vs interpolated towards the next frame): hundredths of a degree, mm/s.
    assert np.max(np.abs(rp(live[late, :4]) - rp(q_off[late]))) < 0.1
    assert np.max(np.abs(live[late, 4:] - v_off[late])) < 0.01
    # The controller sees nothing before the first estimate, then ages of one or two reads.
    assert not observed[0].valid
    ages = np.array([o.age_s for o in observed if o.valid])
    assert len(ages) > 0.9 * len(observed)
    assert 0.0 <= ages.min() and np.median(ages) < 0.05


def test_frames_out_of_order_are_refused() -> None:
    stream = LeggedStream()
    stream.on_frame(0.0, np.zeros(8), np.zeros(4), np.zeros(4))
    with pytest.raises(InputError, match="not after the previous one"):
        stream.on_frame(0.0, np.zeros(8), np.zeros(4), np.zeros(4))
    with pytest.raises(InputError, match="8 servos"):
        stream.on_frame(1.0, np.zeros(5), np.zeros(4), np.zeros(4))


def test_servo_steps_equal_the_batch_servo_model() -> None:
    """The live filter's servo model (one frame at a time) is the offline one, deadband and
    slew limit included."""
    from estimation.legged.description import load_robot_description
    from estimation.legged.joints import servo_setpoints, servo_step

    servo = load_robot_description().servo
    rng = np.random.default_rng(0)
    cmd = np.cumsum(rng.normal(0.0, 0.05, (300, 8)), axis=0)  # slews and small steps
    cmd[100:110] += 1.0  # a jump the slew limit spreads over several frames
    want = servo_setpoints(cmd, servo)
    acc, sp = np.zeros(8), np.zeros(8)
    got = np.empty_like(cmd)
    for k in range(len(cmd)):
        servo_step(
            cmd[k],
            acc,
            sp,
            servo.deadband_rad,
            servo.max_speed_rad_s / servo.command_rate_hz,
            got[k],
        )
    np.testing.assert_array_equal(got, want)


def test_encoder_mode_feeds_the_measured_joint_angles() -> None:
    """With ``encoders=True`` every IMU read reaches the filter with the joint angles of the
    truth at the read's time (0.5° noise), not the commanded set-points."""
    gait = load_preset(preset_path("trot_2p5hz"))
    world = trot_world(gait, "rigid")
    cpg = Cpg(gait.cpg, np.random.default_rng(2))
    servos = ServoBank(gait.servo, np.zeros(len(SERVO_ACTUATORS)))
    nstep = 2000
    fb = EstimateFeedback(world, seed=2, nstep=nstep, encoders=True)
    rec = TruthRecorder(world, nstep)
    per = round(servos.dt_s / world.dt_s)
    seen: list[tuple[float, np.ndarray]] = []
    inner = fb.filter.on_imu

    def keep(t, g, a, joints=None):
        assert joints is not None
        seen.append((t, np.asarray(joints).copy()))
        return inner(t, g, a, joints)

    fb.filter.on_imu = keep  # type: ignore[method-assign]
    for _ in range(nstep // per):
        t = float(world.data.time)
        sp = cpg.step(servos.dt_s)
        cmd = sp.copy()
        world.set_servo_targets(servos.update(sp))
        fb.on_command(t, cmd, cpg.warped_phase_rad(), cpg.amp)
        for _ in range(per):
            mujoco.mj_step(world.model, world.data)
            rec.rows[rec.count] = world.sensordata
            rec.count += 1
        fb.after_physics(rec.rows[rec.count - per : rec.count])
    truth = rec.truth()
    names = list(truth.joint_names)
    cols = [names.index(n) for n in fb.filter.description.servo_order]
    t_read = fb.imu.plan.t_read[: len(seen)]
    want = np.stack([np.interp(t_read, truth.t_s, truth.joint_pos_rad[:, c]) for c in cols], 1)
    got = np.stack([q for _, q in seen])
    err = got - want
    assert len(seen) > 90
    assert abs(np.std(err) - np.radians(0.5)) < np.radians(0.1)  # the encoders' noise only
    assert np.max(np.abs(np.mean(err, axis=0))) < np.radians(0.15)
