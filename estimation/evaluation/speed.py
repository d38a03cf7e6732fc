"""Speed scores of an estimate with a velocity (issue 11): forward and up speed in the heading
frame, the forward error's slope, and the error of the distance travelled.

Each velocity is split in its own heading frame: forward = the body x axis projected on the
ground plane (the estimate's own body x for the estimate, the reference's for the reference:
an estimator's world yaw is arbitrary), up = world z. The reference is the trunk's centre of
mass from the simulator truth (``TruthSeries.v_w_mps``, ``q_wb``), or the MoCap body's
velocity (its low-passed position differentiated) with the body heading through the
mounting. Both are taken at the estimate's own row times, as ``speed_rmse_mps``: a filter
whose rows describe earlier instants (the legged filter's) states them in ``t_s``.

The distance is the forward speed integrated over the scored rows; its error is given as a
share of the reference's distance (not computed when the robot moved less than
:data:`MIN_DISTANCE_M`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation import metrics
from estimation.alignment import slerp
from estimation.conventions import quat_conj, quat_mul, quat_rotate, quat_to_mat
from estimation.types import TruthSeries

from .reference import Reference

__all__ = [
    "MIN_DISTANCE_M",
    "SpeedReference",
    "SpeedScores",
    "forward_up_speed",
    "mocap_speed_reference",
    "score_speed",
    "truth_speed_reference",
]

FloatArray = NDArray[np.float64]

MIN_DISTANCE_M = 0.1
"""Below this reference distance (m) the distance error (a share of it) is not computed."""


@dataclass(frozen=True)
class SpeedScores:
    """Speed scores of one estimate (SI units).

    Attributes:
        forward_speed_rmse_mps: RMS error of the forward speed.
        forward_speed_bias_mps: mean error of the forward speed.
        up_speed_rmse_mps: RMS error of the vertical speed.
        forward_speed_error_slope_mps_per_s: least-squares slope of the forward error over
            time (drift).
        distance_error_pct: |estimated − reference distance| / reference distance, %; NaN
            when the reference moved less than :data:`MIN_DISTANCE_M`.
        distance_m: the reference's distance over the scored rows, m.
        speed_samples: rows scored.
    """

    forward_speed_rmse_mps: float
    forward_speed_bias_mps: float
    up_speed_rmse_mps: float
    forward_speed_error_slope_mps_per_s: float
    distance_error_pct: float
    distance_m: float
    speed_samples: int


@dataclass(frozen=True)
class SpeedReference:
    """A reference velocity and body attitude at its own times.

    Attributes:
        t_s: (M,) times on the estimates' clock, s.
        v_w_mps: (M, 3) velocity in the world, m/s (NaN where unknown).
        q_wb: (M, 4) body → world attitude (for the heading).
    """

    t_s: FloatArray
    v_w_mps: FloatArray
    q_wb: FloatArray

    def at(self, t_s: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(v_w (N, 3), q_wb (N, 4))`` interpolated at ``t_s``; NaN outside the span."""
        t = np.asarray(t_s, dtype=np.float64)
        v = np.stack(
            [np.interp(t, self.t_s, self.v_w_mps[:, i], left=np.nan, right=np.nan)
             for i in range(3)], 1,
        )  # fmt: skip
        return v, slerp(self.t_s, self.q_wb, t)


def truth_speed_reference(truth: TruthSeries) -> SpeedReference:
    """The trunk's centre of mass from the simulator truth."""
    return SpeedReference(
        np.asarray(truth.t_s, dtype=np.float64),
        np.asarray(truth.v_w_mps, dtype=np.float64),
        np.asarray(truth.q_wb, dtype=np.float64),
    )


def mocap_speed_reference(ref: Reference, q_bs: ArrayLike) -> SpeedReference | None:
    """The MoCap body's velocity (world) with the body attitude ``q_ws ⊗ q_bs*``, or None
    when the MoCap reference has no velocity (too short or too slow to differentiate)."""
    if ref.v_s_mps is None:
        return None
    q_wb = quat_mul(ref.q_ws, quat_conj(np.asarray(q_bs, dtype=np.float64)))
    return SpeedReference(ref.t_s, quat_rotate(ref.q_ws, ref.v_s_mps), q_wb)


def forward_up_speed(v_w_mps: ArrayLike, q_wb: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(forward (N,), up (N,))`` speeds: ``v`` on the body x axis projected on the ground
    plane, and world z. Rows whose body x is vertical or not finite give NaN."""
    v = np.asarray(v_w_mps, dtype=np.float64)
    q = np.asarray(q_wb, dtype=np.float64)
    h = np.full((len(q), 2), np.nan)
    ok = np.all(np.isfinite(q), axis=1)
    if np.any(ok):
        h[ok] = quat_to_mat(q[ok])[:, :2, 0]
    norm = np.linalg.norm(h, axis=1)
    h = h / np.where(norm > 1e-6, norm, np.nan)[:, None]
    return np.sum(v[:, :2] * h, axis=1), v[:, 2]


def _rms(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else math.nan


def score_speed(
    t_s: ArrayLike,
    v_w_mps: ArrayLike,
    q_wb: ArrayLike,
    ref_v_w_mps: ArrayLike,
    ref_q_wb: ArrayLike,
    mask: ArrayLike | None = None,
) -> SpeedScores:
    """Speed scores of an estimate against a reference at the same times (module docstring).

    Args:
        t_s: (N,) row times, s.
        v_w_mps: (N, 3) estimated velocity, its own world frame, m/s.
        q_wb: (N, 4) estimated body → world attitude (its heading splits ``v_w_mps``).
        ref_v_w_mps: (N, 3) reference velocity at the same times, m/s.
        ref_q_wb: (N, 4) reference body attitude at the same times.
        mask: optional (N,) bool of the rows to score (e.g. after a convergence skip).
    """
    t = np.asarray(t_s, dtype=np.float64)
    fwd, up = forward_up_speed(v_w_mps, q_wb)
    rf, ru = forward_up_speed(ref_v_w_mps, ref_q_wb)
    ok = np.isfinite(t) & np.isfinite(fwd) & np.isfinite(up) & np.isfinite(rf) & np.isfinite(ru)
    if mask is not None:
        ok &= np.asarray(mask, dtype=bool)
    tk = t[ok]
    ef, eu = fwd[ok] - rf[ok], up[ok] - ru[ok]
    n = int(tk.size)
    # Each row stands for the time since the previous scored row (the first for none).
    dt = np.diff(tk, prepend=tk[0]) if n else tk
    dist_ref = float(np.sum(rf[ok] * dt))
    dist_err = float(np.sum(ef * dt))
    pct = 100.0 * abs(dist_err) / abs(dist_ref) if abs(dist_ref) >= MIN_DISTANCE_M else math.nan
    return SpeedScores(
        forward_speed_rmse_mps=_rms(ef),
        forward_speed_bias_mps=float(np.mean(ef)) if n else math.nan,
        up_speed_rmse_mps=_rms(eu),
        forward_speed_error_slope_mps_per_s=float(metrics.drift_slope(tk, ef))
        if n >= 2
        else math.nan,
        distance_error_pct=pct,
        distance_m=dist_ref,
        speed_samples=n,
    )
