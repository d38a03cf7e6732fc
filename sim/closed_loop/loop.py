"""The closed-loop simulation loop: sense, control, command, physics, one control tick at a time.

Per control tick (the servo command period; 10 physics steps at the shipped 100 Hz / 1 ms)::

    disturbances.apply(t)                      # pushes, payload drops due at t
    obs = source.observe(t)                    # what the controller knows at t
    offsets = controller.act(obs, cpg)         # may change CPG frequency / hip amplitude
    command = cpg.step(dt) + offsets           # the set-points the robot sends
    world.set_servo_targets(servos.update(command))
    source.on_command(t, command, cpg.warped_phase_rad(), cpg.amp)
    physics: one control period, one truth row per step
    source.after_physics(rows of the period)

The order of the CPG step and the servo frame is that of :func:`sim.scenarios.trot_loop`, so
with zero offsets and an unchanged CPG the run is the open-loop trot's. Everything is
deterministic: no clock, no random draw in the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..cpg import Cpg
from ..scenarios.trot import period_steps
from ..servo import ServoBank
from ..truth import TruthRecorder
from ..world import World
from .controllers import Controller
from .disturbances import Disturbances
from .feedback import FeedbackSource

__all__ = ["LoopTrace", "run_loop"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LoopTrace:
    """What happened at each control tick (M ticks).

    Attributes:
        t_s: (M,) tick times, s.
        command_rad: (M, 8) set-points sent (CPG plus offsets), servo order, rad.
        offsets_rad: (M, 8) the controller's offsets, rad.
        phase_rad: (M, 4) warped CPG phase per leg, rad.
        amplitude: (M, 4) CPG amplitude per leg.
        frequency_hz: (M,) CPG frequency used, Hz.
        hip_amplitude_rad: (M,) CPG hip amplitude used, rad.
        obs_valid: (M,) whether the observation was valid.
        obs_roll_rad, obs_pitch_rad, obs_forward_mps: (M,) the observation (NaN if invalid).
        obs_age_s: (M,) its age, s.
    """

    t_s: FloatArray
    command_rad: FloatArray
    offsets_rad: FloatArray
    phase_rad: FloatArray
    amplitude: FloatArray
    frequency_hz: FloatArray
    hip_amplitude_rad: FloatArray
    obs_valid: NDArray[np.bool_]
    obs_roll_rad: FloatArray
    obs_pitch_rad: FloatArray
    obs_forward_mps: FloatArray
    obs_age_s: FloatArray


def run_loop(
    world: World,
    cpg: Cpg,
    servos: ServoBank,
    source: FeedbackSource,
    controller: Controller,
    disturbances: Disturbances,
    recorder: TruthRecorder,
    nstep: int,
) -> LoopTrace:
    """Run ``nstep`` physics steps in closed loop (see the module docstring).

    Args:
        world: world, already reset.
        cpg: pattern generator.
        servos: servo bank (its command rate sets the control period).
        source: the feedback source.
        controller: the controller.
        disturbances: the run's disturbance schedule.
        recorder: truth recorder with room for ``nstep`` rows.
        nstep: physics steps to run.

    Returns:
        The per-tick trace.
    """
    per_ctrl = period_steps(world, servos)
    if recorder.count + nstep > recorder.rows.shape[0]:
        raise ValueError(
            f"recorder has room for {recorder.rows.shape[0] - recorder.count} rows, not {nstep}"
        )
    nticks = -(-nstep // per_ctrl)
    tr = {
        "t_s": np.empty(nticks),
        "command_rad": np.empty((nticks, 8)),
        "offsets_rad": np.empty((nticks, 8)),
        "phase_rad": np.empty((nticks, 4)),
        "amplitude": np.empty((nticks, 4)),
        "frequency_hz": np.empty(nticks),
        "hip_amplitude_rad": np.empty(nticks),
        "obs_valid": np.empty(nticks, dtype=bool),
        "obs_roll_rad": np.empty(nticks),
        "obs_pitch_rad": np.empty(nticks),
        "obs_forward_mps": np.empty(nticks),
        "obs_age_s": np.empty(nticks),
    }
    m, d = world.model, world.data
    mj_step = mujoco.mj_step
    live_b = memoryview(world.sensordata).cast("B")
    row_nb = live_b.nbytes
    rows = recorder.rows
    rows_b = memoryview(rows).cast("B")
    i = recorder.count
    end = i + nstep
    dt_ctrl = servos.dt_s
    for k in range(nticks):
        t = float(d.time)
        disturbances.apply(t)
        obs = source.observe(t)
        offsets = controller.act(obs, cpg)
        command = cpg.step(dt_ctrl) + offsets
        world.set_servo_targets(servos.update(command))
        phase, amp = cpg.warped_phase_rad(), cpg.amp
        source.on_command(t, command, phase, amp)
        i0 = i
        stop = min(i + per_ctrl, end)
        while i < stop:
            mj_step(m, d)
            a = i * row_nb  # a row copied as bytes: a plain memcpy (see trot_loop)
            rows_b[a : a + row_nb] = live_b
            i += 1
        source.after_physics(rows[i0:i])
        tr["t_s"][k] = t
        tr["command_rad"][k] = command
        tr["offsets_rad"][k] = offsets
        tr["phase_rad"][k] = phase
        tr["amplitude"][k] = amp
        tr["frequency_hz"][k] = cpg.frequency_hz
        tr["hip_amplitude_rad"][k] = cpg.hip_amplitude_rad
        tr["obs_valid"][k] = obs.valid
        tr["obs_roll_rad"][k] = obs.roll_rad
        tr["obs_pitch_rad"][k] = obs.pitch_rad
        tr["obs_forward_mps"][k] = obs.forward_speed_mps
        tr["obs_age_s"][k] = obs.age_s
    recorder.count = i
    return LoopTrace(**tr)
