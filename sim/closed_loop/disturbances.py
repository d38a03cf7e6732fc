"""Disturbances a closed-loop run applies at its control ticks: pushes and a payload.

- :class:`Push`: a force on the trunk for a while, through ``MjData.xfrc_applied`` (a world
  force at the trunk's centre of mass plus the moment of applying it ``height_m`` above it).
- :class:`PayloadDrop`: a mass put on the trunk mid-run. The trunk's inertial properties
  (mass, centre of mass, inertia) become those of the model variant with that
  :class:`~sim.variant_spec.Payload` (compiled with PyMJCF, :func:`sim.variants.compile_variant`),
  so MuJoCo's compiler combines the bodies, not this module; ``mj_setConst`` then refreshes
  the derived constants (on a scratch ``MjData``: the run's state is untouched).

:class:`Disturbances` holds a run's schedule and applies it at each tick.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from ..variant_spec import ModelVariant, Payload
from ..variants import compile_variant
from ..world import World

__all__ = ["Disturbances", "PayloadDrop", "Push"]


@dataclass(frozen=True)
class Push:
    """A force on the trunk.

    Attributes:
        start_s: when it starts, s.
        duration_s: how long it lasts, s.
        force_w_n: (x, y, z) force in the world frame, N.
        height_m: height of the point of application above the trunk's centre of mass, m.
    """

    start_s: float
    duration_s: float
    force_w_n: tuple[float, float, float]
    height_m: float = 0.0

    @property
    def impulse_n_s(self) -> float:
        """Magnitude of the impulse, N·s."""
        return float(np.linalg.norm(self.force_w_n)) * self.duration_s

    def active(self, t_s: float) -> bool:
        """Whether the push acts during the control period starting at ``t_s``."""
        return self.start_s <= t_s < self.start_s + self.duration_s


@dataclass(frozen=True)
class PayloadDrop:
    """A payload fixed onto the trunk at ``t_s`` (s) for the rest of the run."""

    t_s: float
    payload: Payload


class Disturbances:
    """A run's pushes and payload drops, applied by :meth:`apply` at every control tick.

    Args:
        world: the running world (its model copy is changed by a payload drop).
        variant: the model variant the world was built from.
        pushes: the pushes.
        payloads: the payload drops.
    """

    def __init__(
        self,
        world: World,
        variant: ModelVariant,
        pushes: tuple[Push, ...] = (),
        payloads: tuple[PayloadDrop, ...] = (),
    ) -> None:
        self._world = world
        self.pushes = pushes
        self.payloads = payloads
        m = world.model
        self._trunk = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk"))
        self._loaded = [False] * len(payloads)
        # Compile the loaded models now, not in the middle of the run's loop.
        self._inertials = [
            _trunk_inertial(replace(variant, payload=p.payload, name=f"{variant.name}+payload"))
            for p in payloads
        ]

    def apply(self, t_s: float) -> None:
        """Set the trunk's applied wrench and load due payloads for the period at ``t_s``."""
        d = self._world.data
        for k, drop in enumerate(self.payloads):
            if not self._loaded[k] and t_s >= drop.t_s:
                self._load(self._inertials[k])
                self._loaded[k] = True
        wrench = np.zeros(6)
        for push in self.pushes:
            if push.active(t_s):
                f = np.asarray(push.force_w_n, dtype=float)
                wrench[:3] += f
                wrench[3:] += np.cross([0.0, 0.0, push.height_m], f)
        d.xfrc_applied[self._trunk] = wrench

    def _load(self, inertial: tuple[np.ndarray, ...]) -> None:
        m = self._world.model
        mass, ipos, iquat, inertia = inertial
        m.body_mass[self._trunk] = mass
        m.body_ipos[self._trunk] = ipos
        m.body_iquat[self._trunk] = iquat
        m.body_inertia[self._trunk] = inertia
        mujoco.mj_setConst(m, mujoco.MjData(m))


def _trunk_inertial(variant: ModelVariant) -> tuple[np.ndarray, ...]:
    """(mass, ipos, iquat, inertia) of the trunk body of ``variant``, as compiled."""
    m = compile_variant(variant).model
    b = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk"))
    return (
        np.array(m.body_mass[b]),
        m.body_ipos[b].copy(),
        m.body_iquat[b].copy(),
        m.body_inertia[b].copy(),
    )
