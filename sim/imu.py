"""Simulated RoBoard RM-G146: a pure function of (truth, params, rng).

The chain follows ``shared/STYLE.md`` (truth → corruptor → sample-and-hold → delay), one stage
per function of :func:`simulate_imu`:

1. **draws**: every random number, in a fixed order, whether or not its term is on, so
   switching one term off leaves the others' realisations unchanged for the same seed
   (:func:`_draw`).
2. **read times** of the driver at ``rate_hz`` with jitter and latency (:func:`_read_timing`).
3. **mounting**: the truth (sensor frame of the nominal mounting, ``TruthSeries``) rotated into
   the chip's real axes (``q_sn_sa``, small, on top of ``Q_BS_NOMINAL``).
4. **one sensor chain for the gyro and the accelerometer** (:func:`sim.imu_chain.run_chip`):
   chip low-pass (2nd-order Butterworth at the gyro DLPF bandwidth / the accel cut-off of its
   ODR, skipped above 0.45 × physics rate), sampling at the chip's own ODR and clock phase,
   then in sensor units::

       raw = diag(s)⁻¹ · M⁻¹ · true + b_on + b_gm(t) + b_rw(t) + k_T · (T(t) − T_ref) + n

   with ``M · diag(s)`` the exact inverse of scale error and misalignment, so
   :func:`estimation.sensor_model.apply_calibration` with ``state.gyro_calibration`` (or
   accel) undoes the constant part exactly. ``b_gm`` is first-order Gauss–Markov (bias
   instability), ``b_rw`` a random walk, ``n`` white with σ = N·√f_odr (so the Allan deviation
   is N/√τ); quantisation and saturation to 12-bit (accel) and 16-bit (gyro) counts.
5. **magnetometer and temperature**: ``raw = A_soft · R_sw · B_w + b_hard + n`` with its
   separate Z gain and −4096 on an overflowing axis (:func:`sim.imu_mag.run_mag`); the gyro
   die temperature (ambient plus self-heating) read as MPU-3050 TEMP_OUT counts.
6. **reads and flags**: each read returns the newest chip sample older than ``latency_s``
   (sample-and-hold); the reported timestamp is the read time plus ``time_offset_s``. A read
   that comes before a chip's first sample (its clock phase) is missing (gyro, accel) or has no
   mag value (``MAG_MISSING``); drops are missing; :class:`~estimation.types.SampleFlag` bits
   mark saturation, staleness and overflow.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from estimation.conventions import Q_BS_NOMINAL, quat_from_rotvec, quat_mul, quat_to_mat
from estimation.errors import InputError
from estimation.sensor_model import CalibrationModel
from estimation.types import RAW_FLAGS_DTYPE, ImuRawSeries, ImuSeries, SampleFlag, TruthSeries

from .imu_chain import (
    ChipDraws,
    ChipOutput,
    ChipPlan,
    ChipSpec,
    ReadTiming,
    accel_spec,
    chip_filter,
    chip_samples,
    filter_start,
    gyro_spec,
    physics_rate_hz,
    plan_chip,
    rows_times,
    sos_filter,
)
from .imu_mag import MagOutput, MagPlan, die_temperature, plan_mag, run_mag, temperature_reading
from .imu_params import ImuParams

__all__ = [
    "ImuErrorState",
    "ImuPlan",
    "ImuSimResult",
    "assemble",
    "chip_signal",
    "chip_settings",
    "plan_imu",
    "simulate_imu",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ImuErrorState:
    """Internal error states of one simulated run (what an estimator should recover).

    Attributes:
        t_s: (N,) true read times (simulation clock, before ``time_offset_s``), s.
        gyro_bias_rad_s: (N, 3) total gyro bias of the sample returned by each read, rad/s.
        accel_bias_mps2: (N, 3) total accel bias, m/s².
        temp_C: (N,) true die temperature at each read, °C.
        q_sn_sa: (4,) mounting error: real chip axes → nominal sensor frame.
        q_bs: (4,) real chip axes → body (``Q_BS_NOMINAL ⊗ q_sn_sa``).
        gyro_calibration: constant part of the gyro error as a calibration model (turn-on
            bias, scale, misalignment); applying it to the output removes it.
        accel_calibration: same for the accelerometer.
        mag_hard_iron_T: (3,) magnetometer offset, T.
        mag_soft_iron: (3, 3) magnetometer matrix.
        gyro_true_s_rad_s: (N, 3) true rate at each read's chip sample, real chip axes.
        accel_true_s_mps2: (N, 3) true specific force likewise.
        dropped: (N,) reads lost.
        seed_info: free-form numbers (effective rates, chip phases).
    """

    t_s: FloatArray
    gyro_bias_rad_s: FloatArray
    accel_bias_mps2: FloatArray
    temp_C: FloatArray
    q_sn_sa: FloatArray
    q_bs: FloatArray
    gyro_calibration: CalibrationModel
    accel_calibration: CalibrationModel
    mag_hard_iron_T: FloatArray
    mag_soft_iron: FloatArray
    gyro_true_s_rad_s: FloatArray
    accel_true_s_mps2: FloatArray
    dropped: NDArray[np.bool_]
    seed_info: dict[str, float] = field(default_factory=dict)


class ImuSimResult(NamedTuple):
    """What :func:`simulate_imu` returns: SI series, raw counts, internal error states."""

    imu: ImuSeries
    raw: ImuRawSeries
    state: ImuErrorState


def chip_settings(params: ImuParams) -> dict[str, float]:
    """Chip settings as numbers (ranges, rates, register values) for logs and raw series."""
    a, g, m = params.accel, params.gyro, params.mag
    return {
        "rate_hz": float(params.rate_hz),
        "accel_range_g": float(a.range_g),
        "accel_odr_hz": float(a.odr_hz),
        "accel_lowpass_hz": float(a.lowpass_hz),
        "accel_mps2_per_count": float(a.mps2_per_count),
        "gyro_range_dps": float(g.range_dps),
        "gyro_odr_hz": float(g.effective_odr_hz),
        "gyro_dlpf_cfg": float(g.dlpf_cfg),
        "gyro_dlpf_hz": float(g.dlpf_hz),
        "gyro_smplrt_div": float(g.smplrt_div),
        "gyro_rad_s_per_count": float(g.rad_s_per_count),
        "mag_range_gauss": float(m.range_gauss) if params.with_mag else 0.0,
        "mag_odr_hz": float(m.odr_hz) if params.with_mag else 0.0,
        "mag_T_per_count_xy": float(m.T_per_count[0]),
        "mag_T_per_count_z": float(m.T_per_count[2]),
    }


# --------------------------------------------------------------------------------- 1. draws
@dataclass(frozen=True)
class _Draws:
    """Every random number of one run (stage 1)."""

    mount: FloatArray  # (3,) unit normals of the random mounting rotation
    gyro: ChipDraws
    accel: ChipDraws
    mag_phase: float
    mag_gen: np.random.Generator
    jitter: FloatArray  # (N,) unit normals of the read-time jitter
    drop: FloatArray  # (N,) uniforms deciding the drops
    temp: FloatArray  # (N,) unit normals of the temperature reading noise


def _draw(rng: np.random.Generator, n: int) -> _Draws:
    """The draws in their fixed order (changing it changes every seeded run)."""
    z_mount = rng.standard_normal(3)
    z_acc_on, z_gyr_on = rng.standard_normal(3), rng.standard_normal(3)
    z_acc_scale, z_gyr_scale = rng.standard_normal(3), rng.standard_normal(3)
    z_acc_mis, z_gyr_mis = rng.standard_normal((3, 3)), rng.standard_normal((3, 3))
    phases = rng.random(3)  # accel, gyro, mag clock phases (fraction of a period)
    z_jitter = rng.standard_normal(n)
    u_drop = rng.random(n)
    z_temp = rng.standard_normal(n)
    gen_acc = np.random.Generator(np.random.PCG64(rng.integers(2**63)))
    gen_gyr = np.random.Generator(np.random.PCG64(rng.integers(2**63)))
    gen_mag = np.random.Generator(np.random.PCG64(rng.integers(2**63)))
    return _Draws(
        mount=z_mount,
        gyro=ChipDraws(z_gyr_on, z_gyr_scale, z_gyr_mis, float(phases[1]), gen_gyr),
        accel=ChipDraws(z_acc_on, z_acc_scale, z_acc_mis, float(phases[0]), gen_acc),
        mag_phase=float(phases[2]),
        mag_gen=gen_mag,
        jitter=z_jitter,
        drop=u_drop,
        temp=z_temp,
    )


# ---------------------------------------------------------------------------- 2. read times
def _read_count(t: FloatArray, params: ImuParams) -> int:
    """Number of driver reads in the truth's span; :class:`InputError` for a bad truth."""
    if len(t) < 2 or not np.all(np.diff(t) > 0.0):
        raise InputError("truth must have ≥ 2 strictly increasing times", where="truth.t_s")
    n = int(np.floor((float(t[-1]) - float(t[0])) / _read_period_s(params) + 1e-9))
    if n < 1:
        raise InputError(
            f"truth lasts {t[-1] - t[0]:g} s, shorter than one IMU period", where="truth.t_s"
        )
    return n


def _read_period_s(params: ImuParams) -> float:
    """The driver's true read period: the nominal one, longer by ``stamp_period_error``."""
    slow = params.stamp_period_error if params.on("timebase") else 0.0
    return (1.0 + slow) / float(params.rate_hz)


def _stamps(t_read: FloatArray, t0: float, params: ImuParams) -> FloatArray:
    """The timestamps the driver writes: the read times, or with ``timebase`` on, its sample
    index on the nominal period (read k stamped ``t0 + k / rate_hz``; the true read, jitter
    and all, is later by about ``stamp_period_error`` × k periods)."""
    if params.stamp_period_error == 0.0 or not params.on("timebase"):
        return t_read
    return t0 + np.arange(1, t_read.shape[0] + 1) / float(params.rate_hz)


def _read_timing(
    t: FloatArray, n: int, params: ImuParams, z_jitter: FloatArray
) -> tuple[FloatArray, ReadTiming]:
    """True read times (N,) and what each read can see."""
    t0, t1 = float(t[0]), float(t[-1])
    period = _read_period_s(params)
    t_read = t0 + period * np.arange(1, n + 1)
    if params.on("jitter"):
        jit = np.clip(params.jitter_std_s * z_jitter, -0.45 * period, 0.45 * period)
        t_read = np.minimum(t_read + jit, t1)
    latency = params.latency_s if params.on("latency") else 0.0
    timing = ReadTiming(t0, t1, t_read - latency, period, not params.on("latency"))
    return t_read, timing


# ------------------------------------------------------------------------------- 3. mounting
def _mounting(params: ImuParams, z_mount: FloatArray) -> FloatArray:
    """``q_sn_sa``: the real chip axes in the nominal sensor frame."""
    rotvec = np.zeros(3)
    if params.on("mounting"):
        rotvec = np.asarray(params.mounting_error_rotvec_rad) + params.mounting_error_std_rad * (
            z_mount
        )
    return quat_from_rotvec(rotvec)


# ----------------------------------------------------------------- the truth-independent plan
@dataclass(frozen=True)
class ImuPlan:
    """Everything of a run that depends on the truth's times but not on its values: the
    draws, the read times, the mounting, each chip's samples, errors and noise, the
    temperature, the drops. :func:`simulate_imu` makes it from a recorded truth; the in-loop
    IMU (:mod:`sim.imu_stream`) from the times the physics will record, before it runs.

    Attributes:
        params: the parameters.
        t_s: (M,) truth times, s.
        fs_hz: the physics rate the chip filters are designed at, Hz.
        draws: every random number (stage 1).
        t_read: (N,) true read times; ``timing`` what each read can see (stage 2).
        q_sn_sa: (4,) mounting error; ``r_sn_sa`` its matrix (stage 3).
        gyro, accel: the chips' plans (stage 4); ``mag`` the magnetometer's or None.
        hard_T, soft: magnetometer iron errors (identity/zero when off).
        temp_true: (N,) die temperature at each read, °C; ``temp`` the reading (°C, counts).
        dropped: (N,) reads that return nothing (drops and reads before a chip's first
            sample).
        t_report: (N,) the stamps the driver reports, s.
    """

    params: ImuParams
    t_s: FloatArray
    fs_hz: float
    draws: _Draws
    t_read: FloatArray
    timing: ReadTiming
    q_sn_sa: FloatArray
    r_sn_sa: FloatArray
    gyro: ChipPlan
    accel: ChipPlan
    mag: MagPlan | None
    hard_T: FloatArray
    soft: FloatArray
    temp_true: FloatArray
    temp: tuple[FloatArray, NDArray[np.int16]]
    dropped: NDArray[np.bool_]
    t_report: FloatArray


def _temperature_bias(params: ImuParams, t0: float) -> Callable[[FloatArray], FloatArray] | None:
    """The gyro's temperature-dependent bias at chip sample times, or None when off."""
    if not params.on("temperature"):
        return None

    def bias(t_chip: FloatArray) -> FloatArray:
        g = params.gyro
        temp_chip = die_temperature(params, t0, t_chip)
        return np.outer(temp_chip - g.temp_ref_C, g.temp_coeff_rad_s_per_C)

    return bias


def plan_imu(t_s: FloatArray, params: ImuParams, rng: np.random.Generator) -> ImuPlan:
    """The run's :class:`ImuPlan` for truth times ``t_s`` (stages 1-3, the truth-independent
    half of 4-6), drawing from ``rng`` in the documented order.

    Raises:
        InputError: if the times are too short or not increasing.
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = _read_count(t, params)
    draws = _draw(rng, n)
    t_read, timing = _read_timing(t, n, params, draws.jitter)
    q_sn_sa = _mounting(params, draws.mount)
    gyro = plan_chip(
        gyro_spec(params), draws.gyro, timing, params, _temperature_bias(params, timing.t0)
    )
    accel = plan_chip(accel_spec(params), draws.accel, timing, params)
    mag = plan_mag(timing, draws.mag_phase, draws.mag_gen, params) if params.with_mag else None
    hard = np.asarray(params.mag.hard_iron_T) if params.on("hard_iron") else np.zeros(3)
    soft = np.asarray(params.mag.soft_iron) if params.on("soft_iron") else np.eye(3)
    temp_true = die_temperature(params, timing.t0, gyro.grid.t_s)[gyro.grid.index]
    temp = temperature_reading(params, temp_true, draws.temp)
    dropped = (draws.drop < params.drop_probability) if params.on("drops") else np.zeros(n, bool)
    # A read before the gyro's or accel's first sample has nothing to return: missing.
    dropped = dropped | gyro.grid.early | accel.grid.early
    t_report = _stamps(t_read, float(t[0]), params) + (
        params.time_offset_s if params.on("time_offset") else 0.0
    )
    return ImuPlan(
        params=params,
        t_s=t,
        fs_hz=physics_rate_hz(t),
        draws=draws,
        t_read=t_read,
        timing=timing,
        q_sn_sa=q_sn_sa,
        r_sn_sa=quat_to_mat(q_sn_sa),
        gyro=gyro,
        accel=accel,
        mag=mag,
        hard_T=hard,
        soft=soft,
        temp_true=temp_true,
        temp=temp,
        dropped=dropped,
        t_report=t_report,
    )


# ------------------------------------------------------------------------ 4. gyro and accel
def chip_signal(plan: ImuPlan, spec: ChipSpec, true_sn: FloatArray) -> FloatArray:
    """One chip's input over the whole record: the truth (nominal sensor frame) rotated into
    the chip's real axes (``v_sa = R_sn_saᵀ v_sn``, i.e. rows times ``R_sn_sa``), through the
    chip's low-pass."""
    x = rows_times(np.asarray(true_sn, dtype=np.float64), plan.r_sn_sa)
    sos = chip_filter(spec, plan.fs_hz, plan.params)
    if sos is not None:
        x = sos_filter(sos, x, filter_start(sos, x[0]))
    return x


def _chip(plan: ImuPlan, spec: ChipSpec, cp: ChipPlan, true_sn: FloatArray) -> ChipOutput:
    sig = chip_signal(plan, spec, true_sn)
    true_at, si, counts, sat = chip_samples(spec, cp, plan.t_s, sig, slice(None), plan.params)
    return ChipOutput(cp.grid, true_at, cp.calibration, cp.bias_t, si, counts, sat)


def _gyro_and_accel(truth: TruthSeries, plan: ImuPlan) -> tuple[ChipOutput, ChipOutput]:
    """Both chips through the one chain (:mod:`sim.imu_chain`), in their real axes (one
    chip's physics-rate signal at a time)."""
    params = plan.params
    gyro = _chip(plan, gyro_spec(params), plan.gyro, truth.imu_gyro_s_rad_s)
    accel = _chip(plan, accel_spec(params), plan.accel, truth.imu_specific_force_s_mps2)
    return gyro, accel


# ------------------------------------------------------------------------- 6. reads, flags
def _bits(mask: NDArray[np.bool_], flag: SampleFlag) -> NDArray[np.uint16]:
    return np.where(mask, int(flag), 0).astype(RAW_FLAGS_DTYPE)


def _flags(
    gyro: ChipOutput, accel: ChipOutput, mag: MagOutput | None, dropped: NDArray[np.bool_]
) -> NDArray[np.uint16]:
    """The :class:`SampleFlag` bits of every read (a dropped read is only ``MISSING``)."""
    gi, ai = gyro.grid.index, accel.grid.index
    flags = np.zeros(len(dropped), dtype=RAW_FLAGS_DTYPE)
    flags |= _bits(accel.saturated[ai], SampleFlag.ACCEL_SATURATED)
    flags |= _bits(gyro.saturated[gi], SampleFlag.GYRO_SATURATED)
    flags |= _bits(accel.grid.stale, SampleFlag.ACCEL_STALE)
    flags |= _bits(gyro.grid.stale, SampleFlag.GYRO_STALE)
    if mag is not None:
        flags |= _bits(mag.overflow[mag.grid.index], SampleFlag.MAG_OVERFLOW)
        flags |= _bits(mag.grid.stale, SampleFlag.MAG_STALE)
        flags |= _bits(mag.grid.early, SampleFlag.MAG_MISSING)
    return np.where(dropped, int(SampleFlag.MISSING), flags).astype(RAW_FLAGS_DTYPE)


def _held(values: NDArray, index: NDArray[np.intp], lost: NDArray[np.bool_]) -> NDArray:
    """Per read, the chip sample it returns (a copy), with lost reads NaN (floats) or 0."""
    out = values[index].copy()
    out[lost] = np.nan if out.dtype.kind == "f" else 0
    return out


def _series(
    params: ImuParams,
    t_report: FloatArray,
    gyro: ChipOutput,
    accel: ChipOutput,
    mag: MagOutput | None,
    temp: tuple[FloatArray, NDArray[np.int16]],
    dropped: NDArray[np.bool_],
) -> tuple[ImuSeries, ImuRawSeries]:
    """Stage 6: the SI series and the raw counts the driver would have returned."""
    gi, ai = gyro.grid.index, accel.grid.index
    temp_c, temp_counts = temp
    temp_c, temp_counts = temp_c.copy(), temp_counts.copy()
    temp_c[dropped] = np.nan
    temp_counts[dropped] = 0
    mag_t = mag_counts = None
    if mag is not None:
        mag_lost = dropped | mag.grid.early
        mag_t = _held(mag.si, mag.grid.index, mag_lost)
        mag_counts = _held(mag.counts, mag.grid.index, mag_lost)
    imu = ImuSeries(
        t_s=t_report,
        gyro_rad_s=_held(gyro.si, gi, dropped),
        accel_mps2=_held(accel.si, ai, dropped),
        mag_T=mag_t,
        temp_C=temp_c,
        valid=~dropped,
        saturated=(accel.saturated[ai] | gyro.saturated[gi]) & ~dropped,
    ).validate("simulate_imu")
    raw = ImuRawSeries(
        t_s=t_report.copy(),
        counter=np.arange(len(t_report), dtype=np.uint32),
        accel_counts=_held(accel.counts, ai, dropped),
        gyro_counts=_held(gyro.counts, gi, dropped),
        mag_counts=mag_counts,
        temp_counts=temp_counts,
        flags=_flags(gyro, accel, mag, dropped),
        settings=chip_settings(params),
    ).validate("simulate_imu")
    return imu, raw


def _error_state(
    params: ImuParams,
    t: FloatArray,
    t_read: FloatArray,
    q_sn_sa: FloatArray,
    gyro: ChipOutput,
    accel: ChipOutput,
    mag_iron: tuple[FloatArray, FloatArray],
    temp_true: FloatArray,
    dropped: NDArray[np.bool_],
    draws: _Draws,
) -> ImuErrorState:
    """What the run did to each read (biases, true signals, mounting) for the estimators."""
    hard, soft = mag_iron
    gi, ai = gyro.grid.index, accel.grid.index
    return ImuErrorState(
        t_s=t_read,
        gyro_bias_rad_s=gyro.calibration.bias + gyro.bias_t[gi],
        accel_bias_mps2=accel.calibration.bias + accel.bias_t[ai],
        temp_C=temp_true,
        q_sn_sa=q_sn_sa,
        q_bs=quat_mul(Q_BS_NOMINAL, q_sn_sa),
        gyro_calibration=gyro.calibration,
        accel_calibration=accel.calibration,
        mag_hard_iron_T=hard,
        mag_soft_iron=soft,
        gyro_true_s_rad_s=gyro.true_at[gi],
        accel_true_s_mps2=accel.true_at[ai],
        dropped=dropped,
        seed_info={
            "physics_rate_hz": float(1.0 / np.median(np.diff(t))),
            "gyro_chip_phase": draws.gyro.phase,
            "accel_chip_phase": draws.accel.phase,
            "mag_chip_phase": draws.mag_phase,
            "gyro_odr_hz": float(params.gyro.effective_odr_hz),
        },
    )


def assemble(
    plan: ImuPlan, gyro: ChipOutput, accel: ChipOutput, mag: MagOutput | None
) -> ImuSimResult:
    """Stage 6 and the error state from the chips' outputs over the whole run."""
    imu, raw = _series(plan.params, plan.t_report, gyro, accel, mag, plan.temp, plan.dropped)
    state = _error_state(
        plan.params,
        plan.t_s,
        plan.t_read,
        plan.q_sn_sa,
        gyro,
        accel,
        (plan.hard_T, plan.soft),
        plan.temp_true,
        plan.dropped,
        plan.draws,
    )
    return ImuSimResult(imu, raw, state)


def simulate_imu(truth: TruthSeries, params: ImuParams, rng: np.random.Generator) -> ImuSimResult:
    """Simulate what the RM-G146 driver would have returned during ``truth``.

    Args:
        truth: ground truth at physics rate (uses ``t_s``, ``q_ws``, ``imu_gyro_s_rad_s``,
            ``imu_specific_force_s_mps2``; sensor frame = nominal mounting).
        params: chip and driver parameters (:mod:`sim.imu_params`).
        rng: the only source of randomness.

    Returns:
        ``(imu, raw, state)``: SI series at ``params.rate_hz`` (sensor frame, NaN and
        ``valid=False`` for dropped reads; ``saturated`` where a gyro or accel axis is at its
        range — a mag overflow is NaN in ``mag_T`` and flagged in ``raw`` only, as in
        ``hardware.reader``), raw chip counts, and the internal error states.

    Raises:
        InputError: if the truth is too short or not increasing in time.
    """
    plan = plan_imu(np.asarray(truth.t_s, dtype=np.float64), params, rng)
    gyro, accel = _gyro_and_accel(truth, plan)
    mag = None
    if plan.mag is not None:
        q_sn_sa = plan.q_sn_sa
        mag = run_mag(
            plan.t_s,
            lambda rows: quat_mul(truth.q_ws[rows], q_sn_sa),
            plan.mag,
            params,
            plan.hard_T,
            plan.soft,
        )
    return assemble(plan, gyro, accel, mag)
