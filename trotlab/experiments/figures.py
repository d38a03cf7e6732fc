"""PNG figures in the spirit of the 2012 report's Figures 3.5 and 6.3–6.10.

Each function takes plain arrays (time in s, angles in degrees, accelerations in m/s², speeds
in m/s), draws one figure with matplotlib's object API (``matplotlib.figure.Figure``, rendered
by Agg; no pyplot state, no display needed) and writes it to ``path``. The report's own
figures are lost, so these follow their captions (section numbers in each docstring).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

__all__ = [
    "plot_attitude",
    "plot_accel_axes",
    "plot_accel_filters",
    "plot_calibration",
    "plot_drift",
    "plot_orient_run",
    "plot_q_tuning",
    "plot_relative_rotation",
    "plot_speed",
]

_DPI = 110
_REF = {"color": "black", "lw": 1.4}
_IMU = {"color": "tab:red", "lw": 1.0}
_TRUTH = {"color": "tab:green", "lw": 1.0, "ls": "--"}
_LEGGED_COLOURS = ("tab:blue", "tab:purple", "tab:orange")


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def _finish(ax: Any, ylabel: str, ncol: int = 3) -> None:
    """Label, grid and legend of one panel (the shared look of every time-series figure)."""
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=ncol, loc="upper left")


def _a(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def plot_drift(
    path: str | Path,
    t_s: ArrayLike,
    chains_deg: Mapping[str, ArrayLike],
    slopes_deg_s: Mapping[str, Sequence[float]],
    title: str = "",
) -> Path:
    """Figure 6.3: roll and pitch of three chains with their least-squares drift lines.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        chains_deg: ``{chain: (N, 2) roll, pitch in degrees}`` for ``kalman_bias_corrected``,
            ``bias_corrected_only``, ``no_correction``.
        slopes_deg_s: ``{chain: (slope_roll, slope_pitch)}`` in °/s (drawn through the mean).
        title: figure title (run name).
    """
    t = _a(t_s)
    labels = {
        "kalman_bias_corrected": "Kalman + bias correction",
        "bias_corrected_only": "gyro integration, bias corrected",
        "no_correction": "gyro integration, no correction",
    }
    fig = Figure(figsize=(10, 7))
    axes = fig.subplots(3, 1, sharex=True)
    for ax, (chain, label) in zip(axes, labels.items(), strict=True):
        if chain not in chains_deg:
            ax.set_visible(False)
            continue
        ang = _a(chains_deg[chain])
        for k, (name, color) in enumerate((("roll", "tab:blue"), ("pitch", "tab:orange"))):
            ax.plot(t, ang[:, k], color=color, lw=0.9, label=name)
            slope = float(slopes_deg_s[chain][k])
            ok = np.isfinite(ang[:, k])
            c = np.mean(ang[ok, k]) - slope * np.mean(t[ok])
            ax.plot(
                t, slope * t + c, color=color, ls="--", lw=1.2, label=f"{name} fit {slope:+.3f} °/s"
            )
        ax.set_title(label, fontsize=10)
        _finish(ax, "angle (°)", ncol=4)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or "Drift with and without Kalman filter and bias correction (cf. Fig. 6.3)")
    return _save(fig, path)


def plot_q_tuning(
    path: str | Path,
    t_s: ArrayLike,
    ref_deg: ArrayLike,
    variants_deg: Mapping[str, ArrayLike],
    angle_name: str = "pitch",
) -> Path:
    """Figure 6.4: the same EKF with a small and a large gyro process noise against MoCap.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        ref_deg: (N,) reference angle (MoCap in the IMU frame), degrees.
        variants_deg: ``{label: (N,) angle}`` e.g. ``{"Q small": ..., "Q large": ...}``.
        angle_name: which angle is shown.
    """
    t = _a(t_s)
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, len(variants_deg), sharey=True, squeeze=False)[0]
    for ax, (label, ang) in zip(axes, variants_deg.items(), strict=True):
        ax.plot(t, _a(ref_deg), label="MoCap", **_REF)
        ax.plot(t, _a(ang), label="EKF", **_IMU)
        d = _a(ang) - _a(ref_deg)
        rms = float(np.sqrt(np.nanmean(d**2))) if np.any(np.isfinite(d)) else float("nan")
        ax.set_title(f"{label}: RMSE {rms:.2f}°", fontsize=10)
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel(f"{angle_name} (°)")
    fig.suptitle("Effect of the process noise Q on the attitude EKF (cf. Fig. 6.4)")
    return _save(fig, path)


def plot_orient_run(
    path: str | Path,
    t_s: ArrayLike,
    ref_deg: ArrayLike,
    ekf_deg: ArrayLike,
    gyro_deg: ArrayLike,
    truth_deg: ArrayLike | None = None,
) -> Path:
    """Figure 6.5: roll and pitch of EKF, MoCap and gyro-only on orient_run, with errors.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        ref_deg: (N, 2) MoCap roll, pitch in the IMU frame, degrees.
        ekf_deg: (N, 2) EKF roll, pitch, degrees.
        gyro_deg: (N, 2) gyro-only roll, pitch, degrees.
        truth_deg: optional (N, 2) simulator truth.
    """
    t = _a(t_s)
    ref, ekf, gyro = _a(ref_deg), _a(ekf_deg), _a(gyro_deg)
    fig = Figure(figsize=(10, 7))
    axes = fig.subplots(2, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("roll", "pitch"), strict=True)):
        ax.plot(t, ref[:, k], label="MoCap", **_REF)
        ax.plot(t, ekf[:, k], color="tab:blue", lw=1.0, label="EKF")
        ax.plot(t, gyro[:, k], color="tab:gray", lw=1.0, ls="--", label="gyro only")
        if truth_deg is not None:
            ax.plot(t, _a(truth_deg)[:, k], label="truth", **_TRUTH)
        ax.plot(t, np.abs(ekf[:, k] - ref[:, k]), color="tab:olive", lw=0.8, label="|EKF − MoCap|")
        ax.plot(
            t,
            np.abs(gyro[:, k] - ref[:, k]),
            color="tab:olive",
            lw=0.8,
            ls=":",
            label="|gyro − MoCap|",
        )
        _finish(ax, f"{name} (°)")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("orient_run: EKF vs MoCap vs gyro alone (cf. Fig. 6.5)")
    return _save(fig, path)


def plot_relative_rotation(
    path: str | Path,
    t_s: ArrayLike,
    imu_deg: ArrayLike,
    mocap_before_deg: ArrayLike,
    mocap_after_deg: ArrayLike,
) -> Path:
    """Figure 6.6: roll/pitch of a cheetah_run before and after the MoCap→IMU rotation.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        imu_deg: (N, 2) IMU (EKF) roll and pitch, degrees.
        mocap_before_deg: (N, 2) MoCap roll, pitch of its own rigid-body frame.
        mocap_after_deg: (N, 2) MoCap roll, pitch after the relative rotation (IMU frame).
    """
    t = _a(t_s)
    fig = Figure(figsize=(10, 6))
    axes = fig.subplots(2, 2, sharex=True)
    for col, (label, mocap) in enumerate(
        (("BEFORE", mocap_before_deg), ("AFTER", mocap_after_deg))
    ):
        for k, name in enumerate(("roll", "pitch")):
            ax = axes[k, col]
            ax.plot(t, _a(mocap)[:, k], label="MoCap", **_REF)
            ax.plot(t, _a(imu_deg)[:, k], label="IMU (EKF)", **_IMU)
            ax.set_title(f"{label}: {name}", fontsize=10)
            ax.set_ylabel(f"{name} (°)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Relative rotation MoCap → IMU applied to a cheetah_run (cf. Fig. 6.6)")
    return _save(fig, path)


def plot_accel_filters(
    path: str | Path,
    t_s: ArrayLike,
    mocap_mps2: ArrayLike,
    signals_mps2: Mapping[str, ArrayLike],
    truth_mps2: ArrayLike | None = None,
    ref_label: str = "MoCap",
) -> Path:
    """Figure 6.7: forward (Y) acceleration, MoCap vs the raw IMU and each filter.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        mocap_mps2: (N,) reference from MoCap, m/s².
        signals_mps2: ``{label: (N,)}`` raw and filtered IMU signals (up to 4 panels).
        truth_mps2: optional (N,) simulator truth.
        ref_label: legend label of the reference.
    """
    t = _a(t_s)
    n = len(signals_mps2)
    fig = Figure(figsize=(10, 2.3 * n + 0.6))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, sig) in zip(axes, signals_mps2.items(), strict=True):
        ax.plot(t, _a(mocap_mps2), label=ref_label, **_REF)
        if truth_mps2 is not None:
            ax.plot(t, _a(truth_mps2), label="truth", **_TRUTH)
        ax.plot(t, _a(sig), label=label, **_IMU)
        ax.set_title(label, fontsize=10)
        _finish(ax, "m/s²")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(
        f"Forward (Y) acceleration: {ref_label} and IMU with different filters (cf. Fig. 6.7)"
    )
    return _save(fig, path)


def plot_accel_axes(
    path: str | Path,
    t_s: ArrayLike,
    ref_mps2: ArrayLike,
    imu_mps2: ArrayLike,
    truth_mps2: ArrayLike | None = None,
) -> Path:
    """Figure 6.8: unfiltered IMU vs reference on the Y (forward) and Z (up) axes.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        ref_mps2: (N, 2) MoCap reference Y and Z, m/s².
        imu_mps2: (N, 2) gravity-compensated IMU Y and Z, m/s².
        truth_mps2: optional (N, 2) truth Y and Z.
    """
    t = _a(t_s)
    fig = Figure(figsize=(10, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("Y (forward)", "Z (up)"), strict=True)):
        ax.plot(t, _a(ref_mps2)[:, k], label="MoCap", **_REF)
        if truth_mps2 is not None:
            ax.plot(t, _a(truth_mps2)[:, k], label="truth", **_TRUTH)
        ax.plot(t, _a(imu_mps2)[:, k], label="IMU, unfiltered", **_IMU)
        ax.set_title(f"{name} axis", fontsize=10)
        _finish(ax, "m/s²")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Reference vs unfiltered IMU acceleration per axis (cf. Fig. 6.8)")
    return _save(fig, path)


def plot_speed(
    path: str | Path,
    t_s: ArrayLike,
    imu_mps: ArrayLike,
    mocap_mps: ArrayLike | None,
    truth_mps: ArrayLike | None = None,
) -> Path:
    """Figure 6.9: forward speed integrated from the filtered IMU acceleration vs MoCap.

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        imu_mps: (N,) integrated IMU speed, m/s.
        mocap_mps: (N,) MoCap speed, m/s, or None.
        truth_mps: optional (N,) true speed.
    """
    t = _a(t_s)
    fig = Figure(figsize=(10, 3.8))
    ax = fig.subplots()
    if mocap_mps is not None:
        ax.plot(t, _a(mocap_mps), label="MoCap", **_REF)
    if truth_mps is not None:
        ax.plot(t, _a(truth_mps), label="truth", **_TRUTH)
    ax.plot(t, _a(imu_mps), label="IMU, integrated", **_IMU)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forward speed (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ref = "MoCap" if mocap_mps is not None else "truth"
    fig.suptitle(f"Speed by integration of the filtered acceleration vs {ref} (cf. Fig. 6.9)")
    return _save(fig, path)


def plot_speed_beyond(
    path: str | Path,
    t_s: ArrayLike,
    integrated_mps: ArrayLike,
    truth: tuple[ArrayLike, ArrayLike],
    legged: Mapping[str, tuple[ArrayLike, ArrayLike]],
) -> Path:
    """Figure 6.9 beyond the report: the integrated speed and the legged filters' vs truth.

    Args:
        path: output PNG.
        t_s: (N,) IMU stamps, s; ``integrated_mps`` (N,) the report's speed at them, m/s.
        truth: (times, forward speeds) of the true trunk, s and m/s.
        legged: name → (times (M,), forward speeds (M,)) of each legged filter.
    """
    t = _a(t_s)
    fig = Figure(figsize=(10, 3.8))
    ax = fig.subplots()
    ax.plot(_a(truth[0]), _a(truth[1]), label="truth (trunk)", **_TRUTH)
    ax.plot(t, _a(integrated_mps), label="report: IMU, integrated", **_IMU)
    for i, (name, (tl, v)) in enumerate(legged.items()):
        ax.plot(_a(tl), _a(v), label=name, lw=1.0, color=_LEGGED_COLOURS[i % len(_LEGGED_COLOURS)])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forward speed (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Forward speed: the report's integration and the legged-inertial filter")
    return _save(fig, path)


def plot_calibration(
    path: str | Path,
    residuals_mps2: Mapping[str, ArrayLike],
) -> Path:
    """Figure 3.5: remaining accelerometer bias per static measurement and method.

    Args:
        path: output PNG.
        residuals_mps2: ``{method: (M, 3) residual per measurement and axis}``, m/s².
    """
    fig = Figure(figsize=(10, 3.6))
    axes = fig.subplots(1, 3, sharey=True)
    colors = {"none": "tab:red", "A": "black", "B": "tab:green", "C": "tab:blue"}
    for k, ax in enumerate(axes):
        for method, res in residuals_mps2.items():
            r = _a(res)
            ax.plot(
                np.arange(1, len(r) + 1),
                r[:, k],
                marker="o",
                ms=3,
                lw=0.8,
                color=colors.get(method),
                label="raw" if method == "none" else f"method {method}",
            )
        ax.axhline(0.0, color="gray", lw=0.6)
        ax.set_title(f"{'XYZ'[k]} axis", fontsize=10)
        ax.set_xlabel("measurement")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("remaining bias (m/s²)")
    axes[-1].legend(fontsize=7)
    fig.suptitle("Remaining accelerometer bias per calibration method (cf. Fig. 3.5)")
    return _save(fig, path)


def plot_attitude(
    path: str | Path,
    t_s: ArrayLike,
    series_deg: Mapping[str, ArrayLike],
    title: str,
    ref: str | None = None,
) -> Path:
    """Roll and pitch of several estimates (one panel each).

    Args:
        path: output PNG.
        t_s: (N,) time, s.
        series_deg: ``{label: (N, 2) roll, pitch in degrees}``.
        title: figure title.
        ref: label of the reference series (drawn in black).
    """
    t = _a(t_s)
    fig = Figure(figsize=(10, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    colors = iter(("tab:blue", "tab:gray", "tab:orange", "tab:purple"))
    styles = {
        label: (_REF if label == ref else {"color": next(colors), "lw": 1.0})
        for label in series_deg
    }
    for k, (ax, name) in enumerate(zip(axes, ("roll", "pitch"), strict=True)):
        for label, ang in series_deg.items():
            ax.plot(t, _a(ang)[:, k], label=label, **styles[label])
        _finish(ax, f"{name} (°)", ncol=len(series_deg))
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return _save(fig, path)
