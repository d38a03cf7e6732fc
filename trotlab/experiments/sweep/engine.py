"""Running a sweep on Dask distributed: a local cluster by default, any cluster by address.

Cluster (:func:`connect`): without an address a :class:`distributed.LocalCluster` with one
worker process per core and one thread each (the MuJoCo loop and the numba kernels are
single-threaded, the GIL would serialise threads), its HTTP endpoint on a free port (two
sweeps on one machine do not collide on Dask's default 8787); with ``tcp://HOST:PORT`` the
scheduler of an existing cluster (``dask scheduler`` / ``dask worker``, dask-jobqueue, the
Kubernetes operator: docs/SWEEPS.md). An unreachable scheduler is one :class:`InputError`
after ``timeout_s``. Every worker imports the simulator and loads the compiled filter kernels
once, when it joins (:func:`warm_up`), not per run.

Task graph (:func:`run_sweep`): one task per physics key (:func:`~.study.physics_or_error`:
the MuJoCo run, once) and one task per run depending on it (:func:`~.study.run_point`), so
Dask runs a run where its physics already sits and the simulation is shared by every run that
only changes sensor or estimator factors. Runs whose fragment exists are not submitted.

Results are streamed: the driver takes each run's rows as it completes
(:class:`distributed.as_completed`), writes its fragment and lets the future go, so its memory
does not grow with the number of runs. A run that raises on the worker, or whose worker dies,
is recorded as failed with the error; the sweep goes on.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from estimation.errors import InputError

from .outdir import OutputDir
from .spec import RunPoint, SweepSpec
from .study import _one_line, _row, physics_or_error, run_point
from .table import schema, write_fragment

__all__ = ["SweepOutcome", "connect", "run_sweep", "warm_up"]

DEFAULT_TIMEOUT_S = 10.0


WARM_UP_SPEC = {
    "estimators": ["ekf", "ekf_smoother", "gyro"],
    "factors": {"seed": 0, "duration_s": 0.6},
}
"""A short run through every stage (MuJoCo, CPG, IMU chain, EKF, smoother, scoring)."""


def warm_up() -> int:
    """Import the simulator and estimators and load their compiled kernels from numba's cache
    by one short run (once per worker process); returns the process id."""
    from .spec import expand, parse_spec

    spec = parse_spec(WARM_UP_SPEC)
    run_point(expand(spec)[0], spec.estimators, spec.metrics)
    return os.getpid()


# Dask's statistical profiler samples each busy worker thread's stack every 10 ms; on the
# Python-heavy MuJoCo loop that cost 40-60 % of a run (`trotlab bench sweep --duration 20`,
# one worker: 18.2 s with it, 11.4 s without, 8.3 s in-process). Local workers run without it
# (the dashboard's profile page stays empty); for hand-started workers see docs/SWEEPS.md.
_LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


@contextlib.contextmanager
def local_cluster(n_workers: int) -> Iterator[Any]:
    """A :class:`distributed.LocalCluster` of ``n_workers`` single-threaded worker processes
    without the statistical profiler, its HTTP endpoint on a free port."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(_LOCAL_WORKER_CONFIG), LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    ) as cluster:
        yield cluster


@contextlib.contextmanager
def connect(
    address: str | None = None, n_workers: int | None = None, timeout_s: float = DEFAULT_TIMEOUT_S
) -> Iterator[Any]:
    """A :class:`distributed.Client` on a new local cluster or on the scheduler at ``address``.

    Args:
        address: ``tcp://HOST:PORT`` of a running scheduler, or None for a local cluster.
        n_workers: local worker processes (default: one per core).
        timeout_s: how long to try to reach the scheduler.

    Raises:
        InputError: the scheduler cannot be reached within ``timeout_s``.
    """
    from distributed import Client

    if address is None:
        with local_cluster(n_workers or os.cpu_count() or 1) as cluster, Client(cluster) as client:
            client.run(warm_up)
            yield client
        return
    try:
        client = Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(
            f"cannot reach the Dask scheduler within {timeout_s:g} s ({_one_line(exc)})",
            f"--scheduler {address}",
            "start one (dask scheduler; dask worker ADDRESS) or omit --scheduler",
        ) from None
    with client:
        client.run(warm_up)
        yield client


@dataclass(frozen=True)
class SweepOutcome:
    """What one call of :func:`run_sweep` did.

    Attributes:
        n_runs: runs in the spec.
        n_before: runs already recorded when it started (resumed).
        n_done: runs recorded now (all of them when complete).
        n_failed: failed runs recorded by this call.
    """

    n_runs: int
    n_before: int
    n_done: int
    n_failed: int


def _failed_rows(point: RunPoint, error: str) -> list[dict[str, Any]]:
    return [_row(point, "", "", float("nan"), error)]


def run_sweep(
    client: Any,
    spec: SweepSpec,
    points: Sequence[RunPoint],
    out: OutputDir,
    on_progress: Callable[[int, int, int], None] | None = None,
) -> SweepOutcome:
    """Run every point that has no fragment yet; write each one's fragment as it completes.

    Args:
        client: a :class:`distributed.Client`.
        spec: the sweep (estimators, metrics, evaluation options).
        points: its runs (:func:`~.spec.expand`).
        out: the prepared output folder.
        on_progress: ``on_progress(done, total, failed)`` after each recorded run.
    """
    from distributed import as_completed

    sch = schema(spec)
    todo = [p for p in points if not out.done(p.run_id)]
    n_before = len(points) - len(todo)
    by_key: dict[tuple[Any, ...], list[RunPoint]] = {}
    for p in todo:
        by_key.setdefault(p.physics_key, []).append(p)
    pending = as_completed()
    point_of: dict[str, RunPoint] = {}
    for key, runs in by_key.items():
        phys = client.submit(physics_or_error, key, pure=False, key=f"physics-{runs[0].run_id}")
        for p in runs:
            fut = client.submit(run_point, p, spec.estimators, spec.metrics, spec.skip_s, phys,
                                pure=False, key=f"run-{p.run_id}")  # fmt: skip
            point_of[fut.key] = p
            pending.add(fut)
        del phys  # the runs hold it; Dask frees the truth when its last run is done
    done, failed = n_before, 0
    if on_progress is not None:
        on_progress(done, len(points), failed)
    for fut in pending:
        p = point_of.pop(fut.key)
        if fut.status == "finished":
            rows = fut.result()
        else:
            rows = _failed_rows(p, _one_line(fut.exception()))
        fut.release()
        write_fragment(out.path, p.run_id, rows, sch)
        done += 1
        failed += any(r["status"] != "ok" for r in rows)
        if on_progress is not None:
            on_progress(done, len(points), failed)
    return SweepOutcome(len(points), n_before, done, failed)
