"""Which feet stand, and how much to trust them: contact trust from the CPG phase (and touch).

The Cheetah-cub's CPG gives each leg a warped phase ``ϑ`` in ``[0, 2π)``: the controller
commands stance on ``[0, π)`` and swing on ``[π, 2π)`` (:mod:`sim.cpg`). A commanded stance is
not a standing foot. On simulated 30 s ``cheetah_run``s (seeds 0–3) the front feet touch down
near ϑ ≈ 20–30° and stand still (median speed ≤ 0.02 m/s) from ≈ 30° to ≈ 180°; the rear feet
touch down *during their commanded swing* (ϑ ≈ 285°), scuff forward at 0.1–1 m/s until
ϑ ≈ 45–60° and only stand from ≈ 60° to ≈ 150°. So the trust window is per leg pair.

Trust ``w`` in ``[0, 1]`` divides the leg measurement's variance (``R / w``), the way the MIT
Cheetah's linear KF ramps its contact trust over the start and end of stance
(mit-biomimetics/Cheetah-Software, ``PositionVelocityEstimator.cpp``). Here, with
``lo, hi`` the window and ``ρ`` the ramp::

    w(ϑ) = clip((ϑ − lo)/ρ, 0, 1) · clip((hi − ϑ)/ρ, 0, 1)     for lo ≤ ϑ ≤ hi, else 0

While the gait amplitude is below ``stand_amp`` (standing before the gait starts, legs at
home) every foot stands: ``w = 1``. A touch sensor, when present, multiplies the trust (a foot
that does not touch is not used); it cannot tell a scuffing foot from a standing one, which
the filter's consistency checks do (:mod:`estimation.legged.filter`: the per-sample χ² gate and
the stance-drift test, which finds a foot that slides within a trusted window).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["ContactParams", "contact_trust"]


@dataclass(frozen=True)
class ContactParams:
    """Trust window of each leg pair, in warped CPG phase (rad).

    The defaults (for commanded joint angles) and :meth:`for_encoders` were chosen on the
    training seeds 0–3 of simulated 30 s ``cheetah_run``s together with the filter's noise
    parameters: inside the phases where the feet stand still (module docstring), with
    commanded angles the windows are short and ramp slowly, so that the knee-spring and servo
    deflection changes little where the feet are trusted; with encoders they cover the whole
    still phase.
    """

    front_lo_rad: float = math.radians(45.0)
    """Start of the front feet's window (rad)."""
    front_hi_rad: float = math.radians(135.0)
    """End of the front feet's window (rad)."""
    rear_lo_rad: float = math.radians(45.0)
    """Start of the rear feet's window (rad)."""
    rear_hi_rad: float = math.radians(180.0)
    """End of the rear feet's window (rad)."""
    ramp_rad: float = math.radians(30.0)
    """Width of the linear trust ramp at each end of a window (rad); 0 = hard window."""
    stand_amp: float = 0.05
    """Gait amplitude below which every foot stands (the robot stands at home)."""

    @classmethod
    def for_encoders(cls) -> ContactParams:
        """Windows for measured joint angles (the deflection is measured, not missed)."""
        return cls(
            front_lo_rad=math.radians(30.0),
            front_hi_rad=math.radians(210.0),
            rear_lo_rad=math.radians(60.0),
            rear_hi_rad=math.radians(180.0),
            ramp_rad=math.radians(15.0),
        )

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0.0):
                raise InputError(f"must be a finite number ≥ 0, got {v!r}", f"ContactParams.{name}")
        for pair in ("front", "rear"):
            lo, hi = getattr(self, f"{pair}_lo_rad"), getattr(self, f"{pair}_hi_rad")
            if not lo < hi <= 2.0 * math.pi:
                raise InputError(
                    f"window [{lo:g}, {hi:g}] rad is empty or beyond 2π",
                    f"ContactParams.{pair}_lo_rad/{pair}_hi_rad",
                    "give 0 ≤ lo < hi ≤ 2π",
                )


def _window(
    phase: NDArray[np.float64],
    lo: float | NDArray[np.float64],
    hi: float | NDArray[np.float64],
    ramp: float,
) -> NDArray[np.float64]:
    ph = np.mod(phase, 2.0 * math.pi)
    if ramp > 0.0:
        w = np.clip((ph - lo) / ramp, 0.0, 1.0) * np.clip((hi - ph) / ramp, 0.0, 1.0)
    else:
        w = ((ph >= lo) & (ph <= hi)).astype(np.float64)
    w[(ph < lo) | (ph > hi)] = 0.0
    return w


def contact_trust(
    phase_rad: ArrayLike,
    leg_names: tuple[str, ...],
    params: ContactParams | None = None,
    *,
    amplitude: ArrayLike | None = None,
    touch: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Per-leg contact trust from the CPG phase, optionally gated by touch sensors.

    Args:
        phase_rad: (N, L) warped CPG phase ϑ per leg (stance on [0, π)), rad; NaN = unknown
            (trust 0).
        leg_names: the L leg names; names starting with ``F`` are front legs, others rear.
        params: windows (default :class:`ContactParams`).
        amplitude: (N, L) CPG amplitude per leg (0 standing, 1 full gait), or None.
        touch: (N, L) touch flags (bool), or None.

    Returns:
        (N, L) trust in [0, 1].

    Raises:
        InputError: shapes that do not match.
    """
    p = params if params is not None else ContactParams()
    ph = np.asarray(phase_rad, dtype=np.float64)
    n_legs = len(leg_names)
    if ph.ndim != 2 or ph.shape[1] != n_legs:
        raise InputError(
            f"phase_rad must have shape (N, {n_legs}), got {ph.shape}", "contact_trust"
        )
    w = np.zeros(ph.shape)
    finite = np.isfinite(ph)
    safe = np.where(finite, ph, 0.0)
    front = np.array([name.upper().startswith("F") for name in leg_names])
    lo = np.where(front, p.front_lo_rad, p.rear_lo_rad)
    hi = np.where(front, p.front_hi_rad, p.rear_hi_rad)
    w[:, :] = _window(safe, lo, hi, p.ramp_rad)  # every leg at once, its own window
    if amplitude is not None:
        amp = np.asarray(amplitude, dtype=np.float64)
        if amp.shape != ph.shape:
            raise InputError(
                f"amplitude must have shape {ph.shape}, got {amp.shape}", "contact_trust"
            )
        standing = np.isfinite(amp) & (amp < p.stand_amp)
        w[standing] = 1.0
        finite |= standing
    w[~finite] = 0.0
    if touch is not None:
        tc = np.asarray(touch)
        if tc.shape != ph.shape:
            raise InputError(f"touch must have shape {ph.shape}, got {tc.shape}", "contact_trust")
        w = w * tc.astype(bool)
    return w
