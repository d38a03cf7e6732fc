"""The closed-loop scenarios: what the ground, the targets and the disturbances are.

Each :class:`ClosedLoopScenario` is the robot (the ``velcro`` variant, the ``cheetah_run``
default: IMU board on Velcro, hard feet, hobby-servo hip gears) on a terrain, a target speed
profile for the speed hold, and the disturbances. Every run uses the speed hold and the
attitude reflex; ``push_run`` also the push reflex (:class:`~.controllers.BraceReflex`: a
scenario's ``push_reflex``, off elsewhere because its trigger also fires on the rough trot of
the 0.4 m/s uphill section of ``speed_steps``, where every brace costs speed: truth-fed speed
RMSE 0.021 → 0.136 m/s on seeds 100-105). The feedback mode decides what they see
(``open``: nothing, so only the feed-forward map acts).

- ``speed_steps``: 0.2 → 0.4 → 0.3 m/s (at 0, 4.5 and 7.5 s, 11.5 s in all), a 6° uphill
  section from x = 0.3 m to 1.6 m (the first two targets climb it) and a 0.3 kg payload put
  on at 8.5 s (a quarter of the robot's 1.1 kg): what the flat-ground, unloaded feed-forward
  map cannot know.
- ``slope_run`` / ``slope_run_5deg``: flat, then a 10° (5°) uphill ramp from x = 0.3 m,
  at 0.3 m/s.
- ``push_run``: flat ground at 0.3 m/s, two lateral pushes of 3.0 N ± 15 % for 0.15 s
  (0.45 N·s, 0.41 m/s of lateral speed for 1.1 kg) 2 cm above the trunk's centre of mass,
  about 2.5 s and 4.5 s; side, timing and strength drawn from the seed. The strength is the
  one (in 0.25 N steps) at which the open-loop trot falls about half the time on the tuning
  seeds 100-119 (2.5 / 2.75 / 3.0 / 3.25 / 3.5 N: 3 / 6 / 8 / 13 / 19 falls of 20), chosen
  before the reflex was scored there: the earlier 3.5 N (≈ 0.48 m/s, about what tips even a
  standing robot over its feet 6 cm to the side) toppled almost every run in every mode.
- ``rough_run``: seeded rough ground (0.7 cm RMS, 6 cm correlation), 0.3 m/s.

Seeds: the run's generator ``default_rng(seed)`` draws the start pose and CPG jitter exactly
as :func:`sim.scenarios.trot.run_trot`; the disturbances draw from ``default_rng([seed, 3])``
and the terrain from ``default_rng([seed, 4])`` (the IMU's stream is ``[seed, 1]``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from estimation.errors import InputError

from ..variant_spec import Flat, ModelVariant, Payload, Terrain, variant_preset, with_mount
from .controllers import SpeedProfile
from .disturbances import PayloadDrop, Push
from .terrain import ramp, rough

__all__ = ["CL_SCENARIOS", "ClosedLoopScenario", "get_cl_scenario", "scenario_names"]

DEFAULT_VARIANT = "velcro"  # The cheetah_run default robot (sim.scenarios.registry).


def _flat(_: np.random.Generator) -> Terrain:
    return Flat()


def _no_pushes(_: np.random.Generator) -> tuple[Push, ...]:
    return ()


@dataclass(frozen=True)
class ClosedLoopScenario:
    """One closed-loop scenario.

    Attributes:
        name: its name (``trotlab closed-loop NAME``).
        description: one line.
        duration_s: default simulated time, s.
        profile: target forward speed.
        terrain: the ground from the run's terrain generator.
        pushes: the pushes from the run's disturbance generator.
        payloads: payload drops.
        scored_from_s: start of the scored window (after standing and the gait's ramp), s.
        base_variant: the robot (a :data:`sim.variant_spec.VARIANTS` name); the terrain
            replaces its ground.
        push_reflex: whether the push reflex runs (see the module docstring).
    """

    name: str
    description: str
    duration_s: float
    profile: SpeedProfile
    terrain: Callable[[np.random.Generator], Terrain] = _flat
    pushes: Callable[[np.random.Generator], tuple[Push, ...]] = _no_pushes
    payloads: tuple[PayloadDrop, ...] = field(default=())
    scored_from_s: float = 1.5
    base_variant: str = DEFAULT_VARIANT
    push_reflex: bool = False

    def variant(self, seed: int, mount: str | None = None) -> ModelVariant:
        """The model of a run of ``seed`` (terrain drawn from ``default_rng([seed, 4])``)."""
        base = variant_preset(self.base_variant)
        if mount is not None:
            base = with_mount(base, mount)
        terrain = self.terrain(np.random.default_rng([seed, 4]))
        if isinstance(terrain, Flat):
            return base
        return replace(base, terrain=terrain, name=f"{base.name}+{self.name}")

    def disturbance_pushes(self, seed: int) -> tuple[Push, ...]:
        """The pushes of a run of ``seed`` (from ``default_rng([seed, 3])``)."""
        return self.pushes(np.random.default_rng([seed, 3]))


def _speed_steps_terrain(_: np.random.Generator) -> Terrain:
    return ramp(math.radians(6.0), start_x_m=0.3, top_x_m=1.6, half_x_m=4.0)


def _slope(angle_deg: float) -> Callable[[np.random.Generator], Terrain]:
    def terrain(_: np.random.Generator) -> Terrain:
        return ramp(math.radians(angle_deg), start_x_m=0.3, half_x_m=3.0)

    return terrain


PUSH_FORCE_N = 3.0  # Nominal lateral push, N (× 0.15 s = 0.45 N·s: 0.41 m/s on 1.1 kg).


def _pushes(rng: np.random.Generator) -> tuple[Push, ...]:
    """Two lateral pushes, 2 s apart from about 2.5 s, random side, ±15 % strength."""
    out = []
    for k in range(2):
        start = 2.5 + 2.0 * k + float(rng.uniform(-0.2, 0.2))
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        force = PUSH_FORCE_N * float(rng.uniform(0.85, 1.15))
        out.append(Push(start, 0.15, (0.0, side * force, 0.0), height_m=0.02))
    return tuple(out)


def _rough(rng: np.random.Generator) -> Terrain:
    return rough(rng, rms_m=0.007, corr_m=0.06, half_x_m=3.0)


_CRUISE = SpeedProfile((0.0,), (0.3,))

CL_SCENARIOS: dict[str, ClosedLoopScenario] = {
    s.name: s
    for s in (
        ClosedLoopScenario(
            "speed_steps",
            "0.2 → 0.4 → 0.3 m/s, a 6° uphill section, 0.3 kg payload at 8.5 s",
            duration_s=11.5,
            profile=SpeedProfile((0.0, 4.5, 7.5), (0.2, 0.4, 0.3)),
            terrain=_speed_steps_terrain,
            payloads=(PayloadDrop(8.5, Payload(0.3)),),
        ),
        ClosedLoopScenario(
            "slope_run",
            "flat, then a 10° uphill ramp from x = 0.3 m, 0.3 m/s",
            duration_s=6.0,
            profile=_CRUISE,
            terrain=_slope(10.0),
        ),
        ClosedLoopScenario(
            "slope_run_5deg",
            "flat, then a 5° uphill ramp from x = 0.3 m, 0.3 m/s",
            duration_s=6.0,
            profile=_CRUISE,
            terrain=_slope(5.0),
        ),
        ClosedLoopScenario(
            "push_run",
            "flat ground, 0.3 m/s, two lateral pushes (~0.45 N·s each)",
            duration_s=6.5,
            profile=_CRUISE,
            pushes=_pushes,
            push_reflex=True,
        ),
        ClosedLoopScenario(
            "rough_run",
            "seeded rough ground (0.7 cm RMS), 0.3 m/s",
            duration_s=6.0,
            profile=_CRUISE,
            terrain=_rough,
        ),
    )
}


def scenario_names() -> tuple[str, ...]:
    """Names of the closed-loop scenarios, in their listed order."""
    return tuple(CL_SCENARIOS)


def get_cl_scenario(name: str) -> ClosedLoopScenario:
    """The scenario ``name``; :class:`InputError` listing the known ones if absent."""
    try:
        return CL_SCENARIOS[name]
    except KeyError:
        raise InputError(
            f"unknown closed-loop scenario '{name}'",
            where="scenario",
            fix=f"choose one of: {', '.join(CL_SCENARIOS)}",
        ) from None
