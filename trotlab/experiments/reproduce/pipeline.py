"""The 2012 report's whole methodology (its Figure 6.2) run on simulated recordings.

Steps, each a small function with its own ``numpy.random.Generator`` (all derived from one
seed with :class:`numpy.random.SeedSequence` ``spawn``, in the fixed order of
:data:`~.config.STREAMS`, so the same seed gives the same report):

1. ``calib_run`` → accelerometer method C (ellipsoid); ``six_position`` → methods A and B;
   Table 3.1 = remaining bias per axis on the 18 static readings (§3.1–3.2).
2. ``static_bias`` → gyro bias (mean of the still recordings) and its spread (§3.2).
3. ``orient_run`` → time offset (cross-correlation; the report shifted by hand), relative
   rotation MoCap→IMU (gravity projection + polar factor, §4.2), roll/pitch/yaw RMSE of the
   attitude EKF and of the gyro alone against MoCap and truth (§6.3.1).
4. ``cheetah_run`` × N (different seeds; the robot of ``cfg.variant``, by default the
   report's with its Velcro-mounted IMU) → time alignment, attitude EKF, drift slopes of
   three chains (Table 6.2), gravity compensation, forward acceleration filters (Table 6.3,
   against MoCap as the report and against truth), unfiltered Y vs Z (Table 6.4), speed by
   integration (Figure 6.9); cheetah_run1 again on the rigid model: the mount's spectrum and
   touchdown transients (:mod:`.mount`); beyond the report, the legged-inertial filter on
   every cheetah_run (:mod:`.beyond`).
5. Diagnostics the report could not make: gyro-only error per IMU error group, each filter's
   gain at the trot frequency, the MoCap reference's own error, the accelerometer's own lag;
   with ``ablations`` the report's further work (:mod:`.ablations`).

Angles are the trunk's roll/pitch/yaw (ZYX) obtained from the sensor attitude through the
nominal mounting; accelerations are compared along the body's forward and up axes (the
sensor's Y and Z, the report's axes). References and scores: :mod:`estimation.evaluation`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .ablations import run_ablations
from .beyond import BeyondTraces, analyse_beyond
from .calibration import CalibrationStep, step_calibration, step_gyro_bias
from .cheetah import CheetahAnalysis, CheetahTraces, Processing, analyse_cheetah_run
from .config import STREAMS, ReproduceConfig
from .device import device_for, ekf_for_device, ekf_presets, sensor_assumptions
from .diagnostics import gyro_error_sources
from .mount import MountTraces, analyse_mount
from .orient import OrientAnalysis, OrientTraces, analyse_orient_run, orient_presets
from .results import GyroBiasResult, MountResult
from .simulate import SimRun, simulate_run
from .summary import ReproductionSummary, RunMeta, summarise

__all__ = ["Reproduction", "ReproductionTraces", "run_reproduction"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ReproductionTraces:
    """The arrays the figures are drawn from.

    Attributes:
        calibration_residuals: (K, 3) remaining bias per static reading, per method (Fig. 3.5).
        orient: orient_run roll/pitch of EKF, MoCap, gyro alone and truth (Fig. 6.5).
        cheetah: cheetah_run1's arrays (Figs. 6.3, 6.4, 6.6–6.9).
        mount: cheetah_run1's accelerometer spectra and touchdown transients, default model
            and rigid.
        beyond: cheetah_run1's forward speeds with the legged filters (beyond the report).
    """

    calibration_residuals: dict[str, FloatArray]
    orient: OrientTraces
    cheetah: CheetahTraces
    mount: MountTraces
    beyond: BeyondTraces | None = None


@dataclass(frozen=True)
class Reproduction:
    """A reproduction: every number (:class:`~.summary.ReproductionSummary`) and the arrays
    of its figures."""

    summary: ReproductionSummary
    traces: ReproductionTraces


@dataclass
class _Context:
    """The session's fixed parts: configuration, seed streams, the one IMU, the EKF tuning."""

    cfg: ReproduceConfig
    streams: dict[str, np.random.SeedSequence]
    device: Any
    tick: Callable[[str], None]
    cheetah_seqs: list[np.random.SeedSequence]


def _calibrate(ctx: _Context) -> CalibrationStep:
    ctx.tick("calib_run + six_position (accelerometer calibration)")
    calib = simulate_run("calib_run", ctx.streams["calib_run"], ctx.cfg.calib_duration_s,
                         ctx.device)  # fmt: skip
    six = simulate_run("six_position", ctx.streams["six_position"], 0.0, ctx.device)
    return step_calibration(calib, six)


def _gyro_bias(ctx: _Context) -> tuple[FloatArray, GyroBiasResult]:
    ctx.tick("static_bias (gyro bias)")
    duration = (ctx.cfg.static_recordings, ctx.cfg.static_duration_s)
    static = simulate_run("static_bias", ctx.streams["static_bias"], duration, ctx.device)
    return step_gyro_bias(static, ctx.device)


def _orient(ctx: _Context, proc: Processing) -> tuple[SimRun, OrientAnalysis, dict]:
    ctx.tick("orient_run (relative rotation, attitude accuracy)")
    run = simulate_run("orient_run", ctx.streams["orient_run"], ctx.cfg.orient_duration_s,
                       ctx.device, with_mocap=True)  # fmt: skip
    assert ctx.cfg.ekf is not None
    orient = analyse_orient_run(run, proc.accel_cal, proc.gyro_bias, ctx.cfg.ekf)
    presets = orient_presets(run, proc.accel_cal, proc.gyro_bias, ekf_presets())
    return run, orient, presets


def _cheetah(
    ctx: _Context, proc: Processing, q_sm: FloatArray, mocap_q_sm: FloatArray | None
) -> tuple[list[SimRun], list[CheetahAnalysis]]:
    cfg = ctx.cfg
    assert cfg.ekf is not None
    runs: list[SimRun] = []
    out: list[CheetahAnalysis] = []
    for i, s in enumerate(ctx.cheetah_seqs):
        ctx.tick(f"cheetah_run{i + 1}")
        run = simulate_run(
            "cheetah_run", s, cfg.cheetah_duration_s, ctx.device, with_mocap=True,
            name=f"cheetah_run{i + 1}", mocap_q_sm=mocap_q_sm, variant=cfg.variant,
        )  # fmt: skip
        runs.append(run)
        variants = {"Q small": cfg.q_small, "Q large": cfg.q_large} if i == 0 else None
        out.append(analyse_cheetah_run(run, proc, q_sm, cfg.ekf, variants))
    return runs, out


def _mount(ctx: _Context, first: SimRun) -> tuple[MountResult, MountTraces]:
    """cheetah_run1 again on the rigid model (same seed streams) beside the default one."""
    ctx.tick("mount: cheetah_run1 on the rigid model (spectrum, touchdown transients)")
    rigid = simulate_run(
        "cheetah_run", ctx.cheetah_seqs[0], ctx.cfg.cheetah_duration_s, ctx.device,
        name=first.name, variant="rigid",
    )  # fmt: skip
    return analyse_mount(first, rigid, ctx.cfg.variant_name)


def _meta(ctx: _Context, ekf_preset: str, runs: list[SimRun], t_start: float) -> RunMeta:
    cfg = ctx.cfg
    assert cfg.ekf is not None
    return RunMeta(
        seed=cfg.seed,
        quick=cfg.quick,
        imu_preset=cfg.imu_preset,
        n_cheetah_runs=cfg.n_cheetah_runs,
        cheetah_duration_s=cfg.cheetah_duration_s,
        calib_duration_s=cfg.calib_duration_s,
        orient_duration_s=cfg.orient_duration_s,
        static_recordings=cfg.static_recordings,
        scenario_seeds={r.name: r.seed for r in runs},
        ekf=cfg.ekf.to_dict(),
        ekf_preset=ekf_preset,
        runtime_s=time.perf_counter() - t_start,
        model_variant=cfg.variant_name,
    )


def run_reproduction(
    cfg: ReproduceConfig, progress: Callable[[str], None] | None = None
) -> Reproduction:
    """Run the whole methodology; ``progress(label)`` is called before each step."""
    t_start = time.perf_counter()
    streams = dict(zip(STREAMS, np.random.SeedSequence(cfg.seed).spawn(len(STREAMS)), strict=True))
    device = device_for(cfg.imu_preset, streams["device"])
    ekf_preset = "given" if cfg.ekf is not None else "rm_g146 (chip preset of the device)"
    cfg = replace(cfg, ekf=cfg.ekf if cfg.ekf is not None else ekf_for_device(device))
    cheetah_seqs = streams["cheetah"].spawn(cfg.n_cheetah_runs)
    ctx = _Context(cfg, streams, device, progress or (lambda _label: None), cheetah_seqs)
    cal = _calibrate(ctx)
    gyro_bias, bias_result = _gyro_bias(ctx)
    proc = Processing(accel_cal=cal.models["C"], gyro_bias=gyro_bias)
    orient_run, orient, presets = _orient(ctx, proc)
    runs, cheetah = _cheetah(ctx, proc, orient.q_sm, orient_run.q_sm_true)
    mount, mount_traces = _mount(ctx, runs[0])
    ctx.tick("beyond the report: the legged filter on the cheetah_runs")
    beyond = [analyse_beyond(r, c) for r, c in zip(runs, cheetah, strict=True)]
    ctx.tick("gyro error sources (orient_run, cheetah_run1)")
    sources = {
        "orient_run": gyro_error_sources(orient_run, device, gyro_bias),
        runs[0].name: gyro_error_sources(runs[0], device, gyro_bias),
    }
    ablations = []
    if cfg.ablations:
        ablations = run_ablations(cfg, device, streams["ablations"], runs, proc, orient.q_sm,
                                  cal.models, ctx.tick, cheetah_seqs)  # fmt: skip
    results = [c.result for c in cheetah]
    residual = float(np.nanmean([c.stand_bias_deg_s for c in results]))
    summary = summarise(
        meta=_meta(ctx, ekf_preset, runs, t_start),
        calibration=(cal.table_3_1, cal.info),
        gyro_bias=replace(bias_result, residual_deg_s=residual),
        orient=(orient.result, presets),
        cheetah=results,
        error_sources=sources,
        sensor=sensor_assumptions(device),
        ablations=ablations,
        mount=mount,
        beyond=tuple(b[0] for b in beyond),
    )
    traces = ReproductionTraces(
        cal.residuals, orient.traces, cheetah[0].traces, mount_traces, beyond[0][1]
    )
    return Reproduction(summary, traces)
