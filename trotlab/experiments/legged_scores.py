"""A legged-filter run scored against the simulator's truth (the demo and ``reproduce``).

The rows describe their own instants (each the accelerometer sample's, stamp − estimated
age): the truth is taken there. Speeds are the trunk's in the heading frame
(:func:`estimation.evaluation.speed.score_speed`), roll and pitch the trunk's ZYX angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation.conventions import quat_to_euler
from estimation.evaluation.speed import forward_up_speed, score_speed, truth_speed_reference
from estimation.legged.results import LeggedResults
from estimation.types import TruthSeries

__all__ = ["LeggedScores", "row_instants", "score_legged"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LeggedScores:
    """Scores from a start time on (SI units, degrees).

    Attributes:
        forward_speed_rmse_mps, up_speed_rmse_mps: speed errors, RMS.
        end_error_mps: |forward speed error| on the last row.
        distance_error_pct: error of the forward distance, % of the true one.
        roll_rmse_deg, pitch_rmse_deg: trunk roll and pitch errors, RMS.
    """

    forward_speed_rmse_mps: float
    up_speed_rmse_mps: float
    end_error_mps: float
    distance_error_pct: float
    roll_rmse_deg: float
    pitch_rmse_deg: float


def row_instants(res: LeggedResults, stamps_s: ArrayLike) -> FloatArray:
    """The instants the rows describe (the stamps where the filter gave none)."""
    return np.where(np.isfinite(res.t_s), res.t_s, np.asarray(stamps_s, dtype=np.float64))


def score_legged(
    res: LeggedResults, t_s: ArrayLike, truth: TruthSeries, from_s: float
) -> LeggedScores:
    """``res`` (rows at ``t_s``, :func:`row_instants`) against ``truth`` from ``from_s``."""
    t = np.asarray(t_s, dtype=np.float64)
    v_ref, q_ref = truth_speed_reference(truth).at(t)
    keep = (t >= from_s) & np.all(np.isfinite(res.v_w_mps), axis=1)
    sp = score_speed(t, res.v_w_mps, res.q_wb, v_ref, q_ref, mask=keep)
    fwd, _ = forward_up_speed(res.v_w_mps[-1:], res.q_wb[-1:])
    true_fwd, _ = forward_up_speed(v_ref[-1:], q_ref[-1:])
    err = quat_to_euler(res.q_wb[keep]) - quat_to_euler(q_ref[keep])
    err = np.degrees((err + np.pi) % (2.0 * np.pi) - np.pi)
    return LeggedScores(
        forward_speed_rmse_mps=sp.forward_speed_rmse_mps,
        up_speed_rmse_mps=sp.up_speed_rmse_mps,
        end_error_mps=float(abs(fwd[0] - true_fwd[0])),
        distance_error_pct=sp.distance_error_pct,
        roll_rmse_deg=float(np.sqrt(np.mean(err[:, 2] ** 2))),
        pitch_rmse_deg=float(np.sqrt(np.mean(err[:, 1] ** 2))),
    )
