"""The trotting scenario: ``cheetah_run``, its simulation loop, and gait-frequency variants.

``cheetah_run`` is the 2012 report's straight trot trials (section 6.1 and table 6.1: trot at
2.5 Hz, about 6 s, started from standing). :func:`trot_loop` is the hot loop (controller at the
servo rate, physics and a truth row at every step); :func:`frequency_presets` makes the gait
variants of a frequency sweep (:func:`sim.scenarios.registry.sweep_frequency` runs them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np
from numpy.typing import NDArray

from estimation.errors import InputError
from estimation.types import TruthSeries

from ..cpg import Cpg, GaitPreset, control_step
from ..servo import ServoBank
from ..truth import GaitSignals, TruthRecorder, gradient_rows, steady_rows, summarise_gait
from ..truth_spool import DEFAULT_BLOCK_ROWS, TruthSpool
from ..variant_spec import ModelVariant
from ..variants import compile_variant
from ..world import SERVO_ACTUATORS, World
from .base import RunRequest, ScenarioResult, StreamedResult

__all__ = [
    "frequency_presets",
    "period_steps",
    "run_trot",
    "stream_trot",
    "trot_loop",
    "trot_world",
]

_RAMP_S = 1.0  # Time after the stand phase excluded from "steady" gait numbers (s).
_ROLLOUT_STEPS = 4000  # Physics steps per rollout call: bounds its control and state buffers.


def period_steps(world: World, servos: ServoBank) -> int:
    """Physics steps per servo command period; :class:`InputError` when the period is not a
    whole number of steps."""
    per_ctrl = round(servos.dt_s / world.dt_s)
    if per_ctrl < 1 or not math.isclose(per_ctrl * world.dt_s, servos.dt_s, rel_tol=1e-6):
        raise InputError(
            f"servo command period {servos.dt_s:g} s is not a multiple of the physics step "
            f"{world.dt_s:g} s",
            where="[servo].command_rate_hz",
            fix="use a command rate that divides the physics rate",
        )
    return per_ctrl


def trot_loop(
    world: World, cpg: Cpg, servos: ServoBank, recorder: TruthRecorder | None, nstep: int
) -> None:
    """The simulation loop: controller at the servo rate, physics and truth at every step.

    Args:
        world: world, already reset.
        cpg: pattern generator.
        servos: servo bank (its command rate sets the control period).
        recorder: truth recorder with room for ``nstep`` rows, or None to record nothing.
        nstep: physics steps to run.
    """
    per_ctrl = period_steps(world, servos)
    if recorder is not None and recorder.count + nstep > recorder.rows.shape[0]:
        raise ValueError(
            f"recorder has room for {recorder.rows.shape[0] - recorder.count} rows, not {nstep}"
        )
    # Hot loop: locals only, no allocation per step. The controller is one compiled call per
    # control period (CPG + servo frame, see sim.cpg.control_step).
    control = control_step(cpg, servos)
    set_targets = world.set_servo_targets
    m, d = world.model, world.data
    mj_step = mujoco.mj_step
    if recorder is None:
        done = 0
        while done < nstep:
            set_targets(control())
            n = min(per_ctrl, nstep - done)
            mj_step(m, d, n)
            done += n
        return
    # One truth row per step. The controller never reads the physics, so a stretch's
    # set-points are computed first and MuJoCo's rollout (mujoco.rollout) steps the stretch in
    # C, writing each step's sensordata row straight into the recorder: bit for bit the rows of
    # a Python mj_step loop (tests/test_trot_rollout.py), without a Python call per step.
    ids = world.servo_actuator_ids
    rows = recorder.rows
    chunk = per_ctrl * max(1, _ROLLOUT_STEPS // per_ctrl)  # whole control periods
    done = 0
    while done < nstep:
        k = min(chunk, nstep - done)
        nper = -(-k // per_ctrl)
        ctrl = np.repeat(d.ctrl[None], nper, axis=0)  # other actuators keep their value
        for j in range(nper):
            ctrl[j, ids] = control()
        a = recorder.count + done
        _rollout(m, d, np.repeat(ctrl, per_ctrl, axis=0)[:k], rows[a : a + k])
        done += k
    recorder.count += nstep


def _rollout(
    m: mujoco.MjModel, d: mujoco.MjData, ctrl: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """Step ``d`` ``len(ctrl)`` times with the actuator controls ``ctrl`` (one row per step),
    writing each step's ``sensordata`` into ``out`` (a C-contiguous (k, nsensordata) view).

    The rollout starts from ``d``'s full physics state and its solver warm start, so it
    continues exactly where a Python loop would; ``d`` ends in the last step's state.
    """
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    _, sensordata = mujoco.rollout.rollout(
        m,
        d,
        state[None],
        ctrl[None],
        initial_warmstart=d.qacc_warmstart[None].copy(),
        sensordata=out[None],
    )
    if not np.shares_memory(sensordata, out):  # a copy would leave the recorder unfilled
        out[...] = sensordata[0]


def trot_world(preset: GaitPreset, variant: ModelVariant | str = "rigid") -> World:
    """A world of the model ``variant`` (compiled once per process, :mod:`sim.variants`) with
    the preset's servo gains, reset to the variant's ``home`` keyframe."""
    compiled = compile_variant(variant)
    world = World(model=compiled.model, source=compiled.label)
    world.set_servo_gains(SERVO_ACTUATORS, preset.servo.kp_n_m_rad, preset.servo.torque_n_m)
    world.reset_home()
    return world


def _start(request: RunRequest) -> tuple[World, Cpg, ServoBank, int]:
    """World, pattern generator and servos of a trot, the random draws made (in the order
    :func:`run_trot` documents), and the number of physics steps."""
    rng = np.random.default_rng(request.seed)
    preset = request.preset
    world = trot_world(preset, request.variant)
    world.perturb_start((0.0, rng.normal(0.0, 0.002), 0.0), rng.normal(0.0, 0.01))
    cpg = Cpg(preset.cpg, rng)
    servos = ServoBank(preset.servo, np.zeros(len(SERVO_ACTUATORS)))
    nstep = max(1, round(request.duration_s / world.dt_s))
    return world, cpg, servos, nstep


def _summary(
    request: RunRequest, scenario: str, world: World, t_s: NDArray[np.float64], signals: GaitSignals
) -> dict[str, Any]:
    cpg = request.preset.cpg
    summary = summarise_gait(t_s, signals, cpg.frequency_hz, cpg.stand_s + _RAMP_S)
    summary.update(
        scenario=scenario,
        seed=request.seed,
        duration_s=request.duration_s,
        cpg_frequency_hz=cpg.frequency_hz,
        model_variant=request.variant.name,
        mujoco_warnings=world.warnings(),
    )
    return summary


def _steady_from_s(request: RunRequest) -> float:
    return request.preset.cpg.stand_s + _RAMP_S


def run_trot(request: RunRequest, scenario: str = "cheetah_run") -> ScenarioResult:
    """Trot in a straight line from standing (the ``cheetah_run`` scenario).

    The run's generator draws, in this order: a lateral start offset (σ 2 mm), a start yaw
    (σ 0.01 rad), then the CPG's initial phase jitter. Same seed → identical truth.

    Args:
        request: seed, duration, preset and model variant.
        scenario: name recorded in the result.

    Returns:
        The result with truth at physics rate and the gait summary.
    """
    world, cpg, servos, nstep = _start(request)
    recorder = TruthRecorder(world, nstep)
    t0 = time.perf_counter()
    trot_loop(world, cpg, servos, recorder, nstep)
    wall = time.perf_counter() - t0
    truth = recorder.truth()
    signals = GaitSignals.of(truth, steady_rows(truth.t_s, _steady_from_s(request)))
    return ScenarioResult(
        scenario=scenario,
        seed=request.seed,
        duration_s=request.duration_s,
        truth=truth,
        preset=request.preset,
        wall_time_s=wall,
        summary=_summary(request, scenario, world, truth.t_s, signals),
        world=world,
        variant=request.variant,
    )


def stream_trot(
    request: RunRequest,
    scenario: str = "cheetah_run",
    folder: str | Path | None = None,
    block_rows: int = DEFAULT_BLOCK_ROWS,
) -> StreamedResult:
    """:func:`run_trot` with the truth spooled to a temporary file (in ``folder``) block by
    block: memory does not grow with the duration; the truth and summary are the same.

    The loop runs one spool block at a time; a block (``block_rows`` rounded up to a whole
    number of control periods) ends on a control period, so the controller is called at the
    same steps as in one long loop.
    """
    world, cpg, servos, nstep = _start(request)
    per_ctrl = max(1, round(servos.dt_s / world.dt_s))
    rows = per_ctrl * max(1, -(-int(block_rows) // per_ctrl))
    spool = TruthSpool(world, rows, folder)
    wall = 0.0
    done = 0
    while done < nstep:
        k = min(rows, nstep - done)
        t0 = time.perf_counter()
        trot_loop(world, cpg, servos, spool, k)
        wall += time.perf_counter() - t0
        spool.flush()
        done += k
    t_s = spool.columns().t_s
    steady = steady_rows(t_s, _steady_from_s(request))

    signals = GaitSignals.join(_block_signals(spool, t_s, steady), int(np.count_nonzero(steady)))
    return StreamedResult(
        scenario=scenario,
        seed=request.seed,
        duration_s=request.duration_s,
        spool=spool,
        preset=request.preset,
        wall_time_s=wall,
        summary=_summary(request, scenario, world, t_s, signals),
        world=world,
        variant=request.variant,
    )


def _block_signals(
    spool: TruthSpool, t_s: NDArray[np.float64], steady: NDArray[np.bool_]
) -> Iterator[GaitSignals]:
    """The gait signals of each spooled block, in order. A block is held until the next one
    is read, so the derivative of ``mount_v_w_mps`` at its edge rows sees the neighbouring
    rows (:func:`sim.truth.gradient_rows`), as in the whole truth."""
    steps = np.diff(t_s)
    uniform = bool(steps.size) and bool(np.all(steps == steps[0]))
    held: TruthSeries | None = None
    before: NDArray[np.float64] | None = None  # last mount_v_w_mps row of the block before
    i0 = 0

    def signals_of(block: TruthSeries, after: NDArray[np.float64] | None) -> GaitSignals:
        k = len(block)
        accel = None
        if block.mount_v_w_mps is not None:
            rows = [r for r in (before, block.mount_v_w_mps, after) if r is not None]
            v = np.concatenate([np.atleast_2d(r) for r in rows])
            lo, hi = i0 - (before is not None), i0 + k + (after is not None)
            accel = gradient_rows(v, t_s[lo:hi], uniform, before is not None, after is not None)
        return GaitSignals.of(block, steady[i0 : i0 + k], accel)

    for block in spool.blocks():
        if held is not None:
            nxt = None if block.mount_v_w_mps is None else block.mount_v_w_mps[0]
            yield signals_of(held, nxt)
            before = None if held.mount_v_w_mps is None else held.mount_v_w_mps[-1].copy()
            i0 += len(held)
        held = block
    if held is not None:
        yield signals_of(held, None)


def frequency_presets(base: GaitPreset, frequencies_hz: list[float]) -> list[GaitPreset]:
    """``base`` at each gait frequency, other parameters unchanged.

    Raises:
        InputError: a frequency the CPG does not accept.
    """
    out = []
    for f in frequencies_hz:
        try:
            cpg = replace(base.cpg, frequency_hz=float(f))
        except ValueError as exc:
            raise InputError(str(exc), where="frequency list") from None
        out.append(GaitPreset(cpg=cpg, servo=base.servo, source=f"{base.source} (f={f:g} Hz)"))
    return out
