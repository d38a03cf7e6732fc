"""Bad-input campaign (issue 14): every command × every kind of bad input.

Each case runs :func:`trotlab.cli.main` in-process and asserts: exit code 2, exactly one
stderr line, starting ``trotlab: error:`` (never twice), no traceback, and that nothing in
the campaign folder changed — every file hashed before and after, so an existing output
that a command was asked to write over (without ``--force``) is proven untouched, and no
``.partial`` or new file appeared. Cases stop before any long work; the inputs of the output
cases are valid, so each of them fails on its output.

The case ids are ``<category>/<command>/<what>``; the categories are the rows of the
campaign table in the issue's closing note (``test_campaign_covers_every_command`` checks
that every command that reads or writes a file has a case in each row that applies).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from trotlab.cli import EXIT_INPUT_ERROR, main

_RNG_SEED = 14  # the bad bytes are the same on every run


def _digest(root: Path) -> dict[str, str]:
    """Every file and folder under ``root``: sha256 of a file, ``"dir"`` for a folder."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def camp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The campaign folder: good logs, bad files of every kind, existing outputs."""
    d = tmp_path_factory.mktemp("campaign")
    log, est = d / "log.mcap", d / "est.mcap"
    assert main(["simulate", "calib_run", "--duration", "1", "-o", str(log)]) == 0
    assert main(["estimate", str(log), "-o", str(est), "--filter", "ekf,gyro"]) == 0
    good = est.read_bytes()
    rng = np.random.default_rng(_RNG_SEED)
    noise = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
    binary = b"\x7fELF\x02\x01\x01\x00" + bytes(56) + bytes(range(256)) * 16
    for suffix in (".mcap", ".toml", ".npz", ".hdf5", ".txt", ".mp4"):
        stem = suffix[1:]
        (d / f"random_{stem}{suffix}").write_bytes(noise)
        (d / f"binary_{stem}{suffix}").write_bytes(binary)
        (d / f"empty_{stem}{suffix}").write_bytes(b"")
        (d / f"folder_{stem}{suffix}").mkdir()
    (d / "cut.mcap").write_bytes(good[: len(good) * 6 // 10])  # a cut copy: incomplete
    damaged = bytearray(good)
    mid = len(good) // 2
    damaged[mid : mid + 16] = bytes(b ^ 0xFF for b in damaged[mid : mid + 16])
    (d / "damaged.mcap").write_bytes(bytes(damaged))
    (d / "text.txt").write_text("0.00 0 0 9.8 0 0 0\n0.01 0 0 9.8 0 0 0\n0.02 0 0 9.8 0 0 0\n")
    t = np.arange(0.0, 3.0, 0.01)  # 3 s standing still: a valid gyro-bias recording, so an
    np.savez(  # output case of calibrate fails on its output, not on its input
        d / "still.npz",
        t_s=t,
        accel_mps2=np.tile([0.0, 0.0, 9.81], (t.size, 1)) + rng.normal(0.0, 0.01, (t.size, 3)),
        gyro_rad_s=rng.normal(0.0, 1e-3, (t.size, 3)),
    )
    import h5py

    with h5py.File(d / "allnan.hdf5", "w") as f:  # a BROAD-shaped trial with only NaN
        f.attrs["sampling_rate"] = 286.0
        for name, tail in (("imu_gyr", 3), ("imu_acc", 3), ("imu_mag", 3), ("opt_pos", 3),
                           ("opt_quat", 4)):  # fmt: skip
            f.create_dataset(name, data=np.full((300, tail), np.nan))
        f.create_dataset("movement", data=np.ones(300, dtype=bool))
    (d / "spec.toml").write_text('estimators = ["gyro"]\n[factors]\nseed = [0, 1]\n')
    # Outputs of earlier runs that a command is asked to write over.
    for name in ("old.mcap", "old.npz", "old.toml", "old.mp4"):
        (d / name).write_bytes(b"an earlier output: " + name.encode())
    for name in ("stale.mcap", "stale.npz", "stale.toml", "stale.mp4"):
        (d / f"{name}.partial").write_bytes(b"what an interrupted run wrote")
    for name in ("olddemo", "oldrep"):
        (d / name).mkdir()
        (d / name / "report.md").write_text("an earlier report\n")
        (d / f"stale{name}.partial").mkdir()
        (d / f"stale{name}.partial" / "report.md").write_text("an interrupted report\n")
    return d


# What a bad file stands in for, by the slot's suffix.
_BAD_FILES = ("missing", "folder", "random", "binary", "empty")


def _bad(kind: str, suffix: str) -> str:
    stem = suffix[1:]
    return "{d}/none" + suffix if kind == "missing" else f"{{d}}/{kind}_{stem}{suffix}"


def _input_cases() -> list[tuple[str, str]]:
    """Bad files in every input slot: missing, a folder, random bytes, a binary, empty,
    and (for logs) a cut and a damaged copy; an MCAP log where a TOML is expected."""
    slots = {  # command/slot: (argv with {x} for the bad file, suffix, extra kinds)
        "simulate/config": ("simulate cheetah_run --duration 0.1 --config {x}", ".toml",
                            ("mcap",)),
        "simulate/imu-config": ("simulate cheetah_run -o {d}/new.mcap --imu-config {x}",
                                ".toml", ("mcap",)),
        "record/config": ("record --fake --fast --duration 0.2 -o {d}/new.mcap --config {x}",
                          ".toml", ("mcap",)),
        "info/log": ("info {x}", ".mcap", ()),
        "estimate/log": ("estimate {x} -o {d}/new.mcap", ".mcap", ("cut", "damaged", "text")),
        "evaluate/log": ("evaluate {x}", ".mcap", ("cut", "damaged", "text")),
        "calibrate/log": ("calibrate {x} --method gyro -o {d}/new.toml", ".mcap",
                          ("damaged",)),
        "calibrate/npz": ("calibrate {x} --method gyro -o {d}/new.toml", ".npz", ()),
        "calibrate/text": ("calibrate {x} --method gyro -o {d}/new.toml", ".txt", ()),
        "render/log": ("render {x} -o {d}/new.mp4", ".mcap", ("damaged",)),
        "broad/trial": ("broad {x}", ".hdf5", ("mcap", "allnan")),
        "sweep/spec": ("sweep {x} -o {d}/new", ".toml", ("mcap",)),
    }  # fmt: skip
    extra = {"mcap": "{d}/log.mcap", "cut": "{d}/cut.mcap", "damaged": "{d}/damaged.mcap",
             "text": "{d}/text.txt", "allnan": "{d}/allnan.hdf5"}  # fmt: skip
    cases = []
    for slot, (argv, suffix, more) in slots.items():
        kinds = [k for k in _BAD_FILES if not (k == "empty" and suffix == ".toml")]
        for kind in kinds:  # (an empty TOML is a valid one: no overrides)
            cases.append((f"input/{slot}/{kind}", argv.replace("{x}", _bad(kind, suffix))))
        for kind in more:
            cases.append((f"input/{slot}/{kind}", argv.replace("{x}", extra[kind])))
    return cases


def _output_cases() -> list[tuple[str, str]]:
    """Outputs that must not be written: an existing file or folder and an unfinished
    ``.partial`` (both without --force), a wrong suffix, a folder for a file (and the other
    way round), the input itself, a missing parent folder."""
    files = {  # command: (argv with {o} for the output, suffix)
        "simulate-mcap": ("simulate cheetah_run --duration 0.1 -o {o}", ".mcap"),
        "simulate-npz": ("simulate cheetah_run --duration 0.1 -o {o}", ".npz"),
        "estimate": ("estimate {d}/log.mcap -o {o}", ".mcap"),
        "calibrate": ("calibrate {d}/still.npz --method gyro -o {o}", ".toml"),
        "render": ("render {d}/est.mcap -o {o}", ".mp4"),
        "record": ("record --fake --fast --duration 0.2 -o {o}", ".mcap"),
        "tune": ("tune ekf --budget 2 -o {o}", ".toml"),
        "closed-loop": ("closed-loop push_run --duration 0.1 -o {o}", ".mcap"),
    }
    cases = []
    for cmd, (argv, suffix) in files.items():
        stem = suffix[1:]
        outs = {
            "existing": "{d}/old" + suffix,
            "unfinished-partial": "{d}/stale" + suffix,
            "wrong-suffix": "{d}/new.txt",
            "folder": "{d}/folder_" + stem + suffix,
            "no-parent": "{d}/none/new" + suffix,
        }
        for what, out in outs.items():
            cases.append((f"output/{cmd}/{what}", argv.replace("{o}", out)))
    for cmd, argv in {
        "estimate": "estimate {d}/est.mcap -o {d}/est.mcap",
        "calibrate": "calibrate {d}/random_toml.toml --method gyro -o {d}/random_toml.toml",
        "render": "render {d}/old.mp4 -o {d}/old.mp4",
    }.items():
        cases.append((f"output/{cmd}/is-input", argv))
    for cmd, argv in {
        "demo": "demo --duration 2 -o {o}",
        "reproduce": "reproduce --quick -o {o}",
        "sweep": "sweep {d}/spec.toml -o {o}",
        "closed-loop-report": "closed-loop report --seeds 0 -o {o}",
    }.items():
        old = "olddemo" if cmd == "demo" else "oldrep"
        outs = {
            "existing": "{d}/" + old,
            "unfinished-partial": "{d}/stale" + old,
            "file": "{d}/old.toml",
            "no-parent": "{d}/none/new",
        }
        for what, out in outs.items():
            cases.append((f"output/{cmd}/{what}", argv.replace("{o}", out)))
    return cases


_NUMBERS = [
    ("simulate", "simulate cheetah_run --duration {v}", ("-1", "nan", "inf", "1e12", "0")),
    ("simulate", "simulate cheetah_run --seed {v} --duration 0.1", ("-1", "1.5")),
    ("simulate", "simulate cheetah_run -o {d}/new.mcap --imu-rate {v}", ("-5", "nan", "0")),
    ("simulate", "simulate cheetah_run --sweep {v}", ("nan", "-2", "2,abc")),
    ("evaluate", "evaluate {d}/est.mcap --gait-hz {v}", ("-1", "nan", "inf")),
    ("evaluate", "evaluate {d}/est.mcap --skip-s {v}", ("-1", "nan", "1e9")),
    ("evaluate", "evaluate {d}/est.mcap --q-sm {v} 0 0 0", ("nan", "0")),
    ("calibrate", "calibrate {d}/text.txt --method a -o {d}/new.toml --rate-hz {v}",
     ("nan", "-1")),
    ("calibrate", "calibrate {d}/text.txt --method a -o {d}/new.toml --skip-rows {v}", ("-3",)),
    ("render", "render {d}/est.mcap -o {d}/new.mp4 --fps {v}", ("-1", "nan", "0")),
    ("render", "render {d}/est.mcap -o {d}/new.mp4 --height {v}", ("-5", "100000", "100")),
    ("render", "render {d}/est.mcap -o {d}/new.mp4 --seconds {v}", ("-1", "nan")),
    ("record", "record --fake --fast -o {d}/new.mcap --duration {v}", ("-1", "nan")),
    ("record", "record --fake --fast -o {d}/new.mcap --seed {v}", ("-1",)),
    ("record", "record --fake --fast -o {d}/new.mcap --rt-priority {v}", ("500", "-1")),
    ("demo", "demo -o {d}/new --duration {v}", ("-1", "nan", "1e9")),
    ("demo", "demo -o {d}/new --seed {v}", ("-1", "abc")),
    ("reproduce", "reproduce --quick -o {d}/new --seed {v}", ("-1", "abc")),
    ("bench-sim", "bench sim --duration {v}", ("-1", "nan")),
    ("bench-log", "bench log --duration {v}", ("nan",)),
    ("bench-ekf", "bench ekf --samples {v}", ("-1",)),
    ("bench-record", "bench record --rate {v}", ("1e9",)),
    ("sweep", "sweep {d}/spec.toml -o {d}/new --workers {v}", ("0", "-1", "abc")),
    ("sweep", "sweep {d}/spec.toml -o {d}/new --timeout {v}", ("-1", "nan", "0")),
    ("tune", "tune ekf -o {d}/new.toml --budget {v}", ("0", "-3", "1e12")),
    ("tune", "tune ekf -o {d}/new.toml --duration {v}", ("-1", "nan", "1e9")),
    ("tune", "tune ekf -o {d}/new.toml --train {v}", ("x", "-2", "3-1")),
    ("tune", "tune ekf -o {d}/new.toml --timeout {v}", ("nan",)),
    ("reproduce", "reproduce --quick -o {d}/new --seeds {v}", ("x", "5-2")),
    ("closed-loop", "closed-loop push_run --seed {v}", ("-1", "abc")),
    ("closed-loop", "closed-loop push_run --duration {v}", ("-1", "nan", "0", "1e9")),
    ("closed-loop", "closed-loop report -o {d}/new --seeds {v}", ("x", "5-2")),
]  # fmt: skip

_NAMES = [  # (command/what, argv)
    ("top/command", "nosuch"),
    ("top/bench-target", "bench nosuch"),
    ("simulate/scenario", "simulate nosuch_run --duration 0.1"),
    ("simulate/--imu", "simulate cheetah_run -o {d}/new.mcap --imu nosuch"),
    ("estimate/--filter", "estimate {d}/log.mcap -o {d}/new.mcap --filter nosuch"),
    ("estimate/--params", "estimate {d}/log.mcap -o {d}/new.mcap --params nosuch"),
    ("evaluate/--reference", "evaluate {d}/est.mcap --reference nosuch"),
    ("calibrate/--method", "calibrate {d}/text.txt --method z -o {d}/new.toml"),
    ("render/--estimate", "render {d}/est.mcap -o {d}/new.mp4 --estimate nosuch"),
    ("record/--imu-preset", "record --fake --fast -o {d}/new.mcap --imu-preset nosuch"),
    ("record/--scenario", "record --fake --fast -o {d}/new.mcap --scenario nosuch"),
    ("record/--config", "record --fake --fast -o {d}/new.mcap --config nosuch"),
    ("sweep/--scheduler", "sweep {d}/spec.toml -o {d}/new --scheduler localhost:1"),
    ("tune/--method", "tune ekf -o {d}/new.toml --method nosuch"),
    ("tune/--imu", "tune ekf -o {d}/new.toml --imu nosuch"),
    ("tune/--scenario", "tune ekf -o {d}/new.toml --scenario nosuch"),
    ("tune/filter", "tune nosuch -o {d}/new.toml"),
    ("closed-loop/scenario", "closed-loop nosuch"),
    ("closed-loop/--feedback", "closed-loop push_run --feedback nosuch"),
    ("closed-loop/--scenarios", "closed-loop report -o {d}/new --scenarios nosuch"),
]
# An option no command has (argparse: once the top-level parser's error, named now).
_UNKNOWN_OPTION = {
    "simulate": "simulate cheetah_run --bogus",
    "info": "info {d}/log.mcap --bogus",
    "estimate": "estimate {d}/log.mcap -o {d}/new.mcap --bogus",
    "evaluate": "evaluate {d}/est.mcap --bogus",
    "calibrate": "calibrate {d}/text.txt --method a -o {d}/new.toml --bogus",
    "broad": "broad {d}/allnan.hdf5 --bogus",
    "record": "record --fake -o {d}/new.mcap --bogus",
    "reproduce": "reproduce -o {d}/new --bogus",
    "demo": "demo -o {d}/new --bogus",
    "render": "render {d}/est.mcap --bogus",
    "bench": "bench ekf --bogus",
    "sweep": "sweep {d}/spec.toml -o {d}/new --bogus",
    "tune": "tune ekf -o {d}/new.toml --bogus",
    "closed-loop": "closed-loop push_run --bogus",
}


def _cases() -> list[tuple[str, str]]:
    cases = _input_cases() + _output_cases()
    for cmd, argv, values in _NUMBERS:
        option = argv.split("{v}")[0].split()[-1]
        cases += [(f"number/{cmd}/{option}={v}", argv.replace("{v}", v)) for v in values]
    cases += [(f"name/{what}", argv) for what, argv in _NAMES]
    cases += [(f"option/{cmd}/--bogus", argv) for cmd, argv in _UNKNOWN_OPTION.items()]
    return cases


CASES = _cases()


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse errors exit here (one line, see trotlab.cli)
        return int(exc.code or 0)


@pytest.mark.parametrize("argv", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_one_line_exit_2_nothing_changed(
    argv: str,
    camp: Path,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # anything written by mistake to the cwd is caught below
    args = [a.replace("{d}", str(camp)) for a in argv.split()]
    before = _digest(camp)
    capsys.readouterr()
    code = _run(args)
    _, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == EXIT_INPUT_ERROR, (code, err)
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    assert lines[0].startswith("trotlab: error: "), err
    assert not lines[0].startswith("trotlab: error: trotlab"), err  # the prefix once
    assert _digest(camp) == before  # nothing written, replaced or removed
    assert list(tmp_path.iterdir()) == []


def test_refusals_of_an_existing_output_name_force(
    camp: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every refusal of an existing output or of an unfinished .partial says how to
    replace it: the same --force everywhere."""
    refused = [c for c in CASES if c[0].endswith(("/existing", "/unfinished-partial"))]
    assert len(refused) == 24
    for _, argv in refused:
        capsys.readouterr()
        assert _run([a.replace("{d}", str(camp)) for a in argv.split()]) == EXIT_INPUT_ERROR
        assert "pass --force" in capsys.readouterr().err


def test_campaign_covers_every_command() -> None:
    """Each sub-command of the CLI has cases, and each row of the table is filled for the
    commands it applies to."""
    from trotlab.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    by_category: dict[str, set[str]] = {}
    assert len({c[0] for c in CASES}) == len(CASES)  # ids are unique
    for case_id, _ in CASES:
        category, command = case_id.split("/")[:2]
        # A command's own name, or the part before "-" of a case id ("bench-sim").
        name = command if command in sub.choices else command.split("-")[0]
        name = next((c for c in sub.choices if command.startswith(c + "-")), name)
        by_category.setdefault(category, set()).add(name)
    covered = set().union(*by_category.values())
    assert set(sub.choices) <= covered, set(sub.choices) - covered
    readers = {"simulate", "record", "info", "estimate", "evaluate", "calibrate", "render",
               "broad"}  # fmt: skip
    writers = {"simulate", "estimate", "calibrate", "render", "record", "demo", "reproduce",
               "sweep", "tune"}  # fmt: skip
    assert readers <= by_category["input"]
    assert writers <= by_category["output"]
    assert set(sub.choices) <= by_category["option"]
