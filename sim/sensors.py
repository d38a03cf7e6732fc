"""Sensors on a scenario run, and the run's MCAP log.

:func:`simulate_sensors` puts the simulated RM-G146 (:mod:`sim.imu`) and, for the run types
the report recorded with MoCap on (``cheetah_run``, ``orient_run``), the MoCap
(:mod:`sim.mocap`) on a scenario's ground truth. :func:`write_run_log` writes everything to
one MCAP file with the run metadata (scenario, seeds, every parameter, package versions).

Seeds: the IMU draws from ``default_rng([seed, 1])`` and the MoCap from
``default_rng([seed, 2])``, so the truth (drawn from ``seed`` by the scenario), the IMU and
the MoCap are independent and each reproducible.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from estimation.errors import InputError
from estimation.logio import LogWriter

from .control_replay import control_series
from .imu import ImuSimResult, simulate_imu
from .imu_params import ImuParams, preset
from .leg_sensors import LegSensorParams, simulate_leg_sensors
from .mocap import MocapParams, MocapResult, simulate_mocap
from .scenarios.base import ScenarioResult, StreamedResult
from .truth_spool import TruthColumns

__all__ = [
    "IMU_TRUTH_FIELDS",
    "MOCAP_SCENARIOS",
    "MOCAP_TRUTH_FIELDS",
    "SensorRun",
    "simulate_sensors",
    "run_metadata",
    "simulate_streamed_sensors",
    "write_run_log",
]

MOCAP_SCENARIOS = frozenset({"cheetah_run", "orient_run"})  # Table 6.1: "MoCap ON".
# The truth fields each sensor model reads (sim.imu.simulate_imu, sim.mocap.simulate_mocap).
IMU_TRUTH_FIELDS = ("q_ws", "imu_gyro_s_rad_s", "imu_specific_force_s_mps2")
MOCAP_TRUTH_FIELDS = ("p_wb_m", "q_wb", "q_ws")


@dataclass(frozen=True)
class SensorRun:
    """Sensors simulated on one scenario result."""

    imu: ImuSimResult
    mocap: MocapResult | None
    imu_params: ImuParams
    mocap_params: MocapParams | None
    seeds: dict[str, Any]


def _uses_mocap(result: ScenarioResult | StreamedResult, mocap: bool | None) -> bool:
    if mocap is not None:
        return mocap
    return result.scenario in MOCAP_SCENARIOS or bool(result.summary.get("mocap"))


def _sensors(
    result: ScenarioResult | StreamedResult,
    imu_truth: Callable[[], Any],
    mocap_truth: Callable[[], Any],
    imu_params: ImuParams | None,
    mocap_params: MocapParams | None,
    mocap: bool | None,
) -> SensorRun:
    """The sensors on a run's truth; ``imu_truth()`` and ``mocap_truth()`` give the truth
    (or the columns) each model reads, one after the other, so a streamed run holds only
    one model's columns at a time."""
    params = imu_params if imu_params is not None else preset("seed_2012")
    seed = int(result.seed)
    imu = simulate_imu(imu_truth(), params, np.random.default_rng([seed, 1]))
    use_mocap = _uses_mocap(result, mocap)
    mres = None
    mp = None
    if use_mocap:
        mp = mocap_params if mocap_params is not None else MocapParams()
        markers = np.array(list(result.world.marker_offsets_b().values()))
        mres = simulate_mocap(mocap_truth(), markers, mp, np.random.default_rng([seed, 2]))
    seeds = {"truth": seed, "imu": [seed, 1], "mocap": [seed, 2] if use_mocap else None}
    return SensorRun(imu, mres, params, mp, seeds)


def simulate_sensors(
    result: ScenarioResult,
    imu_params: ImuParams | None = None,
    mocap_params: MocapParams | None = None,
    *,
    mocap: bool | None = None,
) -> SensorRun:
    """IMU (and MoCap where the run type had it) on a scenario result.

    Args:
        result: the run (its ``truth``, ``seed``, ``scenario``, ``world``).
        imu_params: IMU parameters (default: the ``seed_2012`` preset).
        mocap_params: MoCap parameters (default :class:`MocapParams`).
        mocap: force MoCap on/off; None = on for :data:`MOCAP_SCENARIOS` or when the
            scenario's summary says so.
    """
    return _sensors(
        result, lambda: result.truth, lambda: result.truth, imu_params, mocap_params, mocap
    )


def simulate_streamed_sensors(
    result: StreamedResult,
    imu_params: ImuParams | None = None,
    mocap_params: MocapParams | None = None,
    *,
    mocap: bool | None = None,
) -> SensorRun:
    """:func:`simulate_sensors` on a streamed run: each model gets only the truth columns it
    reads (:data:`IMU_TRUTH_FIELDS`, :data:`MOCAP_TRUTH_FIELDS`), read from the spool when
    it needs them; the same numbers."""
    spool = result.spool

    def imu_truth() -> TruthColumns:
        # The magnetometer reads the orientation at its own sample rows only; the gyro and
        # accelerometer columns are read whole when their chain needs them, one at a time.
        return dataclasses.replace(
            spool.columns(), **{f: spool.rows_of(f) for f in IMU_TRUTH_FIELDS}
        )

    def mocap_truth() -> TruthColumns:
        # The MoCap reads the trunk pose at the rows around its frames, a block of frames at
        # a time, and the IMU's orientation at the first row only (its mounting).
        return dataclasses.replace(
            spool.columns(), **{f: spool.rows_of(f) for f in MOCAP_TRUTH_FIELDS}
        )

    return _sensors(
        result,
        imu_truth,
        mocap_truth,
        imu_params,
        mocap_params,
        mocap,
    )


def run_metadata(result: ScenarioResult | StreamedResult, sensors: SensorRun) -> dict[str, Any]:
    """The ``trotlab.run`` record (of demo logs too, so both record the true mounting
    ``imu_truth.q_bs`` that ``evaluate`` scores with): a function of the seeds and parameters
    only (no wall-clock time), so the same seed writes the same bytes."""
    meta = result.metadata()
    meta.update(
        scenario=result.scenario,
        seed=int(result.seed),
        seeds=sensors.seeds,
        imu_params=sensors.imu_params.to_dict(),
        mocap_params=dataclasses.asdict(sensors.mocap_params) if sensors.mocap_params else None,
        summary=result.summary,
    )
    st = sensors.imu.state
    meta["imu_truth"] = {
        "q_sn_sa": st.q_sn_sa,
        "q_bs": st.q_bs,
        "gyro_calibration": dataclasses.asdict(st.gyro_calibration),
        "accel_calibration": dataclasses.asdict(st.accel_calibration),
        "mag_hard_iron_T": st.mag_hard_iron_T,
        "mag_soft_iron": st.mag_soft_iron,
    }
    if sensors.mocap is not None:
        ms = sensors.mocap.state
        meta["mocap_truth"] = {
            "q_sm": ms.q_sm,
            "q_bm": ms.q_bm,
            "start_offset_s": ms.start_offset_s,
            "markers_m_m": ms.markers_m_m,
        }
    return meta


def write_run_log(
    path: str | Path,
    result: ScenarioResult | StreamedResult,
    sensors: SensorRun,
    *,
    truth_odom_rate_hz: float | None = 50.0,
    leg_sensors: LegSensorParams | None = None,
) -> Path:
    """Write a scenario run with its sensors to one MCAP log; returns the path. A streamed
    run's truth goes from its spool to the log block by block (the same bytes).

    ``leg_sensors``: joint encoders and/or foot touch sensors to simulate on the run
    (:mod:`sim.leg_sensors`, generator ``[seed, 5]``) and log as ``/legs/block``; they need
    the whole truth in memory (not a streamed run).

    Raises:
        InputError: the file cannot be written (nothing is left at ``path``), or leg sensors
            asked for on a streamed run.
    """
    meta = run_metadata(result, sensors)
    legs = None
    if leg_sensors is not None and leg_sensors.any:
        if isinstance(result, StreamedResult):
            raise InputError(
                "leg sensors need the run's whole truth", "write_run_log", "run it unstreamed"
            )
        from estimation.legged.description import load_robot_description

        names = tuple(load_robot_description().servo_order)
        rng = np.random.default_rng([int(result.seed), 5])
        legs = simulate_leg_sensors(result.truth, names, leg_sensors, rng)
        meta["seeds"] = {**meta["seeds"], "legs": [int(result.seed), 5]}
        meta["leg_sensors"] = leg_sensors.to_dict()
    with LogWriter(path, metadata=meta, truth_odom_rate_hz=truth_odom_rate_hz) as w:
        w.write_imu_series(sensors.imu.imu, sensors.imu.raw)
        if sensors.mocap is not None:
            w.write_mocap_series(sensors.mocap.mocap)
        if isinstance(result, StreamedResult):
            w.write_truth_blocks(result.spool.blocks)
        else:
            w.write_truth_series(result.truth)
        control = control_series(result)
        if control is not None:
            w.write_control_series(control)
        if legs is not None:
            w.write_leg_sensors(legs)
        segments = result.summary.get("segments")
        if segments:
            w.add_metadata("trotlab.segments", {"segments": segments})
    return Path(path)
