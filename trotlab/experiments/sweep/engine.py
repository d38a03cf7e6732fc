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
only changes sensor or estimator factors; a key with a single run is that run's task alone.
Runs whose fragment exists are not submitted.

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

__all__ = ["SweepOutcome", "connect", "run_sweep", "warm_up", "worker_environ"]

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


# Two Dask defaults cost the Python-heavy run loop on a worker, measured against the same runs
# called in the driver (docs/SWEEPS.md, "Speed"); local workers run without both:
# - the statistical profiler samples each busy worker thread's stack every 10 ms: 40-60 % of a
#   run (`trotlab bench sweep --duration 20`, one worker: 18.2 s with it, 11.4 s without);
# - the nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536 (``pre-spawn-environ``, to hand
#   freed memory back to the OS). Setting it at all turns off glibc's sliding mmap threshold, so
#   every array over 128 KiB is a fresh mmap, zero-filled page by page: 4 runs of 20 s cost the
#   worker 432 000 minor page faults instead of 7 000, 1.1 s of system time instead of 0.04 s and
#   5.0 s of CPU instead of 3.6 s (3.5 s in the driver), +40 %. Unset (None), the workers
#   allocate as the driver does and glibc keeps freed blocks for reuse: a worker's peak RSS
#   389 MiB after 8 runs, 395 MiB after 24 (364 MiB with the trim), it does not grow with the
#   runs. The thread limits of the same table (OMP/MKL/OPENBLAS_NUM_THREADS=1) stay.
# And the event-loop tick, which only measures how late the loop is (an "unresponsive" log line
# after 3 s), runs each second instead of each 20 ms: idle, a worker then costs 0.65 % of a core
# instead of 1.7 %, the driver (scheduler, nannies) 1.6 % instead of 3.1 % - CPU that 2 busy
# workers on 2 cores would lose.
# Hand-started workers get the same from worker_environ() (docs/SWEEPS.md).
_LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.admin.tick.interval": "1s",
}
_ENVIRON_KEYS = (
    "distributed.worker.profile.enabled",
    "distributed.nanny.pre-spawn-environ",  # a table: set whole, Dask lowercases env keys
    "distributed.admin.tick.interval",
)


def worker_environ() -> dict[str, str]:
    """The ``DASK_*`` environment variables that give workers started by hand (``dask
    worker``) the settings of the local cluster's workers (``_LOCAL_WORKER_CONFIG``)."""
    import dask
    import distributed  # noqa: F401 - loads the defaults the settings amend

    with dask.config.set(_LOCAL_WORKER_CONFIG):  # repr inside: get returns the live table
        return {"DASK_" + k.upper().replace(".", "__").replace("-", "_"): repr(dask.config.get(k))
                for k in _ENVIRON_KEYS}  # fmt: skip


@contextlib.contextmanager
def local_cluster(n_workers: int) -> Iterator[Any]:
    """A :class:`distributed.LocalCluster` of ``n_workers`` single-threaded worker processes
    without the statistical profiler and without Dask's malloc trim setting
    (``_LOCAL_WORKER_CONFIG``), its HTTP endpoint on a free port."""

    # silence_logs quiets Distributed's own handler, but its INFO records still propagate to
    # a root handler when some import has installed one (dm_control's does): they stop at the
    # "distributed" logger for the cluster's life.
    log = logging.getLogger("distributed")
    propagate = log.propagate
    log.propagate = False
    try:
        with _quiet_cluster(n_workers) as cluster:
            yield cluster
    finally:
        log.propagate = propagate


@contextlib.contextmanager
def _quiet_cluster(n_workers: int) -> Iterator[Any]:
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
        # A key with one run is one task: the run simulates it itself (study.physics), which
        # halves the scheduler round trips of a sweep over seeds alone; the rows are the same.
        phys = (client.submit(physics_or_error, key, pure=False, key=f"physics-{runs[0].run_id}")
                if len(runs) > 1 else None)  # fmt: skip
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
