"""Simulated recordings of the reproduction: the seam to the simulator.

Ground truth comes from ``sim.scenarios`` (``cheetah_run``, MuJoCo, and the hand-held run
types in ``sim.scenarios.handheld``), the IMU from ``sim.imu``, the MoCap from ``sim.mocap``.
Each recording draws from its own spawned :class:`numpy.random.SeedSequence` (truth, IMU and
MoCap each a child), so the same seed gives the same recordings.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from estimation.types import ControlSeries, ImuSeries, MocapSeries, TruthSeries
from sim.control_replay import control_series
from sim.imu import simulate_imu as _simulate_imu
from sim.mocap import MocapParams
from sim.mocap import simulate_mocap as _simulate_mocap
from sim.scenarios import HANDHELD_SCENARIOS, run_scenario
from sim.world import World

__all__ = ["SimRun", "imu_again", "resimulate_imu", "simulate_run"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SimRun:
    """One simulated recording.

    Attributes:
        name: scenario name plus index.
        truth: ground truth at physics rate.
        imu: IMU series as the driver gives it (sensor frame, SI, uncalibrated; NaN rows
            where reads were dropped).
        mocap: MoCap series on its own clock, or None.
        mocap_offset_s: true ``t_imu − t_mocap`` offset, s (0 without MoCap).
        q_sm_true: true MoCap-body → sensor rotation (4,), or None.
        stand_s: time standing before the gait starts, s (0 for hand-held runs).
        gait_hz: gait frequency, Hz (0 for hand-held runs).
        seed: scenario seed.
        segments: labelled windows from the scenario (hand-held runs).
        imu_state: the IMU model's internal error state (true calibration, biases).
        imu_seq: seed sequence of the IMU's generator (reused for paired ablations).
        imu_params: the ``ImuParams`` the IMU series was simulated with.
        control: the controller's commands and CPG phase of a trotting run (what
            ``trotlab simulate`` logs as ``/control/block``), None for the hand-held runs.
    """

    name: str
    truth: TruthSeries
    imu: ImuSeries
    mocap: MocapSeries | None
    mocap_offset_s: float
    q_sm_true: FloatArray | None
    stand_s: float
    gait_hz: float
    seed: int
    segments: list[dict[str, Any]] = field(default_factory=list)
    imu_state: Any = None
    imu_seq: Any = None
    imu_params: Any = None
    control: ControlSeries | None = None


def _int_seed(seq: np.random.SeedSequence) -> int:
    return int(seq.generate_state(1, dtype=np.uint32)[0])


def _truth(
    scenario: str, seed: int, duration: Any, rng: np.random.Generator, variant: str | None
) -> tuple[TruthSeries, float, float, list[dict[str, Any]], ControlSeries | None]:
    """``(truth, stand_s, gait_hz, segments, control)``; ``duration`` is the run length, or
    for ``static_bias`` the pair (number of still recordings, length of each); ``variant``:
    the trotting robot's model (None: ``cheetah_run``'s default)."""
    if scenario == "cheetah_run":
        res = run_scenario("cheetah_run", seed=int(seed), duration_s=duration, variant=variant)
        cpg = res.preset.cpg
        return res.truth, float(cpg.stand_s), float(cpg.frequency_hz), [], control_series(res)
    fn = HANDHELD_SCENARIOS[scenario]
    if scenario == "six_position":
        run = fn(rng)
    elif scenario == "static_bias":
        n, record_s = duration
        run = fn(rng, n_recordings=int(n), record_s=float(record_s))
    else:
        run = fn(rng, duration_s=duration)
    return run.truth, 0.0, 0.0, list(run.segments), None


@functools.cache
def _marker_offsets() -> FloatArray:
    """(K, 3) MoCap marker positions on the Cheetah-cub trunk, from the model."""
    return np.array(list(World().marker_offsets_b().values()))


def _mocap(
    truth: TruthSeries, rng: np.random.Generator, q_sm: FloatArray | None
) -> tuple[MocapSeries, float, FloatArray]:
    """``(mocap, true t_imu − t_mocap offset, true q_sm)`` of the trunk's markers.

    The hand-held runs move the same trunk (with its markers) as the trotting runs. One
    session keeps one rigid-body definition: pass the ``q_sm`` of the first recording to the
    later ones (None draws a new one, as ``sim.mocap`` does by default).
    """
    params = MocapParams() if q_sm is None else MocapParams(q_sm=tuple(float(x) for x in q_sm))
    res = _simulate_mocap(truth, _marker_offsets(), params, rng)
    return res.mocap, float(res.state.start_offset_s), np.asarray(res.state.q_sm)


def simulate_run(
    scenario: str,
    seq: np.random.SeedSequence,
    duration: Any,
    device: Any,
    *,
    with_mocap: bool = False,
    name: str | None = None,
    mocap_q_sm: FloatArray | None = None,
    variant: str | None = None,
) -> SimRun:
    """Truth, IMU and (optionally) MoCap of one recording, each from its own spawned stream.

    Args:
        scenario: ``cheetah_run`` or a ``sim.scenarios`` hand-held run type.
        seq: the recording's seed sequence.
        duration: run length, s (``static_bias``: (recordings, seconds each)).
        device: ``ImuParams`` of the reproduction's IMU.
        with_mocap: also simulate the MoCap.
        name: run name (default: the scenario).
        mocap_q_sm: fix the MoCap rigid-body rotation (one definition per session).
        variant: model variant of a ``cheetah_run`` (None: the scenario's default, the
            Velcro-mounted IMU); the same ``seq`` with another variant gives the same trot
            seed, IMU and MoCap draws (a paired comparison).
    """
    s_truth, s_imu, s_mocap = seq.spawn(3)
    seed = _int_seed(s_truth)
    rng = np.random.default_rng(s_truth)
    truth, stand, gait, segments, control = _truth(scenario, seed, duration, rng, variant)
    res = _simulate_imu(truth, device, np.random.default_rng(s_imu))
    mocap, offset, q_sm = None, 0.0, None
    if with_mocap:
        mocap, offset, q_sm = _mocap(truth, np.random.default_rng(s_mocap), mocap_q_sm)
    return SimRun(
        name or scenario, truth, res.imu, mocap, offset, q_sm, stand, gait, seed, segments,
        res.state, s_imu, device, control,
    )  # fmt: skip


def resimulate_imu(run: SimRun, device: Any, seq: np.random.SeedSequence) -> SimRun:
    """The same trot (truth and MoCap) seen by another sensor (ablations).

    The run's own IMU generator is reused (``seq`` only when the run has none): ``sim.imu``
    draws every random number in a fixed order, so the comparison is paired where the sample
    count allows (common random numbers).
    """
    s_imu = run.imu_seq if run.imu_seq is not None else seq.spawn(3)[1]
    res = _simulate_imu(run.truth, device, np.random.default_rng(s_imu))
    return replace(run, imu=res.imu, imu_state=res.state, imu_params=device)


def imu_again(run: SimRun, device: Any) -> tuple[ImuSeries, Any]:
    """``(imu, state)`` of the run's truth through another device with the run's own IMU
    generator (the gyro error-source diagnostics)."""
    res = _simulate_imu(run.truth, device, np.random.default_rng(run.imu_seq))
    return res.imu, res.state
