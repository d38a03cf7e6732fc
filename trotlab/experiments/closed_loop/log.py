"""A closed-loop run as an MCAP log that ``trotlab render`` (and ``info``) can read.

The log holds the in-loop IMU's samples (``estimate`` feedback: the ones the filter saw),
the truth at physics rate, the controller's commands and CPG phase per tick
(``/control/block``) and, for ``truth`` and ``estimate`` feedback, what the controller saw as
``/estimate/feedback``: the observed roll and pitch as an IMU-frame attitude (nominal
mounting, yaw 0: ``trotlab render`` draws its ghost trunk with the estimate's roll and pitch
and the true heading) with the observed forward speed along the trunk heading. The run
record (``trotlab.run``) carries the scenario, feedback mode, seed, variant and scores.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from estimation.conventions import Q_BS_NOMINAL, euler_to_quat, quat_mul
from estimation.logio import LogWriter
from estimation.types import ControlSeries
from sim.closed_loop.run import ClosedLoopResult
from sim.world import SERVO_ACTUATORS

__all__ = ["FEEDBACK_ESTIMATE", "write_closed_loop_log"]

FEEDBACK_ESTIMATE = "feedback"  # /estimate/<name> of what the controller saw


def _metadata(result: ClosedLoopResult) -> dict[str, Any]:
    return {
        "scenario": result.scenario,
        "seed": result.seed,
        "duration_s": result.duration_s,
        "closed_loop": result.document(),
        "model_variant": result.variant.to_dict(),
        "cpg": dataclasses.asdict(result.preset.cpg),
        "servo": dataclasses.asdict(result.preset.servo),
        "physics_dt_s": result.world.dt_s,
    }


def write_closed_loop_log(path: str | Path, result: ClosedLoopResult) -> Path:
    """Write ``result`` to the MCAP log ``path`` (atomically, via ``path.partial``).

    Raises:
        InputError: the file cannot be written.
    """
    tr = result.trace
    with LogWriter(path, metadata=_metadata(result)) as w:
        if result.imu is not None:  # the samples the estimate was made from
            w.write_imu_series(result.imu.imu, result.imu.raw)
        w.write_truth_series(result.truth)
        w.write_control_series(
            ControlSeries(
                t_s=tr.t_s,
                command_rad=tr.command_rad,
                phase_rad=tr.phase_rad,
                amplitude=tr.amplitude,
                servo_names=SERVO_ACTUATORS,
            )
        )
        ok = tr.obs_valid
        if np.any(ok):
            t = tr.t_s[ok]
            angles = np.stack([np.zeros(t.size), tr.obs_pitch_rad[ok], tr.obs_roll_rad[ok]], 1)
            q_ws = quat_mul(euler_to_quat(angles, "zyx"), Q_BS_NOMINAL)
            v = np.zeros((t.size, 3))
            v[:, 0] = tr.obs_forward_mps[ok]  # along the heading (yaw 0 in this record)
            w.write_estimate_series(FEEDBACK_ESTIMATE, t, q_ws, v_w_mps=v)
    return Path(path)
