"""``trotlab sweep`` on Dask: a hand-started scheduler gives the local cluster's table; a
killed sweep (SIGINT, SIGKILL, part way) resumes to the uninterrupted table; an unreachable
scheduler is one line and exit 2. Small sweeps (1 s runs) so each cluster costs seconds."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from trotlab.cli import main
from trotlab.experiments.sweep.engine import worker_environ

# 8 runs: 2 seeds × 2 IMU rates × 2 EKF parameter sets; 200 Hz with 5 ms jitter is invalid, so
# the 200 Hz runs are recorded failures (a run that raises does not stop the sweep).
SPEC = """
name = "cluster test"
estimators = ["ekf", "gyro"]
metrics = ["roll_rmse_deg", "pitch_rmse_deg", "nees_inside"]
[factors]
seed = [0, 1]
duration_s = 1.2
"imu.rate_hz" = [50.0, 200.0]
"imu.jitter_std_s" = 0.005
param_set = ["broad", "rm-g146"]
"""
N_RUNS = 8
ENV = {**os.environ, "MUJOCO_GL": "egl"}


def _wait_for(cond, timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, started by hand."""
    from distributed import Client

    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    dask = Path(sys.executable).with_name("dask")
    procs = [subprocess.Popen(
        [str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(sched_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)]  # fmt: skip
    try:
        _wait_for(sched_file.exists, 60, "the scheduler file")
        worker_env = {**ENV, **worker_environ()}  # the local workers' settings (docs/SWEEPS.md)
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(dask), "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                 "--no-dashboard", "--death-timeout", "30"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=worker_env))  # fmt: skip
        with Client(scheduler_file=str(sched_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "spec.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def local_table(spec_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "out"
    assert main(["sweep", str(spec_file), "-o", str(out), "--workers", "2"]) == 0
    return out


def _table(out: Path):
    return pq.read_table(out / "results.parquet")


def _same(a: Path, b: Path) -> bool:
    """Same schema and the same rows, value for value (repr of floats is exact; NaN == NaN)."""
    ta, tb = _table(a), _table(b)
    return ta.schema == tb.schema and repr(ta.to_pylist()) == repr(tb.to_pylist())


def test_local_sweep_table_and_plots(local_table):
    t = _table(local_table)
    status = dict(zip(t["run_id"].to_pylist(), t["status"].to_pylist(), strict=True))
    assert len(status) == N_RUNS
    rates = dict(zip(t["run_id"].to_pylist(), t["imu.rate_hz"].to_pylist(), strict=True))
    assert {r for r, s in status.items() if s == "failed"} == {
        r for r, hz in rates.items() if hz == 200.0
    }
    assert set(t.column_names) >= {"seed", "imu.rate_hz", "param_set", "estimator", "metric",
                                   "value", "status", "error", "run_id"}  # fmt: skip
    csv = (local_table / "results.csv").read_text().splitlines()
    assert len(csv) == t.num_rows + 1
    assert sorted(p.name for p in (local_table / "plots").glob("*.png")) == [
        "nees_inside.png", "pitch_rmse_deg.png", "roll_rmse_deg.png"]  # fmt: skip


def test_hand_started_scheduler_gives_the_local_table(scheduler, spec_file, local_table, tmp_path):
    out = tmp_path / "remote"
    assert main(["sweep", str(spec_file), "-o", str(out), "--scheduler", scheduler]) == 0
    assert _same(out, local_table)
    assert (out / "results.csv").read_bytes() == (local_table / "results.csv").read_bytes()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_killed_half_way_resumes_to_the_same_table(sig, scheduler, spec_file, local_table,
                                                   tmp_path, capsys):  # fmt: skip
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "trotlab.cli", "sweep", str(spec_file), "-o", str(out),
           "--scheduler", scheduler]  # fmt: skip
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    runs = out.with_name("killed.partial") / "runs"
    # Signalled at the first fragment (a failed run's, instant): the 4 runs that compute are
    # still to come. Waiting for half of them raced the end of the sweep under load (the
    # signal came after the last fragment; seen in the full suite at load 10).
    _wait_for(lambda: runs.is_dir() and any(runs.glob("*.parquet")), 120, "the first run")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    done = len(list(runs.glob("*.parquet")))
    assert proc.returncode != 0 and done < N_RUNS and not out.exists()
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and b"run the same command to resume" in err
    assert main(cmd[3:]) == 0  # the same command again, in this process
    assert f"{done} resumed" in capsys.readouterr().out
    assert _same(out, local_table) and not runs.parent.exists()


def test_unreachable_scheduler_is_one_line_and_exit_2(spec_file, tmp_path, capsys):
    out = tmp_path / "nowhere"
    code = main(["sweep", str(spec_file), "-o", str(out), "--scheduler", "tcp://127.0.0.1:9",
                 "--timeout", "1"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0
    assert err.startswith("trotlab: error:") and "scheduler" in err
    assert not out.exists() and not out.with_name("nowhere.partial").exists()


def test_local_workers_run_without_the_profiler():
    """The profiler costs the simulation loop 40-60 % (engine._LOCAL_WORKER_CONFIG)."""
    import dask
    from distributed import Client

    from trotlab.experiments.sweep.engine import local_cluster

    def enabled() -> bool:
        return bool(dask.config.get("distributed.worker.profile.enabled"))

    with local_cluster(1) as cluster, Client(cluster) as client:
        assert list(client.run(enabled).values()) == [False]


def test_hand_started_workers_with_worker_environ_match_local_ones(scheduler):
    """docs/SWEEPS.md: ``dask worker`` with engine.worker_environ() runs like a local worker."""
    from distributed import Client

    from trotlab.experiments.sweep.engine import local_cluster

    def _worker_settings() -> tuple[object, ...]:  # nested: pickled by value, not by module
        import os

        import dask

        return (
            dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.admin.tick.interval"),
            os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            os.environ.get("OMP_NUM_THREADS"),
        )

    with local_cluster(1) as cluster, Client(cluster) as client:
        local = list(client.run(_worker_settings).values())
    with Client(scheduler, timeout=30) as client:
        remote = list(client.run(_worker_settings).values())
    assert local == [(False, "1s", None, "1")]
    assert remote == local * 2


def test_local_workers_start_without_the_malloc_trim_setting(monkeypatch):
    """Dask's MALLOC_TRIM_THRESHOLD_=65536 costs a worker's run loop ~40 % in page faults
    (engine._LOCAL_WORKER_CONFIG); the thread limits of the same table stay."""
    from distributed import Client

    from trotlab.experiments.sweep.engine import local_cluster

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)

    def environ() -> tuple[str | None, str | None]:
        return os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS")

    with local_cluster(1) as cluster, Client(cluster) as client:
        assert list(client.run(environ).values()) == [(None, "1")]


def test_task_graph_shares_physics_only_between_runs(tmp_path):
    """Runs of one physics key depend on one physics task; a key with one run is one task."""
    from distributed import Client, get_task_stream

    from trotlab.experiments.sweep.engine import local_cluster, run_sweep
    from trotlab.experiments.sweep.outdir import prepare
    from trotlab.experiments.sweep.spec import expand, parse_spec

    cases = [({"seed": 0, "imu.rate_hz": [50.0, 100.0]}, 1), ({"seed": [0, 1]}, 0)]
    with local_cluster(1) as cluster, Client(cluster) as client:
        for i, (factors, n_physics) in enumerate(cases):
            spec = parse_spec({"estimators": ["gyro"], "factors": {**factors, "duration_s": 0.6}})
            points = expand(spec)
            out = prepare(tmp_path / f"out{i}", spec, "", len(points), force=False)
            with get_task_stream(client) as ts:
                outcome = run_sweep(client, spec, points, out)
            keys = sorted(str(t["key"]).split("-")[0] for t in ts.data)
            assert outcome.n_done == 2 and outcome.n_failed == 0
            assert keys == ["physics"] * n_physics + ["run"] * 2
