"""Score every estimate of a log against the log's reference (what ``trotlab evaluate`` prints).

The reference is the simulator truth when the log has it, otherwise MoCap
(:mod:`estimation.evaluation.reference`): truth is sampled at the IMU's lag behind it (fitted on
the gyro, unless ``align`` is off), MoCap is put on the IMU clock and into the sensor frame with
a rate-fitted (or given) MoCap-body → sensor rotation. For each estimate: body roll/pitch scores
(:func:`~estimation.evaluation.attitude.score_attitude`), the speed RMSE when it has a velocity
and the reference is truth, and — when the log has IMU samples — the forward-acceleration
filters on the IMU signal gravity-compensated with that estimate
(:mod:`estimation.evaluation.accel`), raw forward against raw up (Table 6.4); estimates with a
velocity also get forward/up speed and distance scores (:mod:`estimation.evaluation.speed`).

Consistency (:mod:`estimation.evaluation.consistency`): an estimate that carries its tilt
covariance (``tilt_cov_w``) and NIS (``nis``, ``nis_dof``) — an in-memory estimate of a filter
run with diagnostics — also gets the shares of its NEES and NIS inside the 95 % χ² band;
estimates without them (other filters, estimates read back from a log) get none.

Body angles use ``q_bs``: the log's true chip mounting (run metadata ``imu_truth.q_bs``) when
scoring against truth, else the nominal :data:`~estimation.conventions.Q_BS_NOMINAL`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation import metrics
from estimation.alignment import resample_mocap, slerp
from estimation.conventions import Q_BS_NOMINAL, quat_conj, quat_mul
from estimation.errors import InputError
from estimation.gravity import gravity_free_accel_s

from .accel import SignalScores, filter_forward_accel, forward_up, score_signals
from .attitude import AttitudeEvaluation, AttitudeScores, score_attitude
from .consistency import Consistency, score_consistency
from .reference import (
    Reference,
    TimeAlignment,
    fit_mocap_rotation_rates,
    imu_lag,
    mocap_clock,
    mocap_reference,
    truth_reference,
)
from .speed import (
    SpeedReference,
    SpeedScores,
    mocap_speed_reference,
    score_speed,
    truth_speed_reference,
)

__all__ = [
    "EstimateEvaluation",
    "EvaluationOptions",
    "ForwardAccelEvaluation",
    "GyroRatio",
    "LogEvaluation",
    "ReferenceInfo",
    "evaluate_log",
    "evaluation_document",
    "gyro_ratios",
    "recorded_mounting",
]

FloatArray = NDArray[np.float64]
_MIN_ACCEL_SAMPLES = 32  # Fewest IMU samples the forward-acceleration scores are computed on.
# Truth rows further apart than this many median steps have lost rows between them (a damaged
# or cut log): nothing is interpolated across them.
_TRUTH_GAP_STEPS = 1.5


@dataclass(frozen=True)
class EvaluationOptions:
    """How to score a log.

    Attributes:
        gait_hz: gait frequency of the locomotion KF, Hz.
        skip_s: seconds at the start of each estimate left out (filter convergence).
        align: fit the IMU's lag behind the truth (else compare at the sample stamps).
        q_sm: (4,) MoCap-body → sensor rotation to use instead of fitting one.
        reference: ``"auto"`` (truth if the log has it, else MoCap), ``"truth"``, ``"mocap"``.
        mounting: ``"auto"`` (the log's mounting when it has one and the reference is truth),
            ``"nominal"`` or ``"log"``.
        truth_point: ``"mount"`` (the trunk under a compliantly mounted IMU board: the robot's
            motion) or ``"board"`` (the board's own motion); the same on a rigid mount.
        mocap_shift_s: added to the fitted IMU–MoCap clock offset, s (positive: the MoCap
            reference is taken that much later than it should be). 0 scores at the fitted
            offset; another value measures what an alignment error costs (the report shifted
            its MoCap by hand, §6.2).
    """

    gait_hz: float = 2.5
    skip_s: float = 0.5
    align: bool = True
    q_sm: ArrayLike | None = None
    reference: str = "auto"
    mounting: str = "auto"
    truth_point: str = "mount"
    mocap_shift_s: float = 0.0


@dataclass(frozen=True)
class ReferenceInfo:
    """What the estimates were scored against.

    Attributes:
        kind: ``"truth"`` or ``"mocap"``.
        alignment: fitted clock offset (IMU lag behind truth, or IMU–MoCap), None if not aligned.
        q_sm: (4,) MoCap-body → sensor rotation (MoCap only).
        q_sm_source: ``"fitted (rates)"`` or ``"given"`` (MoCap only).
        rotation_residual_rad_s: residual of the rate fit, rad/s (fitted MoCap rotation only).
        mounting_source: ``"log"`` or ``"nominal"``.
        q_bs: (4,) sensor → body rotation used for body angles.
        truth_span_s: first and last truth time (truth only), s.
        truth_gaps_s: spans of truth time with lost rows (truth only); samples whose truth
            falls there, or outside ``truth_span_s``, are not scored.
    """

    kind: str
    alignment: TimeAlignment | None
    q_sm: FloatArray | None
    q_sm_source: str | None
    rotation_residual_rad_s: float | None
    mounting_source: str
    q_bs: FloatArray
    truth_span_s: tuple[float, float] | None = None
    truth_gaps_s: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class ForwardAccelEvaluation:
    """Forward-acceleration scores of one attitude estimate and the arrays scored (K samples).

    Attributes:
        t_s: (K,) IMU times scored, s.
        forward_mps2, up_mps2: (K,) gravity-free IMU acceleration, body forward and up.
        ref_forward_mps2, ref_up_mps2: (K,) reference at the same times.
        filtered: ``{filter: (K,)}`` the filtered forward acceleration.
        filters: ``{"raw", *FILTER_NAMES: SignalScores}`` against the reference forward axis.
        forward, up: raw forward and raw up scores (Table 6.4).
    """

    t_s: FloatArray
    forward_mps2: FloatArray
    up_mps2: FloatArray
    ref_forward_mps2: FloatArray
    ref_up_mps2: FloatArray
    filtered: Mapping[str, FloatArray]
    filters: Mapping[str, SignalScores]
    forward: SignalScores
    up: SignalScores


@dataclass(frozen=True)
class EstimateEvaluation:
    """All scores of one ``/estimate/<name>``."""

    name: str
    attitude: AttitudeEvaluation
    speed_rmse_mps: float | None
    forward_accel: ForwardAccelEvaluation | None
    consistency: Consistency | None = None
    speed: SpeedScores | None = None


@dataclass(frozen=True)
class GyroRatio:
    """Gyro-only RMSE over another estimate's: per axis and for the sum of both (report §4.1)."""

    roll: float
    pitch: float
    roll_pitch: float


@dataclass(frozen=True)
class LogEvaluation:
    """Result of :func:`evaluate_log`."""

    log: str
    reference: ReferenceInfo
    skip_s: float
    estimates: Mapping[str, EstimateEvaluation]
    gyro_ratio: Mapping[str, GyroRatio]


def recorded_mounting(log: Any) -> FloatArray | None:
    """(4,) normalised chip mounting ``q_bs`` the log's run metadata records, or None."""
    run = log.run if isinstance(log.run, dict) else {}
    q = (run.get("imu_truth") or {}).get("q_bs")
    if q is None:
        return None
    a = np.asarray(q, dtype=np.float64)
    return a / np.linalg.norm(a)


def _mounting(log: Any, kind: str, mounting: str) -> tuple[FloatArray, str]:
    q_log = recorded_mounting(log)
    if mounting == "log" and q_log is None:
        raise InputError(
            "the log records no chip mounting (run metadata imu_truth.q_bs)",
            where=str(log.path),
            fix="score with the nominal mounting",
        )
    if q_log is not None and (mounting == "log" or (mounting == "auto" and kind == "truth")):
        return q_log, "log"
    return Q_BS_NOMINAL.copy(), "nominal"


def _truth_gaps(t_s: FloatArray) -> tuple[tuple[float, float], ...]:
    """Spans between consecutive truth rows with rows lost between them."""
    if len(t_s) < 3:
        return ()
    dt = np.diff(t_s)
    wide = np.flatnonzero(dt > _TRUTH_GAP_STEPS * float(np.median(dt)))
    return tuple((float(t_s[i]), float(t_s[i + 1])) for i in wide)


def _without_truth(t_truth: FloatArray, info: ReferenceInfo) -> NDArray[np.bool_]:
    """Which truth times ``t_truth`` have no truth to interpolate from (outside its span by
    more than one step, or inside a gap of lost rows)."""
    if info.truth_span_s is None:
        return np.zeros(len(t_truth), dtype=bool)
    t0, t1 = info.truth_span_s
    out = (t_truth < t0) | (t_truth > t1)
    for a, b in info.truth_gaps_s:
        out |= (t_truth > a) & (t_truth < b)
    return out


def _kind(log: Any, wanted: str) -> str:
    if wanted == "truth" and log.truth is None:
        raise InputError("the log has no /truth channel", where=str(log.path))
    if wanted == "mocap" and (log.mocap is None or log.imu is None):
        raise InputError("the log has no /mocap (and /imu) channel", where=str(log.path))
    if log.truth is not None and wanted != "mocap":
        return "truth"
    if log.mocap is not None and log.imu is not None:
        return "mocap"
    raise InputError(
        "the log has no reference (neither /truth nor /mocap with /imu)",
        where=str(log.path),
        fix="evaluate a simulated log or one recorded with MoCap",
    )


class _LogReference:
    """The log's reference at any times: attitude per estimate, acceleration at the IMU."""

    def __init__(self, log: Any, opts: EvaluationOptions) -> None:
        self.log = log
        self.truth_point = opts.truth_point
        kind = _kind(log, opts.reference)
        self.q_bs, mount = _mounting(log, kind, opts.mounting)
        self._mocap: Reference | None = None
        q_sm, source, resid, align = None, None, None, None
        if kind == "truth":
            imu = log.imu
            if opts.align and imu is not None and len(imu) > 16:
                align = imu_lag(imu.t_s, imu.gyro_rad_s, log.truth)
        else:
            imu = log.imu
            align = mocap_clock(imu.t_s, imu.gyro_rad_s, log.mocap)
            if opts.mocap_shift_s:
                align = replace(align, offset_s=align.offset_s + float(opts.mocap_shift_s))
            if opts.q_sm is None:
                q_wm = resample_mocap(log.mocap, imu.t_s, align.offset_s).q_wm
                rot = fit_mocap_rotation_rates(imu.t_s, imu.gyro_rad_s, q_wm)
                q_sm, source, resid = rot.q_sm, "fitted (rates)", float(rot.residual_rms)
            else:
                q_sm, source = np.asarray(opts.q_sm, dtype=np.float64), "given"
            self._mocap = mocap_reference(imu.t_s, log.mocap, align.offset_s, q_sm)
        span, gaps = None, ()
        if kind == "truth":
            t = np.asarray(log.truth.t_s, dtype=np.float64)
            step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
            span, gaps = (float(t[0]) - step, float(t[-1]) + step), _truth_gaps(t)
        self.info = ReferenceInfo(kind, align, q_sm, source, resid, mount, self.q_bs, span, gaps)

    @property
    def _lag_s(self) -> float:
        return self.info.alignment.offset_s if self.info.alignment is not None else 0.0

    def attitude_at(self, t_s: FloatArray, own_instants: bool = False) -> FloatArray:
        """The reference attitude at ``t_s``: the truth ``lag`` earlier (the IMU's lag), or
        at ``t_s`` itself for an estimate whose rows already describe their own instants
        (:func:`own_instants`), which the lag would shift a second time."""
        if self._mocap is not None:
            return self._mocap.attitude_at(t_s)
        lag = 0.0 if own_instants else self._lag_s
        q_chip = self.q_bs if self.info.mounting_source == "log" else None
        q = truth_reference(self.log.truth, t_s, delay_s=lag, q_bs=q_chip, at=self.truth_point).q_ws
        q[_without_truth(np.asarray(t_s) - lag, self.info)] = np.nan
        return q

    def speed_reference(self) -> SpeedReference | None:
        """The reference velocity and body heading (:mod:`.speed`), or None without one."""
        if self._mocap is not None:
            return mocap_speed_reference(self._mocap, self.q_bs)
        ref = truth_speed_reference(self.log.truth)
        lost = _without_truth(ref.t_s, self.info)
        return SpeedReference(ref.t_s, np.where(lost[:, None], np.nan, ref.v_w_mps), ref.q_wb)

    def forward_up_at_imu(self) -> tuple[FloatArray, FloatArray] | None:
        """Reference forward and up acceleration at the IMU times (sensor → nominal body)."""
        if self._mocap is not None:
            ref: Reference | None = self._mocap
        else:
            ref = truth_reference(
                self.log.truth, self.log.imu.t_s, delay_s=self._lag_s, at=self.truth_point
            )
        if ref is None or ref.accel_s_mps2 is None:
            return None
        forward, up = forward_up(ref.accel_s_mps2)
        if self._mocap is None:
            lost = _without_truth(self.log.imu.t_s - self._lag_s, self.info)
            forward, up = np.where(lost, np.nan, forward), np.where(lost, np.nan, up)
        return forward, up


def _sensor_attitude(est: Any) -> FloatArray:
    """The estimate's sensor → world attitude (estimates of the body frame are converted)."""
    return est.q if est.child_frame != "base_link" else quat_mul(est.q, Q_BS_NOMINAL)


def _speed_rmse(log: Any, est: Any, info: ReferenceInfo) -> float | None:
    if est.v_w_mps is None or info.kind != "truth":
        return None
    tr = log.truth
    v_ref = np.stack([np.interp(est.t_s, tr.t_s, tr.v_w_mps[:, i]) for i in range(3)], 1)
    v_ref[_without_truth(np.asarray(est.t_s), info)] = np.nan
    return float(metrics.rmse(est.v_w_mps, v_ref))


def _speed(
    est: Any, q_ws: FloatArray, ref: SpeedReference | None, q_bs: FloatArray, keep: Any
) -> SpeedScores | None:
    """Speed scores of an estimate with a velocity (its body heading through ``q_bs``)."""
    if est.v_w_mps is None or ref is None or not len(est):
        return None
    v_ref, q_ref = ref.at(est.t_s)
    q_wb = quat_mul(q_ws, quat_conj(q_bs))
    return score_speed(est.t_s, est.v_w_mps, q_wb, v_ref, q_ref, keep)


def _forward_accel(
    log: Any,
    q_ws: FloatArray,
    t_est: FloatArray,
    ref_fu: tuple[FloatArray, FloatArray],
    opts: EvaluationOptions,
) -> ForwardAccelEvaluation | None:
    """The IMU's forward acceleration, gravity-compensated with one estimate, scored."""
    imu = log.imu
    fwd, up = forward_up(gravity_free_accel_s(imu.accel_mps2, slerp(t_est, q_ws, imu.t_s)))
    ref_f, ref_u = ref_fu
    ok = np.isfinite(fwd) & np.isfinite(ref_f) & np.isfinite(ref_u)
    ok &= imu.t_s >= imu.t_s[0] + opts.skip_s
    if np.count_nonzero(ok) <= _MIN_ACCEL_SAMPLES:
        return None
    t, f, u, rf, ru = imu.t_s[ok], fwd[ok], up[ok], ref_f[ok], ref_u[ok]
    filtered = filter_forward_accel(t, f, opts.gait_hz, smoother=True)
    return ForwardAccelEvaluation(
        t_s=t,
        forward_mps2=f,
        up_mps2=u,
        ref_forward_mps2=rf,
        ref_up_mps2=ru,
        filtered=filtered,
        filters=score_signals({"raw": f, **filtered}, rf),
        forward=SignalScores.of(f, rf),
        up=SignalScores.of(u, ru),
    )


def _consistency(
    est: Any, q_ws: FloatArray, q_ref: FloatArray, keep: NDArray[np.bool_]
) -> Consistency | None:
    """NEES/NIS of an estimate that carries its covariance or NIS, else None."""
    cov, nis = getattr(est, "tilt_cov_w", None), getattr(est, "nis", None)
    if cov is None and nis is None:
        return None
    return score_consistency(q_ws, q_ref, cov, nis, keep, int(getattr(est, "nis_dof", 2)))


def own_instants(log: Any, name: str) -> bool:
    """Whether the estimate ``name``'s rows describe their own instants (the legged filter's:
    each row is the accelerometer sample's instant, stamp − estimated age), as its estimator
    recorded in the log's run record (``estimates.<name>.own_instants``)."""
    run = log.run if isinstance(getattr(log, "run", None), dict) else {}
    info = (run.get("estimates") or {}).get(name)
    return isinstance(info, dict) and info.get("own_instants") is True


def evaluate_log(log: Any, options: EvaluationOptions | None = None) -> LogEvaluation:
    """Score every estimate of a log (see the module docstring).

    Args:
        log: :class:`estimation.logio.Log` with ``/estimate/*`` channels.
        options: how to score (defaults: 2.5 Hz gait, 0.5 s skipped, lag aligned, auto
            reference and mounting).

    Raises:
        InputError: no estimates, no usable reference, or a mounting the log does not record.
    """
    opts = options or EvaluationOptions()
    if not log.estimates:
        raise InputError(
            "the log has no /estimate/* channels", where=str(log.path), fix="add estimates first"
        )
    ref = _LogReference(log, opts)
    ref_fu = ref.forward_up_at_imu() if log.imu is not None else None
    with_v = any(e.v_w_mps is not None for e in log.estimates.values())
    speed_ref = ref.speed_reference() if with_v else None
    out: dict[str, EstimateEvaluation] = {}
    for name, est in sorted(log.estimates.items()):
        q_ws = _sensor_attitude(est)
        keep = est.t_s >= est.t_s[0] + opts.skip_s if len(est) else np.zeros(0, bool)
        q_ref = ref.attitude_at(est.t_s, own_instants(log, name))
        att = score_attitude(est.t_s, q_ws, q_ref, ref.q_bs, keep)
        fa = _forward_accel(log, q_ws, est.t_s, ref_fu, opts) if ref_fu is not None else None
        cons = _consistency(est, q_ws, q_ref, keep)
        spd = _speed(est, q_ws, speed_ref, ref.q_bs, keep)
        out[name] = EstimateEvaluation(name, att, _speed_rmse(log, est, ref.info), fa, cons, spd)
    scores = {k: v.attitude.scores for k, v in out.items()}
    return LogEvaluation(str(log.path), ref.info, opts.skip_s, out, gyro_ratios(scores))


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den > 0.0 and math.isfinite(num) else float("nan")


def gyro_ratios(scores: Mapping[str, AttitudeScores], gyro: str = "gyro") -> dict[str, GyroRatio]:
    """RMSE of the gyro-only estimate over that of every other estimate (report §4.1: ≈ 4).

    Returns:
        ``{name: GyroRatio}``; empty when there is no ``gyro`` estimate.
    """
    if gyro not in scores:
        return {}
    g = scores[gyro]
    return {
        name: GyroRatio(
            roll=_ratio(g.roll_rmse_deg, s.roll_rmse_deg),
            pitch=_ratio(g.pitch_rmse_deg, s.pitch_rmse_deg),
            roll_pitch=_ratio(
                g.roll_rmse_deg + g.pitch_rmse_deg, s.roll_rmse_deg + s.pitch_rmse_deg
            ),
        )
        for name, s in scores.items()
        if name != gyro
    }


def _alignment_doc(info: ReferenceInfo) -> dict[str, Any]:
    doc: dict[str, Any] = {}
    if info.alignment is not None:
        doc = {"time_offset_s": info.alignment.offset_s,
               "rate_correlation": info.alignment.correlation}  # fmt: skip
    if info.rotation_residual_rad_s is not None:
        doc["relative_rotation_residual_rad_s"] = info.rotation_residual_rad_s
    if info.q_sm is not None:
        doc["q_sm_source"] = info.q_sm_source
        doc["q_sm"] = [float(v) for v in info.q_sm]
    return doc


def _estimate_doc(ev: EstimateEvaluation) -> dict[str, Any]:
    doc: dict[str, Any] = dict(vars(ev.attitude.scores))
    if ev.speed_rmse_mps is not None:
        doc["speed_rmse_mps"] = ev.speed_rmse_mps
    if ev.speed is not None:
        doc.update(vars(ev.speed))
    doc["consistency"] = (
        None
        if ev.consistency is None
        else {"nees": ev.consistency.nees, "nis": ev.consistency.nis, "band": 0.95}
    )
    if ev.forward_accel is not None:
        doc["forward_accel"] = dict(ev.forward_accel.filters)
        doc["raw_forward_vs_up"] = {"forward": ev.forward_accel.forward, "up": ev.forward_accel.up}
    return doc


def evaluation_document(ev: LogEvaluation) -> dict[str, Any]:
    """The ``trotlab evaluate --json`` document of an evaluation (scores only, no arrays).

    Keys: ``log``, ``reference``, ``alignment``, ``mounting`` (``source``, ``q_bs``),
    ``skip_s``, ``estimates`` (per estimate: the :class:`AttitudeScores` fields,
    ``speed_rmse_mps``, the :class:`~.speed.SpeedScores` fields (estimates with a velocity),
    ``consistency`` (NEES/NIS :class:`~.consistency.BandShare` or null),
    ``forward_accel`` per filter, ``raw_forward_vs_up``) and
    ``gyro_ratio``. Values may be dataclasses; pass through
    :func:`estimation.serialization.to_jsonable`.
    """
    info = ev.reference
    return {
        "log": ev.log,
        "reference": info.kind,
        "alignment": _alignment_doc(info),
        "mounting": {"source": info.mounting_source, "q_bs": [float(v) for v in info.q_bs]},
        "skip_s": ev.skip_s,
        "estimates": {k: _estimate_doc(v) for k, v in ev.estimates.items()},
        "gyro_ratio": dict(ev.gyro_ratio),
    }
