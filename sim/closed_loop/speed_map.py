"""The open-loop speed map: which CPG frequency and hip amplitude give a forward speed.

The map is measured once on flat ground (:func:`measure_grid`, an open-loop trot at each
point of a frequency × hip-amplitude grid, several seeds each) and shipped as a small TOML file
(``speed_map.toml`` beside this module, with the command that made it). It is the feed-forward
of the speed hold and all that open-loop control has: it cannot know about a payload or a
slope.

The speed hold acts on the **hip amplitude** at the gait frequency: the legged-inertial
filter's speed is unbiased within 0.026 m/s for hip amplitudes 0.2-0.4 rad at 2.5 Hz but
biased by several cm/s off 2.5 Hz (its deflection profile was fitted on the 2.5 Hz trot;
:mod:`sim.closed_loop.sensing`), so an estimate-fed hold must not move the frequency.

Choosing the points: for each frequency, the hip-amplitude sweep from the smallest amplitude
up to the first point where a seed fell or the speed stopped increasing is a candidate map
(speed rises monotonically along it, so a controller acting on the speed command sees a
monotone plant). Of the candidates reaching at least ``min_top_speed_mps`` (headroom above the
fastest target, for a payload or a slope), the one with the smallest trunk rocking (mean roll
plus pitch oscillation amplitude) is the map. Between its points it
interpolates linearly, beyond them it holds the end points.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from estimation.errors import InputError
from estimation.serialization import dumps_toml, load_toml

from ..cpg import GaitPreset
from ..scenarios.base import RunRequest
from ..scenarios.trot import run_trot
from ..variant_spec import ModelVariant

__all__ = [
    "DEFAULT_MAP_PATH",
    "TOP_SPEED_MPS",
    "GridPoint",
    "SpeedMap",
    "choose_points",
    "load_speed_map",
    "measure_grid",
]

DEFAULT_MAP_PATH = Path(__file__).resolve().parent / "speed_map.toml"
TOP_SPEED_MPS = 0.45  # The map must reach this: the fastest target (0.4 m/s) and headroom.


@dataclass(frozen=True)
class GridPoint:
    """One measured point of the sweep (means over its seeds).

    Attributes:
        frequency_hz: CPG frequency, Hz.
        hip_amplitude_rad: CPG hip amplitude, rad.
        speed_mps: mean forward speed in the steady window, m/s.
        rocking_deg: mean roll plus pitch oscillation amplitude, degrees.
        falls: seeds on which the robot fell.
    """

    frequency_hz: float
    hip_amplitude_rad: float
    speed_mps: float
    rocking_deg: float
    falls: int


@dataclass(frozen=True)
class SpeedMap:
    """Speed → (CPG frequency, hip amplitude), linear between measured points.

    Attributes:
        speeds_mps: increasing measured speeds, m/s.
        frequencies_hz: the CPG frequency of each, Hz.
        hip_amplitudes_rad: the hip amplitude of each, rad.
        source: how the map was made (the command and its parameters).
    """

    speeds_mps: tuple[float, ...]
    frequencies_hz: tuple[float, ...]
    hip_amplitudes_rad: tuple[float, ...]
    source: str = ""

    def __post_init__(self) -> None:
        n = len(self.speeds_mps)
        if n < 2 or len(self.frequencies_hz) != n or len(self.hip_amplitudes_rad) != n:
            raise ValueError("a speed map needs at least two points with three values each")
        if not all(b > a for a, b in zip(self.speeds_mps, self.speeds_mps[1:], strict=False)):
            raise ValueError("speed map speeds must increase")

    @property
    def min_speed_mps(self) -> float:
        """Slowest mapped speed, m/s."""
        return self.speeds_mps[0]

    @property
    def max_speed_mps(self) -> float:
        """Fastest mapped speed, m/s."""
        return self.speeds_mps[-1]

    def command(self, speed_mps: float) -> tuple[float, float]:
        """(frequency Hz, hip amplitude rad) for ``speed_mps`` (held at the map's ends)."""
        s = self.speeds_mps
        # Once per control tick: plain floats (np.interp's per-call cost would show), with
        # np.interp's own formula, so the numbers are its own.
        if speed_mps <= s[0]:
            return float(self.frequencies_hz[0]), float(self.hip_amplitudes_rad[0])
        if speed_mps >= s[-1]:
            return float(self.frequencies_hz[-1]), float(self.hip_amplitudes_rad[-1])
        k = bisect_right(s, speed_mps) - 1
        dx = speed_mps - s[k]
        f, a = self.frequencies_hz, self.hip_amplitudes_rad
        return (
            float((f[k + 1] - f[k]) / (s[k + 1] - s[k]) * dx + f[k]),
            float((a[k + 1] - a[k]) / (s[k + 1] - s[k]) * dx + a[k]),
        )

    def to_toml(self) -> str:
        """The map file's text."""
        return dumps_toml(
            {
                "source": self.source,
                "points": {
                    "speed_mps": list(self.speeds_mps),
                    "frequency_hz": list(self.frequencies_hz),
                    "hip_amplitude_rad": list(self.hip_amplitudes_rad),
                },
            }
        )


def load_speed_map(path: str | Path = DEFAULT_MAP_PATH) -> SpeedMap:
    """Read a speed map file (as :meth:`SpeedMap.to_toml` writes).

    Raises:
        InputError: missing or malformed file.
    """
    doc = load_toml(Path(path), "speed map file")
    points = doc.get("points")
    keys = ("speed_mps", "frequency_hz", "hip_amplitude_rad")
    if not isinstance(points, dict) or any(not isinstance(points.get(k), list) for k in keys):
        raise InputError(
            "speed map needs a [points] table with lists " + ", ".join(keys), where=str(path)
        )
    try:
        return SpeedMap(
            tuple(float(v) for v in points["speed_mps"]),
            tuple(float(v) for v in points["frequency_hz"]),
            tuple(float(v) for v in points["hip_amplitude_rad"]),
            source=str(doc.get("source", "")),
        )
    except (TypeError, ValueError) as exc:
        raise InputError(f"bad speed map: {exc}", where=str(path)) from None


def measure_grid(
    base: GaitPreset,
    variant: ModelVariant,
    frequencies_hz: list[float],
    amplitudes_rad: list[float],
    seeds: list[int],
    duration_s: float,
) -> list[GridPoint]:
    """Open-loop trots on flat ground at every grid point and seed (:func:`run_trot`)."""
    out = []
    for f in frequencies_hz:
        for a in amplitudes_rad:
            preset = GaitPreset(
                cpg=replace(base.cpg, frequency_hz=f, hip_amplitude_rad=a),
                servo=base.servo,
                source=f"{base.source} (f={f:g} Hz, hip={a:g} rad)",
            )
            speeds, rocking, falls = [], [], 0
            for seed in seeds:
                s = run_trot(RunRequest(seed, duration_s, preset, variant)).summary
                falls += bool(s["fell"])
                speeds.append(float(s["mean_speed_mps"]))
                rocking.append(float(s["roll_amp_deg"]) + float(s["pitch_amp_deg"]))
            out.append(GridPoint(f, a, float(np.mean(speeds)), float(np.mean(rocking)), falls))
    return out


def choose_points(
    grid: list[GridPoint], source: str, min_top_speed_mps: float = TOP_SPEED_MPS
) -> SpeedMap:
    """The map from a measured grid (see the module docstring).

    Raises:
        ValueError: no frequency gives a usable sweep reaching ``min_top_speed_mps``.
    """
    best: list[GridPoint] = []
    best_rocking = math.inf
    for f in sorted({p.frequency_hz for p in grid}):
        sweep = sorted((p for p in grid if p.frequency_hz == f), key=lambda p: p.hip_amplitude_rad)
        chain: list[GridPoint] = []
        for p in sweep:
            if p.falls or not math.isfinite(p.speed_mps):
                break
            if chain and p.speed_mps <= chain[-1].speed_mps:
                break
            chain.append(p)
        if len(chain) < 2 or chain[-1].speed_mps < min_top_speed_mps:
            continue
        rocking = float(np.mean([p.rocking_deg for p in chain]))
        if rocking < best_rocking:
            best, best_rocking = chain, rocking
    if len(best) < 2:
        raise ValueError(f"no frequency gives a usable sweep up to {min_top_speed_mps} m/s")
    return SpeedMap(
        tuple(round(p.speed_mps, 4) for p in best),
        tuple(p.frequency_hz for p in best),
        tuple(p.hip_amplitude_rad for p in best),
        source=source,
    )
