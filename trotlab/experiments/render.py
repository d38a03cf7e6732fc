"""``trotlab render``: a log's trot as a video, the estimate beside the truth.

Each video frame has two halves:

* left, the Cheetah-cub replayed from the log's truth with a translucent red ghost trunk at the
  estimated attitude (:class:`sim.render.Replay`, headless MuJoCo);
* right, the roll and pitch of truth and estimate over the whole run with a cursor at the
  frame's time (drawn once with matplotlib, the cursor is painted per frame).

Frames go to an mp4 through ``imageio-ffmpeg`` (the ``video`` extra, with ``imageio``),
written as ``<name>.partial`` and renamed when complete; without the extra the call fails with
a one-line :class:`InputError`. ``MUJOCO_GL`` must be set (e.g. ``egl``) before MuJoCo is
first imported on a machine without a display.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from estimation.alignment import slerp
from estimation.conventions import Q_IDENTITY
from estimation.errors import InputError
from estimation.evaluation import body_angles_deg
from estimation.logio import read_log
from estimation.outputs import atomic_file
from estimation.types import TruthSeries
from sim.render import Replay, ghost_quat
from sim.variant_spec import VARIANTS, ModelVariant, variant_preset

__all__ = ["RenderResult", "render_log", "run_variant"]

FloatArray = NDArray[np.float64]
_CURSOR_RGB = (30, 120, 220)
_PLOT_POINTS = 2000  # Most truth samples drawn in the plot panel.
_DPI = 100


@dataclass(frozen=True)
class RenderResult:
    """What was rendered.

    Attributes:
        path: the mp4 written.
        frames: number of frames.
        fps: frame rate, Hz.
        size: (width, height) of a frame, pixels.
        estimate: name of the estimate shown (``/estimate/<name>``), or None.
    """

    path: Path
    frames: int
    fps: float
    size: tuple[int, int]
    estimate: str | None


@dataclass(frozen=True)
class _Panel:
    """The plot half: an RGB image, a time → pixel column map and the rows of the axes."""

    image: NDArray[np.uint8]
    column: Callable[[float], int]
    rows: tuple[int, int]

    def at(self, t_s: float) -> NDArray[np.uint8]:
        """The panel with the cursor at ``t_s``."""
        img = self.image.copy()
        x = self.column(t_s)
        if 0 <= x < img.shape[1]:
            img[self.rows[0] : self.rows[1], max(x - 1, 0) : x + 1] = _CURSOR_RGB
        return img


def _require_video() -> None:
    for mod in ("imageio", "imageio_ffmpeg"):
        if importlib.util.find_spec(mod) is None:
            raise InputError(
                f"video export needs the '{mod}' package, which is not installed",
                where="video export",
                fix="pip install 'trotlab[video]'",
            )


def _panel(
    width: int,
    height: int,
    t_s: FloatArray,
    truth_deg: FloatArray,
    est_deg: FloatArray | None,
    est_name: str | None,
) -> _Panel:
    """Roll/pitch of truth and estimate over the run, drawn once."""
    fig = Figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("roll", "pitch"), strict=True)):
        ax.plot(t_s, truth_deg[:, k], color="black", lw=1.2, label="truth")
        if est_deg is not None:
            ax.plot(t_s, est_deg[:, k], color="tab:red", lw=1.0, label=est_name or "estimate")
        ax.set_ylabel(f"{name} (°)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.set_xlim(float(t_s[0]), float(t_s[-1]))
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)", fontsize=8)
    fig.tight_layout()
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
    trans = axes[0].transData
    h = img.shape[0]
    top = h - int(axes[0].get_window_extent().y1)
    bottom = h - int(axes[1].get_window_extent().y0)

    def column(t: float) -> int:
        return int(round(trans.transform((t, 0.0))[0]))

    return _Panel(img, column, (max(top, 0), min(bottom, h)))


def _check(fps: float, height: int, log_path: Path) -> None:
    if not (math.isfinite(fps) and 1.0 <= fps <= 120.0):
        raise InputError(f"fps must be in [1, 120], got {fps!r}", where="render fps")
    if height < 64 or height % 16:
        raise InputError(
            f"height must be a multiple of 16 ≥ 64, got {height}", where="render height"
        )
    if not log_path.is_file():
        raise InputError("log file not found", where=str(log_path))


def run_variant(metadata: dict[str, Any]) -> ModelVariant | None:
    """The model a log's run used, from its ``trotlab.run`` record: a closed-loop run's
    scenario robot (its terrain rebuilt from the scenario and seed), a named variant, or None
    (the shipped scene, also for a log whose variant is not known here)."""
    run = metadata.get("trotlab.run") or {}
    record = run.get("closed_loop")
    if isinstance(record, dict) and "scenario" in record and "seed" in record:
        from sim.closed_loop.scenarios import get_cl_scenario

        try:
            spec = get_cl_scenario(str(record["scenario"]))
            return spec.variant(int(record["seed"]), record.get("imu_mount"))
        except (InputError, ValueError, TypeError):
            return None
    name = (run.get("model_variant") or {}).get("name") if isinstance(run, dict) else None
    if isinstance(name, str) and name in VARIANTS:
        return variant_preset(name)
    return None


def _load(
    src: Path, estimate: str | None
) -> tuple[TruthSeries, Any, str | None, ModelVariant | None]:
    """The log's truth, the estimate to show (``ekf`` by default, else the first), its name,
    and the run's model variant (:func:`run_variant`)."""
    log = read_log(src)
    truth = log.truth
    if truth is None or len(truth) < 2:
        raise InputError(
            "log has no ground truth to replay",
            where=str(src),
            fix="render a simulated log (one with /truth)",
        )
    names = list(log.estimates)
    if estimate is None:
        estimate = "ekf" if "ekf" in names else (names[0] if names else None)
    elif estimate not in names:
        raise InputError(
            f"log has no estimate '{estimate}'",
            where=str(src),
            fix=f"available: {', '.join(names) or 'none'}",
        )
    est = log.estimates[estimate] if estimate else None
    return truth, est, estimate, run_variant(log.metadata)


def _ghost_track(truth: TruthSeries, est: Any) -> FloatArray:
    """(N, 4) ghost body attitude at every truth sample."""
    ok = np.all(np.isfinite(est.q), axis=1)
    t_e = est.t_s[ok]
    q_est = slerp(t_e, est.q[ok], np.clip(truth.t_s, t_e[0], t_e[-1]))
    return ghost_quat(q_est, truth.q_wb)


def _frame_rows(
    truth: TruthSeries, fps: float, max_seconds: float | None
) -> tuple[FloatArray, NDArray[np.intp]]:
    """Frame times and the index of the truth row shown in each frame."""
    t = truth.t_s
    t_end = float(t[-1]) if max_seconds is None else float(t[0]) + float(max_seconds)
    t_frames = np.arange(float(t[0]), min(t_end, float(t[-1])), 1.0 / fps)
    if len(t_frames) < 1:
        raise InputError("nothing to render in the requested time span", where="render")
    return t_frames, np.clip(np.searchsorted(t, t_frames), 0, len(t) - 1)


def _mp4_writer(path: Path, size: tuple[int, int], fps: float) -> Any:
    """imageio-ffmpeg's frame writer (a generator: ``send`` RGB frames, ``close`` to finish)
    for an H.264 mp4 at ``path``; the container is named because ``path`` ends in
    ``.partial``."""
    import imageio_ffmpeg  # the optional 'video' extra, checked by _require_video

    writer = imageio_ffmpeg.write_frames(
        str(path),
        size,
        fps=fps,
        codec="libx264",
        quality=5,
        macro_block_size=16,
        ffmpeg_log_level="quiet",
        output_params=["-f", "mp4"],
    )
    writer.send(None)  # start ffmpeg
    return writer


def render_log(
    log_path: str | Path,
    out_path: str | Path,
    *,
    fps: float = 30.0,
    height: int = 384,
    estimate: str | None = None,
    max_seconds: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    overwrite: bool = False,
) -> RenderResult:
    """Render a log's trot to an mp4.

    Args:
        log_path: MCAP log with ``/truth/block`` and, optionally, ``/estimate/<name>``.
        out_path: mp4 file to write.
        fps: video frame rate, Hz (1 to 120).
        height: frame height, pixels (multiple of 16 ≥ 64; each half is ``1.25 × height``
            wide).
        estimate: which estimate to draw as the ghost (default: ``ekf`` if present, else the
            first one, else none).
        max_seconds: render only the first seconds of the log.
        progress: ``progress(done, total)`` after each frame.
        overwrite: replace an existing ``out_path`` (and an unfinished ``.partial``).

    The video is written to ``<out_path>.partial`` and renamed when the last frame is in
    (:func:`estimation.outputs.atomic_file`): an interrupted render leaves an older video
    untouched.

    Raises:
        InputError: missing video packages, unreadable log, a log without truth, an unknown
            estimate name, bad numbers, no OpenGL context, or an existing output without
            ``overwrite``.
    """
    _require_video()
    src = Path(log_path)
    _check(fps, height, src)
    truth, est, name, variant = _load(src, estimate)
    t_frames, idx = _frame_rows(truth, fps, max_seconds)
    ghost_all = _ghost_track(truth, est) if est is not None else None
    width = int(round(1.25 * height / 16.0)) * 16
    shown = np.flatnonzero(truth.t_s <= t_frames[-1] + 1.0 / fps)
    shown = shown[:: max(1, len(shown) // _PLOT_POINTS)]
    est_deg = None if ghost_all is None else body_angles_deg(ghost_all, Q_IDENTITY)[shown, :2]
    truth_deg = body_angles_deg(truth.q_wb, Q_IDENTITY)[shown, :2]
    panel = _panel(width, height, truth.t_s[shown], truth_deg, est_deg, name)
    replay = Replay(width, height, variant)  # first: without an OpenGL context no video file
    out = Path(out_path)
    try:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot write the video ({exc})", where=str(out)) from None
        with atomic_file(out, overwrite=overwrite) as partial:
            try:
                writer = _mp4_writer(partial, (2 * width, height), fps)
            except OSError as exc:
                raise InputError(f"cannot write the video ({exc})", where=str(out)) from None
            try:
                for n, k in enumerate(idx):
                    ghost = ghost_all[k] if ghost_all is not None else None
                    left = replay.frame(truth, int(k), ghost)
                    frame = np.concatenate([left, panel.at(float(truth.t_s[k]))], axis=1)
                    writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
                    if progress is not None:
                        progress(n + 1, len(idx))
            finally:
                writer.close()  # ffmpeg finishes the file (also after an interruption)
    finally:
        replay.close()
    return RenderResult(out, len(idx), float(fps), (2 * width, height), name)


def render_frame(
    log_path: str | Path,
    out_path: str | Path,
    *,
    at_s: float | None = None,
    height: int = 384,
    estimate: str | None = None,
    overwrite: bool = False,
) -> RenderResult:
    """One frame of :func:`render_log` as a PNG: the replay at ``at_s`` (default: mid-log)
    beside the roll/pitch panel of the whole log, its cursor at ``at_s``.

    Raises:
        InputError: as :func:`render_log`, or ``at_s`` outside the log's truth.
    """
    src = Path(log_path)
    _check(30.0, height, src)
    truth, est, name, variant = _load(src, estimate)
    t0, t1 = float(truth.t_s[0]), float(truth.t_s[-1])
    t = 0.5 * (t0 + t1) if at_s is None else float(at_s)
    if not (math.isfinite(t) and t0 <= t <= t1):
        raise InputError(f"{t:g} s is outside the log's truth ({t0:g}–{t1:g} s)", "at_s")
    k = int(np.clip(np.searchsorted(truth.t_s, t), 0, len(truth.t_s) - 1))
    ghost_all = _ghost_track(truth, est) if est is not None else None
    width = int(round(1.25 * height / 16.0)) * 16
    shown = np.arange(0, len(truth.t_s), max(1, len(truth.t_s) // _PLOT_POINTS))
    est_deg = None if ghost_all is None else body_angles_deg(ghost_all, Q_IDENTITY)[shown, :2]
    truth_deg = body_angles_deg(truth.q_wb, Q_IDENTITY)[shown, :2]
    panel = _panel(width, height, truth.t_s[shown], truth_deg, est_deg, name)
    replay = Replay(width, height, variant)
    try:
        left = replay.frame(truth, k, ghost_all[k] if ghost_all is not None else None)
    finally:
        replay.close()
    frame = np.ascontiguousarray(
        np.concatenate([left, panel.at(float(truth.t_s[k]))], axis=1), dtype=np.uint8
    )
    out = Path(out_path)
    with atomic_file(out, overwrite=overwrite) as partial:
        fig = Figure(figsize=(frame.shape[1] / _DPI, frame.shape[0] / _DPI), dpi=_DPI)
        fig.figimage(frame)
        FigureCanvasAgg(fig).print_png(str(partial))
    return RenderResult(out, 1, 0.0, (frame.shape[1], frame.shape[0]), name)
