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
- :class:`BraceReflex`: the push reflex. A lateral push tips the trotting robot over the
  diagonal line of its two stance feet; the swing feet, in the air, cannot catch it, and
  without abduction no foot can step sideways. The reflex watches the roll's deviation from
  its slow baseline (the gait's mean roll and the estimator's roll offset), led by the roll
  rate (``deviation + lead_s · rate``: the rate is seen before the angle grows); when that
  passes ``trigger_rad`` the robot *braces*: within ``rise_s`` the hip amplitude and the
  swing flexion go to zero, so all four feet stand (a support ±6 cm wide instead of a
  line), and every knee flexes by ``knee_flex_rad`` (a lower trunk needs a larger roll to
  tip over its feet). After ``hold_s`` without a new trigger the gait comes back over
  ``release_s``. Measured on the tuning seeds 100-119 of push_run, truth-fed: the four
  feet down do most of the work (keeping the gait's hip swing in the brace: 14 falls of 20
  against 2 at 3.0 N); bracing asymmetrically was worse than evenly (3.5 N: flexing the low
  side, the side it rolls towards, by 0.5 rad instead of all knees by 0.3 took the falls
  from 4 to 15 of 20, extending the high side's as well to 20); the even crouch cut the
  falls of the stand alone from 6 to 2 (3.5 N, an earlier trigger without the baseline).
- :class:`ControllerSum`: several controllers at once (speed hold plus reflexes).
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
    "BraceParams",
    "BraceReflex",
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


@dataclass(frozen=True)
class BraceParams:
    """Trigger and posture of the push reflex (:class:`BraceReflex`).

    Defaults chosen on the tuning seeds 100-119 of ``push_run`` (truth and estimate fed);
    the trigger leaves the flat-ground cruise alone: no brace in 12 push-free 6.5 s trots
    per feedback mode (seeds 100-111), and it fires 57 ms (truth) / 64 ms (estimate) after
    the start of a 3.5 N push. The rough trot of ``speed_steps``' 0.4 m/s uphill section
    reaches it too (8-11° led deviations), which is why only ``push_run`` runs it.

    Attributes:
        trigger_rad: the led roll deviation that starts a brace, rad (the trot's own rocking
            reaches ±4° about its mean).
        lead_s: how far ahead the roll rate leads the deviation, s.
        rate_lowpass_s: time constant of the low-pass on the roll rate (differences of
            successive observations), s.
        baseline_s: time constant of the roll baseline (a low-pass of the roll, held while
            braced), s.
        hold_s: a brace lasts this long after the last trigger, s.
        rise_s: time to reach the full brace, s.
        release_s: time to give the gait back, s.
        knee_flex_rad: knee flexion of every leg in the full brace, rad.
        start_s: the reflex arms from this time on (after the gait's ramp-in), s.
    """

    trigger_rad: float = math.radians(7.0)
    lead_s: float = 0.05
    rate_lowpass_s: float = 0.02
    baseline_s: float = 1.0
    hold_s: float = 0.4
    rise_s: float = 0.02
    release_s: float = 0.3
    knee_flex_rad: float = 0.3
    start_s: float = 1.5

    def __post_init__(self) -> None:
        for name in ("lead_s", "rate_lowpass_s", "baseline_s", "hold_s", "rise_s", "release_s"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.trigger_rad > 0.0:
            raise ValueError(f"trigger_rad must be > 0, got {self.trigger_rad}")


class BraceReflex:
    """The push reflex: stand on four crouched legs while the roll runs away (module
    docstring).

    It acts on the CPG after the speed hold (put it after :class:`SpeedHold` in a
    :class:`ControllerSum`): the hip amplitude and swing flexion the gait would use are
    scaled by ``1 - level``, where ``level`` rises to 1 in ``rise_s`` while braced and falls
    back in ``release_s``; the knees get ``level · knee_flex_rad``. Without a valid
    observation it never triggers (open loop runs the gait unchanged).

    Args:
        params: trigger and posture.
        dt_s: control period, s.

    Attributes:
        level: current brace level in [0, 1].
        triggers_s: tick times at which a brace started.
    """

    def __init__(self, params: BraceParams, dt_s: float) -> None:
        self.params = params
        self.dt_s = float(dt_s)
        self.level = 0.0
        self.triggers_s: list[float] = []
        self.baseline_rad = float("nan")
        self.rate_rad_s = 0.0
        self._last: tuple[float, float] | None = None  # (instant described, roll), newest
        self._until_s = -math.inf
        self._hip_gait = float("nan")  # the gait's hip amplitude, and the value last written
        self._hip_set = float("nan")
        self._knee_gait: NDArray[np.float64] | None = None
        self._offsets = np.zeros(8)

    def deviation_rad(self, roll_rad: float) -> float:
        """The roll's deviation from the baseline (0 before any observation)."""
        return roll_rad - self.baseline_rad if math.isfinite(self.baseline_rad) else 0.0

    def _observe(self, obs: Observation) -> None:
        p = self.params
        t_est = obs.t_s - obs.age_s  # the instant the observation describes
        last = self._last
        if last is not None and t_est > last[0] + 1e-9:  # a new observation
            dt = t_est - last[0]
            raw = (obs.roll_rad - last[1]) / dt
            self.rate_rad_s += dt / (p.rate_lowpass_s + dt) * (raw - self.rate_rad_s)
        if last is None or t_est > last[0] + 1e-9:
            self._last = (t_est, obs.roll_rad)
        if not math.isfinite(self.baseline_rad):
            self.baseline_rad = obs.roll_rad
        elif self.level == 0.0:  # held while braced: the push is not the gait's mean
            a = self.dt_s / (p.baseline_s + self.dt_s)
            self.baseline_rad += a * (obs.roll_rad - self.baseline_rad)
        led = self.deviation_rad(obs.roll_rad) + p.lead_s * self.rate_rad_s
        if obs.t_s >= p.start_s and abs(led) > p.trigger_rad:
            if obs.t_s >= self._until_s:
                self.triggers_s.append(obs.t_s)
            self._until_s = obs.t_s + p.hold_s

    def act(self, obs: Observation, cpg: Cpg) -> NDArray[np.float64]:
        p = self.params
        hip = cpg.hip_amplitude_rad
        if hip != self._hip_set:  # someone else (the speed hold) set it: the gait's value
            self._hip_gait = hip
        if obs.valid and math.isfinite(obs.roll_rad):
            self._observe(obs)
        if obs.t_s < self._until_s:
            self.level = min(1.0, self.level + _step(self.dt_s, p.rise_s))
        elif self.level > 0.0:
            self.level = max(0.0, self.level - _step(self.dt_s, p.release_s))
        if self._knee_gait is None:
            self._knee_gait = cpg.knee_amplitude_rad
        if not self.triggers_s:  # never braced: the gait runs untouched
            return _NO_OFFSETS
        keep = 1.0 - self.level
        self._hip_set = self._hip_gait * keep
        cpg.set_hip_amplitude_rad(self._hip_set)
        cpg.set_knee_amplitude_rad(self._knee_gait * keep)
        self._offsets[4:] = self.level * p.knee_flex_rad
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


def _step(dt_s: float, ramp_s: float) -> float:
    """Share of a ramp of ``ramp_s`` covered in ``dt_s`` (all of it for a zero ramp)."""
    return dt_s / ramp_s if ramp_s > 0.0 else 1.0


def _clip(x: float, cap: float) -> float:
    return min(max(x, -cap), cap)
