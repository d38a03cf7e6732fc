"""The ``trotlab bench sim`` measurement: bare ``mj_step`` loop vs the full scenario loop.

Both loops run the same model (a model variant, default ``cheetah_run``'s: the Velcro-mounted
IMU, :mod:`sim.variants`) for the same number of steps from the ``home`` keyframe; they
alternate ``repeats`` times and the best rate of each is kept (the machine is shared, the best
run is the least disturbed one). The sensor models (IMU and MoCap, vectorised after the loop)
and writing the MCAP log are timed on the full loop's truth and added to its cost.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from estimation.types import slice_series
from sim.cpg import Cpg, GaitPreset, control_step, load_preset, preset_path
from sim.scenarios import ScenarioResult, get_scenario, resolve_variant, trot_loop, trot_world
from sim.sensors import simulate_sensors, write_run_log
from sim.servo import ServoBank
from sim.truth import TruthRecorder
from sim.variant_spec import ModelVariant
from sim.variants import compile_variant
from sim.world import World

__all__ = ["TARGET_RATIO", "bare_rate", "benchmark_loops", "time_sensors_and_log"]

TARGET_RATIO = 0.8


def bare_rate(variant: ModelVariant, nstep: int) -> float:
    """Steps per second of ``mj_step`` alone from the home keyframe."""
    compiled = compile_variant(variant)
    world = World(model=compiled.model, source=compiled.label)
    world.reset_home()
    m, d = world.model, world.data
    mj_step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(nstep):
        mj_step(m, d)
    return nstep / (time.perf_counter() - t0)


def _trot_physics_rate(preset: GaitPreset, variant: ModelVariant, nstep: int) -> float:
    """Steps per second of the same trot without truth rows: physics and the compiled
    controller only. A trotting model can cost MuJoCo more per step than a standing one (more
    active constraints, more solver iterations: the hip-gear play limits and the hard feet of
    ``velcro``), which the standing bare loop does not see."""
    world = trot_world(preset, variant)
    cpg = Cpg(preset.cpg, np.random.default_rng(0))
    servos = ServoBank(preset.servo, np.zeros(8))
    t0 = time.perf_counter()
    trot_loop(world, cpg, servos, None, nstep)
    return nstep / (time.perf_counter() - t0)


def _full_run(
    preset: GaitPreset, variant: ModelVariant, nstep: int
) -> tuple[float, ScenarioResult]:
    """Steps per second of the ``cheetah_run`` loop (controller, physics, truth rows), and the
    run as a :class:`sim.scenarios.ScenarioResult`."""
    world = trot_world(preset, variant)
    cpg = Cpg(preset.cpg, np.random.default_rng(0))
    servos = ServoBank(preset.servo, np.zeros(8))
    recorder = TruthRecorder(world, nstep)
    t0 = time.perf_counter()
    trot_loop(world, cpg, servos, recorder, nstep)
    wall = time.perf_counter() - t0
    result = ScenarioResult(
        scenario="cheetah_run",
        seed=0,
        duration_s=nstep * world.dt_s,
        truth=recorder.truth(),
        preset=preset,
        wall_time_s=wall,
        summary={},
        world=world,
        variant=variant,
    )
    return nstep / wall, result


def time_sensors_and_log(result: ScenarioResult, repeats: int = 1) -> dict[str, float]:
    """Wall time of the sensor models and of writing the MCAP log for one run.

    Returns:
        ``sensors_s`` (IMU + MoCap models) and ``log_write_s`` (MCAP file, temporary): the
        fastest of ``repeats`` passes each, after one untimed pass on 200 rows (imports).
    """
    sensors_s: list[float] = []
    log_s: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        small = dataclasses.replace(
            result, truth=slice_series(result.truth, slice(0, min(len(result.truth), 200)))
        )
        write_run_log(Path(tmp) / "warm.mcap", small, simulate_sensors(small))
        for i in range(max(1, int(repeats))):
            t0 = time.perf_counter()
            sensors = simulate_sensors(result)
            t1 = time.perf_counter()
            write_run_log(Path(tmp) / f"bench{i}.mcap", result, sensors)
            log_s.append(time.perf_counter() - t1)
            sensors_s.append(t1 - t0)
    # Deleting the temporary logs afterwards is not timed.
    return {"sensors_s": min(sensors_s), "log_write_s": min(log_s)}


def benchmark_loops(
    duration_s: float = 3.0, repeats: int = 3, variant: str | ModelVariant | None = None
) -> dict[str, Any]:
    """Steps per second of the bare ``mj_step`` loop and of the full ``cheetah_run`` loop.

    Args:
        duration_s: simulated time per measurement, s.
        repeats: measurements per loop.
        variant: model variant (name or object); None = ``cheetah_run``'s default.

    Returns:
        ``bare_steps_per_s``, ``full_steps_per_s``, ``ratio`` (full / bare), the sensor and log
        costs and ``ratio_with_sensors_log``, the trot without truth rows
        (``trot_physics_steps_per_s``, ``ratio_with_sensors_log_vs_trot_physics``: the loop's
        and sensors' overhead over the physics of the same trot), ``nstep``, ``repeats``, the
        per-repeat rates, ``variant`` (its name) and ``physics_dt_s``.
    """
    model = resolve_variant(get_scenario("cheetah_run"), variant)
    preset = load_preset(preset_path("trot_2p5hz"))
    # Load (or compile) the controller kernel once, outside the timed loops: a one-time cost
    # per process, not a per-step one.
    control_step(Cpg(preset.cpg, np.random.default_rng(0)), ServoBank(preset.servo, np.zeros(8)))()
    dt_s = float(compile_variant(model).model.opt.timestep)
    nstep = max(1, round(duration_s / dt_s))
    bare_rates: list[float] = []
    trot_rates: list[float] = []
    full_rates: list[float] = []
    result = None
    for _ in range(repeats):
        bare_rates.append(bare_rate(model, nstep))
        trot_rates.append(_trot_physics_rate(preset, model, nstep))
        rate, result = _full_run(preset, model, nstep)
        full_rates.append(rate)
    bare, trot, full = max(bare_rates), max(trot_rates), max(full_rates)
    post = time_sensors_and_log(result, repeats=repeats)
    full_post = nstep / (nstep / full + post["sensors_s"] + post["log_write_s"])
    return {
        "bare_steps_per_s": bare,
        "full_steps_per_s": full,
        "ratio": full / bare,
        "sensors_s": post["sensors_s"],
        "log_write_s": post["log_write_s"],
        "full_with_sensors_log_steps_per_s": full_post,
        "ratio_with_sensors_log": full_post / bare,
        "trot_physics_steps_per_s": trot,
        "ratio_with_sensors_log_vs_trot_physics": full_post / trot,
        "target_ratio": TARGET_RATIO,
        "nstep": nstep,
        "repeats": repeats,
        "bare_rates": bare_rates,
        "full_rates": full_rates,
        "trot_physics_rates": trot_rates,
        "variant": model.name,
        "physics_dt_s": dt_s,
    }
