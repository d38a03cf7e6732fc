"""Parameters of the simulated RoBoard RM-G146 as its driver reads it, and the presets.

:class:`ImuParams` holds the driver's settings (read rate, jitter, drops, latency, mounting)
and the four chip parameter sets of :mod:`sim.imu_chips`. Every error term can be switched off
by name (:data:`ERROR_TERMS`), independently of its magnitude:
``params.without("noise", "jitter")`` or ``params.only("turn_on_bias")``. Presets:
:func:`preset` ``"seed_2012"`` (the report's configuration, default), ``"better"``
(±500 °/s, 200 Hz) and ``"ideal"`` (no error term at all); :func:`load_imu_params` applies a
TOML file of overrides to one of them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from estimation.chips import mpu3050
from estimation.errors import InputError
from estimation.serialization import load_toml

from .imu_chips import AccelParams, GyroParams, MagParams, TemperatureParams, nonneg, vec3

__all__ = [
    "ERROR_TERMS",
    "PRESETS",
    "AccelParams",
    "GyroParams",
    "ImuParams",
    "MagParams",
    "TemperatureParams",
    "load_imu_params",
    "preset",
]

DRIVER_RATE_RANGE_HZ = (50.0, 1000.0)  # Output rates this model supports (issue #3).

# Names of the switchable error terms (see ImuParams.enabled).
ERROR_TERMS: tuple[str, ...] = (
    "turn_on_bias",  # constant offset: fixed part + random draw per run
    "bias_instability",  # first-order Gauss–Markov bias, gyro σ from the full scale
    "bias_random_walk",  # rate random walk
    "noise",  # white noise per output sample
    "scale",  # per-axis scale-factor error
    "misalignment",  # axis misalignment / cross-axis sensitivity
    "mounting",  # rotation of the chip on the trunk on top of Q_BS_NOMINAL
    "temperature",  # gyro bias temperature coefficient
    "hard_iron",  # magnetometer offset
    "soft_iron",  # magnetometer gain/cross-coupling matrix
    "lowpass",  # chip low-pass filters (gyro DLPF, accel LPF)
    "quantisation",  # integer counts
    "saturation",  # full-scale clipping and mag overflow
    "jitter",  # sample-time jitter of the driver's reads
    "drops",  # dropped samples
    "time_offset",  # constant offset of the reported timestamps
    "latency",  # delay between the chip's sample and the driver's read
    "timebase",  # the driver's reads slower than the period its timestamps assume
)


@dataclass(frozen=True)
class ImuParams:
    """The whole RM-G146 as read by its driver.

    Attributes:
        rate_hz: driver read rate = rate of the output series, Hz (50 … 1000; seed: 50).
        accel, gyro, mag, temperature: chip parameters.
        with_mag: simulate the magnetometer (the report did not use it, §4.1).
        mounting_error_rotvec_rad: fixed rotation of the chip on the trunk, on top of
            ``Q_BS_NOMINAL`` (3,), rotation vector in the nominal sensor frame, rad.
        mounting_error_std_rad: σ per axis of a random extra mounting rotation, rad (J).
        jitter_std_s: σ of the driver's read time around its nominal period, s.
        drop_probability: probability that a read is lost, per sample.
        time_offset_s: constant offset added to every reported timestamp, s.
        latency_s: delay between the chip's newest sample and the read that returns it, s.
        stamp_period_error: fraction by which the driver's real read period exceeds the period
            its timestamps assume (term ``timebase``). A loop that sleeps one period after
            each read and writes sample k as k / ``rate_hz`` (the report's driver wrote its
            50 Hz samples to a text file, §6.1, and the report resampled MoCap "to 50 Hz" and
            offset it by hand, §6.2) runs slow by the read's own duration: its stamps fall
            behind the true read times by ``stamp_period_error`` × t. 0 (default): the
            stamps are the read times, as the project's recorder writes them.
        enabled: error terms that are on (subset of :data:`ERROR_TERMS`).
        name: preset name, for the log metadata.
    """

    rate_hz: float = 50.0
    accel: AccelParams = field(default_factory=AccelParams)
    gyro: GyroParams = field(default_factory=GyroParams)
    mag: MagParams = field(default_factory=MagParams)
    temperature: TemperatureParams = field(default_factory=TemperatureParams)
    with_mag: bool = True
    mounting_error_rotvec_rad: tuple[float, float, float] = (0.01, -0.015, 0.02)
    mounting_error_std_rad: float = 0.0
    jitter_std_s: float = 0.0005
    drop_probability: float = 0.002
    time_offset_s: float = 0.0
    latency_s: float = 0.001
    stamp_period_error: float = 0.0
    enabled: frozenset[str] = frozenset(ERROR_TERMS)
    name: str = "seed_2012"

    def __post_init__(self) -> None:
        lo, hi = DRIVER_RATE_RANGE_HZ
        if not (isinstance(self.rate_hz, int | float) and lo <= self.rate_hz <= hi):
            raise InputError(
                f"rate {self.rate_hz!r} Hz outside the supported {lo:g} … {hi:g} Hz",
                where="imu.rate_hz",
            )
        gyro_max = mpu3050.DLPF[self.gyro.dlpf_cfg][1]
        if self.rate_hz > gyro_max:
            raise InputError(
                f"rate {self.rate_hz:g} Hz above the gyro's maximum {gyro_max:g} Hz",
                where="imu.rate_hz",
            )
        object.__setattr__(self, "enabled", frozenset(self.enabled))
        unknown = set(self.enabled) - set(ERROR_TERMS)
        if unknown:
            raise InputError(
                f"unknown error term(s) {sorted(unknown)}",
                where="imu.enabled",
                fix=f"known: {', '.join(ERROR_TERMS)}",
            )
        object.__setattr__(
            self,
            "mounting_error_rotvec_rad",
            vec3(self.mounting_error_rotvec_rad, "imu.mounting_error_rotvec_rad"),
        )
        nonneg(self, "imu", "mounting_error_std_rad", "jitter_std_s", "latency_s")
        if not (0.0 <= self.drop_probability < 1.0):
            raise InputError(
                f"must be in [0, 1), got {self.drop_probability!r}", where="imu.drop_probability"
            )
        if self.jitter_std_s > 0.5 / self.rate_hz:
            raise InputError(
                f"jitter {self.jitter_std_s:g} s is more than half the period",
                where="imu.jitter_std_s",
            )
        if not (
            isinstance(self.stamp_period_error, int | float)
            and 0.0 <= self.stamp_period_error < 0.5
        ):
            raise InputError(
                f"must be in [0, 0.5), got {self.stamp_period_error!r}",
                where="imu.stamp_period_error",
            )
        if not math.isfinite(self.time_offset_s):
            raise InputError("must be finite", where="imu.time_offset_s")

    def on(self, term: str) -> bool:
        """Whether error term ``term`` is switched on."""
        return term in self.enabled

    def without(self, *terms: str) -> ImuParams:
        """Copy with the named error terms switched off."""
        return dataclasses.replace(self, enabled=self.enabled - set(terms))

    def only(self, *terms: str) -> ImuParams:
        """Copy with exactly the named error terms switched on."""
        return dataclasses.replace(self, enabled=frozenset(terms))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (for log metadata); ``from_dict`` reverses it."""
        d = dataclasses.asdict(self)
        d["enabled"] = sorted(self.enabled)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "imu") -> ImuParams:
        """Build from a (possibly partial) nested dict; unknown fields raise InputError."""
        return _replace_nested(cls(), data, where)

    def replace(self, **changes: Any) -> ImuParams:
        """Copy with fields changed; dotted names reach the chips: ``gyro__range_dps=500``."""
        nested: dict[str, Any] = {}
        for key, value in changes.items():
            parts = key.split("__")
            d = nested
            for p in parts[:-1]:
                d = d.setdefault(p, {})
            d[parts[-1]] = value
        return _replace_nested(self, nested, "imu")


def _replace_nested(obj: Any, data: dict[str, Any], where: str) -> Any:
    names = {f.name: f for f in dataclasses.fields(obj)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise InputError(
                f"unknown field '{key}'", where=where, fix=f"known: {', '.join(sorted(names))}"
            )
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            kwargs[key] = _replace_nested(current, value, f"{where}.{key}")
        elif key == "enabled":
            kwargs[key] = frozenset(value)
        else:
            kwargs[key] = value
    try:
        return dataclasses.replace(obj, **kwargs)
    except TypeError as exc:
        raise InputError(f"bad value ({exc})", where=where) from None


def _seed_2012() -> ImuParams:
    return ImuParams()


def _better() -> ImuParams:
    return ImuParams(
        rate_hz=200.0,
        accel=AccelParams(range_g=4, odr_hz=400.0),
        gyro=GyroParams(range_dps=500, odr_hz=200.0, dlpf_cfg=3),
        mag=MagParams(range_gauss=1.9, odr_hz=75.0),
        name="better",
    )


def _report_2012() -> ImuParams:
    """The seed's chips as the report's driver logged them: reads 1.5 % slower than the 50 Hz
    its sample stamps assume (``stamp_period_error``; an estimate fitted on training seeds,
    see models/cheetah_cub/README.md, "The report's time base")."""
    return dataclasses.replace(_seed_2012(), stamp_period_error=0.015, name="report_2012")


def _ideal() -> ImuParams:
    return ImuParams(enabled=frozenset(), name="ideal")


PRESETS = {
    "seed_2012": _seed_2012,
    "report_2012": _report_2012,
    "better": _better,
    "ideal": _ideal,
}


def load_imu_params(path: str | Path, base: str = "seed_2012") -> ImuParams:
    """Parameters from a TOML file of overrides on top of preset ``base``.

    Top-level keys are :class:`ImuParams` fields (``rate_hz``, ``jitter_std_s``, ``enabled``
    ...), tables ``[gyro]``, ``[accel]``, ``[mag]``, ``[temperature]`` override the chips;
    a top-level ``preset = "better"`` picks another base.

    Raises:
        InputError: missing or invalid file, unknown field, invalid value (naming it).
    """
    data = load_toml(path, "IMU parameter file")
    base_name = str(data.pop("preset", base))
    try:
        return _replace_nested(preset(base_name), data, "imu")
    except InputError as exc:
        raise InputError(exc.what, where=f"{path}: {exc.where}", fix=exc.fix) from None


def preset(name: str = "seed_2012") -> ImuParams:
    """Named parameter set: ``seed_2012`` (default), ``better`` or ``ideal``.

    Raises:
        InputError: for an unknown name.
    """
    try:
        return PRESETS[name]()
    except KeyError:
        raise InputError(
            f"unknown IMU preset '{name}'", where="IMU preset", fix=f"use one of {sorted(PRESETS)}"
        ) from None
