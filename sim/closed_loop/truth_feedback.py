"""The two feedback sources that need no sensor: ``open`` (nothing) and ``truth`` (ideal).

``truth`` reads the simulator's trunk state at the tick: roll and pitch are the ZYX Euler
angles of ``q_wb`` (:func:`estimation.conventions.quat_to_euler`), the forward speed is the
trunk velocity along its heading (the world-horizontal projection of the trunk's x axis, as
:func:`trunk_speeds` computes for the truth rows too), the up speed its world z velocity.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from estimation.conventions import quat_rotate, quat_to_euler

from ..world import World
from .feedback import Observation

__all__ = ["OpenFeedback", "TruthFeedback", "trunk_speeds"]


def trunk_speeds(
    q_wb: NDArray[np.float64], v_w_mps: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Forward (along the horizontal heading of the trunk x axis) and up speed, m/s.

    Args:
        q_wb: (N, 4) trunk attitudes.
        v_w_mps: (N, 3) trunk velocities in the world.

    Returns:
        (N,) forward speeds and (N,) world-z speeds.
    """
    x_w = quat_rotate(q_wb, np.array([1.0, 0.0, 0.0]))
    heading = x_w[:, :2] / np.maximum(np.linalg.norm(x_w[:, :2], axis=1, keepdims=True), 1e-9)
    return np.sum(v_w_mps[:, :2] * heading, axis=1), v_w_mps[:, 2].copy()


class _NoInput:
    """A source that needs neither the commands nor the truth rows."""

    def on_command(
        self,
        t_s: float,
        command_rad: NDArray[np.float64],
        phase_rad: NDArray[np.float64],
        amplitude: NDArray[np.float64],
    ) -> None:
        return None

    def after_physics(self, rows: NDArray[np.float64]) -> None:
        return None


class OpenFeedback(_NoInput):
    """No feedback: every observation is invalid (the controller runs its feed-forward)."""

    @property
    def mode(self) -> str:
        return "open"

    def observe(self, t_s: float) -> Observation:
        return Observation(t_s=t_s, valid=False)


class TruthFeedback(_NoInput):
    """The simulator's trunk state at the tick (an ideal sensor: no error).

    The state is the world's live ``sensordata`` (``trunk_quat``, ``trunk_linvel_w``): the
    snapshot of the last physics step, the same as the last truth row, one step old.

    Args:
        world: the running world (its free joint is read at each :meth:`observe`).
    """

    def __init__(self, world: World) -> None:
        self._world = world

    @property
    def mode(self) -> str:
        return "truth"

    def observe(self, t_s: float) -> Observation:
        w = self._world
        q_wb, v_w = w.sensor("trunk_quat"), w.sensor("trunk_linvel_w")
        _, pitch, roll = quat_to_euler(q_wb[None, :], "zyx")[0]
        fwd, up = trunk_speeds(q_wb[None, :], v_w[None, :])
        return Observation(
            t_s=t_s,
            valid=True,
            roll_rad=float(roll),
            pitch_rad=float(pitch),
            forward_speed_mps=float(fwd[0]),
            up_speed_mps=float(up[0]),
            age_s=max(0.0, t_s - float(w.sensor("clock")[0])),
        )
