"""Central pattern generator of the Cheetah-cub: coupled phase oscillators, trot by default.

Each leg ``i`` has a phase ``φ_i`` and an amplitude ``r_i`` (Ijspeert-style oscillators, as used
on the robot's open-loop controller; the 2012 report, section 6.1, runs "trot at 2.5 Hz")::

    φ̇_i = 2π f + Σ_j w r_j sin(φ_j − φ_i − ψ_ij)          ψ_ij = θ_j − θ_i (desired lags)
    r̈_i = a (a/4 (R − r_i) − ṙ_i)                          critically damped, converges to R

``R`` is 0 during the first ``stand_s`` seconds (legs at home and stiff, the "first step of the
CPG" of the report's runs) and 1 afterwards, so the gait ramps in smoothly. The offsets ramp in
with the amplitude: while standing every set-point is exactly the home pose, the settled
``home`` keyframe of the model, so a run starts at rest.

Set-points from the phase with duty factor ``D`` (the stance share of a cycle): the phase is
warped so that ``ϑ`` sweeps ``[0, π)`` during stance (fraction ``D`` of the cycle) and
``[π, 2π)`` during swing::

    hip_i   = r_i (offset_hip + A_hip (−cos ϑ))            retracts (+) in stance
    knee_i  = r_i (offset_knee + A_knee max(0, −sin ϑ))    flexes (+) in swing only

Angles are relative to the home pose (rad); hip positive = leg swung backwards, knee positive
= flexed (see ``models/cheetah_cub/README.md``). Legs are ordered FL, FR, RL, RR.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from estimation.errors import InputError
from estimation.serialization import load_toml

from .servo import ServoBank, ServoParams, servo_kernel

__all__ = [
    "PRESETS_DIR",
    "Cpg",
    "CpgParams",
    "GaitPreset",
    "control_frames",
    "control_step",
    "cpg_kernel",
    "load_preset",
    "preset_path",
]

PRESETS_DIR = Path(__file__).resolve().parent / "presets"
TROT_PHASES_RAD = (0.0, math.pi, math.pi, 0.0)  # FL, FR, RL, RR: diagonal pairs in phase.


@dataclass(frozen=True)
class CpgParams:
    """Parameters of the trot CPG (every angle relative to the home pose).

    Attributes:
        frequency_hz: gait frequency f, Hz. Default 2.5 (2012 report, section 6.1).
        duty_factor: stance share D of a cycle, in (0, 1). Default 0.5.
        hip_amplitude_rad: A_hip, half the hip sweep, rad.
        hip_offset_front_rad: hip offset of the front legs, rad.
        hip_offset_rear_rad: hip offset of the rear legs, rad.
        knee_amplitude_front_rad: A_knee of the front legs (swing flexion), rad.
        knee_amplitude_rear_rad: A_knee of the rear legs, rad.
        knee_offset_rad: knee servo offset of all legs (spring pre-load), rad.
        phase_offsets_rad: θ_i of FL, FR, RL, RR, rad. Default trot (0, π, π, 0).
        coupling_weight: w, 1/s. Default 4.
        amplitude_gain: a, 1/s; the amplitude settles in about 8/a s. Default 8.
        stand_s: time standing with legs at home before the gait starts, s. Default 0.5.
        phase_jitter_rad: standard deviation of the random initial phase error, rad (drawn
            from the run's seeded generator; the coupling removes it). Default 0.1.
    """

    frequency_hz: float = 2.5
    duty_factor: float = 0.5
    hip_amplitude_rad: float = 0.3
    hip_offset_front_rad: float = 0.0
    hip_offset_rear_rad: float = 0.0
    knee_amplitude_front_rad: float = 0.6
    knee_amplitude_rear_rad: float = 0.6
    knee_offset_rad: float = 0.0
    phase_offsets_rad: tuple[float, float, float, float] = TROT_PHASES_RAD
    coupling_weight: float = 4.0
    amplitude_gain: float = 8.0
    stand_s: float = 0.5
    phase_jitter_rad: float = 0.1

    def __post_init__(self) -> None:
        if not 0.0 < self.frequency_hz <= 20.0:
            raise ValueError(f"frequency_hz must be in (0, 20], got {self.frequency_hz}")
        if not 0.0 < self.duty_factor < 1.0:
            raise ValueError(f"duty_factor must be in (0, 1), got {self.duty_factor}")
        if len(self.phase_offsets_rad) != 4:
            raise ValueError("phase_offsets_rad needs 4 values (FL, FR, RL, RR)")
        for name in ("coupling_weight", "amplitude_gain", "stand_s", "phase_jitter_rad"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class GaitPreset:
    """A gait preset file: CPG and servo parameters (TOML sections ``[cpg]``, ``[servo]``)."""

    cpg: CpgParams = field(default_factory=CpgParams)
    servo: ServoParams = field(default_factory=ServoParams)
    source: str = "defaults"


def _from_table(cls: type, table: Any, where: str) -> Any:
    if not isinstance(table, dict):
        raise InputError(f"expected a table, got {type(table).__name__}", where=where)
    known = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key not in known:
            raise InputError(
                f"unknown field '{key}'",
                where=where,
                fix=f"known fields: {', '.join(known)}",
            )
        default = getattr(cls(), key)
        if isinstance(default, tuple):
            ok = isinstance(value, list) and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value
            )
            if not ok:
                raise InputError(f"field '{key}' must be a list of numbers", where=where)
            kwargs[key] = tuple(float(v) for v in value)
        else:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(
                    f"field '{key}' must be a number, got {type(value).__name__}", where=where
                )
            kwargs[key] = float(value)
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise InputError(str(exc), where=where, fix="fix the value in the file") from None


def load_preset(path: str | Path) -> GaitPreset:
    """Read a gait preset TOML file.

    Args:
        path: file with optional tables ``[cpg]`` (fields of :class:`CpgParams`) and
            ``[servo]`` (fields of :class:`ServoParams`); missing fields keep their defaults.

    Returns:
        The preset.

    Raises:
        InputError: missing, unreadable or binary file, TOML syntax error (with line and
            column), unknown table or field, wrong type or out-of-range value; the message
            names the file and field.
    """
    path = Path(path)
    doc = load_toml(path, "gait preset file")
    sections = {"cpg": CpgParams, "servo": ServoParams}
    for key in doc:
        if key not in sections:
            raise InputError(
                f"unknown table '[{key}]'", where=str(path), fix="use [cpg] and/or [servo]"
            )
    cpg = _from_table(CpgParams, doc.get("cpg", {}), f"{path}: [cpg]")
    servo = _from_table(ServoParams, doc.get("servo", {}), f"{path}: [servo]")
    return GaitPreset(cpg=cpg, servo=servo, source=str(path))


def preset_path(name: str) -> Path:
    """Path of a shipped preset, e.g. ``preset_path("trot_2p5hz")``."""
    path = PRESETS_DIR / f"{name.removesuffix('.toml')}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))
        raise InputError(f"unknown preset '{name}'", fix=f"known presets: {', '.join(known)}")
    return path


# Layout of the CPG state buffer (float64, C-contiguous). State first, then coefficients
# derived from CpgParams once, then the 8 set-points, so one array carries everything the
# compiled kernel needs (one argument to dispatch instead of a dozen).
_PHASE = 0  # φ (4), rad, unwrapped
_AMP = 4  # r (4)
_RATE = 8  # ṙ (4), 1/s
_T = 12  # time since start, s
_OMEGA = 13  # 2π f, rad/s
_W = 14  # coupling weight w, 1/s
_A = 15  # amplitude gain a, 1/s
_STAND = 16  # stand_s, s
_DUTY = 17  # duty factor D
_HIP_AMP = 18  # A_hip, rad
_KNEE_OFF = 19  # knee offset, rad
_HIP_OFF = 20  # hip offsets (4), rad
_KNEE_AMP = 24  # A_knee (4), rad
_PSI = 28  # ψ_ij = θ_j − θ_i (4 × 4, row i), rad
_OUT = 44  # set-points (8), rad
_DPHI = 52  # scratch: φ̇ (4), rad/s
_NBUF = 56


@numba.njit(cache=True, inline="always")
def _warp(phase: float, duty: float) -> float:
    u = (phase / (2.0 * math.pi)) % 1.0
    if u < duty:
        return math.pi * u / duty
    return math.pi + math.pi * (u - duty) / (1.0 - duty)


@numba.njit(cache=True, inline="always")
def _setpoints_kernel(buf: NDArray[np.float64]) -> None:
    duty = buf[_DUTY]
    hip_amp = buf[_HIP_AMP]
    knee_off = buf[_KNEE_OFF]
    for i in range(4):
        vt = _warp(buf[_PHASE + i], duty)
        r = buf[_AMP + i]
        # The offsets scale with r too: standing (r = 0) is exactly the home pose.
        buf[_OUT + i] = r * (buf[_HIP_OFF + i] - hip_amp * math.cos(vt))
        s = -math.sin(vt)
        s = s if s > 0.0 else 0.0  # max(0, −sin ϑ), same tie-breaking as Python's max
        buf[_OUT + 4 + i] = r * (knee_off + buf[_KNEE_AMP + i] * s)


@numba.njit(cache=True, inline="always")
def cpg_kernel(buf: NDArray[np.float64], dt_s: float) -> None:
    """Advance the oscillators in ``buf`` by ``dt_s`` and write the set-points, in place.

    Explicit Euler for the phases (all rates from the old phases), semi-implicit Euler for
    the critically damped amplitudes (see the module docstring). The floating-point
    operations are those of a plain-Python evaluation of the equations, in the same order,
    so both agree to the last bit (checked in ``tests/test_scenarios.py``).

    Args:
        buf: (56,) CPG buffer (state, coefficients, set-points; see :class:`Cpg`).
        dt_s: time step, s.
    """
    target = 0.0 if buf[_T] < buf[_STAND] else 1.0
    omega = buf[_OMEGA]
    w = buf[_W]
    for i in range(4):
        acc = 0.0
        for j in range(4):
            if j != i:
                acc += buf[_AMP + j] * math.sin(
                    buf[_PHASE + j] - buf[_PHASE + i] - buf[_PSI + 4 * i + j]
                )
        buf[_DPHI + i] = omega + w * acc
    a = buf[_A]
    for i in range(4):
        buf[_PHASE + i] += dt_s * buf[_DPHI + i]
        # Semi-implicit Euler of the critically damped amplitude equation.
        buf[_RATE + i] += dt_s * a * (0.25 * a * (target - buf[_AMP + i]) - buf[_RATE + i])
        buf[_AMP + i] += dt_s * buf[_RATE + i]
    buf[_T] += dt_s
    _setpoints_kernel(buf)


@numba.njit(cache=True)
def _cpg_step(buf: NDArray[np.float64], dt_s: float) -> None:
    cpg_kernel(buf, dt_s)


@numba.njit(cache=True)
def _cpg_setpoints(buf: NDArray[np.float64]) -> None:
    _setpoints_kernel(buf)


@numba.njit(cache=True)
def _warped_phases(buf: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    for i in range(4):
        out[i] = _warp(buf[_PHASE + i], buf[_DUTY])


@numba.njit(cache=True)
def _control_step(
    cpg_buf: NDArray[np.float64], servo_buf: NDArray[np.float64], dt_s: float
) -> None:
    cpg_kernel(cpg_buf, dt_s)
    servo_kernel(servo_buf, cpg_buf[_OUT : _OUT + 8])


@numba.njit(cache=True)
def _control_frames(
    cpg_buf: NDArray[np.float64],
    servo_buf: NDArray[np.float64],
    servo_out: NDArray[np.float64],
    dt_s: float,
    command: NDArray[np.float64],
    servo: NDArray[np.float64],
    phase: NDArray[np.float64],
    amplitude: NDArray[np.float64],
) -> None:
    for k in range(command.shape[0]):
        _control_step(cpg_buf, servo_buf, dt_s)
        for j in range(8):
            command[k, j] = cpg_buf[_OUT + j]
            servo[k, j] = servo_out[j]
        _warped_phases(cpg_buf, phase[k])
        for i in range(4):
            amplitude[k, i] = cpg_buf[_AMP + i]


class Cpg:
    """Four coupled phase oscillators producing hip and knee set-points.

    The state (phases, amplitudes, their rates, time) and the coefficients derived from
    ``params`` live in one (56,) float64 buffer advanced by the compiled :func:`cpg_kernel`,
    so a control period costs one compiled call instead of a few hundred Python operations.

    Args:
        params: CPG parameters.
        rng: generator for the initial phase jitter (the only random input).

    Attributes:
        params: the parameters.
        buf: (56,) state and coefficient buffer (layout in the ``_PHASE``… constants).
    """

    def __init__(self, params: CpgParams, rng: np.random.Generator) -> None:
        self.params = params
        theta = [float(v) for v in params.phase_offsets_rad]
        jitter = rng.normal(0.0, params.phase_jitter_rad, 4)
        buf = np.zeros(_NBUF)
        buf[_PHASE : _PHASE + 4] = [theta[i] + float(jitter[i]) for i in range(4)]
        buf[_OMEGA] = 2.0 * math.pi * params.frequency_hz
        buf[_W] = params.coupling_weight
        buf[_A] = params.amplitude_gain
        buf[_STAND] = params.stand_s
        buf[_DUTY] = params.duty_factor
        buf[_HIP_AMP] = params.hip_amplitude_rad
        buf[_KNEE_OFF] = params.knee_offset_rad
        buf[_HIP_OFF : _HIP_OFF + 4] = [params.hip_offset_front_rad] * 2 + [
            params.hip_offset_rear_rad
        ] * 2
        buf[_KNEE_AMP : _KNEE_AMP + 4] = [params.knee_amplitude_front_rad] * 2 + [
            params.knee_amplitude_rear_rad
        ] * 2
        # psi[i][j] = theta_j - theta_i: desired phase of j relative to i.
        buf[_PSI : _PSI + 16] = [theta[j] - theta[i] for i in range(4) for j in range(4)]
        self.buf = buf
        self._out = buf[_OUT : _OUT + 8]

    @property
    def t_s(self) -> float:
        """Time since the CPG started, s."""
        return float(self.buf[_T])

    @t_s.setter
    def t_s(self, value: float) -> None:
        self.buf[_T] = value

    @property
    def phase_rad(self) -> NDArray[np.float64]:
        """Unwrapped oscillator phases φ (4,), rad."""
        return self.buf[_PHASE : _PHASE + 4].copy()

    @property
    def amp(self) -> NDArray[np.float64]:
        """Oscillator amplitudes r (4,), dimensionless (0 standing, 1 full gait)."""
        return self.buf[_AMP : _AMP + 4].copy()

    @property
    def frequency_hz(self) -> float:
        """Current gait frequency f, Hz (the params' until :meth:`set_frequency_hz`)."""
        return float(self.buf[_OMEGA] / (2.0 * math.pi))

    def set_frequency_hz(self, frequency_hz: float) -> None:
        """Change the gait frequency from the next :meth:`step` on (the phases stay
        continuous: only their rate changes). A closed-loop controller's handle.

        Raises:
            ValueError: outside (0, 20] Hz, the range :class:`CpgParams` accepts.
        """
        if not 0.0 < frequency_hz <= 20.0:
            raise ValueError(f"frequency_hz must be in (0, 20], got {frequency_hz}")
        self.buf[_OMEGA] = 2.0 * math.pi * frequency_hz

    @property
    def hip_amplitude_rad(self) -> float:
        """Current hip amplitude A_hip, rad."""
        return float(self.buf[_HIP_AMP])

    def set_hip_amplitude_rad(self, amplitude_rad: float) -> None:
        """Change the hip amplitude A_hip from the next set-points on.

        Raises:
            ValueError: negative amplitude.
        """
        if not amplitude_rad >= 0.0:
            raise ValueError(f"hip amplitude must be >= 0, got {amplitude_rad}")
        self.buf[_HIP_AMP] = amplitude_rad

    @property
    def knee_amplitude_rad(self) -> NDArray[np.float64]:
        """Current swing flexion A_knee of FL, FR, RL, RR (4,), rad (a copy)."""
        return self.buf[_KNEE_AMP : _KNEE_AMP + 4].copy()

    def set_knee_amplitude_rad(self, amplitude_rad: NDArray[np.float64]) -> None:
        """Change the swing flexion A_knee of FL, FR, RL, RR from the next set-points on
        (0: the swing legs keep their feet down).

        Raises:
            ValueError: not 4 finite values >= 0.
        """
        a = np.asarray(amplitude_rad, dtype=float)
        if a.shape != (4,) or not np.all(np.isfinite(a)) or np.any(a < 0.0):
            raise ValueError(f"knee amplitudes must be 4 finite values >= 0, got {amplitude_rad}")
        self.buf[_KNEE_AMP : _KNEE_AMP + 4] = a

    def step(self, dt_s: float) -> NDArray[np.float64]:
        """Advance the oscillators by ``dt_s`` and return the 8 set-points (rad).

        Returns:
            (8,) hip FL, FR, RL, RR then knee FL, FR, RL, RR, rad (internal array).
        """
        _cpg_step(self.buf, float(dt_s))
        return self._out

    def warped_phase_rad(self) -> NDArray[np.float64]:
        """ϑ (4,) in [0, 2π): stance in [0, π), swing in [π, 2π)."""
        out = np.empty(4)
        _warped_phases(self.buf, out)
        return out

    def setpoints(self) -> NDArray[np.float64]:
        """Current 8 set-points without advancing (see :meth:`step`)."""
        _cpg_setpoints(self.buf)
        return self._out


def control_frames(
    cpg: Cpg, servos: ServoBank, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``n`` controller frames in one compiled call: what ``n`` calls of :func:`control_step`
    do to ``cpg`` and ``servos``, with each frame's outputs kept.

    Returns:
        ``(command_rad, servo_rad, phase_rad, amplitude)``: (n, 8) CPG set-points, (n, 8)
        set-points after the servo model, (n, 4) warped phase in [0, 2π), (n, 4) oscillator
        amplitudes — the values of :meth:`Cpg.step`, :meth:`ServoBank.update`,
        :meth:`Cpg.warped_phase_rad` and :attr:`Cpg.amp` after each frame.

    Raises:
        ValueError: the bank does not have 8 servos.
    """
    if servos.n != 8:
        raise ValueError(f"the trot controller drives 8 servos, the bank has {servos.n}")
    command, servo = np.empty((n, 8)), np.empty((n, 8))
    phase, amplitude = np.empty((n, 4)), np.empty((n, 4))
    _control_frames(
        cpg.buf, servos.buf, servos.out_rad, float(servos.dt_s), command, servo, phase, amplitude
    )
    return command, servo, phase, amplitude


def control_step(cpg: Cpg, servos: ServoBank) -> Callable[[], NDArray[np.float64]]:
    """One fused controller call per control period: CPG step, then the servo frame.

    Equivalent to ``servos.update(cpg.step(servos.dt_s))`` (same operations in the same
    order) but a single compiled call, for the simulation loop.

    Args:
        cpg: pattern generator (advanced by the servo command period each call).
        servos: bank of 8 servos, ordered as the set-points.

    Returns:
        A function of no argument that advances both and returns the servos' (8,) set-point
        array (the bank's internal array, rad).

    Raises:
        ValueError: the bank does not have 8 servos.
    """
    if servos.n != 8:
        raise ValueError(f"the trot controller drives 8 servos, the bank has {servos.n}")
    cpg_buf, servo_buf, out, dt_s = cpg.buf, servos.buf, servos.out_rad, float(servos.dt_s)
    kernel = _control_step

    def step() -> NDArray[np.float64]:
        kernel(cpg_buf, servo_buf, dt_s)
        return out

    return step
