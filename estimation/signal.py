"""Shared signal helpers: one Butterworth low-pass, one gap-filling policy.

Every package that low-passes a sampled signal or bridges missing samples uses these two
functions, so "the same filter" means the same numbers everywhere (``trotlab evaluate`` and
``trotlab reproduce`` build their MoCap references through :func:`butter_lowpass`).

Gap filling (:func:`fill_gaps`)
    A *row* is missing when any of its components is not finite (a dropped read loses the whole
    sample). Two ways to bridge it, each for one kind of consumer:

    - ``"linear"`` — per column, linear interpolation between the neighbouring good rows;
      the edges repeat the first/last good row. For offline analysis: zero-phase filters,
      references, resampling, where the future sample is known.
    - ``"hold"`` — the last good row is repeated (rows before the first good row take the
      first good row). What a causal consumer would have had at that instant: baselines
      that take no flags, real-time filters.

    If no row is good the input is returned unchanged (still non-finite), so the consumer's
    output is non-finite too rather than silently zero.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from .errors import InputError

__all__ = ["GapPolicy", "butter_lowpass", "fill_gaps", "good_rows"]

FloatArray = NDArray[np.float64]
GapPolicy = Literal["linear", "hold"]


def good_rows(x: ArrayLike) -> NDArray[np.bool_]:
    """(N,) True where every component of row k of ``x`` ((N,) or (N, D)) is finite."""
    a = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(a)
    return ok if a.ndim == 1 else np.all(ok.reshape(a.shape[0], -1), axis=1)


def fill_gaps(x: ArrayLike, policy: GapPolicy = "linear") -> FloatArray:
    """Copy of ``x`` ((N,) or (N, D)) with its missing rows bridged (see the module docstring).

    Args:
        x: samples along axis 0.
        policy: ``"linear"`` (offline) or ``"hold"`` (causal).

    Returns:
        A new float64 array of the same shape (the input is never modified).
    """
    a = np.array(x, dtype=np.float64)
    ok = good_rows(a)
    if ok.all() or not ok.any():
        return a
    if policy == "hold":
        idx = np.where(ok, np.arange(len(a)), -1)
        np.maximum.accumulate(idx, out=idx)
        idx[idx < 0] = int(np.argmax(ok))
        return a[idx]
    if policy != "linear":
        raise InputError(f"unknown gap policy {policy!r}", "fill_gaps", "use 'linear' or 'hold'")
    k = np.arange(len(a), dtype=np.float64)
    flat = a.reshape(len(a), -1)
    for j in range(flat.shape[1]):
        flat[~ok, j] = np.interp(k[~ok], k[ok], flat[ok, j])
    return flat.reshape(a.shape)


def butter_lowpass(
    x: ArrayLike,
    fs_hz: float,
    cutoff_hz: float,
    order: int = 4,
    *,
    zero_phase: bool = True,
    where: str = "butter_lowpass",
) -> FloatArray:
    """Butterworth low-pass along axis 0, in second-order sections.

    Args:
        x: (N,) or (N, D) signal without gaps (bridge them first with :func:`fill_gaps`).
        fs_hz: sample rate, Hz.
        cutoff_hz: −3 dB frequency of the filter itself, Hz, in (0, fs/2).
        order: filter order.
        zero_phase: forward-backward (:func:`scipy.signal.sosfiltfilt`: no delay, squared
            magnitude response) if True; else causal (:func:`scipy.signal.sosfilt`, delayed,
            usable in real time) started at steady state on the first sample.
        where: named in the error when ``cutoff_hz`` is out of range.

    Returns:
        The filtered signal, same shape. A signal too short for the forward-backward padding
        is filtered with the padding it allows.

    Raises:
        InputError: ``cutoff_hz`` outside (0, fs/2).
    """
    xa = np.asarray(x, dtype=np.float64)
    if not 0.0 < cutoff_hz < 0.5 * fs_hz:
        raise InputError(
            f"cut-off {cutoff_hz:g} Hz must lie in (0, fs/2 = {0.5 * fs_hz:g} Hz)", where
        )
    sos = signal.butter(order, cutoff_hz, fs=fs_hz, output="sos")
    if zero_phase:
        padlen = max(min(3 * (2 * len(sos) + 1), xa.shape[0] - 1), 0)
        if xa.ndim != 2 or xa.shape[1] < 2:
            return signal.sosfiltfilt(sos, xa, axis=0, padlen=padlen)
        # One column at a time: the same numbers (each column is filtered on its own either
        # way) with a fifth of the temporaries on a long (N, D) signal.
        out = np.empty(xa.shape)
        for i in range(xa.shape[1]):
            out[:, i] = signal.sosfiltfilt(sos, xa[:, i], padlen=padlen)
        return out
    zi = signal.sosfilt_zi(sos)
    zi = zi.reshape(zi.shape + (1,) * (xa.ndim - 1)) * xa[:1]
    return signal.sosfilt(sos, xa, axis=0, zi=zi)[0]
