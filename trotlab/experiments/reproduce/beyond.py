"""Beyond the report: the legged-inertial filter on the reproduction's cheetah_runs (issue 11).

The report wanted the instantaneous roll and pitch and the forward and upward speed of the
trotting robot (§1); its speed came from integrating the filtered forward acceleration, which
drifts (Figure 6.9). Here each cheetah_run's IMU and the controller's commands (the servo
set-points and CPG phase, :mod:`sim.control_replay`) go through the legged filter
(:mod:`estimation.legged`): ``legged`` (tuned for a rigid IMU mount) and ``legged_soft_mount``
(for an IMU on a compliant pad, the reproduction's default robot). Both use commanded angles
only, contact from the CPG phase.

Scores against the simulator's truth, from the gait start: the legged rows at their own
instants (each row describes its accelerometer sample's instant), speeds in the heading frame
(:func:`estimation.evaluation.speed.score_speed`), the trunk's roll and pitch (ZYX) against
the true trunk's. The report's chain (the attitude EKF, forward speed by integrating its
Kalman-filtered acceleration) is the row :data:`REPORT_ROW`, scored as the reproduction's
section 6 scores it (the IMU's forward axis against the true forward speed under the IMU;
its attitude against the truth at the gyro's lag).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from estimation.estimators.legged import LeggedEstimator
from estimation.evaluation.speed import forward_up_speed, truth_speed_reference
from estimation.legged.params import LeggedEkfParams

from ..legged_scores import row_instants, score_legged
from .cheetah import CheetahAnalysis
from .simulate import SimRun

__all__ = [
    "BEYOND_ESTIMATORS",
    "REPORT_ROW",
    "BeyondResult",
    "BeyondRow",
    "BeyondTraces",
    "analyse_beyond",
]

FloatArray = NDArray[np.float64]

REPORT_ROW = "report: EKF + integrated acceleration"
"""Name of the report's chain in the rows."""

BEYOND_ESTIMATORS: tuple[tuple[str, LeggedEkfParams], ...] = (
    ("legged", LeggedEkfParams()),
    ("legged_soft_mount", LeggedEkfParams.soft_mount()),
)
"""The legged filters run, by their estimator names (``trotlab estimate --filter``)."""


@dataclass(frozen=True)
class BeyondRow:
    """One estimator's scores on one run (SI units, degrees; NaN where it has no such output).

    Attributes:
        estimator: its name (:data:`REPORT_ROW` for the report's chain).
        roll_rmse_deg, pitch_rmse_deg: trunk roll and pitch against the truth.
        forward_speed_rmse_mps, up_speed_rmse_mps: speed errors, RMS.
        end_error_mps: |forward speed error| on the last scored row.
        distance_error_pct: error of the forward distance, % of the true one.
    """

    estimator: str
    roll_rmse_deg: float
    pitch_rmse_deg: float
    forward_speed_rmse_mps: float
    up_speed_rmse_mps: float
    end_error_mps: float
    distance_error_pct: float


@dataclass(frozen=True)
class BeyondResult:
    """The rows of one cheetah_run, the report's chain first."""

    run: str
    rows: tuple[BeyondRow, ...]

    def row(self, estimator: str) -> BeyondRow:
        """The row of ``estimator``."""
        return next(r for r in self.rows if r.estimator == estimator)


@dataclass(frozen=True)
class BeyondTraces:
    """Forward speeds for the figure: the report's integration at the IMU stamps ``t_s``,
    the trunk's true forward speed (heading frame) at the truth's times ``truth_t_s``, each
    legged filter's at its own instants."""

    t_s: FloatArray
    integrated_mps: FloatArray
    truth_t_s: FloatArray
    truth_mps: FloatArray
    legged: dict[str, tuple[FloatArray, FloatArray]]


def _report_row(run: SimRun, cheetah: CheetahAnalysis) -> BeyondRow:
    tr, res = cheetah.traces, cheetah.result
    t = tr.t_s
    ok = (t >= run.stand_s) & np.isfinite(tr.v_int) & np.isfinite(tr.v_true)
    err = tr.v_int[ok] - tr.v_true[ok]
    dt = np.diff(t[ok], prepend=t[ok][0])
    dist = float(np.sum(tr.v_true[ok] * dt))
    return BeyondRow(
        estimator=REPORT_ROW,
        roll_rmse_deg=res.attitude_truth.roll_rmse_deg,
        pitch_rmse_deg=res.attitude_truth.pitch_rmse_deg,
        forward_speed_rmse_mps=float(np.sqrt(np.mean(err**2))),
        up_speed_rmse_mps=math.nan,
        end_error_mps=float(abs(err[-1])),
        distance_error_pct=100.0 * abs(float(np.sum(err * dt))) / abs(dist),
    )


def analyse_beyond(run: SimRun, cheetah: CheetahAnalysis) -> tuple[BeyondResult, BeyondTraces]:
    """The report's chain and the legged filters on one cheetah_run (module docstring).

    Raises:
        ValueError: the run has no controller log (not a trot).
    """
    if run.control is None:
        raise ValueError(f"{run.name} has no controller log: the legged filter needs one")
    rows = [_report_row(run, cheetah)]
    traces: dict[str, tuple[FloatArray, FloatArray]] = {}
    for name, params in BEYOND_ESTIMATORS:
        out = LeggedEstimator(run.control, params, name=name).run_results(run.imu)
        t = row_instants(out, run.imu.t_s)
        sc = score_legged(out, t, run.truth, run.stand_s)
        rows.append(
            BeyondRow(
                estimator=name,
                roll_rmse_deg=sc.roll_rmse_deg,
                pitch_rmse_deg=sc.pitch_rmse_deg,
                forward_speed_rmse_mps=sc.forward_speed_rmse_mps,
                up_speed_rmse_mps=sc.up_speed_rmse_mps,
                end_error_mps=sc.end_error_mps,
                distance_error_pct=sc.distance_error_pct,
            )
        )
        traces[name] = (t, forward_up_speed(out.v_w_mps, out.q_wb)[0])
    ref = truth_speed_reference(run.truth)
    step = max(1, len(ref.t_s) // (4 * len(run.imu.t_s)))  # about 4 points per IMU sample
    t_true = ref.t_s[::step]
    v_true = forward_up_speed(ref.v_w_mps[::step], ref.q_wb[::step])[0]
    return (
        BeyondResult(run.name, tuple(rows)),
        BeyondTraces(cheetah.traces.t_s, cheetah.traces.v_int, t_true, v_true, traces),
    )
