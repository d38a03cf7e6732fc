"""What a closed-loop controller sees, and the interface of the sources that provide it.

A control tick (the servo command rate) goes: the controller reads the source's latest
:class:`Observation`, modulates the CPG and returns leg offsets; the servo frame is sent and
handed to the source (:meth:`FeedbackSource.on_command`: the legged-inertial filter needs the
commands); the physics runs one control period, recording one truth row per step; the new rows
go to the source (:meth:`FeedbackSource.after_physics`), which for ``estimate`` produces the IMU
reads that fell in the period and runs the estimator on them.

Three sources, named by the ``--feedback`` mode:

- ``open``: nothing (the controller runs its feed-forward map);
- ``truth``: the simulator's state of the trunk at the tick (an ideal sensor, no delay);
- ``estimate``: the simulated RM-G146 read at its own times and the streaming estimator's latest
  output (delayed by the IMU's latency and the read period, wrong by the estimator's error).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["FEEDBACK_MODES", "FeedbackSource", "Observation"]

FEEDBACK_MODES = ("open", "truth", "estimate")


@dataclass(frozen=True)
class Observation:
    """What a controller knows about the trunk at a control tick.

    Attributes:
        t_s: simulation time of the tick, s.
        valid: the source has an estimate (False in open loop and before the first IMU read).
        roll_rad, pitch_rad: trunk roll and pitch (ZYX Euler angles of ``q_wb``), rad.
        forward_speed_mps: trunk velocity along its heading (the world-horizontal projection
            of the trunk's x axis), m/s.
        up_speed_mps: trunk velocity along world z, m/s.
        age_s: how old the information is at ``t_s`` (0 for truth), s.
    """

    t_s: float
    valid: bool
    roll_rad: float = float("nan")
    pitch_rad: float = float("nan")
    forward_speed_mps: float = float("nan")
    up_speed_mps: float = float("nan")
    age_s: float = 0.0


class FeedbackSource(Protocol):
    """A source of :class:`Observation` (see the module docstring for the call order)."""

    @property
    def mode(self) -> str:
        """One of :data:`FEEDBACK_MODES`."""
        ...

    def on_command(
        self,
        t_s: float,
        command_rad: NDArray[np.float64],
        phase_rad: NDArray[np.float64],
        amplitude: NDArray[np.float64],
    ) -> None:
        """The frame sent at ``t_s``: (8,) commanded set-points in servo order (the CPG's
        plus the controller's offsets, *before* the servo bank's deadband and slew limit —
        what ``/control/block`` logs and the legged filter models the servos from), (4,)
        warped CPG phase per leg, (4,) CPG amplitude per leg."""
        ...

    def after_physics(self, rows: NDArray[np.float64]) -> None:
        """The truth rows (``sensordata``, one per physics step) recorded in the last control
        period, oldest first (a view: copy what must be kept)."""
        ...

    def observe(self, t_s: float) -> Observation:
        """The latest observation at ``t_s`` (the next control tick)."""
        ...
