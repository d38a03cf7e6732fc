"""One closed-loop run: a scenario, a feedback mode, a seed → a typed result.

:func:`run_closed_loop` builds the world of the scenario's variant, the CPG and servos (the
run's generator draws exactly as :func:`sim.scenarios.trot.run_trot` does), the feedback
source of the mode, the controllers (speed hold, attitude and push reflex, :mod:`.controllers`)
and the disturbance schedule, runs :func:`.loop.run_loop` and scores the truth
(:mod:`.metrics`). Same seed, same mode → identical result.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from estimation.errors import InputError
from estimation.types import TruthSeries

from ..cpg import Cpg, GaitPreset, load_preset, preset_path
from ..imu import ImuSimResult
from ..imu_params import ImuParams
from ..scenarios.trot import trot_world
from ..servo import ServoBank
from ..truth import TruthRecorder
from ..variant_spec import ModelVariant
from ..world import SERVO_ACTUATORS, World
from .controllers import (
    AttitudeReflex,
    BraceParams,
    BraceReflex,
    ControllerSum,
    ReflexParams,
    SpeedHold,
    SpeedHoldParams,
)
from .disturbances import Disturbances, Push
from .feedback import FEEDBACK_MODES, FeedbackSource
from .loop import LoopTrace, run_loop
from .metrics import RunScores, score_run
from .scenarios import ClosedLoopScenario, get_cl_scenario
from .speed_map import SpeedMap, load_speed_map
from .terrain import slope_deg
from .truth_feedback import OpenFeedback, TruthFeedback

__all__ = ["ClosedLoopResult", "ControlConfig", "make_source", "run_closed_loop"]

MAX_CL_DURATION_S = 120.0


@dataclass(frozen=True)
class ControlConfig:
    """The controllers' parameters (defaults: the gains tuned on seeds ≥ 100).

    Attributes:
        speed: speed hold gains and limits.
        reflex: attitude reflex gains and limits.
        brace: push reflex trigger and posture.
        reflex_on: whether the attitude reflex runs.
        brace_on: whether the push reflex runs where the scenario asks for it
            (:attr:`~.scenarios.ClosedLoopScenario.push_reflex`).
        speed_hold_on: whether the speed hold's feedback runs (off: feed-forward only).
    """

    speed: SpeedHoldParams = field(default_factory=SpeedHoldParams)
    reflex: ReflexParams = field(default_factory=ReflexParams)
    brace: BraceParams = field(default_factory=BraceParams)
    reflex_on: bool = True
    brace_on: bool = True
    speed_hold_on: bool = True


@dataclass
class ClosedLoopResult:
    """A closed-loop run.

    Attributes:
        scenario: scenario name.
        feedback: feedback mode.
        seed: the run's seed.
        duration_s: simulated time, s.
        variant: the model variant.
        scores: the run's scores.
        truth: ground truth at physics rate.
        trace: per-tick controller trace.
        pushes: the pushes applied.
        preset: gait preset.
        world: the world after the run.
        wall_time_s: wall-clock time of the loop, s (not part of :meth:`document`).
        mujoco_warnings: non-zero MuJoCo warning counters.
        imu: the in-loop IMU's samples (``estimate`` feedback), else None.
        brace_triggers_s: tick times at which the push reflex braced, s.
    """

    scenario: str
    feedback: str
    seed: int
    duration_s: float
    variant: ModelVariant
    scores: RunScores
    truth: TruthSeries
    trace: LoopTrace
    pushes: tuple[Push, ...]
    preset: GaitPreset
    world: World
    wall_time_s: float
    mujoco_warnings: dict[str, int]
    imu: ImuSimResult | None = None
    brace_triggers_s: tuple[float, ...] = ()

    def document(self) -> dict[str, Any]:
        """The run's JSON record: identification and scores (a function of the seed)."""
        return {
            "scenario": self.scenario,
            "feedback": self.feedback,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "variant": self.variant.name,
            "imu_mount": self.variant.mount.kind,
            "max_slope_deg": round(slope_deg(self.variant.terrain), 3),
            "pushes": [asdict(p) for p in self.pushes],
            **asdict(self.scores),
            "brace_triggers_s": [round(t, 3) for t in self.brace_triggers_s],
            "mujoco_warnings": self.mujoco_warnings,
        }


def make_source(
    mode: str, world: World, seed: int, nstep: int, imu_params: ImuParams | None = None
) -> FeedbackSource:
    """The feedback source of ``mode`` (one of :data:`FEEDBACK_MODES`).

    Raises:
        InputError: unknown mode.
    """
    _check_mode(mode)
    if mode == "open":
        return OpenFeedback()
    if mode == "truth":
        return TruthFeedback(world)
    from .sensing import EstimateFeedback  # imported when used: it loads the filter kernels

    return EstimateFeedback(world, seed=seed, nstep=nstep, imu_params=imu_params)


def _check_mode(mode: str) -> None:
    if mode not in FEEDBACK_MODES:
        raise InputError(
            f"unknown feedback mode '{mode}'",
            where="feedback",
            fix=f"choose one of: {', '.join(FEEDBACK_MODES)}",
        )


def run_closed_loop(
    scenario: str | ClosedLoopScenario,
    feedback: str,
    seed: int,
    *,
    duration_s: float | None = None,
    control: ControlConfig | None = None,
    speed_map: SpeedMap | None = None,
    mount: str | None = None,
    imu_params: ImuParams | None = None,
) -> ClosedLoopResult:
    """Run one scenario in closed loop.

    Args:
        scenario: a scenario or its name.
        feedback: ``open``, ``truth`` or ``estimate``.
        seed: non-negative integer seed.
        duration_s: simulated time, s (default: the scenario's).
        control: controller parameters (default :class:`ControlConfig`).
        speed_map: the feed-forward map (default: the shipped ``speed_map.toml``).
        mount: IMU mount (``rigid`` / ``velcro``; default the scenario robot's, velcro).
        imu_params: IMU parameters of the ``estimate`` source (default its own).

    Raises:
        InputError: unknown scenario or mode, bad seed or duration.
    """
    spec = get_cl_scenario(scenario) if isinstance(scenario, str) else scenario
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}", where="seed")
    seed = int(seed)
    duration = spec.duration_s if duration_s is None else float(duration_s)
    if not (np.isfinite(duration) and 0.0 < duration <= MAX_CL_DURATION_S):
        raise InputError(
            f"duration must be in (0, {MAX_CL_DURATION_S:g}] s, got {duration_s}",
            where="duration_s",
        )
    _check_mode(feedback)
    control = control or ControlConfig()
    smap = speed_map or load_speed_map()
    preset = load_preset(preset_path("trot_2p5hz"))
    variant = spec.variant(seed, mount)

    rng = np.random.default_rng(seed)  # the draws of sim.scenarios.trot._start, in order
    world = trot_world(preset, variant)
    world.perturb_start((0.0, rng.normal(0.0, 0.002), 0.0), rng.normal(0.0, 0.01))
    cpg = Cpg(preset.cpg, rng)
    servos = ServoBank(preset.servo, np.zeros(len(SERVO_ACTUATORS)))
    nstep = max(1, round(duration / world.dt_s))

    pushes = spec.disturbance_pushes(seed)
    disturbances = Disturbances(world, variant, pushes, spec.payloads)
    source = make_source(feedback, world, seed, nstep, imu_params)
    speed_params = control.speed if control.speed_hold_on else _feed_forward_only(control.speed)
    parts = [SpeedHold(speed_params, smap, spec.profile, servos.dt_s)]
    if control.reflex_on:
        parts.append(AttitudeReflex(control.reflex, servos.dt_s))
    on = control.brace_on and spec.push_reflex
    brace = BraceReflex(control.brace, servos.dt_s) if on else None
    if brace is not None:  # after the speed hold: it scales the gait the hold commands
        parts.append(brace)
    controller = ControllerSum(*parts)
    recorder = TruthRecorder(world, nstep)
    t0 = time.perf_counter()
    trace = run_loop(world, cpg, servos, source, controller, disturbances, recorder, nstep)
    wall = time.perf_counter() - t0
    imu_result = getattr(source, "imu_result", None)  # the estimate source's IMU samples
    truth = recorder.truth()
    scores = score_run(truth, spec.profile, variant.terrain, spec.scored_from_s)
    return ClosedLoopResult(
        scenario=spec.name,
        feedback=feedback,
        seed=seed,
        duration_s=duration,
        variant=variant,
        scores=scores,
        truth=truth,
        trace=trace,
        pushes=pushes,
        preset=preset,
        world=world,
        wall_time_s=wall,
        mujoco_warnings=world.warnings(),
        imu=imu_result() if imu_result is not None else None,
        brace_triggers_s=tuple(brace.triggers_s) if brace is not None else (),
    )


def _feed_forward_only(p: SpeedHoldParams) -> SpeedHoldParams:
    return replace(p, kp=0.0, ki=0.0)
