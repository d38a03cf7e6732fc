"""Closed-loop controllers: the CPG is the pattern generator, they modulate it.

One small interface (:class:`Controller`): at each control tick ``act(obs, cpg)`` may change
the CPG's frequency and hip amplitude (:meth:`sim.cpg.Cpg.set_frequency_hz`, …) and returns
(8,) offsets added to its set-points (servo order: hips FL, FR, RL, RR, then knees). Three
controllers and their sum:

- :class:`SpeedHold`: tracks a target forward-speed profile. Feed-forward: the open-loop speed
  map (:mod:`.speed_map`) gives the CPG frequency and hip amplitude of the target. Feedback
  (when the observation is valid): a PI on the gait-cycle average of the observed forward
  speed corrects the *speed command* the map is read at, within ``±max_correction_mps``, with
  conditional integration (anti-windup: the integral stops while the command is held at the
  map's end or the correction limit in the error's direction) and a slew limit on the command.
  Without feedback (``open``) it is the feed-forward map alone.
- :class:`AttitudeReflex`: knee offsets from the low-passed roll and pitch that level the
  trunk. The knee servo flexes (positive offset, shorter leg) the legs on the high side: a
  positive pitch (nose down) flexes the rear knees, a negative one (nose up, uphill) the
  front knees; a positive roll (left side up, ZYX Euler angles of ``q_wb``) the left knees.
  Pitch: an integral beyond a deadband (the trot's own nose-up posture is left alone) that
  relaxes inside it, so the slope posture is built up on a ramp and given back after it.
  Roll: a proportional part beyond a deadband, **off by default** (``kp_roll = 0``): on the
  tuning seeds (100-103, push_run at 2-4 N) every roll reflex tried made lateral pushes
  worse (flexing the high side, extending the low side; gains 1-4 rad/rad, deadbands 5-8°),
  the trot's diagonal support gives the knees no roll authority. The hips do not take part
  (the Cheetah-cub has no abduction joint).
- :class:`ControllerSum`: several controllers at once (speed hold plus reflex).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..cpg import Cpg
from .feedback import Observation
from .speed_map import SpeedMap

__all__ = [
    "AttitudeReflex",
    "Controller",
    "ControllerSum",
    "ReflexParams",
    "SpeedHold",
    "SpeedHoldParams",
    "SpeedProfile",
]

# Per-leg signs (FL, FR, RL, RR) of the knee offset that levels a positive pitch / roll.
_NO_OFFSETS = np.zeros(8)
_NO_OFFSETS.flags.writeable = False  # a controller that only modulates the CPG returns this
_PITCH_SIGN = (-1.0, -1.0, 1.0, 1.0)
_ROLL_SIGN = (1.0, -1.0, 1.0, -1.0)


class Controller(Protocol):
    """A closed-loop controller (see the module docstring)."""

    def act(self, obs: Observation, cpg: Cpg) -> NDArray[np.float64]:
        """Modulate ``cpg`` and return (8,) set-point offsets, rad."""
        ...


@dataclass(frozen=True)
class SpeedProfile:
    """A piecewise-constant target forward speed.

    Attributes:
        times_s: increasing times at which each target starts, s.
        speeds_mps: the target from each time on, m/s (the first also before it).
    """

    times_s: tuple[float, ...]
    speeds_mps: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.times_s or len(self.times_s) != len(self.speeds_mps):
            raise ValueError("a speed profile needs one speed per start time")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            raise ValueError("speed profile times must increase")

    def at(self, t_s: float) -> float:
        """Target at ``t_s``, m/s."""
        k = int(np.searchsorted(self.times_s, t_s, side="right")) - 1
        return self.speeds_mps[max(k, 0)]

    def over(self, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Targets at each of ``t_s`` (N,), m/s."""
        k = np.searchsorted(self.times_s, t_s, side="right") - 1
        return np.asarray(self.speeds_mps)[np.maximum(k, 0)]


@dataclass(frozen=True)
class SpeedHoldParams:
    """Gains and limits of the speed hold.

    Attributes:
        kp: proportional gain, (m/s of command) per (m/s of error).
        ki: integral gain, 1/s.
        max_correction_mps: largest feedback correction of the speed command, m/s.
        slew_mps_per_s: largest change of the speed command per second, m/s².
        start_s: time from which feedback acts (after standing and the gait's ramp-in), s.
    """

    kp: float = 0.1
    ki: float = 0.5
    max_correction_mps: float = 0.15
    slew_mps_per_s: float = 1.0
    start_s: float = 1.5


class SpeedHold:
    """Tracks :class:`SpeedProfile` through the CPG frequency and hip amplitude.

    Args:
        params: gains and limits.
        speed_map: the feed-forward map.
        profile: the target speeds.
        dt_s: control period, s.
    """

    def __init__(
        self, params: SpeedHoldParams, speed_map: SpeedMap, profile: SpeedProfile, dt_s: float
    ) -> None:
        self.params = params
        self.map = speed_map
        self.profile = profile
        self.dt_s = float(dt_s)
        self.integral_mps = 0.0
        self.command_mps = float("nan")
        self._window: deque[tuple[float, float]] = deque()  # (FL phase rad, speed m/s)
        self._sum = 0.0

    def cycle_speed_mps(self) -> float:
        """Mean observed forward speed over the last gait cycle (NaN before any)."""
        return self._sum / len(self._window) if self._window else float("nan")

    def _average(self, phase_rad: float, speed_mps: float) -> float:
        """Add a sample; drop those more than one gait cycle (2π of phase) old."""
        self._window.append((phase_rad, speed_mps))
        self._sum += speed_mps
        while phase_rad - self._window[0][0] >= 2.0 * math.pi:
            self._sum -= self._window.popleft()[1]
        return self._sum / len(self._window)

    def act(self, obs: Observation, cpg: Cpg) -> NDArray[np.float64]:
        p = self.params
        target = self.profile.at(obs.t_s)
        lo, hi = self.map.min_speed_mps, self.map.max_speed_mps
        correction = 0.0
        if obs.valid and obs.t_s >= p.start_s and math.isfinite(obs.forward_speed_mps):
            error = target - self._average(float(cpg.phase_rad[0]), obs.forward_speed_mps)
            trial = self.integral_mps + p.ki * error * self.dt_s
            unclipped = target + p.kp * error + trial
            held_high = (unclipped > hi or trial > p.max_correction_mps) and error > 0.0
            held_low = (unclipped < lo or trial < -p.max_correction_mps) and error < 0.0
            if not (held_high or held_low):
                self.integral_mps = trial
            correction = p.kp * error + self.integral_mps
            correction = min(max(correction, -p.max_correction_mps), p.max_correction_mps)
        wanted = min(max(target + correction, lo), hi)
        if math.isfinite(self.command_mps):
            step = p.slew_mps_per_s * self.dt_s
            wanted = min(max(wanted, self.command_mps - step), self.command_mps + step)
        self.command_mps = wanted
        f_hz, amp_rad = self.map.command(wanted)
        cpg.set_frequency_hz(f_hz)
        cpg.set_hip_amplitude_rad(amp_rad)
        return _NO_OFFSETS


@dataclass(frozen=True)
class ReflexParams:
    """Gains and limits of the attitude reflex.

    Attributes:
        kp_pitch, kp_roll: knee offset per radian of pitch / roll, rad/rad.
        ki_pitch, ki_roll: integral gains, 1/s.
        max_offset_rad: largest knee offset, rad.
        max_integral_rad: largest integral part, rad.
        lowpass_s: time constant of the first-order low-pass the angles go through first,
            s (the gait's own rocking, at the gait frequency and twice it, is not to be
            fought: a reflex that follows it feeds it).
        roll_deadband_rad: the roll's proportional part acts only beyond ± this, rad (the
            trot's diagonal support rocks the trunk by a few degrees each step).
        pitch_deadband_rad: the pitch acts only beyond ± this, rad (the trot's own nose-up
            attitude on flat ground is a few degrees: leave the gait's posture alone).
        leak_per_s: decay rate of the pitch integral while the pitch is inside its deadband,
            1/s (the slope posture is given back once the ground is level again).
    """

    kp_pitch: float = 0.0
    kp_roll: float = 0.0
    ki_pitch: float = 4.0
    ki_roll: float = 0.0
    max_offset_rad: float = 0.5
    max_integral_rad: float = 0.35
    lowpass_s: float = 0.15
    roll_deadband_rad: float = math.radians(8.0)
    pitch_deadband_rad: float = math.radians(4.0)
    leak_per_s: float = 0.5


class AttitudeReflex:
    """Knee offsets that level the trunk (see the module docstring).

    Args:
        params: gains and limits.
        dt_s: control period, s.
    """

    def __init__(self, params: ReflexParams, dt_s: float) -> None:
        self.params = params
        self.dt_s = float(dt_s)
        self.integral_pitch_rad = 0.0
        self.integral_roll_rad = 0.0
        self.pitch_lp_rad = float("nan")
        self.roll_lp_rad = float("nan")
        self._offsets = np.zeros(8)

    def act(self, obs: Observation, cpg: Cpg) -> NDArray[np.float64]:
        p = self.params
        if not (obs.valid and math.isfinite(obs.pitch_rad) and math.isfinite(obs.roll_rad)):
            return self._offsets.copy()  # hold the last posture (zero before any feedback)
        if math.isfinite(self.pitch_lp_rad):
            a = self.dt_s / (p.lowpass_s + self.dt_s) if p.lowpass_s > 0.0 else 1.0
            self.pitch_lp_rad += a * (obs.pitch_rad - self.pitch_lp_rad)
            self.roll_lp_rad += a * (obs.roll_rad - self.roll_lp_rad)
        else:
            self.pitch_lp_rad, self.roll_lp_rad = obs.pitch_rad, obs.roll_rad
        pitch, roll = self.pitch_lp_rad, self.roll_lp_rad
        cap = p.max_integral_rad
        pitch_beyond = pitch - _clip(pitch, p.pitch_deadband_rad)  # the gait's own posture
        if pitch_beyond == 0.0:  # level enough: the posture relaxes back to the gait's
            self.integral_pitch_rad *= 1.0 - min(1.0, p.leak_per_s * self.dt_s)
        self.integral_pitch_rad = _clip(
            self.integral_pitch_rad + p.ki_pitch * pitch_beyond * self.dt_s, cap
        )
        self.integral_roll_rad = _clip(self.integral_roll_rad + p.ki_roll * roll * self.dt_s, cap)
        pitch_cmd = p.kp_pitch * pitch_beyond + self.integral_pitch_rad
        beyond = roll - _clip(roll, p.roll_deadband_rad)  # the gait's own rocking left out
        roll_cmd = p.kp_roll * beyond + self.integral_roll_rad
        # Flex the knees on the high side only (extending the low side's legs beyond the
        # gait's set-points was worse on the tuning seeds).
        cap_off = p.max_offset_rad
        for leg in range(4):  # plain floats: once per control tick
            k = _PITCH_SIGN[leg] * pitch_cmd + _ROLL_SIGN[leg] * roll_cmd
            self._offsets[4 + leg] = min(max(k, 0.0), cap_off)
        return self._offsets.copy()


class ControllerSum:
    """Several controllers acting on one CPG; their offsets add (in the given order)."""

    def __init__(self, *controllers: Controller) -> None:
        self.controllers = controllers

    def act(self, obs: Observation, cpg: Cpg) -> NDArray[np.float64]:
        out = np.zeros(8)
        for c in self.controllers:
            offsets = c.act(obs, cpg)
            if offsets is not _NO_OFFSETS:
                out += offsets
        return out


def _clip(x: float, cap: float) -> float:
    return min(max(x, -cap), cap)
