"""What the trot controller knew, frame by frame: commands, servo set-points, CPG phase.

The Cheetah-cub's controller is open loop: the CPG and the servo model never read the physics
(:func:`sim.scenarios.trot_loop` only writes their output to the actuators). So the
controller's whole history follows from the run's seed and preset alone, and
:func:`replay_controller` reproduces it bit for bit without touching the physics loop — what a
log needs for the legged-inertial filter (issue 11): the commanded set-points the robot sends
(``sensor_msgs/JointState`` at the servo rate), the set-points after the servo's own deadband
and slew limit, and the CPG phase and amplitude per leg.

It mirrors :func:`sim.scenarios.run_trot`'s use of the run's generator: a lateral start offset
and a start yaw are drawn first, then the CPG's initial phase jitter. If that order changes,
``tests/test_legged_ekf.py`` fails (it compares the replay with the actuator targets the
simulator ends a run with).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from estimation.types import ControlSeries

from .cpg import Cpg, GaitPreset, control_frames
from .scenarios.base import ScenarioResult, StreamedResult
from .servo import ServoBank
from .world import SERVO_ACTUATORS

__all__ = ["TROT_SCENARIOS", "ControlLog", "control_series", "replay_controller"]

TROT_SCENARIOS = ("cheetah_run", "cheetah_slip")
"""Scenarios run by :func:`sim.scenarios.trot.run_trot`, whose controller is replayed here."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ControlLog:
    """One row per servo frame (the command rate, 100 Hz for the shipped preset).

    Attributes:
        t_s: (M,) time the frame is sent (simulation time before the control period), s.
        command_rad: (M, 8) CPG set-points, servo order (four hips, then four knees), rad.
        servo_rad: (M, 8) set-points after the servo's deadband and slew limit, rad.
        phase_rad: (M, 4) warped CPG phase per leg in [0, 2π) (stance [0, π)), rad.
        amplitude: (M, 4) oscillator amplitude per leg (0 standing, 1 full gait).
        servo_names: the 8 servo names of the columns.
    """

    t_s: FloatArray
    command_rad: FloatArray
    servo_rad: FloatArray
    phase_rad: FloatArray
    amplitude: FloatArray
    servo_names: tuple[str, ...] = SERVO_ACTUATORS

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def series(self) -> ControlSeries:
        """What the robot's controller sends and logs (``/control/block``): the commands (not
        the servo-internal set-points), the CPG phase and amplitude."""
        return ControlSeries(
            t_s=self.t_s,
            command_rad=self.command_rad,
            phase_rad=self.phase_rad,
            amplitude=self.amplitude,
            servo_names=tuple(self.servo_names),
        )


def replay_controller(
    seed: int, preset: GaitPreset, duration_s: float, physics_dt_s: float = 0.001
) -> ControlLog:
    """The controller history of a ``cheetah_run`` of ``seed`` with ``preset``.

    Args:
        seed: the run's seed (as given to :func:`sim.scenarios.run_scenario`).
        preset: its gait preset.
        duration_s: simulated time, s (frames up to the last control period of the run).
        physics_dt_s: the model's time step (``ScenarioResult.world.dt_s``), s.

    Returns:
        The :class:`ControlLog`.
    """
    rng = np.random.default_rng(seed)
    rng.normal(0.0, 0.002)  # lateral start offset (run_trot)
    rng.normal(0.0, 0.01)  # start yaw (run_trot)
    cpg = Cpg(preset.cpg, rng)
    servos = ServoBank(preset.servo, np.zeros(len(SERVO_ACTUATORS)))
    physics_dt = float(physics_dt_s)
    per_ctrl = round(servos.dt_s / physics_dt)
    nstep = max(1, round(duration_s / physics_dt))
    n = (nstep + per_ctrl - 1) // per_ctrl
    t = np.arange(n) * (per_ctrl * physics_dt)
    cmd, srv, phase, amp = control_frames(cpg, servos, n)
    return ControlLog(t, cmd, srv, phase, amp)


def control_series(result: ScenarioResult | StreamedResult) -> ControlSeries | None:
    """The controller log of a trot scenario's run (None for the hand-held scenarios)."""
    if result.scenario not in TROT_SCENARIOS:
        return None
    log = replay_controller(result.seed, result.preset, result.duration_s, result.world.dt_s)
    return log.series()
