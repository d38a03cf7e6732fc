"""Joint angles for the leg kinematics from what the controller knows: servo commands and phase.

RC servos have no encoders; the controller knows only the set-points it sends (the CPG output
at the servo command rate) and the CPG phase. Three steps turn them into the angles the leg
kinematics need at the IMU sample times:

1. :func:`servo_setpoints` — the servo's own deadband and slew-rate limit applied to the
   commands frame by frame (the same model the simulator's ``sim.servo`` runs; parameters from
   the robot description). A command that changes by less than the deadband from the last
   accepted one is ignored; the set-point then moves towards the accepted command by at most
   ``max_speed · period`` per frame.
2. :func:`sample_at` — linear interpolation of the set-points (and of the unwrapped phase) at
   the IMU times, each set-point reached one command period after it was sent (on simulated
   ``cheetah_run``s the swing-phase hip and knee-pulley angles follow this with the smallest
   RMS error, 0.03 rad, of the lags tried, 0–30 ms).
3. :class:`DeflectionProfile` — optionally, what the commanded angles miss *systematically*:
   the mean deflection of each joint (servo compliance and knee spring under load) as a
   Fourier series of the CPG phase, fitted on calibration runs where the real angles are known
   (simulation truth, or encoders/MoCap on the robot). See the module docstring of
   :mod:`estimation.legged.filter` for what it buys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..serialization import dumps_toml, load_toml
from .description import ServoDescription

__all__ = ["DeflectionProfile", "sample_at", "servo_setpoints", "servo_step"]

FloatArray = NDArray[np.float64]


@numba.njit(cache=True, inline="always")
def _servo_row(
    cmd: FloatArray, accepted: FloatArray, setpoint: FloatArray, deadband: float, max_step: float,
    out: FloatArray,
) -> None:  # fmt: skip
    """One servo frame: each command outside the deadband of the last accepted one is
    accepted, the set-point moves towards it by at most ``max_step``; NaN out (state kept) for
    a non-finite command."""
    for i in range(cmd.shape[0]):
        c = cmd[i]
        if not math.isfinite(c):
            out[i] = math.nan
            continue
        if abs(c - accepted[i]) > deadband:
            accepted[i] = c
        e = accepted[i] - setpoint[i]
        e = e if e > -max_step else -max_step
        e = e if e < max_step else max_step
        setpoint[i] += e
        out[i] = setpoint[i]


@numba.njit(cache=True)
def _servo_frames(
    cmd: FloatArray, start: FloatArray, deadband: float, max_step: float, out: FloatArray
) -> None:
    accepted = start.copy()
    setpoint = start.copy()
    for k in range(cmd.shape[0]):
        _servo_row(cmd[k], accepted, setpoint, deadband, max_step, out[k])


@numba.njit(cache=True)
def servo_step(
    cmd: FloatArray, accepted: FloatArray, setpoint: FloatArray, deadband: float, max_step: float,
    out: FloatArray,
) -> None:  # fmt: skip
    """:func:`servo_setpoints` one frame at a time: the servos' state (last accepted commands,
    set-points, both (S,)) is carried in place, so a loop of steps equals the batch."""
    _servo_row(cmd, accepted, setpoint, deadband, max_step, out)


def servo_setpoints(
    command_rad: ArrayLike, servo: ServoDescription, initial_rad: ArrayLike | None = None
) -> FloatArray:
    """Set-points of the servos' position loops after their deadband and slew-rate limit.

    Args:
        command_rad: (M, S) commands, one row per servo frame (at ``servo.command_rate_hz``).
        servo: servo parameters of the robot description.
        initial_rad: (S,) horn positions before the first frame; default zeros (home).

    Returns:
        (M, S) set-points, rad; a non-finite command gives NaN in its frame and leaves the
        servo's state unchanged.
    """
    cmd = np.ascontiguousarray(np.asarray(command_rad, dtype=np.float64))
    if cmd.ndim != 2:
        raise InputError(f"command_rad must be (M, S), got {cmd.shape}", "servo_setpoints")
    start = (
        np.zeros(cmd.shape[1])
        if initial_rad is None
        else np.asarray(initial_rad, dtype=np.float64).reshape(cmd.shape[1])
    )
    out = np.empty_like(cmd)
    max_step = servo.max_speed_rad_s / servo.command_rate_hz
    _servo_frames(cmd, np.ascontiguousarray(start), servo.deadband_rad, max_step, out)
    return out


def sample_at(
    t_s: ArrayLike,
    t_frames_s: ArrayLike,
    values: ArrayLike,
    *,
    lag_s: float = 0.0,
    periodic: bool = False,
) -> FloatArray:
    """Linear interpolation of per-frame values at other times (e.g. the IMU's).

    Args:
        t_s: (N,) query times, s.
        t_frames_s: (M,) frame times, strictly increasing, s.
        values: (M, C) values per frame.
        lag_s: the value of frame k applies at ``t_frames_s[k] + lag_s``.
        periodic: the values are angles in [0, 2π) (the CPG phase): interpolated unwrapped,
            returned wrapped.

    Returns:
        (N, C); NaN before the first frame and after the last one (plus the lag).
    """
    t = np.asarray(t_s, dtype=np.float64)
    tf = np.asarray(t_frames_s, dtype=np.float64) + float(lag_s)
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or v.shape[0] != tf.shape[0]:
        raise InputError(
            f"values {v.shape} do not have one row per frame time ({tf.shape[0]})", "sample_at"
        )
    if tf.shape[0] < 2 or not np.all(np.diff(tf) > 0.0):
        raise InputError("frame times must be strictly increasing (≥ 2 frames)", "sample_at")
    out = np.empty((t.shape[0], v.shape[1]))
    for j in range(v.shape[1]):
        col = np.unwrap(v[:, j]) if periodic else v[:, j]
        out[:, j] = np.interp(t, tf, col, left=np.nan, right=np.nan)
    if periodic:
        out = np.mod(out, 2.0 * math.pi)
    return out


def _basis(phase: FloatArray, harmonics: int) -> FloatArray:
    cols = [np.ones_like(phase)]
    for k in range(1, harmonics + 1):
        cols.append(np.cos(k * phase))
        cols.append(np.sin(k * phase))
    return np.stack(cols, axis=-1)


@dataclass(frozen=True)
class DeflectionProfile:
    """Mean joint deflection (real − commanded angle) as a Fourier series of the CPG phase.

    ``Δq_j(ϑ) = a·[1, cos ϑ, sin ϑ, …, cos Kϑ, sin Kϑ]`` per joint ``j`` (the 8 servo-driven
    joints in servo order), with ``ϑ`` the phase of the joint's own leg; scaled by the gait
    amplitude, so a standing robot gets none.

    Attributes:
        coefficients: (8, 2K + 1) Fourier coefficients, rad.
        harmonics: K.
        source: where it was fitted (seeds, gait), for the record.
    """

    coefficients: FloatArray
    harmonics: int
    source: str = ""

    @classmethod
    def fit(
        cls,
        phase_rad: ArrayLike,
        deflection_rad: ArrayLike,
        harmonics: int = 6,
        source: str = "",
    ) -> DeflectionProfile:
        """Least-squares fit on calibration samples.

        Args:
            phase_rad: (N, 4) warped CPG phase per leg (full gait only), rad.
            deflection_rad: (N, 8) real minus commanded angle, servo order (hips, knees), rad.
            harmonics: K.
            source: provenance string.
        """
        ph = np.asarray(phase_rad, dtype=np.float64)
        d = np.asarray(deflection_rad, dtype=np.float64)
        if ph.ndim != 2 or ph.shape[1] != 4 or d.shape != (ph.shape[0], 8):
            raise InputError(
                f"phase {ph.shape} and deflection {d.shape} must be (N, 4) and (N, 8)",
                "DeflectionProfile.fit",
            )
        coef = np.empty((8, 2 * harmonics + 1))
        for j in range(8):
            leg = j % 4
            ok = np.isfinite(ph[:, leg]) & np.isfinite(d[:, j])
            A = _basis(ph[ok, leg], harmonics)
            coef[j] = np.linalg.lstsq(A, d[ok, j], rcond=None)[0]
        return cls(coefficients=coef, harmonics=harmonics, source=source)

    def __call__(self, phase_rad: ArrayLike, amplitude: ArrayLike | None = None) -> FloatArray:
        """(N, 8) deflection at the given phases (N, 4), scaled by the amplitude (N, 4)."""
        ph = np.asarray(phase_rad, dtype=np.float64)
        out = np.empty((ph.shape[0], 8))
        bases = [_basis(ph[:, leg], self.harmonics) for leg in range(4)]
        for j in range(8):
            out[:, j] = bases[j % 4] @ self.coefficients[j]
        if amplitude is not None:
            amp = np.clip(np.asarray(amplitude, dtype=np.float64), 0.0, 1.0)
            out *= np.concatenate([amp, amp], axis=1)
        return out

    def at(self, phase_rad: NDArray[np.float64], amplitude: NDArray[np.float64]) -> FloatArray:
        """(8,) deflection at one instant: phases (4,), amplitudes (4,) — :meth:`__call__`
        for a single row (to rounding), without its per-column calls (the live filter's
        path, once per IMU read)."""
        k = np.arange(1, self.harmonics + 1)
        ang = np.outer(np.asarray(phase_rad, dtype=np.float64), k)
        basis = np.empty((4, 2 * self.harmonics + 1))
        basis[:, 0] = 1.0
        basis[:, 1::2] = np.cos(ang)
        basis[:, 2::2] = np.sin(ang)
        legs = np.tile(basis, (2, 1))  # joint j uses its own leg's phase (j % 4)
        amp = np.clip(np.asarray(amplitude, dtype=np.float64), 0.0, 1.0)
        return np.einsum("jk,jk->j", legs, self.coefficients) * np.concatenate([amp, amp])

    def to_toml(self) -> str:
        """TOML text (``harmonics``, ``source``, ``coefficients`` rows)."""
        return dumps_toml(
            {
                "harmonics": self.harmonics,
                "source": self.source,
                "coefficients_rad": self.coefficients.tolist(),
            }
        )

    @classmethod
    def load(cls, path: str) -> DeflectionProfile:
        """Read a profile written by :meth:`to_toml`."""
        doc = load_toml(path, "deflection profile")
        try:
            k = int(doc["harmonics"])
            coef = np.array(doc["coefficients_rad"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            raise InputError(
                "needs 'harmonics' and 'coefficients_rad'", str(path), "write it with to_toml"
            ) from None
        if coef.shape != (8, 2 * k + 1):
            raise InputError(f"coefficients_rad must be 8 × {2 * k + 1}", str(path))
        return cls(coefficients=coef, harmonics=k, source=str(doc.get("source", "")))
