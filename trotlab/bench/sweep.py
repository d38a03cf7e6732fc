"""The ``trotlab bench sweep`` measurement: the same 8 runs in-process, on 1 and on 2 local
Dask workers, timed interleaved.

The runs are 8 ``cheetah_run`` seeds (distinct physics, so nothing is shared between them),
each with the EKF and the gyro-only integration scored by the sweep's default metrics.

What is timed, each ``repeats`` times, the three settings in turn (their order rotating from
one repeat to the next, so a change of machine load falls on all of them):

- **direct**: :func:`~trotlab.experiments.sweep.study.run_point` called in this process for
  each run, one after the other: the run function without any engine;
- **1 worker / 2 workers**: :func:`~trotlab.experiments.sweep.engine.run_sweep` on the sweep's
  own :func:`~trotlab.experiments.sweep.engine.local_cluster` of 1 and of 2 single-threaded
  worker processes, fragments written to a temporary folder: the wall time of the whole call,
  from submitting the tasks to the last fragment written.

Equally warm: this process and every worker do the same one-time warm-up first
(:func:`~trotlab.experiments.sweep.engine.warm_up`: imports, numba cache, the MuJoCo model),
and the physics cache is cleared before every timed set, so every run simulates in all three
settings. The warm-up and the cluster start are reported apart (``start_s``), not counted in
any run: a sweep pays them once, not per run.

``ratio`` = best 1-worker wall / best 2-worker wall (target ≥ 1.8 on 2 cores) and
``overhead`` = best 1-worker wall / best direct wall − 1, the engine's cost per run (target
≤ 5 %). It is split into ``compute_overhead`` (the tasks' compute time on the worker, from
Dask's task stream, against the direct wall: how fast a run is inside a worker process) and
``dispatch_s_per_run`` (1-worker wall − compute: submitting, scheduling, sending results,
writing fragments, per run). CPU times (``cpu``: the worker processes' user + system time
over the sweep, all their threads; the calling thread's during the direct runs) are what a
loaded machine changes least: ``overhead_cpu`` is that ratio − 1.

Two figures explain a ``ratio`` below 2: ``ratio_limit_busiest_worker`` (1-worker wall / the
busier worker's compute time on 2 workers: the ratio without dispatch and without an idle
tail; 8 equal runs are 4 per worker, ``runs_per_worker`` says whether they were) and
``contention_cpu`` (CPU time of the 8 runs on 2 workers / on 1 worker − 1: what running two
at once costs each run, from the machine, not the engine).

``samples`` holds every repeat, ``spread`` each setting's (max − min) / min wall, ``load_avg``
the 1-min load before and after, ``environ`` the thread and malloc variables of each setting's
processes. Both clusters stay up for the whole measurement (interleaving); an idle local
cluster costs about 1.5 % of one core (scheduler and nanny in this process, the idle worker).
"""

from __future__ import annotations

import contextlib
import os
import resource
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from trotlab.experiments.sweep import study
from trotlab.experiments.sweep.engine import local_cluster, run_sweep, warm_up
from trotlab.experiments.sweep.outdir import prepare
from trotlab.experiments.sweep.spec import expand, parse_spec

__all__ = ["TARGET_OVERHEAD", "TARGET_RATIO", "Usage", "benchmark_sweep", "process_usage"]

TARGET_RATIO = 1.8
TARGET_OVERHEAD = 0.05
N_RUNS = 8
WORKER_ENVIRON = ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                  "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")  # fmt: skip
"""Environment variables that change how fast a worker runs (reported per setting)."""


@dataclass(frozen=True)
class Usage:
    """Resource use of one process (``getrusage``), or its difference over an interval.

    Attributes:
        cpu_s: user + system CPU time, s.
        sys_s: system CPU time, s.
        minor_faults: minor page faults.
    """

    cpu_s: float
    sys_s: float
    minor_faults: int

    def __sub__(self, other: Usage) -> Usage:
        return Usage(self.cpu_s - other.cpu_s, self.sys_s - other.sys_s,
                     self.minor_faults - other.minor_faults)  # fmt: skip

    def __add__(self, other: Usage) -> Usage:
        return Usage(self.cpu_s + other.cpu_s, self.sys_s + other.sys_s,
                     self.minor_faults + other.minor_faults)  # fmt: skip


def process_usage(who: int = resource.RUSAGE_SELF) -> Usage:
    """This process's resource use so far: all its threads, or the calling thread alone with
    ``who=resource.RUSAGE_THREAD``."""
    r = resource.getrusage(who)
    return Usage(r.ru_utime + r.ru_stime, r.ru_stime, r.ru_minflt)


def _environ() -> dict[str, str | None]:
    return {k: os.environ.get(k) for k in WORKER_ENVIRON}


@dataclass(frozen=True)
class Timing:
    """One timed set of the 8 runs.

    Attributes:
        wall_s: wall time of the set, s.
        cpu: resource use of what ran the runs: the worker processes (all their threads), or
            for the direct setting the calling thread (the runs are single-threaded).
        compute_s: the tasks' compute time summed over the workers (Dask's task stream), s;
            the wall time for the direct setting.
        busy_s: compute time per worker, s (the direct setting: one entry).
        runs_per_worker: run tasks per worker (the direct setting: all 8).
        driver_cpu_s: CPU time of this process over the set (client, scheduler, nannies and
            fragment writes for a cluster), s.
    """

    wall_s: float
    cpu: Usage
    compute_s: float
    busy_s: tuple[float, ...]
    runs_per_worker: tuple[int, ...]
    driver_cpu_s: float


def _spec(duration_s: float) -> Any:
    factors = {"seed": {"range": [0, N_RUNS]}, "duration_s": duration_s}
    return parse_spec({"estimators": ["ekf", "gyro"], "factors": factors})


def _direct(spec: Any) -> Timing:
    # The runs' own thread: the idle clusters' scheduler and nannies are other threads here.
    study.physics.cache_clear()
    u0, d0, t0 = process_usage(resource.RUSAGE_THREAD), time.process_time(), time.perf_counter()
    for p in expand(spec):
        study.run_point(p, spec.estimators, spec.metrics, spec.skip_s)
    wall, driver = time.perf_counter() - t0, time.process_time() - d0
    use = process_usage(resource.RUSAGE_THREAD) - u0
    return Timing(wall, use, wall, (wall,), (N_RUNS,), driver)


def _workers_usage(client: Any) -> Usage:
    total = Usage(0.0, 0.0, 0)
    for u in client.run(process_usage).values():
        total = total + u
    return total


def _on_cluster(spec: Any, client: Any) -> Timing:
    from distributed import get_task_stream

    client.run(study.physics.cache_clear)
    with tempfile.TemporaryDirectory() as tmp, get_task_stream(client) as stream:
        out = prepare(Path(tmp) / "sweep", spec, "", N_RUNS, force=False)
        w0, d0, t0 = _workers_usage(client), time.process_time(), time.perf_counter()
        run_sweep(client, spec, expand(spec), out)
        wall, driver = time.perf_counter() - t0, time.process_time() - d0
        use = _workers_usage(client) - w0
    busy: dict[str, float] = {}
    runs: dict[str, int] = {}
    for task in stream.data:
        w = task["worker"]
        runs[w] = runs.get(w, 0) + str(task["key"]).startswith("run-")
        for ss in task["startstops"]:
            if ss["action"] == "compute":
                busy[w] = busy.get(w, 0.0) + ss["stop"] - ss["start"]
    workers = sorted(busy)
    return Timing(wall, use, sum(busy.values()), tuple(busy[w] for w in workers),
                  tuple(runs.get(w, 0) for w in workers), driver)  # fmt: skip


@dataclass(frozen=True)
class _Setting:
    name: str
    measure: Callable[[], Timing]


def _spread(walls: list[float]) -> float:
    return (max(walls) - min(walls)) / min(walls)


def benchmark_sweep(duration_s: float = 4.0, repeats: int = 1) -> dict[str, Any]:
    """Times of the same 8 runs in-process and on 1 and 2 workers (module docstring)."""
    from distributed import Client

    spec = _spec(duration_s)
    repeats = max(1, repeats)
    load_before = os.getloadavg()[0]
    start: dict[str, float] = {}
    environ: dict[str, dict[str, str | None]] = {"direct": _environ()}
    with contextlib.ExitStack() as stack:
        t0 = time.perf_counter()
        warm_up()  # imports, kernels and the model, as every worker does
        start["direct"] = time.perf_counter() - t0
        clients = {}
        for name, n in (("one_worker", 1), ("two_workers", 2)):
            t0 = time.perf_counter()
            cluster = stack.enter_context(local_cluster(n))
            client = stack.enter_context(Client(cluster))
            client.run(warm_up)
            start[name] = time.perf_counter() - t0
            environ[name] = next(iter(client.run(_environ).values()))
            clients[name] = client
        settings = [
            _Setting("direct", lambda: _direct(spec)),
            _Setting("one_worker", lambda: _on_cluster(spec, clients["one_worker"])),
            _Setting("two_workers", lambda: _on_cluster(spec, clients["two_workers"])),
        ]
        samples: dict[str, list[Timing]] = {s.name: [] for s in settings}
        for r in range(repeats):
            for s in settings[r % 3:] + settings[: r % 3]:
                samples[s.name].append(s.measure())
    best = {k: min(v, key=lambda t: t.wall_s) for k, v in samples.items()}
    direct, one, two = best["direct"], best["one_worker"], best["two_workers"]
    return {
        "runs": N_RUNS,
        "duration_s": duration_s,
        "repeats": repeats,
        "direct_s": direct.wall_s,
        "one_worker_s": one.wall_s,
        "two_workers_s": two.wall_s,
        "ratio": one.wall_s / two.wall_s,
        "target_ratio": TARGET_RATIO,
        "overhead": one.wall_s / direct.wall_s - 1.0,
        "target_overhead": TARGET_OVERHEAD,
        "compute_overhead": one.compute_s / direct.wall_s - 1.0,
        "dispatch_s_per_run": (one.wall_s - one.compute_s) / N_RUNS,
        "overhead_cpu": one.cpu.cpu_s / direct.cpu.cpu_s - 1.0,
        "ratio_limit_busiest_worker": one.wall_s / max(two.busy_s),
        "contention_cpu": two.cpu.cpu_s / one.cpu.cpu_s - 1.0,
        "spread": {k: _spread([t.wall_s for t in v]) for k, v in samples.items()},
        "load_avg": [load_before, os.getloadavg()[0]],
        "cpu_count": os.cpu_count(),
        "start_s": start,
        "environ": environ,
        "samples": {k: [asdict(t) for t in v] for k, v in samples.items()},
        "measured": (
            "walls of the 8 runs after the same warm-up in this process and in every worker, "
            "physics cache cleared, settings interleaved; cluster start and warm-up in start_s, "
            "not in any wall; best of repeats"
        ),
    }
