"""``trotlab bench sim``'s in-loop measurement: the closed loop with sensors and estimator vs the
bare ``mj_step`` loop (issue 12).

The in-loop run is :func:`sim.closed_loop.run.run_closed_loop` with ``--feedback estimate``
(the in-loop RM-G146, the live legged filter, the speed hold and attitude reflex, one truth
row per step) on ``speed_steps``; its loop wall time (``ClosedLoopResult.wall_time_s``, the
loop alone: no model compilation, no scoring) is compared with the bare ``mj_step`` loop of
the same model variant from its ``home`` keyframe for the same number of steps. They alternate
``repeats`` times after one untimed warm-up run (numba caches, imports) and the best rate of
each is kept, as in :func:`trotlab.bench.sim.benchmark_loops`. Everything runs in this one
process, on one core.
"""

from __future__ import annotations

from typing import Any

from sim.closed_loop.run import run_closed_loop
from sim.closed_loop.scenarios import get_cl_scenario

from .sim import bare_rate

__all__ = ["TARGET_RATIO_IN_LOOP", "benchmark_in_loop"]

TARGET_RATIO_IN_LOOP = 0.6
_SCENARIO = "speed_steps"


def benchmark_in_loop(duration_s: float = 5.0, repeats: int = 3, seed: int = 0) -> dict[str, Any]:
    """Steps per second of the estimate-fed closed loop and of the bare loop.

    Returns:
        ``in_loop_steps_per_s``, ``bare_steps_per_s`` (of the same variant),
        ``ratio_in_loop``, ``in_loop_realtime_factor`` (simulated s per wall s, one core),
        ``target_ratio_in_loop``, the per-repeat rates, ``scenario``, ``variant``, ``nstep``.
    """
    spec = get_cl_scenario(_SCENARIO)
    run_closed_loop(spec, "estimate", seed, duration_s=min(1.0, duration_s))  # warm-up
    in_rates: list[float] = []
    bare_rates: list[float] = []
    res = None
    for _ in range(max(1, int(repeats))):
        res = run_closed_loop(spec, "estimate", seed, duration_s=duration_s)
        nstep = len(res.truth)
        in_rates.append(nstep / res.wall_time_s)
        bare_rates.append(bare_rate(res.variant, nstep))
    assert res is not None
    best_in, best_bare = max(in_rates), max(bare_rates)
    dt_s = float(res.world.dt_s)
    return {
        "in_loop_steps_per_s": best_in,
        "bare_steps_per_s_in_loop_variant": best_bare,
        "ratio_in_loop": best_in / best_bare,
        "in_loop_realtime_factor": best_in * dt_s,
        "target_ratio_in_loop": TARGET_RATIO_IN_LOOP,
        "in_loop_rates": in_rates,
        "in_loop_bare_rates": bare_rates,
        "in_loop_scenario": _SCENARIO,
        "in_loop_variant": res.variant.name,
        "in_loop_nstep": len(res.truth),
    }
