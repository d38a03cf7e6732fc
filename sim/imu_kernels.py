"""Compiled inner loops of the simulated IMU chain (:mod:`sim.imu_chain`).

The in-loop IMU (:mod:`sim.imu_stream`) runs the chain a control period at a time, a few rows
per call, where NumPy's cost per call would exceed the physics'. These kernels do the two
row-by-row stages — the chip's low-pass, and a chip sample from the truth (interpolation, the
error model, quantisation) — and the offline chain calls the same kernels on the whole record,
so both paths give the same numbers by construction. Each kernel performs, per element, the
floating-point operations of its NumPy description in the same order (checked against it in
``tests/test_imu_stream.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["chip_rows", "sos_rows"]

FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def sos_rows(sos: FloatArray, x: FloatArray, zi: FloatArray, y: FloatArray) -> None:
    """Second-order sections down the rows of ``x`` (n, c) into ``y``, state ``zi`` (s, 2, c)
    updated in place: transposed direct form II, the recursion of
    :func:`scipy.signal.sosfilt` (normalised sections, ``a0 = 1``)."""
    n, c = x.shape
    for j in range(c):
        for k in range(n):
            v = x[k, j]
            for i in range(sos.shape[0]):
                out = sos[i, 0] * v + zi[i, 0, j]
                zi[i, 0, j] = sos[i, 1] * v - sos[i, 4] * out + zi[i, 1, j]
                zi[i, 1, j] = sos[i, 2] * v - sos[i, 5] * out
                v = out
            y[k, j] = v


@numba.njit(cache=True, inline="always")
def _bracket(t_src: FloatArray, t: float) -> int:
    """Index ``j`` with ``t_src[j] <= t < t_src[j + 1]`` (−1 before, n − 1 at or after the end)."""
    lo, hi = 0, t_src.shape[0]
    while lo < hi:  # first index with t_src > t
        mid = (lo + hi) // 2
        if t_src[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@numba.njit(cache=True)
def chip_rows(
    t_src: FloatArray,
    x_src: FloatArray,
    t_chip: FloatArray,
    raw_matrix: FloatArray,
    bias_c: FloatArray,
    bias_t: FloatArray,
    noise: FloatArray,
    lsb: float,
    max_counts: int,
    saturation: bool,
    quantisation: bool,
    true_out: FloatArray,
    si_out: FloatArray,
    counts_out: NDArray[np.int16],
    sat_out: NDArray[np.bool_],
) -> None:
    """Chip samples at ``t_chip`` (k,) from the truth ``x_src`` (n, 3) at ``t_src`` (n,).

    Per sample: the truth interpolated linearly (``np.interp``: clamped at the ends, the row's
    own value on a row time), ``raw = true @ raw_matrix + bias_c + bias_t (+ noise)`` (rows of
    ``noise`` (k, 3), or an empty array for none), then counts ``rint(raw / lsb)``, saturated
    to ``−max − 1 … max`` when ``saturation``, SI value the counts' (``quantisation``) or the
    exact ratio's times ``lsb``. Outputs (k, 3) true value, SI value, int16 counts, (k,)
    saturation flag.
    """
    n = t_src.shape[0]
    with_noise = noise.shape[0] > 0
    lo_c = -float(max_counts) - 1.0
    hi_c = float(max_counts)
    for r in range(t_chip.shape[0]):
        t = t_chip[r]
        j = _bracket(t_src, t)
        for c in range(3):
            if j < 0:
                v = x_src[0, c]
            elif j >= n - 1 or t_src[j] == t:
                v = x_src[max(j, 0), c]
            else:
                slope = (x_src[j + 1, c] - x_src[j, c]) / (t_src[j + 1] - t_src[j])
                v = slope * (t - t_src[j]) + x_src[j, c]
            true_out[r, c] = v
        sat = False
        for c in range(3):
            raw = true_out[r, 0] * raw_matrix[0, c] + true_out[r, 1] * raw_matrix[1, c]
            raw = raw + true_out[r, 2] * raw_matrix[2, c]
            raw = raw + bias_c[c]
            raw = raw + bias_t[r, c]
            if with_noise:
                raw = raw + noise[r, c]
            exact = raw / lsb
            counts_f = np.rint(exact)
            if saturation:
                counts_f = min(max(counts_f, lo_c), hi_c)
                if counts_f >= hi_c or counts_f <= lo_c:
                    sat = True
                exact = min(max(exact, lo_c), hi_c)
            counts_out[r, c] = np.int16(min(max(counts_f, -32768.0), 32767.0))
            si_out[r, c] = (counts_f if quantisation else exact) * lsb
        sat_out[r] = sat


@numba.njit(cache=True)
def advance_chip(
    t_all: FloatArray,
    start: int,
    x_new: FloatArray,
    r: FloatArray,
    sos: FloatArray,
    zi: FloatArray,
    tail: FloatArray,
    need_row: NDArray[np.intp],
    done: int,
    t_chip: FloatArray,
    raw_matrix: FloatArray,
    bias_c: FloatArray,
    bias_t: FloatArray,
    noise: FloatArray,
    lsb: float,
    max_counts: int,
    saturation: bool,
    quantisation: bool,
    true_out: FloatArray,
    si_out: FloatArray,
    counts_out: NDArray[np.int16],
    sat_out: NDArray[np.bool_],
) -> int:
    """One chip of the in-loop IMU over the truth rows ``start … start + k − 1`` (``x_new``
    (k, 3), nominal sensor frame): rotated into the chip's axes (rows times ``r``, the
    operations of :func:`sim.imu_chain.rows_times`), through the sections ``sos`` from state
    ``zi`` (:func:`sos_rows`; none when ``sos`` has no rows), then every chip sample from
    ``done`` on whose right neighbour row (``need_row``) is among the rows seen, by
    :func:`chip_rows` between the previous push's last filtered row ``tail`` (3,) and the new
    rows. ``zi`` and ``tail`` are updated in place; returns the new number of samples done.
    """
    k = x_new.shape[0]
    off = 1 if start > 0 else 0
    win = np.empty((k + off, 3))
    if off:
        win[0, :] = tail
    for i in range(k):
        for c in range(3):
            v = x_new[i, 0] * r[0, c] + x_new[i, 1] * r[1, c]
            win[off + i, c] = v + x_new[i, 2] * r[2, c]
    if sos.shape[0] > 0:  # in place: each element is read before it is written
        sos_rows(sos, win[off:], zi, win[off:])
    tail[:] = win[k + off - 1]
    rows_seen = start + k
    end = done
    while end < need_row.shape[0] and need_row[end] < rows_seen:
        end += 1
    if end > done:
        nz = noise[done:end] if noise.shape[0] > 0 else noise
        chip_rows(
            t_all[start - off : rows_seen], win, t_chip[done:end], raw_matrix, bias_c,
            bias_t[done:end], nz, lsb, max_counts, saturation, quantisation,
            true_out[done:end], si_out[done:end], counts_out[done:end], sat_out[done:end],
        )  # fmt: skip
    return end
