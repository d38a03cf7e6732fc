"""The estimator interface: what every attitude estimator takes, gives and may stream.

An estimator is any object with a ``name``, a ``streaming`` flag and ``run(imu) -> Estimate``
(:class:`Estimator`). A streaming one also has ``reset()``, ``update(gyro_rad_s, accel_mps2,
dt_s)`` and a ``state`` property that gets a copy of its state and restores one
(:class:`StreamingFilter`, together :class:`StreamingEstimator`). These are structural
protocols: a class written elsewhere conforms by having the members, it need not inherit from
anything here. :mod:`estimation.estimators.registry` lists the built-in ones and builds them
from an :class:`EstimatorConfig`.

Every batch run starts from :func:`prepare_imu`, the one place that turns a log's IMU channel
into estimator input: samples flagged invalid become NaN rows (a filter skips and flags them),
saturated samples keep their gyro but lose their accelerometer reading, and the time step of
sample k is ``t_k − t_{k−1}`` (the first sample gets the median step). Estimators that take no
flags (the library baselines) use :meth:`ImuArrays.held`, the causal gap fill of
:func:`estimation.signal.fill_gaps` on whole samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..signal import fill_gaps
from ..types import ControlSeries, ImuSeries, LegSensorSeries
from .param_file import is_param_file
from .param_sets import PARAM_SETS

__all__ = [
    "PARAM_SETS",
    "Estimate",
    "EstimateInfo",
    "Estimator",
    "EstimatorConfig",
    "ImuArrays",
    "StreamSample",
    "StreamingEstimator",
    "StreamingFilter",
    "prepare_imu",
]

FloatArray = NDArray[np.float64]


def _frozen_mapping(m: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(m or {}))


@dataclass(frozen=True)
class EstimatorConfig:
    """What a registry factory builds an estimator from.

    Attributes:
        param_set: one of :data:`PARAM_SETS`.
        rate_hz: sample rate of the data (Hz), or None if not known yet.
        chip_settings: the chip settings a log records (``ImuRawSeries.settings``: ranges,
            rates, register values; SI-named numbers). The gyro low-pass must be given as its
            bandwidth ``gyro_dlpf_hz`` (the register → bandwidth table is the caller's).
        chip_source: where ``chip_settings`` came from, recorded in the estimate's info.
        control: the controller's commands and CPG phase (a log's ``/control/block``), for
            the estimators that need them (``legged``); None if the log has none.
        legs: measured joint angles and foot touch flags (a log's ``/legs/block``), which
            the legged filters use when present; None if the robot has no such sensors.
        diagnostics: also return the consistency diagnostics an estimator has (its tilt
            covariance and NIS, :attr:`Estimate.tilt_cov_w`, :attr:`Estimate.nis`); off by
            default (they cost memory on long logs).
    """

    param_set: str = "broad"
    rate_hz: float | None = None
    chip_settings: Mapping[str, float] = field(default_factory=dict)
    chip_source: str = "given"
    control: ControlSeries | None = None
    legs: LegSensorSeries | None = None
    diagnostics: bool = False

    def __post_init__(self) -> None:
        if self.param_set not in PARAM_SETS and not is_param_file(self.param_set):
            raise InputError(
                f"unknown parameter set {self.param_set!r}",
                "EstimatorConfig.param_set",
                f"use one of {', '.join(PARAM_SETS)} or a parameter file (*.toml)",
            )
        if self.rate_hz is not None and not (np.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise InputError(
                f"must be a positive number, got {self.rate_hz!r}",
                "EstimatorConfig.rate_hz",
                "pass the sample rate in Hz or None",
            )
        object.__setattr__(self, "chip_settings", _frozen_mapping(self.chip_settings))


@dataclass(frozen=True)
class ImuArrays:
    """IMU samples prepared for an estimator (see the module docstring).

    Attributes:
        t_s: (N,) sample times, s.
        gyro_rad_s: (N, 3) angular rate, sensor frame, NaN rows where invalid.
        accel_mps2: (N, 3) specific force, sensor frame, NaN rows where invalid or saturated.
        dt_s: (N,) time since the previous sample, s (the median step for the first).
        period_s: median sample period, s (for libraries that take one fixed period).
    """

    t_s: FloatArray
    gyro_rad_s: FloatArray
    accel_mps2: FloatArray
    dt_s: FloatArray
    period_s: float

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def held(self) -> tuple[FloatArray, FloatArray]:
        """Gyro and accelerometer with every incomplete sample replaced by the last complete
        one (``fill_gaps(…, "hold")`` on the (N, 6) rows): for estimators that take no flags."""
        both = fill_gaps(np.hstack([self.gyro_rad_s, self.accel_mps2]), "hold")
        return np.ascontiguousarray(both[:, :3]), np.ascontiguousarray(both[:, 3:])


def prepare_imu(imu: ImuSeries) -> ImuArrays:
    """Estimator input from an IMU series: flags applied as NaN, dt from the stamps.

    Raises:
        InputError: fewer than 2 samples, or shapes that do not match.
    """
    imu.validate("ImuSeries")
    if len(imu) < 2:
        raise InputError(
            f"{len(imu)} IMU sample(s); an estimator needs at least 2",
            "ImuSeries",
            "pass a recording with an IMU channel",
        )
    t = np.asarray(imu.t_s, dtype=np.float64)
    steps = np.diff(t)
    period = float(np.median(steps))
    dt = np.empty_like(t)
    dt[0] = period
    dt[1:] = steps
    gyro = np.array(imu.gyro_rad_s, dtype=np.float64)
    acc = np.array(imu.accel_mps2, dtype=np.float64)
    if imu.valid is not None:
        bad = ~np.asarray(imu.valid, dtype=bool)
        gyro[bad] = np.nan
        acc[bad] = np.nan
    if imu.saturated is not None:
        acc[np.asarray(imu.saturated, dtype=bool)] = np.nan
    return ImuArrays(t_s=t, gyro_rad_s=gyro, accel_mps2=acc, dt_s=dt, period_s=period)


@dataclass(frozen=True)
class EstimateInfo:
    """Diagnostics of one run: what was used and what was skipped (JSON-ready by ``to_dict``).

    Attributes:
        params: the estimator's parameters, SI-named numbers (empty: library defaults).
        skipped_samples: samples the estimator skipped entirely, or None if it does not say.
        period_s: the fixed period given to estimators that take one, or None.
        param_set: how the parameter set was chosen (name, chip settings), or None.
        details: further estimator-specific diagnostics, JSON-ready values by name (the
            gyro-only start-up choices are ``details["start"]``).
    """

    params: Mapping[str, float] = field(default_factory=dict)
    skipped_samples: int | None = None
    period_s: float | None = None
    param_set: Mapping[str, Any] | None = None
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", _frozen_mapping(self.params))
        object.__setattr__(self, "details", _frozen_mapping(self.details))
        if self.param_set is not None:
            object.__setattr__(self, "param_set", _frozen_mapping(self.param_set))

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of the fields that are set (for run metadata)."""
        out: dict[str, Any] = {}
        if self.params:
            out["params"] = dict(self.params)
        if self.skipped_samples is not None:
            out["skipped_samples"] = self.skipped_samples
        if self.period_s is not None:
            out["period_s"] = self.period_s
        if self.param_set is not None:
            out["param_set"] = dict(self.param_set)
        out.update(self.details)
        return out


@dataclass(frozen=True)
class Estimate:
    """What an estimator's batch run gives: attitude (and what else it estimates) per sample.

    Attributes:
        name: the estimator's name.
        t_s: (N,) sample times, s.
        q_ws: (N, 4) sensor→world quaternion, scalar first.
        omega_s_rad_s: (N, 3) angular rate, sensor frame, bias removed, or None.
        p_w_m: (N, 3) position in the world frame, m, or None.
        v_w_mps: (N, 3) velocity in the world frame, m/s, or None.
        info: diagnostics of the run.
        tilt_cov_w: (N, 2, 2) covariance of the horizontal tilt error about world x and y,
            rad² (the error ``δθ`` of ``q_true = Exp(δθ) ⊗ q_ws``), or None: the estimator has
            none or diagnostics were not asked for (:attr:`EstimatorConfig.diagnostics`).
        nis: (N,) normalised innovation squared of each correction (NaN where none), or None.
        nis_dof: degrees of freedom of ``nis``.
    """

    name: str
    t_s: FloatArray
    q_ws: FloatArray
    omega_s_rad_s: FloatArray | None = None
    p_w_m: FloatArray | None = None
    v_w_mps: FloatArray | None = None
    info: EstimateInfo = field(default_factory=EstimateInfo)
    tilt_cov_w: FloatArray | None = None
    nis: FloatArray | None = None
    nis_dof: int = 2

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


class StreamSample(Protocol):
    """One streaming output: at least the attitude and the gyro bias estimate."""

    @property
    def q_ws(self) -> FloatArray:
        """(4,) sensor→world quaternion, scalar first."""
        ...

    @property
    def gyro_bias_rad_s(self) -> FloatArray:
        """(3,) gyro bias estimate, sensor frame (rad/s); NaN if the estimator has none."""
        ...


@runtime_checkable
class StreamingFilter(Protocol):
    """A filter that runs one sample at a time (the recorder's live estimator)."""

    def reset(self) -> None:
        """Back to the initial state."""
        ...

    def update(self, gyro_rad_s: ArrayLike, accel_mps2: ArrayLike, dt_s: float) -> StreamSample:
        """One sample in (sensor frame, rad/s, m/s², s since the previous one); estimate out."""
        ...

    @property
    def state(self) -> Any:
        """A copy of the filter state; assigning one restores it."""
        ...

    @state.setter
    def state(self, value: Any) -> None: ...


@runtime_checkable
class Estimator(Protocol):
    """An attitude estimator run on a whole IMU series."""

    name: str
    """The estimator's name (the registry's, for built-ins)."""
    streaming: bool
    """True if it also has the :class:`StreamingFilter` members."""

    def run(self, imu: ImuSeries) -> Estimate:
        """Estimates for every sample of ``imu`` (prepared with :func:`prepare_imu`)."""
        ...

    def params_dict(self) -> dict[str, float]:
        """The parameters it runs with, SI-named numbers (empty: library defaults)."""
        ...


@runtime_checkable
class StreamingEstimator(Estimator, StreamingFilter, Protocol):
    """An :class:`Estimator` that also streams; ``run`` continues from the current state."""
