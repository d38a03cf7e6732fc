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

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .contact import ContactParams
from .description import RobotDescription, load_robot_description
from .filter import LeggedEkf
from .joints import DeflectionProfile, servo_step
from .params import LeggedEkfParams
from .results import LeggedEstimate

__all__ = ["LeggedStream"]

FloatArray = NDArray[np.float64]
_HISTORY = 8  # servo frames kept: the stamps a read can fall between, with the servo lag


@numba.njit(cache=True)
def _leg_inputs(
    tf: FloatArray,
    sp: FloatArray,
    ph_f: FloatArray,
    am_f: FloatArray,
    n: int,
    t: float,
    lag: float,
    lo: FloatArray,
    hi: FloatArray,
    ramp: float,
    stand_amp: float,
    coef: FloatArray,
    joints: FloatArray,
    trust: FloatArray,
) -> None:
    """Joints (8,) and trust (4,) at ``t`` from the ``n`` newest frames (rows ``0 … n−1`` of
    ``tf``, ``sp`` set-points, ``ph_f`` phases, ``am_f`` amplitudes, oldest first); see
    :meth:`LeggedStream._legs`. ``coef`` (8, 2K+1) the deflection profile (K = 0 rows of zeros
    for none); ``lo``, ``hi`` (4,) the legs' trust windows, ``ramp`` their ramps."""
    two_pi = 2.0 * math.pi
    k = n - 2
    while k > 0 and tf[k] > t:
        k -= 1
    u = (t - tf[k]) / (tf[k + 1] - tf[k])
    tq = t - lag
    j = n - 1
    while j >= 0 and tf[j] > tq:
        j -= 1
    for c in range(sp.shape[1]):
        if j < 0:
            joints[c] = sp[0, c]
        elif j >= n - 1:
            joints[c] = sp[n - 1, c]
        else:
            v = (tq - tf[j]) / (tf[j + 1] - tf[j])
            joints[c] = sp[j, c] + v * (sp[j + 1, c] - sp[j, c])
    harmonics = (coef.shape[1] - 1) // 2
    for leg in range(4):
        d = (ph_f[k + 1, leg] - ph_f[k, leg] + math.pi) % two_pi - math.pi
        ph = (ph_f[k, leg] + u * d) % two_pi
        am = am_f[k, leg] + u * (am_f[k + 1, leg] - am_f[k, leg])
        am = min(max(am, 0.0), 1.0)
        if ramp > 0.0:
            w = min(max((ph - lo[leg]) / ramp, 0.0), 1.0) * min(
                max((hi[leg] - ph) / ramp, 0.0), 1.0
            )
        else:
            w = 1.0 if lo[leg] <= ph <= hi[leg] else 0.0
        if ph < lo[leg] or ph > hi[leg]:
            w = 0.0
        if am < stand_amp:
            w = 1.0
        trust[leg] = w
        for jj in (leg, leg + 4):  # the leg's hip and knee
            acc = coef[jj, 0]
            for h in range(1, harmonics + 1):
                acc += coef[jj, 2 * h - 1] * math.cos(h * ph) + coef[jj, 2 * h] * math.sin(h * ph)
            joints[jj] += acc * am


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
        # The newest frames, oldest first (rows 0 … n−1).
        n_servo = len(self.description.servo_order)
        self._tf = np.zeros(_HISTORY)
        self._sp = np.zeros((_HISTORY, n_servo))
        self._ph = np.zeros((_HISTORY, 4))
        self._am = np.zeros((_HISTORY, 4))
        self._n = 0
        c = self.contact
        front = np.array([name.upper().startswith("F") for name in self.description.leg_names])
        self._lo = np.where(front, c.front_lo_rad, c.rear_lo_rad)
        self._hi = np.where(front, c.front_hi_rad, c.rear_hi_rad)
        self._coef = (
            np.ascontiguousarray(profile.coefficients, dtype=np.float64)
            if profile is not None
            else np.zeros((n_servo, 1))
        )
        # The servo model's state (:func:`~estimation.legged.joints.servo_step`): from home.
        servo = self.description.servo
        self._setpoint = np.zeros(len(self.description.servo_order))
        self._accepted = np.zeros(len(self.description.servo_order))
        self._deadband = float(servo.deadband_rad)
        self._max_step = float(servo.max_speed_rad_s / servo.command_rate_hz)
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
        if self._n and t_s <= self._tf[self._n - 1]:
            raise InputError(
                f"frame at {t_s:g} s is not after the previous one ({self._tf[self._n - 1]:g} s)",
                "LeggedStream.on_frame",
                "send frames in time order",
            )
        sp = np.empty(cmd.shape[1])
        servo_step(cmd[0], self._accepted, self._setpoint, self._deadband, self._max_step, sp)
        if self._n == _HISTORY:  # drop the oldest
            for a in (self._tf, self._sp, self._ph, self._am):
                a[:-1] = a[1:]
            self._n -= 1
        i = self._n
        self._tf[i] = t_s
        self._sp[i] = sp
        self._ph[i] = phase_rad
        self._am[i] = amplitude
        self._n += 1

    def _legs(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Joint angles (8,) and contact trust (4,) at the stamp ``t_s`` (one compiled call,
        :func:`_leg_inputs`).

        The joints are the set-points interpolated at ``t_s`` minus the servo lag (held at
        the newest one beyond it), as :func:`~estimation.legged.joints.sample_at` does
        offline, plus the deflection profile. A read falls after the newest frame (the next
        one is not sent yet), where the offline estimator interpolates towards a frame the live
        one does not have: the CPG's phase and amplitude are carried on at their rate over the
        last frame interval (the phase advances at the gait frequency, so up to the next frame
        this is the interpolation's value). Trust: the leg pair's phase window
        (:func:`~estimation.legged.contact.contact_trust`), 1 while the robot stands.
        """
        joints = np.empty(self._sp.shape[1])
        trust = np.empty(4)
        _leg_inputs(
            self._tf, self._sp, self._ph, self._am, self._n, t_s, self._lag_s, self._lo,
            self._hi, self.contact.ramp_rad, self.contact.stand_amp, self._coef, joints, trust,
        )  # fmt: skip
        return joints, trust

    def on_imu(
        self, t_s: float, gyro_rad_s: ArrayLike, accel_mps2: ArrayLike
    ) -> LeggedEstimate | None:
        """One IMU read stamped ``t_s`` (NaN rows for a read that returned nothing); the
        filter's estimate, or None while fewer than two frames have been sent."""
        if self._n < 2:
            return None
        dt = self._period_s if self._t_prev is None else float(t_s) - self._t_prev
        self._t_prev = float(t_s)
        joints, trust = self._legs(float(t_s))
        self.latest = self.ekf.update(gyro_rad_s, accel_mps2, dt, joints, trust)
        return self.latest
