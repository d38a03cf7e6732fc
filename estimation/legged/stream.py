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

from bisect import bisect_right
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .contact import ContactParams, contact_trust
from .description import RobotDescription, load_robot_description
from .filter import LeggedEkf
from .joints import DeflectionProfile, servo_setpoints
from .params import LeggedEkfParams
from .results import LeggedEstimate

__all__ = ["LeggedStream"]

FloatArray = NDArray[np.float64]
_HISTORY = 8  # servo frames kept: the stamps a read can fall between, with the servo lag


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
        self.contact = contact if contact is not None else ContactParams()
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

        The joints are the set-points interpolated at ``t_s`` minus the servo lag (held at
        the newest one beyond it), as :func:`~estimation.legged.joints.sample_at` does
        offline. A read falls after the newest frame (the next one is not sent yet), where the
        offline estimator interpolates towards a frame the live one does not have: the CPG's
        phase and amplitude are carried on at their rate over the last frame interval (the
        phase advances at the gait frequency, so up to the next frame this is the
        interpolation's value).
        """
        f = self._frames
        tf = [fr[0] for fr in f]
        k = min(max(bisect_right(tf, t_s) - 1, 0), len(f) - 2)
        u = (t_s - tf[k]) / (tf[k + 1] - tf[k])
        d_ph = np.mod(f[k + 1][2] - f[k][2] + np.pi, 2.0 * np.pi) - np.pi  # unwrapped step
        ph = np.mod(f[k][2] + u * d_ph, 2.0 * np.pi)
        am = np.clip(f[k][3] + u * (f[k + 1][3] - f[k][3]), 0.0, 1.0)
        tq = t_s - self._lag_s
        j = bisect_right(tf, tq) - 1
        if j < 0:
            joints = f[0][1].copy()
        elif j >= len(f) - 1:
            joints = f[-1][1].copy()
        else:
            v = (tq - tf[j]) / (tf[j + 1] - tf[j])
            joints = f[j][1] + v * (f[j + 1][1] - f[j][1])
        trust = contact_trust(
            ph[None, :], self.description.leg_names, self.contact, amplitude=am[None, :]
        )[0]
        if self.profile is not None:
            joints = joints + self.profile.at(ph, am)
        return joints, trust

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
        self.latest = self.ekf.update(gyro_rad_s, accel_mps2, dt, joints, trust)
        return self.latest
