"""The reproduction's numbers in one typed object, and what ``summary.json`` is made of.

:class:`ReproductionSummary` holds every step's result and the means over the cheetah_runs;
the report, the claims and ``summary.json`` (:func:`summary_json`) are all rendered from it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from estimation.serialization import dumps_json

from .beyond import BeyondResult
from .results import (
    AblationRow,
    AxisBias,
    AxisScores,
    CalibrationInfo,
    CheetahResult,
    DriftSlopes,
    FilterScores,
    GyroBiasResult,
    GyroErrorRow,
    MeanStd,
    MountResult,
    OrientResult,
    PresetScores,
    QTuning,
    SensorAssumptions,
    SignalScores,
)

__all__ = [
    "FilterStats",
    "GainPhaseStats",
    "GyroOnlyStats",
    "PerRunFilters",
    "ReferenceStats",
    "ReproductionSummary",
    "ResponseStats",
    "RunMeta",
    "ShiftedStats",
    "SignalStats",
    "SpeedStats",
    "summarise",
    "summary_json",
]


@dataclass(frozen=True)
class RunMeta:
    """What was run: configuration, scenario seeds, EKF tuning and wall time."""

    seed: int
    quick: bool
    imu_preset: str
    n_cheetah_runs: int
    cheetah_duration_s: float
    calib_duration_s: float
    orient_duration_s: float
    static_recordings: int
    scenario_seeds: Mapping[str, int]
    ekf: Mapping[str, float]
    ekf_preset: str
    runtime_s: float
    model_variant: str = "rigid"


@dataclass(frozen=True)
class SignalStats:
    """Mean ± std over runs of :class:`~estimation.evaluation.SignalScores`."""

    corr: MeanStd
    snr_db: MeanStd
    rmse: MeanStd


@dataclass(frozen=True)
class FilterStats:
    """Table 6.3: each filter's scores, mean ± std over the cheetah_runs."""

    lowpass: SignalStats
    median: SignalStats
    kalman: SignalStats


@dataclass(frozen=True)
class ShiftedStats:
    """Scores against a MoCap aligned ``shift_ms`` off (positive: MoCap later) or with the IMU
    time base ``clock_error_percent`` off (:class:`~.results.ShiftedScores`), mean ± std over
    runs: the unfiltered forward signal and each filter."""

    shift_ms: float
    raw: SignalStats
    filters: FilterStats
    clock_error_percent: float = 0.0


@dataclass(frozen=True)
class PerRunFilters:
    """One run's Table 6.3 scores against MoCap and truth, and the unfiltered one vs truth."""

    name: str
    mocap: FilterScores
    truth: FilterScores
    unfiltered_truth: SignalScores


@dataclass(frozen=True)
class GainPhaseStats:
    gain: MeanStd
    phase_deg: MeanStd


@dataclass(frozen=True)
class ResponseStats:
    """Gain and phase at the trot's 2 × gait frequency, mean ± std over runs."""

    unfiltered: GainPhaseStats
    lowpass: GainPhaseStats
    median: GainPhaseStats
    kalman: GainPhaseStats


@dataclass(frozen=True)
class ReferenceStats:
    """:class:`~.results.ReferenceCheck`, mean ± std over runs."""

    mocap_vs_truth_rmse_y: MeanStd
    mocap_vs_truth_rmse_z: MeanStd
    truth_fwd_power_above_6hz: MeanStd
    truth_fwd_rms: MeanStd
    coriolis_rms_mps2: MeanStd


@dataclass(frozen=True)
class GyroOnlyStats:
    """Gyro-only integration from the true start, vs truth, mean ± std over runs, °."""

    gyro_only_rmse_deg: MeanStd
    gyro_only_end_deg: MeanStd


@dataclass(frozen=True)
class SpeedStats:
    """:class:`~.results.RunSpeed`, mean ± std over runs."""

    end_error_mps: MeanStd
    error_slope_mps_per_s: MeanStd
    mocap_mean_speed_mps: MeanStd
    truth_mean_speed_mps: MeanStd
    end_error_truth_mps: MeanStd
    end_error_unfiltered_truth_mps: MeanStd


@dataclass(frozen=True)
class ReproductionSummary:
    """Every number of a reproduction (see the report for what each table means).

    ``table_*`` are the report's tables (3.1: remaining accelerometer bias per method; 6.2:
    drift slopes per run and chain; 6.3: filters vs MoCap / truth, mean ± std over runs; 6.4:
    unfiltered forward (Y) vs up (Z), mean over runs). The per-run lists follow the order of
    ``table_6_2``. ``gyro_error_sources``: ``{run: {error group: row}}``;
    ``orient_ekf_presets``: other EKF tunings on orient_run; ``q_tuning``: Figure 6.4's
    comparison on cheetah_run1; ``mount``: the IMU mount's signature on cheetah_run1 (default
    model and rigid); ``alignment_shifts``: Tables 6.3/6.4 against a MoCap aligned off by a
    few tens of ms, or with the IMU's time base a percent or two off; ``beyond``: per
    cheetah_run, the report's chain beside the legged-inertial filters (:mod:`.beyond`).
    """

    meta: RunMeta
    table_3_1: Mapping[str, AxisBias]
    calibration: CalibrationInfo
    gyro_bias: GyroBiasResult
    orient_run: OrientResult
    table_6_2: Mapping[str, DriftSlopes]
    table_6_3_mocap: FilterStats
    table_6_3_truth: FilterStats
    table_6_4_mocap: AxisScores
    table_6_4_truth: AxisScores
    table_6_3_per_run: tuple[PerRunFilters, ...]
    filter_response: ResponseStats
    reference: ReferenceStats
    gyro_error_sources: Mapping[str, Mapping[str, GyroErrorRow]]
    orient_ekf_presets: Mapping[str, PresetScores]
    q_tuning: Mapping[str, QTuning]
    gyro_only_cheetah: GyroOnlyStats
    sensor: SensorAssumptions
    speed: SpeedStats
    time_offset_error_ms: tuple[float, ...]
    imu_delay_ms: tuple[float, ...]
    accel_delay_ms: tuple[float, ...]
    accel_repeats: tuple[int, ...]
    y_corr_truth_no_delay: tuple[float, ...]
    ablations: tuple[AblationRow, ...]
    mount: MountResult | None = None
    alignment_shifts: tuple[ShiftedStats, ...] = ()
    beyond: tuple[BeyondResult, ...] = ()

    def ablation(self, name: str) -> AblationRow | None:
        """The ablation row called ``name`` (None without ablations)."""
        return next((r for r in self.ablations if r.name == name), None)


def _stats(cls: type, items: Sequence[Any]) -> Any:
    """``cls`` (a dataclass of :class:`MeanStd`) over the same-named fields of ``items``."""
    return cls(**{f.name: MeanStd.of(getattr(x, f.name) for x in items) for f in fields(cls)})


def _signal_stats(scores: Sequence[SignalScores]) -> SignalStats:
    return _stats(SignalStats, scores)


def _filter_stats(per_run: Sequence[FilterScores]) -> FilterStats:
    return FilterStats(
        *(_signal_stats([getattr(r, f) for r in per_run]) for f in ("lowpass", "median", "kalman"))
    )


def _axis_means(per_run: Sequence[AxisScores]) -> AxisScores:
    def mean(axis: str) -> SignalScores:
        s = _signal_stats([getattr(r, axis) for r in per_run])
        return SignalScores(s.corr.mean, s.snr_db.mean, s.rmse.mean)

    return AxisScores(mean("y"), mean("z"))


def _response(cheetah: Sequence[CheetahResult]) -> ResponseStats:
    def of(name: str) -> GainPhaseStats:
        pairs = [getattr(c.response, name) for c in cheetah]
        return GainPhaseStats(MeanStd.of(p.gain for p in pairs),
                              MeanStd.of(p.phase_deg for p in pairs))  # fmt: skip

    return ResponseStats(*(of(f.name) for f in fields(ResponseStats)))


def _shifted_stats(cheetah: Sequence[CheetahResult]) -> tuple[ShiftedStats, ...]:
    """Per MoCap alignment shift: raw and filter scores, mean ± std over runs."""
    if not cheetah or not cheetah[0].vs_mocap_shifted:
        return ()
    out = []
    for k, first in enumerate(cheetah[0].vs_mocap_shifted):
        rows = [c.vs_mocap_shifted[k] for c in cheetah]
        out.append(
            ShiftedStats(
                shift_ms=first.shift_ms,
                raw=_signal_stats([r.raw for r in rows]),
                filters=_filter_stats([r.filters for r in rows]),
                clock_error_percent=first.clock_error_percent,
            )
        )
    return tuple(out)


def summarise(
    meta: RunMeta,
    calibration: tuple[Mapping[str, AxisBias], CalibrationInfo],
    gyro_bias: GyroBiasResult,
    orient: tuple[OrientResult, Mapping[str, PresetScores]],
    cheetah: Sequence[CheetahResult],
    error_sources: Mapping[str, Mapping[str, GyroErrorRow]],
    sensor: SensorAssumptions,
    ablations: Sequence[AblationRow],
    mount: MountResult | None = None,
    beyond: Sequence[BeyondResult] = (),
) -> ReproductionSummary:
    """Every step's result and the means over the cheetah_runs in one object."""
    return ReproductionSummary(
        meta=meta,
        table_3_1=calibration[0],
        calibration=calibration[1],
        gyro_bias=gyro_bias,
        orient_run=orient[0],
        table_6_2={c.name: c.slopes for c in cheetah},
        table_6_3_mocap=_filter_stats([c.vs_mocap for c in cheetah]),
        table_6_3_truth=_filter_stats([c.vs_truth for c in cheetah]),
        table_6_4_mocap=_axis_means([c.axes_mocap for c in cheetah]),
        table_6_4_truth=_axis_means([c.axes_truth for c in cheetah]),
        table_6_3_per_run=tuple(
            PerRunFilters(c.name, c.vs_mocap, c.vs_truth, c.axes_truth.y) for c in cheetah
        ),
        filter_response=_response(cheetah),
        reference=_stats(ReferenceStats, [c.reference for c in cheetah]),
        gyro_error_sources=error_sources,
        orient_ekf_presets=orient[1],
        q_tuning=cheetah[0].q_tuning,
        gyro_only_cheetah=_stats(GyroOnlyStats, [c.attitude_truth for c in cheetah]),
        sensor=sensor,
        speed=_stats(SpeedStats, [c.speed for c in cheetah]),
        time_offset_error_ms=tuple(c.time_offset_error_ms for c in cheetah),
        imu_delay_ms=tuple(c.imu_delay_ms for c in cheetah),
        accel_delay_ms=tuple(c.accel_delay_ms for c in cheetah),
        accel_repeats=tuple(c.accel_repeats for c in cheetah),
        y_corr_truth_no_delay=tuple(c.y_corr_truth_no_delay for c in cheetah),
        ablations=tuple(ablations),
        mount=mount,
        beyond=tuple(beyond),
        alignment_shifts=_shifted_stats(cheetah),
    )


def summary_json(summary: ReproductionSummary) -> str:
    """``summary.json``: the summary as JSON (NaN as null, keys sorted)."""
    return dumps_json(summary, indent=2, unknown="raise") + "\n"
