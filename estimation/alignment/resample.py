"""MoCap on the IMU's sample times (report §6.2): slerp, resampling, rates from orientations.

:func:`resample_mocap` — MoCap to the IMU sample times (250 → 50 Hz in the report): linear
interpolation of positions, slerp of orientations (:func:`slerp`); NaN where tracking was lost.
:func:`body_rates_from_quat` — body-frame angular rates differentiated from an orientation
sequence (what the rate-based rotation fit and the time-offset search compare with the gyro).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import as_rows
from ..conventions import quat_conj, quat_mul, quat_normalize, quat_slerp, quat_to_rotvec
from ..errors import InputError
from ..signal import good_rows
from ..types import MocapSeries

__all__ = ["body_rates_from_quat", "resample_mocap", "slerp"]

FloatArray = NDArray[np.float64]
_RATE_BLOCK_ROWS = 65_536  # rows per block of body_rates_from_quat


def body_rates_from_quat(t_s: ArrayLike, q_wb: ArrayLike) -> FloatArray:
    """Body-frame angular rate differentiated from an orientation sequence.

    Central difference ``ω_k = rotvec(q_{k−1}* ⊗ q_{k+1}) / (t_{k+1} − t_{k−1})`` (one-sided at
    the ends); NaN where a neighbour is NaN.

    Args:
        t_s: (N,) times, s, increasing.
        q_wb: (N, 4) orientations body → world.

    Returns:
        (N, 3) body-frame rates, rad/s.
    """
    t = np.asarray(t_s, dtype=np.float64)
    q = as_rows(q_wb, 4, "q_wb")
    n = len(t)
    if n < 2 or q.shape[0] != n:
        raise InputError("need at least two orientations matching the times", where="q_wb")
    out = np.full((n, 3), np.nan)
    # Row blocks: each rate reads only its two neighbours, so a long (physics-rate) sequence
    # costs block-sized temporaries, with the same numbers.
    for k0 in range(0, n, _RATE_BLOCK_ROWS):
        k = np.arange(k0, min(n, k0 + _RATE_BLOCK_ROWS))
        lo = np.clip(k - 1, 0, n - 2)
        hi = np.clip(k + 1, 1, n - 1)
        ok = good_rows(q[lo]) & good_rows(q[hi]) & (t[hi] > t[lo])
        if np.any(ok):
            dq = quat_mul(quat_conj(q[lo][ok]), q[hi][ok])
            out[k[ok]] = quat_to_rotvec(dq) / (t[hi] - t[lo])[ok, None]
    return out


def slerp(t_key_s: ArrayLike, q_key: ArrayLike, t_query_s: ArrayLike) -> FloatArray:
    """Spherical linear interpolation of orientations between time-stamped keys.

    ``q(t) = q_k ⊗ (q_k* ⊗ q_{k+1})^α`` with ``α = (t − t_k)/(t_{k+1} − t_k)`` along the shorter
    arc (:func:`estimation.conventions.quat_slerp`). NaN outside ``[t_key[0], t_key[-1]]`` and
    where a neighbour is NaN.

    Args:
        t_key_s: (K,) increasing key times, s.
        q_key: (K, 4) key orientations.
        t_query_s: (N,) query times, s.

    Returns:
        (N, 4) unit quaternions (w ≥ 0).
    """
    tk = np.asarray(t_key_s, dtype=np.float64)
    qk = as_rows(q_key, 4, "q_key")
    tq = np.asarray(t_query_s, dtype=np.float64)
    out = np.full((len(tq), 4), np.nan)
    if len(tk) < 2:
        return out
    inside = (tq >= tk[0]) & (tq <= tk[-1]) & np.isfinite(tq)
    idx = np.clip(np.searchsorted(tk, tq[inside], side="right") - 1, 0, len(tk) - 2)
    q0, q1 = qk[idx], qk[idx + 1]
    ok = good_rows(q0) & good_rows(q1)
    q0, q1, idx = q0[ok], q1[ok], idx[ok]
    alpha = (tq[inside][ok] - tk[idx]) / (tk[idx + 1] - tk[idx])
    res = np.full((int(np.count_nonzero(inside)), 4), np.nan)
    if len(q0):
        res[ok] = quat_normalize(quat_slerp(q0, q1, alpha[:, None]))
    out[inside] = res
    return out


def resample_mocap(mocap: MocapSeries, t_s: ArrayLike, offset_s: float = 0.0) -> MocapSeries:
    """MoCap resampled at the IMU sample times.

    Args:
        mocap: the MoCap series on its own clock.
        t_s: (N,) target times on the IMU clock, s.
        offset_s: ``t_imu − t_mocap`` (from :func:`.time_offset.estimate_time_offset`), s.

    Returns:
        A :class:`MocapSeries` with ``t_s`` equal to the target times; positions linearly
        interpolated, orientations slerped; NaN outside the MoCap time span or across lost
        tracking. Markers are dropped.
    """
    t = np.asarray(t_s, dtype=np.float64)
    tq = t - offset_s
    tm = np.asarray(mocap.t_s, dtype=np.float64)
    p = np.stack(
        [np.interp(tq, tm, mocap.p_wm_m[:, i], left=np.nan, right=np.nan) for i in range(3)], 1
    )
    q = slerp(tm, mocap.q_wm, tq)
    p[~np.all(np.isfinite(q), axis=1)] = np.nan
    return MocapSeries(t_s=t.copy(), p_wm_m=p, q_wm=q)
