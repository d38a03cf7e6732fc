"""trot_loop steps the physics through MuJoCo's rollout: the truth rows, the final state and
the warnings must be those of a plain Python ``mj_step`` loop, step for step."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.cpg import Cpg, control_step, load_preset, preset_path
from sim.scenarios.trot import period_steps, trot_loop, trot_world
from sim.servo import ServoBank
from sim.truth import TruthRecorder

GAIT = load_preset(preset_path("trot_2p5hz"))


def _python_loop(world, cpg, servos, nstep):
    control = control_step(cpg, servos)
    per = period_steps(world, servos)
    rows = np.empty((nstep, world.nsensordata))
    done = 0
    while done < nstep:
        world.set_servo_targets(control())
        for _ in range(min(per, nstep - done)):
            mujoco.mj_step(world.model, world.data)
            rows[done] = world.data.sensordata
            done += 1
    return rows


def _parts(seed):
    world = trot_world(GAIT, "velcro")
    world.perturb_start((0.0, 0.001 * seed, 0.0), 0.003 * seed)
    return world, Cpg(GAIT.cpg, np.random.default_rng(seed)), ServoBank(GAIT.servo, np.zeros(8))


@pytest.mark.parametrize("nstep", [1, 7, 1234, 9001])
def test_rollout_rows_equal_the_python_loop(nstep):
    ref_world, cpg, servos = _parts(3)
    ref = _python_loop(ref_world, cpg, servos, nstep)
    world, cpg, servos = _parts(3)
    rec = TruthRecorder(world, nstep + 5)
    rec.count = 5  # rows are written after those already recorded
    trot_loop(world, cpg, servos, rec, nstep)
    assert rec.count == nstep + 5
    np.testing.assert_array_equal(rec.rows[5:], ref)
    for field in ("qpos", "qvel", "act", "ctrl", "qacc_warmstart"):
        np.testing.assert_array_equal(getattr(world.data, field), getattr(ref_world.data, field))
    assert world.data.time == ref_world.data.time
    assert [w.number for w in world.data.warning] == [w.number for w in ref_world.data.warning]


def test_two_calls_continue_like_one():
    world, cpg, servos = _parts(1)
    rec = TruthRecorder(world, 6000)
    trot_loop(world, cpg, servos, rec, 2000)
    trot_loop(world, cpg, servos, rec, 4000)
    ref_world, cpg, servos = _parts(1)
    np.testing.assert_array_equal(rec.rows, _python_loop(ref_world, cpg, servos, 6000))
