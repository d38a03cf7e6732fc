"""The sensor chain of one simulated chip, shared by the gyroscope and the accelerometer.

For a chip described by a :class:`ChipSpec` and its random draws (:class:`ChipDraws`)::

    truth (physics rate) → chip low-pass → sample at the chip's ODR and clock phase
        → raw = diag(s)⁻¹ · M⁻¹ · true + b_on + b(t) + n → counts (quantise, saturate)

:func:`run_chip` does it and returns every intermediate an error state needs. Every chip
(the magnetometer of :mod:`sim.imu_mag` too) samples with :func:`chip_grid`: per driver read,
the newest chip sample older than the latency (sample-and-hold).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from estimation.chips import mpu3050
from estimation.chips.lsm303 import LSM303DLH_ACCEL
from estimation.sensor_model import CalibrationModel

from .imu_kernels import chip_rows, sos_rows
from .imu_params import ImuParams

__all__ = [
    "ChipDraws",
    "ChipGrid",
    "ChipOutput",
    "ChipSpec",
    "ReadTiming",
    "accel_spec",
    "chip_grid",
    "gyro_spec",
    "interp",
    "ChipPlan",
    "chip_filter",
    "chip_samples",
    "filter_start",
    "physics_rate_hz",
    "plan_chip",
    "rows_times",
    "run_chip",
    "sos_filter",
]

FloatArray = NDArray[np.float64]


class ChipGrid(NamedTuple):
    """A chip's own samples and which one each driver read returns."""

    t_s: FloatArray  # chip sample times, s
    index: NDArray[np.intp]  # chip sample returned by each read
    stale: NDArray[np.bool_]  # the read returns the same sample as the previous one
    early: NDArray[np.bool_]  # read before the chip's first sample: nothing to return


def chip_grid(
    t0: float, t1: float, odr_hz: float, phase: float, t_avail: FloatArray, aligned: bool
) -> ChipGrid:
    """Chip sample times and, per read, the newest sample available at ``t_avail``.

    Args:
        t0, t1: span of the truth, s.
        odr_hz: the chip's output data rate, Hz.
        phase: the chip's clock phase, fraction of a period.
        t_avail: (N,) newest time each read can see (read time − latency), s.
        aligned: no latency or phase modelling: the chip samples exactly when the driver asks.
    """
    if aligned:
        idx = np.arange(len(t_avail))
        none = np.zeros(len(t_avail), dtype=bool)
        return ChipGrid(t_avail.copy(), idx, none, none.copy())
    period = 1.0 / odr_hz
    start = t0 + phase * period
    k = int(np.floor((t1 - start) / period)) + 1
    t_chip = start + period * np.arange(max(k, 1))
    idx = np.searchsorted(t_chip, t_avail, side="right") - 1
    early = idx < 0  # the chip's clock phase puts its first sample after this read
    idx = np.clip(idx, 0, len(t_chip) - 1)
    stale = np.zeros(len(idx), dtype=bool)
    stale[1:] = (idx[1:] == idx[:-1]) & ~early[:-1]  # after an early read the sample is new
    return ChipGrid(t_chip, idx, stale, early)


def interp(t_src: FloatArray, x: FloatArray, t_dst: FloatArray) -> FloatArray:
    """Linear interpolation of the columns of ``x`` (N, D) from ``t_src`` to ``t_dst``."""
    return np.stack([np.interp(t_dst, t_src, x[:, i]) for i in range(x.shape[1])], axis=1)


@lru_cache(maxsize=32)
def _chip_filter(cutoff_hz: float, fs_hz: float) -> FloatArray:
    """Second-order sections of a chip's 2nd-order Butterworth (its start state:
    :func:`filter_start`)."""
    return signal.butter(2, cutoff_hz, btype="low", fs=fs_hz, output="sos")


def _gauss_markov(w: FloatArray, sigma: float, tau_s: float, dt_s: float) -> FloatArray:
    """Stationary first-order Gauss–Markov from unit normals ``w`` (K, 3), uniform ``dt_s``."""
    a = float(np.exp(-dt_s / tau_s))
    drive = sigma * np.sqrt(1.0 - a * a) * w[1:]
    x0 = sigma * w[0]
    out = np.empty_like(w)
    out[0] = x0
    if len(w) > 1:
        out[1:], _ = signal.lfilter([1.0], [1.0, -a], drive, axis=0, zi=(a * x0)[None, :])
    return out


def _misalignment(std_rad: float, z: FloatArray) -> FloatArray:
    """Identity plus random off-diagonal cross-axis terms from unit normals ``z`` (3, 3)."""
    m = std_rad * z
    np.fill_diagonal(m, 0.0)
    return np.eye(3) + m


@dataclass(frozen=True)
class ChipSpec:
    """What the chain needs to know about one chip (gyro or accel), in its sensor unit.

    Attributes:
        sensor, unit: names recorded in the calibration model (``"gyro"``, ``"rad/s"``).
        odr_hz: output data rate the chip really produces, Hz.
        lowpass_hz: its low-pass cut-off, Hz.
        lsb: SI value of one count.
        max_counts: positive full-scale count (saturation at ``−max − 1 … max``).
        bias, bias_std: fixed turn-on bias (3,) and σ of its random part.
        scale_error, scale_error_std: fixed scale error (3,) and σ of its random part.
        misalignment_std_rad: σ of each cross-axis term, rad.
        instability_std, instability_tau_s: Gauss–Markov σ and time constant (s).
        random_walk_rts: bias random walk, unit per √s.
        noise_density_rthz: white noise density, unit per √Hz.
    """

    sensor: str
    unit: str
    odr_hz: float
    lowpass_hz: float
    lsb: float
    max_counts: int
    bias: tuple[float, float, float]
    bias_std: float
    scale_error: tuple[float, float, float]
    scale_error_std: float
    misalignment_std_rad: float
    instability_std: float
    instability_tau_s: float
    random_walk_rts: float
    noise_density_rthz: float


def gyro_spec(params: ImuParams) -> ChipSpec:
    """The MPU-3050 of ``params`` as a chain spec (rad/s)."""
    g = params.gyro
    return ChipSpec(
        sensor="gyro",
        unit="rad/s",
        odr_hz=g.effective_odr_hz,
        lowpass_hz=g.dlpf_hz,
        lsb=g.rad_s_per_count,
        max_counts=mpu3050.COUNTS_MAX,
        bias=g.bias_rad_s,
        bias_std=g.turn_on_bias_std_rad_s,
        scale_error=g.scale_error,
        scale_error_std=g.scale_error_std,
        misalignment_std_rad=g.misalignment_std_rad,
        instability_std=g.bias_instability_std_rad_s,
        instability_tau_s=g.bias_instability_tau_s,
        random_walk_rts=g.bias_random_walk_rad_s_rts,
        noise_density_rthz=g.noise_density_rad_s_rthz,
    )


def accel_spec(params: ImuParams) -> ChipSpec:
    """The LSM303DLH accelerometer of ``params`` as a chain spec (m/s²)."""
    a = params.accel
    return ChipSpec(
        sensor="accel",
        unit="m/s^2",
        odr_hz=a.odr_hz,
        lowpass_hz=a.lowpass_hz,
        lsb=a.mps2_per_count,
        max_counts=LSM303DLH_ACCEL.counts_max,
        bias=a.bias_mps2,
        bias_std=a.turn_on_bias_std_mps2,
        scale_error=a.scale_error,
        scale_error_std=a.scale_error_std,
        misalignment_std_rad=a.misalignment_std_rad,
        instability_std=a.bias_instability_std_mps2,
        instability_tau_s=a.bias_instability_tau_s,
        random_walk_rts=a.bias_random_walk_mps2_rts,
        noise_density_rthz=a.noise_density_mps2_rthz,
    )


@dataclass(frozen=True)
class ChipDraws:
    """The random numbers of one chip, drawn up front in a fixed order.

    Attributes:
        turn_on: (3,) unit normals of the turn-on bias.
        scale: (3,) unit normals of the scale error.
        misalignment: (3, 3) unit normals of the cross-axis terms.
        phase: clock phase, fraction of a period.
        gen: the chip's own generator for its time-varying errors.
    """

    turn_on: FloatArray
    scale: FloatArray
    misalignment: FloatArray
    phase: float
    gen: np.random.Generator


class ChipOutput(NamedTuple):
    """Everything the chain produced for one chip (per chip sample, not per read)."""

    grid: ChipGrid
    true_at: FloatArray  # (K, 3) true signal at the chip samples (after the low-pass)
    calibration: CalibrationModel  # constant error, as the model that removes it
    bias_t: FloatArray  # (K, 3) time-varying bias
    si: FloatArray  # (K, 3) output in SI units (quantised or not)
    counts: NDArray[np.int16]  # (K, 3)
    saturated: NDArray[np.bool_]  # (K,)


def _constant_errors(spec: ChipSpec, draws: ChipDraws, params: ImuParams) -> CalibrationModel:
    """The constant error (turn-on bias, scale, misalignment) as the calibration model that
    removes it; switched-off terms are identity."""
    on = params.on
    return CalibrationModel(
        bias=(np.asarray(spec.bias) + spec.bias_std * draws.turn_on)
        if on("turn_on_bias")
        else np.zeros(3),
        scale=1.0 / (1.0 + np.asarray(spec.scale_error) + spec.scale_error_std * draws.scale)
        if on("scale")
        else np.ones(3),
        misalignment=np.linalg.inv(_misalignment(spec.misalignment_std_rad, draws.misalignment))
        if on("misalignment")
        else np.eye(3),
        sensor=spec.sensor,
        unit=spec.unit,
        method="simulated truth",
    )


def _varying_errors(
    spec: ChipSpec, gen: np.random.Generator, k: int, dt_s: float, params: ImuParams
) -> tuple[FloatArray, FloatArray | None]:
    """Time-varying bias (Gauss–Markov + random walk) and white noise over ``k`` chip samples
    ``dt_s`` apart; three (k, 3) unit-normal blocks are drawn whatever is on."""
    w_gm, w_rw, w_n = (gen.standard_normal((k, 3)) for _ in range(3))
    bias = np.zeros((k, 3))
    if params.on("bias_instability"):
        bias += _gauss_markov(w_gm, spec.instability_std, spec.instability_tau_s, dt_s)
    if params.on("bias_random_walk"):
        bias += np.cumsum(spec.random_walk_rts * np.sqrt(dt_s) * w_rw, axis=0)
    noise = spec.noise_density_rthz * np.sqrt(1.0 / dt_s) * w_n if params.on("noise") else None
    return bias, noise


@dataclass(frozen=True)
class ReadTiming:
    """When the driver reads, on the truth's clock.

    Attributes:
        t0, t1: span of the truth, s.
        t_avail: (N,) newest chip time each read can see (read time − latency), s.
        period_s: the driver's nominal read period, s.
        aligned: latency is off: chips sample exactly at the reads.
    """

    t0: float
    t1: float
    t_avail: FloatArray
    period_s: float
    aligned: bool


class ChipPlan(NamedTuple):
    """What a chip does that does not depend on the truth's values, only on the read times and
    the draws (:func:`plan_chip`): the in-loop IMU (:mod:`sim.imu_stream`) makes it before
    the physics runs and the offline chain from the recorded truth; the same numbers."""

    grid: ChipGrid
    calibration: CalibrationModel  # constant error, as the model that removes it
    raw_matrix: FloatArray  # (3, 3) true → raw: ``(M · diag(s))⁻¹``
    bias_t: FloatArray  # (K, 3) time-varying bias (with the gyro's temperature term)
    noise: FloatArray | None  # (K, 3) white noise, or None when off


def rows_times(x: FloatArray, m: FloatArray) -> FloatArray:
    """``x @ m`` for (N, 3) rows and a (3, 3) matrix, element by element.

    A BLAS product's rounding depends on how many rows it is given, so the in-loop IMU (a few
    rows at a time) and the offline chain (all rows) would differ in the last bit; this sum of
    three scaled columns gives every row the same operations whatever N is.
    """
    return x[:, 0:1] * m[0] + x[:, 1:2] * m[1] + x[:, 2:3] * m[2]


def plan_chip(
    spec: ChipSpec,
    draws: ChipDraws,
    timing: ReadTiming,
    params: ImuParams,
    extra_bias: Callable[[FloatArray], FloatArray] | None = None,
) -> ChipPlan:
    """The truth-independent part of the chain: chip sample times, constant and time-varying
    errors, noise.

    Args:
        spec: the chip; ``draws`` its random numbers; ``timing`` the driver's reads;
            ``params`` which error terms are on.
        extra_bias: chip sample times → (K, 3) bias added to the time-varying one (the gyro's
            temperature term), or None.
    """
    grid = chip_grid(timing.t0, timing.t1, spec.odr_hz, draws.phase, timing.t_avail, timing.aligned)
    cal = _constant_errors(spec, draws, params)
    dt_s = timing.period_s if timing.aligned else 1.0 / spec.odr_hz
    bias_t, noise = _varying_errors(spec, draws.gen, len(grid.t_s), dt_s, params)
    if extra_bias is not None:
        bias_t += extra_bias(grid.t_s)
    return ChipPlan(grid, cal, np.linalg.inv(cal.matrix).T, bias_t, noise)


def chip_samples(
    spec: ChipSpec,
    plan: ChipPlan,
    t_src: FloatArray,
    x_src: FloatArray,
    rows: slice,
    params: ImuParams,
) -> tuple[FloatArray, FloatArray, NDArray[np.int16], NDArray[np.bool_]]:
    """The chip's samples ``rows`` from the (low-passed) truth ``x_src`` (n, 3) at times
    ``t_src`` (n,), which must bracket them: the true value there (linear interpolation),
    ``raw = diag(s)⁻¹ M⁻¹ true + b_on + b(t) + n``, SI value, counts and saturation (one
    compiled loop, :func:`sim.imu_kernels.chip_rows`). Sample by sample, so any split of the
    samples gives the same numbers.

    Returns:
        ``(true_at, si, counts, saturated)``: (k, 3), (k, 3), (k, 3) int16, (k,).
    """
    t_chip = np.ascontiguousarray(plan.grid.t_s[rows])
    k = t_chip.shape[0]
    true_at, si = np.empty((k, 3)), np.empty((k, 3))
    counts, sat = np.empty((k, 3), dtype=np.int16), np.empty(k, dtype=bool)
    noise = plan.noise[rows] if plan.noise is not None else np.empty((0, 3))
    chip_rows(
        np.ascontiguousarray(t_src), np.ascontiguousarray(x_src), t_chip,
        np.ascontiguousarray(plan.raw_matrix), np.asarray(plan.calibration.bias, dtype=np.float64),
        np.ascontiguousarray(plan.bias_t[rows]), np.ascontiguousarray(noise), float(spec.lsb),
        int(spec.max_counts), params.on("saturation"), params.on("quantisation"),
        true_at, si, counts, sat,
    )  # fmt: skip
    return true_at, si, counts, sat


def chip_filter(spec: ChipSpec, fs_hz: float, params: ImuParams) -> FloatArray | None:
    """The chip's own filter at physics rate ``fs_hz`` (a model of the chip, causal like the
    silicon: a 2nd-order Butterworth, started at steady state on the first row), as
    second-order sections; None when it is off or its cut-off is above 0.45 × the physics
    rate. (The analysis low-pass of the project is :func:`estimation.signal.butter_lowpass`;
    this design is cached because a run makes it twice and it costs as much as the rest of
    the IMU model on a short run.)"""
    if not params.on("lowpass") or spec.lowpass_hz >= 0.45 * fs_hz:
        return None
    return _chip_filter(float(spec.lowpass_hz), round(float(fs_hz), 6))


def sos_filter(sos: FloatArray, x: FloatArray, zi: FloatArray) -> FloatArray:
    """``x`` (n, c) through the sections ``sos`` from state ``zi`` (s, 2, c), which is
    advanced in place; the filtered rows.

    Compiled, because the in-loop IMU filters a control period's rows at a time, where
    :func:`scipy.signal.sosfilt`'s per-call cost would exceed the physics'; the offline chain
    uses it too, so both give the same numbers by construction (they agree with ``sosfilt`` to
    rounding, ``tests/test_imu_stream.py``).
    """
    y = np.empty_like(x)
    sos_rows(sos, np.ascontiguousarray(x), zi, y)
    return y


def filter_start(sos: FloatArray, first_row: FloatArray) -> FloatArray:
    """Initial state (s, 2, c) of the sections at steady state on ``first_row`` (c,)."""
    zi0 = _unit_start(np.ascontiguousarray(sos, dtype=np.float64).tobytes())
    return np.ascontiguousarray(zi0[:, :, None] * np.asarray(first_row)[None, None, :])


@lru_cache(maxsize=32)
def _unit_start(sos_bytes: bytes) -> FloatArray:
    """:func:`scipy.signal.sosfilt_zi` of the sections whose float64 bytes are given (cached:
    a run starts each chip's filter once, and the design is the same run after run)."""
    zi = signal.sosfilt_zi(np.frombuffer(sos_bytes).reshape(-1, 6))
    zi.setflags(write=False)
    return zi


def physics_rate_hz(t_s: FloatArray) -> float:
    """The truth's sample rate as the chain designs its filters with, Hz."""
    return float(1.0 / np.median(np.diff(t_s)))


def run_chip(
    spec: ChipSpec,
    draws: ChipDraws,
    t_s: FloatArray,
    true_s: FloatArray,
    timing: ReadTiming,
    params: ImuParams,
    extra_bias: Callable[[FloatArray], FloatArray] | None = None,
) -> ChipOutput:
    """One chip through the chain above, on a whole truth record.

    Args:
        spec: the chip.
        draws: its random numbers.
        t_s: (M,) truth times, s; ``true_s`` (M, 3) the true signal in the chip's axes.
        timing: the driver's reads.
        params: which error terms are on.
        extra_bias: see :func:`plan_chip`.
    """
    plan = plan_chip(spec, draws, timing, params, extra_bias)
    sos = chip_filter(spec, physics_rate_hz(t_s), params)
    sig = true_s if sos is None else sos_filter(sos, true_s, filter_start(sos, true_s[0]))
    true_at, si, counts, sat = chip_samples(spec, plan, t_s, sig, slice(None), params)
    return ChipOutput(plan.grid, true_at, plan.calibration, plan.bias_t, si, counts, sat)
