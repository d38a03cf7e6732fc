"""Magnetometer and die thermometer of the simulated RM-G146 (stage 5 of :mod:`sim.imu`).

The LSM303DLH magnetometer: ``raw = A_soft · R_sw · B_w + b_hard + n`` in the real chip axes,
sampled at its ODR and clock phase, counts with the separate Z gain and −4096 on an axis beyond
the 12-bit range. The MPU-3050 die temperature: ambient plus a self-heating exponential, read
as TEMP_OUT counts with the chip's formula (:mod:`estimation.chips.mpu3050`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from estimation.chips import mpu3050
from estimation.chips.lsm303 import LSM303DLH_MAG
from estimation.conventions import quat_rotate_inverse

from .imu_chain import ChipGrid, ReadTiming, chip_grid, interp, rows_times
from .imu_params import ImuParams

__all__ = [
    "MagOutput",
    "MagPlan",
    "bracketing_rows",
    "die_temperature",
    "mag_values",
    "plan_mag",
    "run_mag",
    "temperature_reading",
]

FloatArray = NDArray[np.float64]


def bracketing_rows(t_src: FloatArray, t_dst: FloatArray) -> NDArray[np.intp]:
    """Sorted source rows that ``np.interp(t_dst, t_src, ·)`` reads (both neighbours)."""
    j = np.searchsorted(t_src, t_dst, side="right") - 1
    last = len(t_src) - 1
    used = np.zeros(len(t_src), dtype=bool)
    used[np.clip(j, 0, last)] = True
    used[np.clip(j + 1, 0, last)] = True
    return np.flatnonzero(used)


class MagOutput(NamedTuple):
    """The magnetometer's chain output, per chip sample."""

    grid: ChipGrid
    si: FloatArray  # (K, 3) T, NaN on an overflowing sample
    counts: NDArray[np.int16]  # (K, 3), −4096 on an overflowing axis
    overflow: NDArray[np.bool_]  # (K,)


class MagPlan(NamedTuple):
    """The magnetometer's truth-independent part: its samples and their noise."""

    grid: ChipGrid
    noise_T: FloatArray | None  # (K, 3) white noise, T, or None when off


def plan_mag(
    timing: ReadTiming, phase: float, gen: np.random.Generator, params: ImuParams
) -> MagPlan:
    """Mag sample times (its ODR and clock ``phase``) and noise (from its generator ``gen``)."""
    mag_p = params.mag
    grid = chip_grid(timing.t0, timing.t1, mag_p.odr_hz, phase, timing.t_avail, timing.aligned)
    noise = None
    if params.on("noise"):
        noise = mag_p.noise_std_T * gen.standard_normal((len(grid.t_s), 3))
    return MagPlan(grid, noise)


def mag_values(
    plan: MagPlan,
    rows: slice,
    t_src: FloatArray,
    q_ws_actual: FloatArray,
    params: ImuParams,
    hard_T: FloatArray,
    soft: FloatArray,
) -> tuple[FloatArray, NDArray[np.int16], NDArray[np.bool_]]:
    """The mag samples ``rows``: ``raw = A_soft · R_sw · B_w + b_hard + n``, then counts.

    Args:
        plan: the magnetometer's plan; ``rows`` the samples to produce.
        t_src: (R,) truth times that bracket those samples; ``q_ws_actual`` (R, 4) the real
            chip axes' orientation in the world there.
        params: the parameters (``mag`` and the switches).
        hard_T: (3,) hard-iron offset, T; ``soft`` (3, 3) soft-iron matrix.

    Returns:
        SI value (T, NaN on an overflowing sample), counts (−4096 on an overflowing axis),
        overflow flag per sample.
    """
    mag_p = params.mag
    b_s = quat_rotate_inverse(q_ws_actual, np.asarray(mag_p.field_w_T))
    m_raw = rows_times(interp(t_src, b_s, plan.grid.t_s[rows]), soft.T) + hard_T
    if plan.noise_T is not None:
        m_raw = m_raw + plan.noise_T[rows]
    lsb = np.asarray(mag_p.T_per_count)
    exact = m_raw / lsb
    counts_f = np.rint(exact)
    # Valid range −2048 … +2047 (12-bit, digest §3); beyond it the chip reports −4096.
    chip = LSM303DLH_MAG
    over_axis = (counts_f > chip.counts_max) | (counts_f < chip.counts_min)
    if params.on("saturation"):
        counts_f = np.where(over_axis, float(chip.overflow_counts), counts_f)
    else:
        over_axis = np.zeros_like(over_axis)
    overflow = np.any(over_axis, axis=1)
    counts = np.clip(counts_f, -32768, 32767).astype(np.int16)
    si = (counts_f if params.on("quantisation") else exact) * lsb
    si[overflow] = np.nan
    return si, counts, overflow


def run_mag(
    t_s: FloatArray,
    q_ws_actual_of: Callable[[NDArray[np.intp]], FloatArray],
    plan: MagPlan,
    params: ImuParams,
    hard_T: FloatArray,
    soft: FloatArray,
) -> MagOutput:
    """The magnetometer over a whole truth record (:func:`mag_values` on every sample).

    Only the physics rows that bracket a mag sample enter the interpolation, so the field is
    rotated into the sensor frame there alone (same values, fewer rows).

    Args:
        t_s: (M,) truth times, s.
        q_ws_actual_of: truth rows → (R, 4) orientation of the real chip axes in the world.
        plan: :func:`plan_mag`'s; the rest as :func:`mag_values`.
    """
    rows = bracketing_rows(t_s, plan.grid.t_s)
    si, counts, overflow = mag_values(
        plan, slice(None), t_s[rows], q_ws_actual_of(rows), params, hard_T, soft
    )
    return MagOutput(plan.grid, si, counts, overflow)


def die_temperature(params: ImuParams, t0: float, t_s: FloatArray) -> FloatArray:
    """True gyro die temperature at ``t_s``: ambient plus the self-heating exponential, °C."""
    tp = params.temperature
    return tp.ambient_C + tp.warmup_rise_C * (1.0 - np.exp(-(t_s - t0) / tp.warmup_tau_s))


def temperature_reading(
    params: ImuParams, temp_true: FloatArray, z_temp: FloatArray
) -> tuple[FloatArray, NDArray[np.int16]]:
    """The MPU-3050's temperature output per read: °C (quantised or not) and TEMP_OUT counts."""
    noise = params.temperature.noise_std_C * z_temp if params.on("noise") else 0.0
    temp_meas = temp_true + noise
    counts_f = np.rint(mpu3050.temp_counts_from_c(temp_meas))
    counts = np.clip(counts_f, -32768, 32767).astype(np.int16)
    if params.on("quantisation"):
        temp_meas = mpu3050.temp_c_from_counts(counts_f)
    return temp_meas, counts
