"""Ground of the closed-loop scenarios, as height fields (:class:`~sim.variant_spec.Heightfield`).

A ramp (flat, then rising at a given angle along +x, the walking direction) and rough ground
(seeded random heights, smoothed to a correlation length). Both become model variants through
the PyMJCF edits of :mod:`sim.model_edits`; :func:`ground_height_m` reads the height under a
point back from the same grid, for the fall test (trunk height above the local ground).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..variant_spec import Flat, Heightfield, Slope, Terrain

__all__ = ["ground_height_m", "ramp", "rough"]

_CELL_M = 0.02  # Grid spacing of both fields (m): finer than a foot sphere's footprint.
_HALF_Y_M = 0.6  # Half width of the fields (m).


def _grid_x(half_x_m: float) -> NDArray[np.float64]:
    return np.linspace(-half_x_m, half_x_m, int(round(2 * half_x_m / _CELL_M)) + 1)


def ramp(
    angle_rad: float, start_x_m: float, half_x_m: float = 3.0, top_x_m: float | None = None
) -> Heightfield:
    """Flat ground up to ``start_x_m``, then a slope of ``angle_rad`` along +x (uphill).

    Args:
        angle_rad: inclination, rad.
        start_x_m: where the slope starts, m (the robot starts at x = 0).
        half_x_m: half length of the field, m (it spans ``[-half_x_m, half_x_m]``).
        top_x_m: where the slope ends and the ground is flat again, m (None: at the end).
    """
    x = _grid_x(half_x_m)
    end = half_x_m if top_x_m is None else top_x_m
    z = np.tan(angle_rad) * (np.clip(x, start_x_m, end) - start_x_m)
    rows = int(round(2 * _HALF_Y_M / 0.3)) + 1  # flat across: a few rows suffice
    return Heightfield.from_array(np.tile(z, (rows, 1)), half_size_m=(half_x_m, _HALF_Y_M))


def rough(
    rng: np.random.Generator, rms_m: float, corr_m: float = 0.06, half_x_m: float = 3.0
) -> Heightfield:
    """Random ground: white heights smoothed by a Gaussian of ``corr_m``, scaled to ``rms_m``.

    A patch of 0.3 m around the start is flat, so the robot starts standing level.

    Args:
        rng: the run's generator for the terrain.
        rms_m: root-mean-square height of the field, m.
        corr_m: correlation length (Gaussian σ), m.
        half_x_m: half length of the field, m.
    """
    x = _grid_x(half_x_m)
    y = np.linspace(-_HALF_Y_M, _HALF_Y_M, int(round(2 * _HALF_Y_M / _CELL_M)) + 1)
    field = ndimage.gaussian_filter(rng.normal(size=(y.size, x.size)), corr_m / _CELL_M)
    field *= rms_m / max(float(np.std(field)), 1e-12)
    # Blend to flat within the start patch (|x| < 0.3 m), smoothly over 0.2 m.
    blend = np.clip((np.abs(x) - 0.3) / 0.2, 0.0, 1.0)
    field = field * blend[None, :]
    return Heightfield.from_array(field, half_size_m=(half_x_m, _HALF_Y_M))


def ground_height_m(
    terrain: Terrain, x_m: NDArray[np.float64], y_m: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Height of the ground under world points (x, y), m (bilinear on a height field)."""
    x_m, y_m = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
    if isinstance(terrain, Flat):
        return np.zeros_like(x_m)
    if isinstance(terrain, Slope):
        return np.tan(terrain.angle_rad) * x_m
    grid = np.asarray(terrain.elevation_m, dtype=float)
    hx, hy = terrain.half_size_m
    rows, cols = grid.shape
    # MuJoCo's height field: column 0 at −x, row 0 at −y (sim.variant_spec.Heightfield).
    u = np.clip((x_m + hx) / (2 * hx) * (cols - 1), 0, cols - 1)
    v = np.clip((y_m + hy) / (2 * hy) * (rows - 1), 0, rows - 1)
    return ndimage.map_coordinates(grid, [v, u], order=1, mode="nearest")


def slope_deg(terrain: Terrain) -> float:
    """Largest inclination of a terrain along x, degrees (for run metadata)."""
    if isinstance(terrain, Slope):
        return math.degrees(terrain.angle_rad)
    if isinstance(terrain, Heightfield):
        grid = np.asarray(terrain.elevation_m, dtype=float)
        dx = 2 * terrain.half_size_m[0] / (grid.shape[1] - 1)
        return math.degrees(math.atan(float(np.max(np.abs(np.diff(grid, axis=1)))) / dx))
    return 0.0
