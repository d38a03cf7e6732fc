"""Step 4: one cheetah_run through the report's chain (§6.2), scored against MoCap and truth.

Attitude (Table 6.2): the EKF with the static gyro-bias correction, bias-corrected gyro
integration and raw gyro integration, with their drift slopes. MoCap is put on the IMU clock
and into the sensor frame with the orient_run's rotation; truth is taken at the gyro's lag for
attitudes and at the accelerometer's own lag for accelerations (both band-limited like the
MoCap, :mod:`estimation.evaluation.reference`). Forward acceleration (Table 6.3): the
gravity-compensated IMU signal through the report's filters, scored from the gait start; raw
forward vs up (Table 6.4); speed by integration (Figure 6.9); and diagnostics the report
could not make (the reference's own error, each filter's gain at the trot frequency, the
scores against a MoCap aligned a few tens of ms off as a hand alignment might leave it, and
on an IMU time base a percent or two off).
"Truth" is the trunk under the IMU (on a compliant mount, not the board: the robot's motion).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from estimation import metrics
from estimation.alignment import resample_mocap
from estimation.ekf_attitude import AttitudeEkfParams
from estimation.evaluation import (
    MOCAP_LOWPASS_HZ,
    Reference,
    SignalScores,
    accel_lag_s,
    body_angles_deg,
    filter_forward_accel,
    forward_up,
    mocap_clock,
    mocap_reference,
    score_attitude,
    truth_reference,
)
from estimation.kf_locomotion import mean_peak_amplitude
from estimation.sensor_model import CalibrationModel
from estimation.signal import fill_gaps
from estimation.types import MocapSeries

from ..chain import (
    gravity_free_accel,
    gyro_integrate,
    initial_tilt,
    run_ekf,
    speed_by_integration,
    stand_reading,
    truth_lag_s,
)
from .diagnostics import gain_phase, power_fraction_above
from .qtuning import q_tuning, q_variant_pitch_deg
from .results import (
    AttitudeVsTruth,
    AxisScores,
    CheetahResult,
    DriftSlopes,
    FilterResponse,
    FilterScores,
    QTuning,
    ReferenceCheck,
    RunSpeed,
    ShiftedScores,
    Slope,
)
from .simulate import SimRun

__all__ = [
    "CheetahAnalysis",
    "CheetahTraces",
    "Processing",
    "analyse_cheetah_run",
    "stretched_clock",
]

FloatArray = NDArray[np.float64]
_DEFAULT_GAIT_HZ = 2.5  # Gait frequency assumed when a run does not state one, Hz.
_HIGH_BAND_HZ = 6.0  # The low-pass baseline's cut-off: truth content above it is reported.
# MoCap alignment errors scored besides the fitted one (ms; positive = MoCap taken later): the
# report aligned by hand (§6.2), and its Table 6.3/6.4 numbers imply an in-phase gain of about
# 0.53 that a lag of about 30 ms at the trot's 5 Hz gives (cos 54° ≈ 0.59).
ALIGNMENT_SHIFTS_MS = (-30.0, 20.0, 30.0, 40.0)
# IMU time-base errors scored besides (%, IMU clock slow against the MoCap): the report took
# its IMU file as 50 Hz samples (§6.1) and interpolated the MoCap onto them (§6.2), so a chip
# or driver clock that far off drifts against the MoCap over a run. Estimates: ±1 % is a
# gyro-referenced MEMS clock over temperature (MPU-60X0 product specification §7.15; the
# MPU-3050's own figure is not at hand), a polling driver's period can be further off.
CLOCK_ERRORS_PERCENT = (1.0, 2.0)
CHAINS = ("kalman_bias_corrected", "bias_corrected_only", "no_correction")


@dataclass(frozen=True)
class Processing:
    """Switches of the processing chain (the ablation rows change one each).

    Attributes:
        accel_cal: accelerometer calibration applied to the raw readings.
        gyro_bias: gyro bias subtracted, rad/s.
        truth_attitude: gravity compensation with the true attitude (residual gravity removed).
        coriolis: subtract ``a_c = −2 Ω × v`` using the MoCap velocity (report §6.4).
    """

    accel_cal: CalibrationModel
    gyro_bias: FloatArray
    truth_attitude: bool = False
    coriolis: bool = False


@dataclass(frozen=True)
class CheetahTraces:
    """Arrays of the cheetah_run figures (N IMU samples; angles in degrees, (N, 2) roll/pitch;
    accelerations (N, 2) forward/up in m/s²; speeds (N,) in m/s)."""

    t_s: FloatArray
    angles_deg: dict[str, FloatArray]
    slopes: DriftSlopes
    mocap_deg: FloatArray
    mocap_before_deg: FloatArray
    truth_deg: FloatArray
    fwd_raw: FloatArray
    filtered: dict[str, FloatArray]
    a_ref: FloatArray
    a_true: FloatArray
    lin_fwd_up: FloatArray
    v_int: FloatArray
    v_ref: FloatArray
    v_true: FloatArray
    q_variants_pitch_deg: dict[str, FloatArray]


@dataclass(frozen=True)
class CheetahAnalysis:
    """One cheetah_run's numbers and its figure arrays."""

    result: CheetahResult
    traces: CheetahTraces


@dataclass(frozen=True)
class _Signals:
    """The run's IMU after the chain's corrections (dropped samples bridged)."""

    t: FloatArray
    fs: float
    gyro_raw: FloatArray
    gyro: FloatArray
    acc: FloatArray
    acc0: FloatArray
    seg: NDArray[np.bool_]  # samples from the gait start on (what is scored)
    gait_hz: float


@dataclass(frozen=True)
class _Refs:
    """MoCap and truth references of the run at the IMU times."""

    mocap: Reference
    mocap_offset_s: float
    truth: Reference  # at the gyro's lag
    accel_true: FloatArray  # (N, 2) true forward/up at the accelerometer's lag
    delay_s: float
    accel_delay_s: float
    q_ekf: FloatArray  # the chain's attitude (gravity compensation, scores)

    @property
    def truth_fwd_speed(self) -> FloatArray:
        """(N,) true forward speed of the IMU, m/s."""
        return forward_up(self.truth.v_s_mps)[0]


def _signals(run: SimRun, proc: Processing) -> _Signals:
    imu = run.imu
    t = imu.t_s
    gyro_raw = fill_gaps(imu.gyro_rad_s)
    acc = proc.accel_cal.apply(fill_gaps(imu.accel_mps2))
    return _Signals(
        t=t,
        fs=float(imu.rate_hz),
        gyro_raw=gyro_raw,
        gyro=gyro_raw - proc.gyro_bias,
        acc=acc,
        acc0=stand_reading(t, acc, run.stand_s),
        seg=t >= run.stand_s,
        gait_hz=run.gait_hz if run.gait_hz > 0 else _DEFAULT_GAIT_HZ,
    )


def _chains(sig: _Signals, ekf: AttitudeEkfParams) -> dict[str, FloatArray]:
    """The three attitude chains of Table 6.2, (N, 4) each."""
    q0 = initial_tilt(sig.acc0[None, :])
    return {
        "kalman_bias_corrected": run_ekf(ekf, sig.t, sig.gyro, sig.acc, sig.acc0),
        "bias_corrected_only": gyro_integrate(sig.t, sig.gyro, q0),
        "no_correction": gyro_integrate(sig.t, sig.gyro_raw, q0),
    }


def _refs(run: SimRun, sig: _Signals, q_sm: FloatArray, q_ekf: FloatArray) -> _Refs:
    assert run.mocap is not None
    clock = mocap_clock(sig.t, sig.gyro, run.mocap)
    moc = mocap_reference(sig.t, run.mocap, clock.offset_s, q_sm)
    delay = truth_lag_s(sig.t, sig.gyro, run.truth)
    delay_acc = accel_lag_s(sig.t, sig.acc, run.truth)
    acc_true = truth_reference(run.truth, sig.t, delay_s=delay_acc, band_hz=MOCAP_LOWPASS_HZ)
    return _Refs(
        mocap=moc,
        mocap_offset_s=clock.offset_s,
        truth=truth_reference(run.truth, sig.t, delay_s=delay, band_hz=MOCAP_LOWPASS_HZ),
        accel_true=np.stack(forward_up(acc_true.accel_s_mps2), 1),
        delay_s=delay,
        accel_delay_s=delay_acc,
        q_ekf=q_ekf,
    )


def _scores(signals: dict[str, FloatArray], ref: FloatArray, seg: NDArray[np.bool_]) -> dict:
    return {k: SignalScores.of(v[seg], ref[seg]) for k, v in signals.items()}


def _speed(
    sig: _Signals, kalman: FloatArray, fwd: FloatArray, v_ref: FloatArray, v_true: FloatArray
) -> tuple[RunSpeed, FloatArray]:
    """Speed integrated from the Kalman-filtered acceleration from the gait start on."""
    t, seg = sig.t, sig.seg
    k0 = int(np.argmax(seg))
    v_int = np.full(len(t), np.nan)
    v0 = float(np.nan_to_num(v_ref[k0]))
    v_int[k0:] = speed_by_integration(t[k0:], kalman[k0:], v0)
    v_raw = speed_by_integration(t[k0:], fwd[k0:], v0)
    err = v_int - v_ref
    speed = RunSpeed(
        end_error_mps=float(abs(err[-1])),
        error_slope_mps_per_s=float(abs(metrics.drift_slope(t[seg], err[seg]))),
        mocap_mean_speed_mps=float(np.nanmean(v_ref[seg])),
        truth_mean_speed_mps=float(np.nanmean(v_true[seg])),
        end_error_truth_mps=float(abs(v_int[-1] - v_true[-1])),
        end_error_unfiltered_truth_mps=float(abs(v_raw[-1] - v_true[-1])),
    )
    return speed, v_int


def _attitude_truth(sig: _Signals, q_ekf: FloatArray, q_true: FloatArray) -> AttitudeVsTruth:
    """The EKF against truth, and gyro integration from the true start (the gyro's error
    alone, no tilt error)."""
    ekf = score_attitude(sig.t, q_ekf, q_true).scores
    e_gyro = score_attitude(sig.t, gyro_integrate(sig.t, sig.gyro, q_true[0]), q_true).err_deg
    e_gyro = e_gyro[:, :2]
    return AttitudeVsTruth(
        roll_rmse_deg=ekf.roll_rmse_deg,
        pitch_rmse_deg=ekf.pitch_rmse_deg,
        drift_pitch_deg_s=float(abs(ekf.pitch_error_slope_deg_s)),
        gyro_only_rmse_deg=float(np.sqrt(np.nanmean(e_gyro**2))),
        gyro_only_end_deg=float(np.nanmax(np.abs(e_gyro[-1]))),
    )


def _reference_check(sig: _Signals, refs: _Refs, a_ref: FloatArray) -> ReferenceCheck:
    seg = sig.seg
    true_fwd = refs.accel_true[seg, 0]
    v_ref = np.nan_to_num(refs.mocap.v_s_mps[seg])
    return ReferenceCheck(
        mocap_vs_truth_rmse_y=float(metrics.rmse(a_ref[seg, 0], true_fwd)),
        mocap_vs_truth_rmse_z=float(metrics.rmse(a_ref[seg, 1], refs.accel_true[seg, 1])),
        truth_fwd_power_above_6hz=power_fraction_above(true_fwd, sig.fs, _HIGH_BAND_HZ),
        truth_fwd_rms=float(np.sqrt(np.nanmean((true_fwd - np.nanmean(true_fwd)) ** 2))),
        coriolis_rms_mps2=float(
            np.sqrt(np.nanmean(np.sum(np.cross(2.0 * sig.gyro[seg], v_ref) ** 2, 1)))
        ),
    )


def _gravity_free(proc: Processing, sig: _Signals, refs: _Refs, q_ekf: FloatArray) -> FloatArray:
    """(N, 2) forward/up acceleration, gravity removed with the EKF's (or the true) attitude;
    with ``proc.coriolis`` also the report's −2 Ω × v term, with the MoCap velocity."""
    q_for_g = refs.truth.q_ws if proc.truth_attitude else q_ekf
    if proc.coriolis:
        v = -np.nan_to_num(refs.mocap.v_s_mps)
        lin = gravity_free_accel(q_for_g, sig.acc, sig.gyro, v)
    else:
        lin = gravity_free_accel(q_for_g, sig.acc)
    return np.stack(forward_up(lin), 1)


@dataclass(frozen=True)
class _Accel:
    """Forward/up accelerations of the run, (N, 2) each, and the filtered forward one."""

    lin: FloatArray  # the IMU, gravity removed
    ref: FloatArray  # MoCap
    filtered: dict[str, FloatArray]


def _accel(proc: Processing, sig: _Signals, refs: _Refs, q_ekf: FloatArray) -> _Accel:
    lin = _gravity_free(proc, sig, refs, q_ekf)
    a_ref = np.stack(forward_up(refs.mocap.accel_s_mps2), 1)
    amp = mean_peak_amplitude(a_ref[sig.seg, 0], sig.fs, 2.0 * sig.gait_hz)
    filtered = filter_forward_accel(sig.t, lin[:, 0], sig.gait_hz, amplitude_mps2=amp)
    return _Accel(lin, a_ref, filtered)


def stretched_clock(mocap: MocapSeries, percent: float) -> MocapSeries:
    """``mocap`` with its clock stretched by ``1 + percent/100`` about the middle of its span.

    Against an IMU whose time base runs ``percent`` slow (its samples taken as exactly
    ``rate_hz`` apart), the MoCap frames then sit where that IMU would place them: at the
    middle, where one fitted offset aligns the two, no error; ``percent/100 · T/2`` at the
    ends of a run of length T.
    """
    t = np.asarray(mocap.t_s, dtype=np.float64)
    mid = 0.5 * (float(t[0]) + float(t[-1]))
    return replace(mocap, t_s=mid + (t - mid) * (1.0 + 1e-2 * percent))


def _shifted(
    run: SimRun, sig: _Signals, refs: _Refs, q_sm: FloatArray, acc: _Accel
) -> tuple[ShiftedScores, ...]:
    """The raw and filtered forward acceleration against MoCap aligned ``shift`` ms off, and
    against MoCap on a clock that drifts against the IMU's by ``CLOCK_ERRORS_PERCENT``."""
    assert run.mocap is not None
    cases = [(shift_ms, 0.0) for shift_ms in ALIGNMENT_SHIFTS_MS]
    cases += [(0.0, pct) for pct in CLOCK_ERRORS_PERCENT]
    out = []
    for shift_ms, pct in cases:
        offset = refs.mocap_offset_s + 1e-3 * shift_ms
        mocap = stretched_clock(run.mocap, pct) if pct else run.mocap
        ref = forward_up(mocap_reference(sig.t, mocap, offset, q_sm).accel_s_mps2)[0]
        scores = _scores({"raw": acc.lin[:, 0], **acc.filtered}, ref, sig.seg)
        raw = scores.pop("raw")
        out.append(ShiftedScores(shift_ms, raw, FilterScores(**scores), pct))
    return tuple(out)


def _axes(lin: FloatArray, ref: FloatArray, seg: NDArray[np.bool_]) -> AxisScores:
    return AxisScores(
        SignalScores.of(lin[seg, 0], ref[seg, 0]), SignalScores.of(lin[seg, 1], ref[seg, 1])
    )


def _traces(
    run: SimRun,
    sig: _Signals,
    chains: dict[str, FloatArray],
    refs: _Refs,
    acc: _Accel,
    v_int: FloatArray,
    variants: dict[str, FloatArray],
) -> CheetahTraces:
    assert run.mocap is not None
    angles = {k: body_angles_deg(q)[:, :2] for k, q in chains.items()}
    q_wm = resample_mocap(run.mocap, sig.t, refs.mocap_offset_s).q_wm
    return CheetahTraces(
        t_s=sig.t,
        angles_deg=angles,
        slopes=_slopes(sig.t, angles),
        mocap_deg=body_angles_deg(refs.mocap.q_ws)[:, :2],
        mocap_before_deg=body_angles_deg(q_wm)[:, :2],
        truth_deg=body_angles_deg(refs.truth.q_ws)[:, :2],
        fwd_raw=acc.lin[:, 0],
        filtered=acc.filtered,
        a_ref=acc.ref,
        a_true=refs.accel_true,
        lin_fwd_up=acc.lin,
        v_int=v_int,
        v_ref=forward_up(refs.mocap.v_s_mps)[0],
        v_true=refs.truth_fwd_speed,
        q_variants_pitch_deg=variants,
    )


def _slopes(t: FloatArray, angles_deg: dict[str, FloatArray]) -> DriftSlopes:
    return DriftSlopes(
        **{k: Slope(*(float(s) for s in metrics.drift_slope(t, a))) for k, a in angles_deg.items()}
    )


def _result(
    run: SimRun,
    proc: Processing,
    sig: _Signals,
    refs: _Refs,
    acc: _Accel,
    tr: CheetahTraces,
    speed: RunSpeed,
    tuning: dict[str, QTuning],
    shifted: tuple[ShiftedScores, ...],
) -> CheetahResult:
    seg, fwd, a_true = sig.seg, tr.fwd_raw, refs.accel_true
    undelayed = truth_reference(run.truth, sig.t, band_hz=MOCAP_LOWPASS_HZ).accel_s_mps2
    response = {
        k: gain_phase(sig.t[seg], v[seg], a_true[seg, 0], 2.0 * sig.gait_hz)
        for k, v in (("unfiltered", fwd), *acc.filtered.items())
    }
    true_bias = getattr(run.imu_state, "gyro_bias_rad_s", None)
    stand_bias = float("nan")
    if true_bias is not None:
        stand_bias = float(np.degrees(np.max(np.abs(np.nanmean(true_bias, 0) - proc.gyro_bias))))
    return CheetahResult(
        name=run.name,
        slopes=tr.slopes,
        vs_mocap=FilterScores(**_scores(acc.filtered, acc.ref[:, 0], seg)),
        vs_truth=FilterScores(**_scores(acc.filtered, a_true[:, 0], seg)),
        axes_mocap=_axes(acc.lin, acc.ref, seg),
        axes_truth=_axes(acc.lin, a_true, seg),
        speed=speed,
        attitude_truth=_attitude_truth(sig, refs.q_ekf, refs.truth.q_ws),
        response=FilterResponse(**response),
        reference=_reference_check(sig, refs, acc.ref),
        time_offset_error_ms=1e3 * (refs.mocap_offset_s - run.mocap_offset_s - refs.delay_s),
        stand_bias_deg_s=stand_bias,
        imu_delay_ms=1e3 * refs.delay_s,
        y_corr_truth_no_delay=metrics.correlation(fwd[seg], forward_up(undelayed)[0][seg]),
        accel_delay_ms=1e3 * refs.accel_delay_s,
        accel_repeats=int(np.sum(np.all(np.diff(run.imu.accel_mps2, axis=0) == 0, axis=1))),
        q_tuning=tuning,
        vs_mocap_shifted=shifted,
    )


def analyse_cheetah_run(
    run: SimRun,
    proc: Processing,
    q_sm: FloatArray,
    ekf: AttitudeEkfParams,
    q_variants: dict[str, float] | None = None,
) -> CheetahAnalysis:
    """One cheetah_run through the report's chain plus the truth comparison.

    Args:
        run: the recording (with MoCap).
        proc: the processing switches.
        q_sm: MoCap-body → sensor rotation from the orient_run.
        ekf: attitude EKF tuning.
        q_variants: ``{label: gyro noise density}`` EKF variants for Figure 6.4.
    """
    sig = _signals(run, proc)
    chains = _chains(sig, ekf)
    refs = _refs(run, sig, q_sm, chains["kalman_bias_corrected"])
    acc = _accel(proc, sig, refs, refs.q_ekf)
    v_ref = forward_up(refs.mocap.v_s_mps)[0]
    speed, v_int = _speed(sig, acc.filtered["kalman"], acc.lin[:, 0], v_ref, refs.truth_fwd_speed)
    variants = {}
    if q_variants:
        variants = q_variant_pitch_deg(ekf, q_variants, sig.t, sig.gyro, sig.acc, sig.acc0)
    traces = _traces(run, sig, chains, refs, acc, v_int, variants)
    tuning = {}
    if q_variants:
        tuning = q_tuning(q_variants, variants, ekf, traces.angles_deg[CHAINS[0]][:, 1],
                           traces.mocap_deg[:, 1], traces.truth_deg[:, 1])  # fmt: skip
    shifted = _shifted(run, sig, refs, q_sm, acc)
    result = _result(run, proc, sig, refs, acc, traces, speed, tuning, shifted)
    return CheetahAnalysis(result, traces)
