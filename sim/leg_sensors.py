"""Joint encoders and foot touch sensors for a simulated robot that has them (issue 11).

The Cheetah-cub has neither; these model what a robot with them would log
(``/legs/block``, :class:`~estimation.types.LegSensorSeries`), so the legged filter's
encoder and touch-sensor inputs can be tested against the simulator's truth:

- **encoders**: the true joint angles, read at ``rate_hz`` on the truth's clock, plus white
  noise of σ ``encoder_noise_rad`` (from the run's generator), quantised to
  ``encoder_resolution_rad`` (default 2π / 4096: a 12-bit magnetic encoder);
- **touch**: each foot's true contact (any contact of the foot geom), read at the same times.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from estimation.errors import InputError
from estimation.types import LegSensorSeries, TruthSeries

__all__ = ["LegSensorParams", "simulate_leg_sensors"]

LEG_NAMES = ("FL", "FR", "RL", "RR")  # the truth's contact columns


@dataclass(frozen=True)
class LegSensorParams:
    """Which leg sensors a simulated robot has, and how good they are.

    Attributes:
        encoder_noise_rad: σ of the encoders' white noise, rad; None = no encoders.
        encoder_resolution_rad: one encoder count, rad (0 = not quantised).
        touch: the feet have touch sensors.
        rate_hz: reading rate of both, Hz.
    """

    encoder_noise_rad: float | None = None
    encoder_resolution_rad: float = 2.0 * math.pi / 4096
    touch: bool = False
    rate_hz: float = 100.0

    def __post_init__(self) -> None:
        if self.encoder_noise_rad is not None and not (
            math.isfinite(self.encoder_noise_rad) and self.encoder_noise_rad >= 0.0
        ):
            raise InputError(
                f"encoder noise {self.encoder_noise_rad!r} rad",
                "LegSensorParams.encoder_noise_rad",
                "give a noise σ ≥ 0",
            )
        if not (math.isfinite(self.encoder_resolution_rad) and self.encoder_resolution_rad >= 0):
            raise InputError(
                f"encoder resolution {self.encoder_resolution_rad!r} rad",
                "LegSensorParams.encoder_resolution_rad",
                "give a resolution ≥ 0",
            )
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 1000.0):
            raise InputError(
                f"rate {self.rate_hz!r} Hz", "LegSensorParams.rate_hz", "use 1-1000 Hz"
            )

    @property
    def any(self) -> bool:
        """Whether there is any leg sensor."""
        return self.encoder_noise_rad is not None or self.touch

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (run metadata)."""
        return asdict(self)


def simulate_leg_sensors(
    truth: TruthSeries,
    joint_names: tuple[str, ...],
    params: LegSensorParams,
    rng: np.random.Generator,
) -> LegSensorSeries:
    """The leg sensors' readings over the truth's span.

    Args:
        truth: the run's truth (``joint_pos_rad`` and ``joint_names`` for encoders,
            ``contacts`` for touch).
        joint_names: the encoder columns, in this order (the robot description's servos).
        params: the sensors.
        rng: the run's generator for the encoder noise.

    Raises:
        InputError: a sensor asked for whose truth the run does not have.
    """
    t = np.asarray(truth.t_s, dtype=np.float64)
    period = 1.0 / params.rate_hz
    t_read = t[0] + period * np.arange(int(np.floor((t[-1] - t[0]) / period)) + 1)
    q = touch = None
    if params.encoder_noise_rad is not None:
        if truth.joint_pos_rad is None:
            raise InputError("the run has no joint angles", "encoders", "simulate a trot")
        names = list(truth.joint_names)
        missing = [n for n in joint_names if n not in names]
        if missing:
            raise InputError(f"no joints {missing} in the run", "encoders", "check the model")
        cols = [names.index(n) for n in joint_names]
        q = np.stack([np.interp(t_read, t, truth.joint_pos_rad[:, j]) for j in cols], 1)
        q = q + rng.normal(0.0, params.encoder_noise_rad, q.shape)
        if params.encoder_resolution_rad > 0.0:
            q = np.round(q / params.encoder_resolution_rad) * params.encoder_resolution_rad
    if params.touch:
        if truth.contacts is None:
            raise InputError("the run has no foot contacts", "touch", "simulate a trot")
        idx = np.clip(np.searchsorted(t, t_read, side="right") - 1, 0, len(t) - 1)
        touch = np.asarray(truth.contacts, dtype=np.float64)[idx]
    return LegSensorSeries(
        t_s=t_read,
        joint_pos_rad=q,
        touch=touch,
        joint_names=tuple(joint_names) if q is not None else (),
        leg_names=LEG_NAMES if touch is not None else (),
    ).validate("simulate_leg_sensors")
