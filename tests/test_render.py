"""``trotlab render``: a very short headless render of a small log."""

from __future__ import annotations

import importlib.util
import os
import subprocess

import numpy as np
import pytest

from estimation.conventions import quat_from_rotvec, quat_mul
from estimation.logio import LogWriter
from trotlab.cli import main

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="module")
def small_log(tmp_path_factory) -> str:
    from sim.scenarios import run_scenario

    res = run_scenario("cheetah_run", seed=2, duration_s=0.6)
    truth = res.truth
    t = truth.t_s[::20]
    q_est = quat_mul(truth.q_ws[::20], quat_from_rotvec(np.array([0.05, -0.03, 0.4])))
    path = tmp_path_factory.mktemp("render") / "small.mcap"
    with LogWriter(path, metadata={"scenario": "cheetah_run", "seed": 2}) as w:
        w.write_truth_series(truth)
        w.write_estimate_series("ekf", t, q_est)
    return str(path)


def _need_video_and_gl() -> None:
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        pytest.skip("imageio-ffmpeg (the 'video' extra) is not installed")
    import mujoco

    from sim.world import World

    try:
        mujoco.Renderer(World().model, 64, 64).close()
    except Exception as exc:  # no GL context on this machine (e.g. MUJOCO_GL not usable)
        pytest.skip(f"headless MuJoCo rendering unavailable: {exc}")


def test_render_few_frames(small_log: str, tmp_path, capsys) -> None:
    _need_video_and_gl()
    import imageio_ffmpeg

    out = tmp_path / "trot.mp4"
    code = main(["render", small_log, "-o", str(out), "--fps", "10", "--seconds", "0.35",
                 "--height", "128"])  # fmt: skip
    assert code == 0
    assert "ghost = /estimate/ekf" in capsys.readouterr().out
    # Decode with the ffmpeg binary in one subprocess.run: imageio-ffmpeg's frame readers
    # leave the process's pipes to the garbage collector (an unraisable ResourceWarning).
    raw = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(out), "-f", "rawvideo",
         "-pix_fmt", "rgb24", "-"],
        capture_output=True,
        check=True,
    ).stdout  # fmt: skip
    frames = np.frombuffer(raw, dtype=np.uint8).reshape(-1, 128, 320, 3)
    assert len(frames) == 4
    assert frames[0].shape == (128, 320, 3)
    # The left half is a rendered scene (not blank), the right half the plot (mostly white).
    left, right = frames[1][:, :160], frames[1][:, 160:]
    assert left.std() > 10.0 and right.mean() > 180.0


def test_render_errors_are_one_line(small_log: str, tmp_path, capsys) -> None:
    assert main(["render", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "x.mp4")]) == 2
    assert "log file not found" in capsys.readouterr().err
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        pytest.skip("imageio-ffmpeg is not installed")
    assert main(["render", small_log, "-o", str(tmp_path / "x.mp4"), "--estimate", "vqf"]) == 2
    assert "no estimate 'vqf'" in capsys.readouterr().err


@pytest.mark.parametrize("seconds", ["nan", "-1", "0"])
def test_render_bad_seconds_is_a_one_line_error(
    small_log: str, tmp_path, capsys, seconds: str
) -> None:
    out = tmp_path / "x.mp4"
    assert main(["render", small_log, "-o", str(out), "--seconds", seconds]) == 2
    err = capsys.readouterr().err
    assert "--seconds" in err and "Traceback" not in err
    assert not out.exists()


def test_render_without_gl_is_a_one_line_error_and_writes_nothing(
    small_log: str, tmp_path, capsys, monkeypatch
) -> None:
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        pytest.skip("imageio-ffmpeg (the 'video' extra) is not installed")
    import mujoco

    def no_context(*args, **kwargs):
        raise mujoco.FatalError("gladLoadGL error")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    out = tmp_path / "trot.mp4"
    code = main(["render", small_log, "-o", str(out), "--seconds", "0.2", "--height", "128"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("trotlab: error: MUJOCO_GL=")
    assert "headless MuJoCo renderer" in err[0]
    assert not out.exists()


def test_importing_sim_render_leaves_mujoco_gl_alone() -> None:
    """MuJoCo picks its GL backend at import: only the render command may choose it."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    code = "import os, sim.render, trotlab.experiments.render; print(os.environ.get('MUJOCO_GL'))"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "None"
