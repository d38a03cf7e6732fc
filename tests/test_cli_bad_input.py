"""Bad input to every ``trotlab`` sub-command: exit code 2, one ``trotlab: error:`` line, no
traceback, and no file written or replaced.

Each case runs :func:`trotlab.cli.main` in-process on files made here (a one-second simulated
log, copies of it broken in different ways, broken TOML, text, BVH and BROAD-like HDF5 files).
Cases stop before any long work: the checks run before a simulation, a filter or a recording.
"""

from __future__ import annotations

import io
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from estimation.errors import InputError
from estimation.readers.bvh import read_bvh
from trotlab.cli import EXIT_BROKEN_PIPE, EXIT_INPUT_ERROR, main

_GOOD_BVH = """HIERARCHY
ROOT body
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  JOINT head
  {
    OFFSET 0 5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 2 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.004
0 0 0 1 2 3 4 5 6
0 0 0 1 2 3 4 5 7
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Name → path of every input the cases use (``{name}`` in a case's argv)."""
    d = tmp_path_factory.mktemp("bad_input")
    log = d / "log.mcap"
    assert main(["simulate", "calib_run", "--duration", "1", "-o", str(log)]) == 0
    est = d / "est.mcap"
    assert main(["estimate", str(log), "-o", str(est)]) == 0
    good = log.read_bytes()
    out: dict[str, Path] = {"log": log, "est": est, "dir": d / "adir.mcap"}
    out["dir"].mkdir()

    def put(name: str, data: bytes | str) -> None:
        out[name.split(".")[0]] = d / name
        (d / name).write_bytes(data.encode() if isinstance(data, str) else data)

    put("empty.mcap", b"")
    put("notmcap.mcap", "this is a text file, not an MCAP log\n" * 4)
    put("trunc.mcap", good[:40])  # cut inside the header
    corrupt = bytearray(good)
    corrupt[8:400] = bytes(b ^ 0x5A for b in corrupt[8:400])  # header and schemas scrambled
    put("corrupt.mcap", bytes(corrupt))
    put("broken.toml", "[cpg\nfrequency_hz = = 2\n")
    put("badval.toml", '[cpg]\nfrequency_hz = "fast"\n')
    put("badhw.toml", 'rate_hz = "fast"\n')
    put("badspec.toml", "[factors]\nsed = [0, 1]\n")
    put("goodspec.toml", "[factors]\nseed = [0, 1]\nduration_s = 1.0\n")
    put("badtext.txt", "0.00 0 0 9.8 0 0 0\n0.01 0 0 9.8 0 0 0\n0.02 0 zz 9.8 0 0 0\n")
    put("shorttext.txt", "0.00 0 0 9.8 0 0 0\n0.01 0 0 9.8\n")
    put("emptytext.txt", "")
    put("onesample.txt", "0.00 0 0 9.8 0 0 0\n")
    put("bad.npz", b"PK\x03\x04 not a zip archive")
    np.savez(d / "missing.npz", t_s=np.arange(10.0))
    t = np.arange(0.0, 3.0, 0.01)  # 3 s standing still: a valid gyro-bias recording
    rng = np.random.default_rng(0)
    np.savez(
        d / "still.npz",
        t_s=t,
        accel_mps2=np.tile([0.0, 0.0, 9.81], (t.size, 1)) + rng.normal(0.0, 0.01, (t.size, 3)),
        gyro_rad_s=rng.normal(0.0, 1e-3, (t.size, 3)),
    )
    out["still"] = d / "still.npz"
    out["missing"] = d / "missing.npz"
    # An MCAP log without any IMU channel.
    from mcap.writer import Writer

    with open(d / "nochan.mcap", "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/other", message_encoding="json", schema_id=sid)
        for i in range(5):
            w.add_message(channel_id=cid, log_time=i, publish_time=i, data=b"{}")
        w.finish()
    out["nochan"] = d / "nochan.mcap"
    # A BROAD-like trial without its gyro dataset, and an HDF5 that is not HDF5.
    import h5py

    with h5py.File(d / "nogyr.hdf5", "w") as f:
        f.attrs["sampling_rate"] = 286.0
        for name, tail in (("imu_acc", 3), ("imu_mag", 3), ("opt_pos", 3), ("opt_quat", 4)):
            f.create_dataset(name, data=np.zeros((20, tail)))
        f.create_dataset("movement", data=np.ones(20, dtype=bool))
    out["nogyr"] = d / "nogyr.hdf5"
    put("notbroad.hdf5", "plain text")
    return out


# (id, argv with {name} placeholders for `files`, text the message must contain)
CASES: list[tuple[str, str, str]] = [
    # top level
    ("unknown-command", "nosuch", "invalid choice"),
    ("bench-unknown-target", "bench nosuch", "invalid choice"),
    # simulate
    ("sim-unknown-scenario", "simulate nosuch_run --duration 0.1", "unknown scenario"),
    ("sim-negative-duration", "simulate cheetah_run --duration -1", "--duration"),
    ("sim-nan-duration", "simulate cheetah_run --duration nan", "--duration"),
    ("sim-huge-duration", "simulate cheetah_run --duration 1e12", "--duration"),
    ("sim-text-duration", "simulate cheetah_run --duration abc", "invalid float"),
    ("sim-negative-seed", "simulate cheetah_run --seed -1 --duration 0.1", "--seed"),
    ("sim-broken-toml", "simulate cheetah_run --config {broken} --duration 0.1", "line 1"),
    ("sim-bad-toml-value", "simulate cheetah_run --config {badval} --duration 0.1", "frequency"),
    ("sim-missing-config", "simulate cheetah_run --config {dir}/no.toml", "no.toml"),
    ("sim-config-is-dir", "simulate cheetah_run --config {dir} --duration 0.1", "folder"),
    ("sim-config-binary", "simulate cheetah_run --config {log} --duration 0.1", "not UTF-8"),
    ("sim-imu-config-dir", "simulate cheetah_run -o {dir}/x.mcap --imu-config {dir}", "folder"),
    ("sim-imu-config-mcap", "simulate cheetah_run -o {dir}/x.mcap --imu-config {log}", "UTF-8"),
    ("sim-wrong-extension", "simulate cheetah_run --duration 0.1 -o {dir}/x.txt", ".txt"),
    ("sim-output-is-dir", "simulate cheetah_run --duration 0.1 -o {dir}", "directory"),
    ("sim-output-no-parent", "simulate cheetah_run --duration 0.1 -o {log}/x.npz", "directory"),
    ("sim-unknown-imu", "simulate cheetah_run -o {dir}/x.mcap --imu nosuch", "--imu"),
    ("sim-negative-imu-rate", "simulate cheetah_run -o {dir}/x.mcap --imu-rate -5", "rate"),
    ("sim-nan-imu-rate", "simulate cheetah_run -o {dir}/x.mcap --imu-rate nan", "rate"),
    ("sim-huge-imu-rate", "simulate cheetah_run -o {dir}/x.mcap --imu-rate 1e9", "rate"),
    ("sim-broken-imu-toml", "simulate cheetah_run -o {dir}/x.mcap --imu-config {broken}", "TOML"),
    ("sim-bad-sweep", "simulate cheetah_run --sweep 2,abc", "--sweep"),
    ("sim-nan-sweep", "simulate cheetah_run --sweep nan", "--sweep"),
    # outputs that cannot be created (/proc takes no new files, even for root)
    ("sim-unwritable", "simulate cheetah_run --duration 0.1 -o /proc/trotlab-x.npz", "cannot"),
    ("est-unwritable", "estimate {log} -o /proc/trotlab-o.mcap", "cannot write"),
    ("cal-unwritable", "calibrate {still} --method gyro -o /proc/trotlab-c.toml", "cannot"),
    ("rec-unwritable", "record --fake --fast -o /proc/trotlab-r.mcap --duration 0.2", "cannot"),
    ("render-unwritable", "render {est} -o /proc/trotlab-x.mp4", "cannot write"),
    ("demo-unwritable", "demo -o /proc/trotlab-demo --duration 2", "cannot create"),
    ("repro-unwritable", "reproduce -o /proc/trotlab-rep --quick", "cannot create"),
    # info
    ("info-missing", "info {dir}/none.mcap", "not found"),
    ("info-dir", "info {dir}", "adir.mcap"),
    ("info-empty", "info {empty}", "MCAP"),
    ("info-not-mcap", "info {notmcap}", "MCAP"),
    ("info-truncated-header", "info {trunc}", "MCAP"),
    # estimate
    ("est-missing", "estimate {dir}/none.mcap -o {dir}/o.mcap", "not found"),
    ("est-not-mcap", "estimate {notmcap} -o {dir}/o.mcap", "MCAP"),
    ("est-corrupt", "estimate {corrupt} -o {dir}/o.mcap", "corrupt.mcap"),
    ("est-no-imu-channel", "estimate {nochan} -o {dir}/o.mcap", "IMU"),
    ("est-wrong-extension", "estimate {log} -o {dir}/o.txt", ".mcap"),
    ("est-output-is-input", "estimate {log} -o {log}", "input"),
    ("est-output-no-parent", "estimate {log} -o {log}/o.mcap", "directory"),
    ("est-unknown-filter", "estimate {log} -o {dir}/o.mcap --filter nosuch", "nosuch"),
    ("est-legged-no-commands", "estimate {log} -o {dir}/o.mcap --filter legged", "/control/block"),
    # evaluate
    ("eval-missing", "evaluate {dir}/none.mcap", "not found"),
    ("eval-empty", "evaluate {empty}", "MCAP"),
    ("eval-no-estimates", "evaluate {log}", "/estimate"),
    ("eval-negative-gait", "evaluate {est} --gait-hz -1", "--gait-hz"),
    ("eval-nan-gait", "evaluate {est} --gait-hz nan", "--gait-hz"),
    ("eval-negative-skip", "evaluate {est} --skip-s -1", "--skip-s"),
    ("eval-huge-skip", "evaluate {est} --skip-s 1e9", "--skip-s"),
    ("eval-zero-quat", "evaluate {est} --q-sm 0 0 0 0", "--q-sm"),
    ("eval-no-mocap", "evaluate {nochan} --reference mocap", "nochan.mcap"),
    # calibrate
    ("cal-missing", "calibrate {dir}/none.mcap --method a -o {dir}/c.toml", "not found"),
    ("cal-dir", "calibrate {dir} --method a -o {dir}/c.toml", "directory"),
    ("cal-not-mcap", "calibrate {notmcap} --method a -o {dir}/c.toml", "MCAP"),
    ("cal-no-imu", "calibrate {nochan} --method a -o {dir}/c.toml", "IMU"),
    ("cal-no-still", "calibrate {est} --method gyro -o {dir}/c.toml", "est.mcap"),
    ("cal-unknown-method", "calibrate {log} --method z -o {dir}/c.toml", "invalid choice"),
    ("cal-wrong-extension", "calibrate {log} --method gyro -o {dir}/c.txt", ".toml"),
    ("cal-output-is-dir", "calibrate {log} --method gyro -o {dir}", ".toml"),
    ("cal-output-no-parent", "calibrate {log} --method gyro -o {log}/c.toml", "directory"),
    ("cal-text-bad-line", "calibrate {badtext} --method gyro -o {dir}/c.toml", "badtext.txt:3"),
    ("cal-text-short-line", "calibrate {shorttext} --method a -o {dir}/c.toml", "shorttext.txt:2"),
    ("cal-text-one-sample", "calibrate {onesample} --method a -o {dir}/c.toml", "onesample"),
    ("cal-text-empty", "calibrate {emptytext} --method gyro -o {dir}/c.toml", "no data"),
    ("cal-text-columns", "calibrate {badtext} --columns t,ax --method a -o {dir}/c.toml", "lacks"),
    ("cal-text-skip", "calibrate {badtext} --skip-rows -3 --method a -o {dir}/c.toml", "skip"),
    ("cal-text-rate", "calibrate {badtext} --rate-hz nan --method a -o {dir}/c.toml", "rate"),
    ("cal-mcap-as-text", "calibrate {log} --format text --method a -o {dir}/c.toml", "UTF-8"),
    ("cal-bad-npz", "calibrate {bad} --method gyro -o {dir}/c.toml", "npz"),
    ("cal-npz-missing-array", "calibrate {missing} --method gyro -o {dir}/c.toml", "gyro_rad_s"),
    # broad
    ("broad-missing", "broad {dir}/none.hdf5", "not found"),
    ("broad-missing-dataset", "broad {nogyr}", "imu_gyr"),
    ("broad-not-hdf5", "broad {notbroad}", "HDF5"),
    ("broad-mcap", "broad {log}", "HDF5"),
    # record (the fake bus; checks come before the bus is opened)
    ("rec-negative-duration", "record --fake --fast -o {dir}/r.mcap --duration -1", "--duration"),
    ("rec-nan-duration", "record --fake --fast -o {dir}/r.mcap --duration nan", "--duration"),
    ("rec-wrong-extension", "record --fake --fast -o {dir}/r.txt --duration 0.2", ".mcap"),
    ("rec-output-is-dir", "record --fake --fast -o {dir} --duration 0.2", "adir.mcap"),
    ("rec-no-parent", "record --fake --fast -o {log}/r.mcap --duration 0.2", "directory"),
    ("rec-overwrite", "record --fake --fast -o {log} --duration 0.2", "exists"),
    ("rec-broken-toml", "record --fake --fast -o {dir}/r.mcap --config {broken}", "TOML"),
    ("rec-bad-toml-value", "record --fake --fast -o {dir}/r.mcap --config {badhw}", "rate_hz"),
    ("rec-config-is-dir", "record --fake --fast -o {dir}/r.mcap --config {dir}", "folder"),
    ("rec-config-binary", "record --fake --fast -o {dir}/r.mcap --config {log}", "UTF-8"),
    ("rec-unknown-preset", "record --fake --fast -o {dir}/r.mcap --config nosuch", "preset"),
    ("rec-unknown-scenario", "record --fake --fast -o {dir}/r.mcap --scenario nosuch", "scenario"),
    ("rec-unknown-imu", "record --fake --fast -o {dir}/r.mcap --imu-preset nosuch", "preset"),
    ("rec-negative-seed", "record --fake --fast -o {dir}/r.mcap --seed -4", "--seed"),
    ("rec-rt-priority", "record --fake --fast -o {dir}/r.mcap --rt-priority 500", "priority"),
    ("rec-fast-without-fake", "record --fast -o {dir}/r.mcap", "--fake"),
    # reproduce / demo
    ("repro-output-is-file", "reproduce -o {log} --quick", "directory"),
    ("repro-negative-seed", "reproduce -o {dir}/r --seed -1 --quick", "seed"),
    ("demo-negative-duration", "demo -o {dir}/d --duration -1", "--duration"),
    ("demo-nan-duration", "demo -o {dir}/d --duration nan", "--duration"),
    ("demo-negative-seed", "demo -o {dir}/d --seed -3", "--seed"),
    # render
    ("render-missing", "render {dir}/none.mcap -o {dir}/x.mp4", "not found"),
    ("render-not-mcap", "render {notmcap} -o {dir}/x.mp4", "MCAP"),
    ("render-no-truth", "render {nochan} -o {dir}/x.mp4", "truth"),
    ("render-wrong-extension", "render {est} -o {dir}/x.txt", ".mp4"),
    ("render-no-parent", "render {est} -o {log}/x.mp4", "directory"),
    ("render-negative-fps", "render {est} -o {dir}/x.mp4 --fps -1", "--fps"),
    ("render-nan-fps", "render {est} -o {dir}/x.mp4 --fps nan", "--fps"),
    ("render-negative-height", "render {est} -o {dir}/x.mp4 --height -5", "--height"),
    ("render-huge-height", "render {est} -o {dir}/x.mp4 --height 100000", "--height"),
    ("render-unknown-estimate", "render {est} -o {dir}/x.mp4 --estimate nosuch", "nosuch"),
    # bench
    ("bench-sim-duration", "bench sim --duration -1", "--duration"),
    ("bench-sim-repeats", "bench sim --repeats 0", "--repeats"),
    ("bench-log-nan", "bench log --duration nan", "--duration"),
    ("bench-log-seed", "bench log --seed -1", "--seed"),
    ("bench-ekf-samples", "bench ekf --samples -1", "--samples"),
    ("bench-ekf-repeats", "bench ekf --repeats 0", "--repeats"),
    ("bench-ekf-stream", "bench ekf --stream-samples -5", "--stream-samples"),
    ("bench-ekf-pyvqf", "bench ekf --pyvqf-samples 0", "--pyvqf-samples"),
    ("bench-legged-samples", "bench legged --samples -1", "--samples"),
    ("bench-legged-repeats", "bench legged --repeats 0", "--repeats"),
    ("bench-legged-stream", "bench legged --stream-samples -5", "--stream-samples"),
    ("bench-memory-durations", "bench memory --durations 5", "--durations"),
    ("bench-memory-same", "bench memory --durations 20,20", "--durations"),
    ("bench-memory-seed", "bench memory --seed -1", "--seed"),
    ("bench-record-duration", "bench record --duration nan", "--duration"),
    ("bench-record-rate", "bench record --rate 1e9", "--rate"),
    ("bench-sweep-duration", "bench sweep --duration 0", "--duration"),
    # sweep / tune (issue 13)
    ("sweep-unknown-factor", "sweep {badspec} -o {dir}/s", "'sed'"),
    ("sweep-missing-spec", "sweep {dir}/no.toml -o {dir}/s", "no.toml"),
    ("sweep-bad-scheduler", "sweep {goodspec} -o {dir}/s --scheduler 127.0.0.1:1", "--scheduler"),
    ("sweep-bad-workers", "sweep {goodspec} -o {dir}/s --workers 0", "--workers"),
    ("sweep-output-is-file", "sweep {goodspec} -o {log}", "directory"),
    ("tune-bad-seeds", "tune ekf -o {dir}/t.toml --train x", "--train"),
    ("tune-overlap", "tune ekf -o {dir}/t.toml --train 0-2 --heldout 2-3", "overlap"),
    ("tune-wrong-extension", "tune ekf -o {dir}/t.txt", ".toml"),
    ("repro-bad-seeds", "reproduce -o {dir}/r --seeds x", "--seeds"),
    # closed-loop (issue 12)
    ("cl-unknown-scenario", "closed-loop bogus", "SCENARIO"),
    ("cl-bad-feedback", "closed-loop push_run --feedback ideal", "--feedback"),
    ("cl-bad-seed", "closed-loop push_run --seed -1", "--seed"),
    ("cl-bad-duration", "closed-loop push_run --duration 0", "--duration"),
    ("cl-log-suffix", "closed-loop push_run -o {dir}/run.txt", ".mcap"),
    ("cl-report-option-on-run", "closed-loop push_run --seeds 0-3", "--seeds"),
    ("cl-report-no-output", "closed-loop report", "--output"),
    ("cl-report-output-is-file", "closed-loop report -o {log}", "directory"),
    ("cl-report-bad-seeds", "closed-loop report -o {dir}/cl --seeds x", "--seeds"),
    ("cl-report-bad-feedbacks", "closed-loop report -o {dir}/cl --feedbacks x", "--feedbacks"),
]


def _listing(root: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize(("argv", "needle"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2(
    argv: str,
    needle: str,
    files: dict[str, Path],
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # anything written by mistake lands here and is caught below
    names = {k: str(v) for k, v in files.items()}
    args = [a.format(**names) for a in argv.split()]
    before = _listing(files["log"].parent)
    capsys.readouterr()
    try:
        code = main(args)
    except SystemExit as exc:  # argparse errors (one line, see trotlab.cli._Parser) exit here
        code = exc.code
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == EXIT_INPUT_ERROR, (code, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("trotlab: error: "), err
    assert "Traceback" not in err
    assert needle.lower() in lines[0].lower(), lines[0]
    assert _listing(files["log"].parent) == before  # nothing written, replaced or removed
    assert list(tmp_path.iterdir()) == []


def test_every_command_has_a_bad_input_case() -> None:
    """The audit covers each sub-command and bench target that the CLI registers."""
    from trotlab.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    commands = set(sub.choices) - {"bench"}
    bench = next(a for a in sub.choices["bench"]._actions if a.dest == "bench_target")
    covered = {c[1].split()[0] for c in CASES}
    covered_bench = {c[1].split()[1] for c in CASES if c[1].startswith("bench ")}
    assert commands <= covered, commands - covered
    assert set(bench.choices) <= covered_bench, set(bench.choices) - covered_bench


def test_truncated_log_keeps_what_was_recorded(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A log cut short (a killed recorder) is still summarised, marked incomplete, exit 0."""
    good = files["log"].read_bytes()
    cut = tmp_path / "cut.mcap.partial"
    cut.write_bytes(good[: len(good) * 2 // 3])
    assert main(["info", str(cut), "--json"]) == 0
    assert '"complete": false' in capsys.readouterr().out


class _ClosedPipe(io.StringIO):
    def write(self, s: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")


def test_broken_pipe_exits_quietly(
    files: dict[str, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``trotlab info LOG --json | head -c 1``: no traceback, no message, exit 141."""
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    assert main(["info", str(files["log"]), "--json"]) == EXIT_BROKEN_PIPE
    assert capsys.readouterr().err == ""


def test_broken_pipe_in_a_real_pipe(files: dict[str, Path]) -> None:
    """The console script in a shell pipeline whose reader has exited."""
    import subprocess

    r, w = os.pipe()
    os.close(r)  # the reader is gone before anything is written
    proc = subprocess.run(
        [sys.executable, "-m", "trotlab.cli", "info", str(files["log"]), "--json"],
        stdout=w,
        stderr=subprocess.PIPE,
        text=True,
        timeout=120,
        check=False,
    )
    os.close(w)
    assert proc.returncode == EXIT_BROKEN_PIPE, proc.stderr
    assert proc.stderr == ""


_BROKEN_BVH = {
    "no-hierarchy": (_GOOD_BVH.replace("HIERARCHY", "HIERARCHIE"), ":1"),
    "missing-brace": (_GOOD_BVH.replace("JOINT head\n  {\n", "JOINT head\n"), ":7"),
    "unknown-channel": (_GOOD_BVH.replace("Zrotation Xrotation Yrotation", "Z X Y"), ":9"),
    "extra-brace": (_GOOD_BVH.replace("}\nMOTION", "}\n}\nMOTION"), ":16"),
    "no-motion": (_GOOD_BVH.split("MOTION")[0], ""),
    "short-motion-line": (_GOOD_BVH.replace("4 5 7", "4 5"), ":20"),
    "frame-count": (_GOOD_BVH.replace("Frames: 2", "Frames: inf"), ":17"),
}


@pytest.mark.parametrize("case", sorted(_BROKEN_BVH))
def test_broken_bvh_names_file_and_line(case: str, tmp_path: Path) -> None:
    """No command reads BVH directly; the reader's errors are what a command would print."""
    text, line = _BROKEN_BVH[case]
    path = tmp_path / "take.bvh"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_bvh(path)
    message = str(info.value)
    assert "\n" not in message
    assert f"{path}{line}" in message, message


def test_good_bvh_parses(tmp_path: Path) -> None:
    """The base of the broken cases is itself valid (so each case breaks one thing)."""
    path = tmp_path / "take.bvh"
    path.write_text(_GOOD_BVH)
    assert read_bvh(path).motion.shape == (2, 9)
    with pytest.raises(InputError, match="cannot read BVH"):
        read_bvh(tmp_path)


def test_broken_pipe_inside_a_command_is_not_silenced(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A broken pipe that is not stdout's (say a video encoder that died) still fails loudly."""
    import trotlab.cli as cli

    def handler(args: object) -> int:
        raise BrokenPipeError(32, "encoder pipe")

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    sub.choices["info"].set_defaults(func=handler)
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    monkeypatch.setattr(cli, "_stdout_gone", lambda: False)
    with pytest.raises(BrokenPipeError):
        cli.main(["info", "x.mcap"])
