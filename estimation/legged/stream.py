"""The legged-inertial filter fed live: servo frames as the controller sends them, IMU reads as
the driver gets them (a robot in the loop, simulated or real).

:class:`LeggedStream` keeps a short history of the controller's frames (the set-points after
the servo model's deadband and slew limit, the CPG phase and amplitude) and, for each IMU read,
gives :class:`~estimation.legged.filter.LeggedEkf` what the offline estimator
(:class:`~estimation.estimators.legged.LeggedEstimator`) gives it for the same sample: the
joint angles and contact trust interpolated at the read's stamp, with the same servo lag and
deflection profile (:func:`~estimation.legged.inputs.leg_inputs_from_commands`).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .contact import ContactParams, contact_trust
from .description import RobotDescription, load_robot_description
from .filter import LeggedEkf
from .joints import DeflectionProfile, sample_at, servo_setpoints
from .params import LeggedEkfParams
from .results import LeggedEstimate

__all__ = ["LeggedStream"]

FloatArray = NDArray[np.float64]
_HISTORY = 8  # servo frames kept: the stamps a read can fall between, with the servo lag


def _extrapolated(t_s: float, t_frames: FloatArray, values: FloatArray) -> FloatArray:
    """(1, C) ``values`` (M, C) at ``t_s``: interpolated inside the frames, carried on along
    the last interval after the newest one."""
    if t_s <= t_frames[-1]:
        return sample_at(np.array([t_s]), t_frames, values)
    rate = (values[-1] - values[-2]) / (t_frames[-1] - t_frames[-2])
    return (values[-1] + rate * (t_s - t_frames[-1]))[None, :]


class LeggedStream:
    """:class:`LeggedEkf` on live frames and reads (module docstring).

    Args:
        params: filter tuning (default: commanded angles).
        description: the robot (default the shipped Cheetah-cub).
        profile: deflection profile added to the commanded angles, or None.
        contact: contact-trust windows (default :class:`ContactParams`).
        rate_hz: the IMU's nominal read rate (the first read's time step), Hz.
    """

    def __init__(
        self,
        params: LeggedEkfParams | None = None,
        description: RobotDescription | None = None,
        profile: DeflectionProfile | None = None,
        contact: ContactParams | None = None,
        rate_hz: float = 50.0,
    ) -> None:
        self.description = description if description is not None else load_robot_description()
        self.ekf = LeggedEkf(params, self.description)
        self.profile = profile
        self.contact = contact
        self._period_s = 1.0 / float(rate_hz)
        self._lag_s = 1.0 / float(self.description.servo.command_rate_hz)
        self._frames: deque[tuple[float, FloatArray, FloatArray, FloatArray]] = deque(
            maxlen=_HISTORY
        )
        self._setpoint = np.zeros(len(self.description.servo_order))
        self._t_prev: float | None = None
        self.latest: LeggedEstimate | None = None

    def on_frame(
        self, t_s: float, command_rad: ArrayLike, phase_rad: ArrayLike, amplitude: ArrayLike
    ) -> None:
        """A servo frame sent at ``t_s``: (8,) commands in the description's servo order,
        (4,) warped CPG phase and (4,) amplitude per leg."""
        cmd = np.asarray(command_rad, dtype=np.float64).reshape(1, -1)
        if cmd.shape[1] != self._setpoint.shape[0]:
            raise InputError(
                f"{cmd.shape[1]} commands, the robot has {self._setpoint.shape[0]} servos",
                "LeggedStream.on_frame",
                "send one command per servo, in the description's servo order",
            )
        if self._frames and t_s <= self._frames[-1][0]:
            raise InputError(
                f"frame at {t_s:g} s is not after the previous one ({self._frames[-1][0]:g} s)",
                "LeggedStream.on_frame",
                "send frames in time order",
            )
        sp = servo_setpoints(cmd, self.description.servo, initial_rad=self._setpoint)[0]
        self._setpoint = sp
        self._frames.append(
            (
                float(t_s),
                sp,
                np.array(phase_rad, dtype=np.float64),
                np.array(amplitude, dtype=np.float64),
            )
        )

    def _legs(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Joint angles (8,) and contact trust (4,) at the stamp ``t_s``.

        A read falls after the newest frame (the next one is not sent yet), where the offline
        estimator interpolates towards a frame the live one does not have: the CPG's phase and
        amplitude are carried on at their rate over the last frame interval (the phase advances
        at the gait frequency, so for the period up to the next frame this is the
        interpolation's value); the joints need no such step, the servo lag puts the read
        between known frames.
        """
        t = np.array([t_s])
        tf = np.array([f[0] for f in self._frames])
        ph_f = np.unwrap(np.stack([f[2] for f in self._frames]), axis=0)
        am_f = np.stack([f[3] for f in self._frames])
        ph = _extrapolated(t_s, tf, ph_f) % (2.0 * np.pi)
        am = np.clip(_extrapolated(t_s, tf, am_f), 0.0, 1.0)
        joints = sample_at(t, tf, np.stack([f[1] for f in self._frames]), lag_s=self._lag_s)
        trust = contact_trust(ph, self.description.leg_names, self.contact, amplitude=am)
        if self.profile is not None:
            joints = joints + self.profile(ph, am)
        return joints[0], trust[0]

    def on_imu(
        self, t_s: float, gyro_rad_s: ArrayLike, accel_mps2: ArrayLike
    ) -> LeggedEstimate | None:
        """One IMU read stamped ``t_s`` (NaN rows for a read that returned nothing); the
        filter's estimate, or None while fewer than two frames have been sent."""
        if len(self._frames) < 2:
            return None
        dt = self._period_s if self._t_prev is None else float(t_s) - self._t_prev
        self._t_prev = float(t_s)
        joints, trust = self._legs(float(t_s))
        if not np.all(np.isfinite(joints)):  # the read is ahead of the last frame + lag
            joints = self._setpoint.copy()
        trust = np.nan_to_num(trust, nan=0.0)
        self.latest = self.ekf.update(gyro_rad_s, accel_mps2, dt, joints, trust)
        return self.latest
