"""The legged-inertial EKF behind the estimator interface (issue 11).

It needs more than the IMU: the controller's servo commands and CPG phase, which a log holds
as ``/control/block`` (:class:`~estimation.types.ControlSeries`) and the caller passes as
``EstimatorConfig.control``. The joint angles are the commands through the servo model plus
the calibrated deflection profile of the shipped trot
(:data:`DEFAULT_PROFILE`); contact trust comes from the CPG phase
(:func:`estimation.legged.inputs.leg_inputs_from_commands`). A robot with joint encoders or
foot touch sensors logs them as ``/legs/block`` (:class:`~estimation.types.LegSensorSeries`,
``EstimatorConfig.legs``): the measured angles then replace the commanded ones (with the
encoder tuning, :func:`tuning_for`) and the touch flags join the phase's contact windows.

The estimate's rows describe the instants the filter estimates, the accelerometer samples'
(stamp − the estimated sample age, :attr:`estimation.legged.results.LeggedResults.t_s`);
``q_ws`` is the IMU's attitude, ``p_w_m`` and ``v_w_mps`` the trunk origin's position and
velocity in the world.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from models import CHEETAH_CUB_DIR

from ..errors import InputError
from ..legged.description import RobotDescription, load_robot_description
from ..legged.filter import LeggedEkf
from ..legged.inputs import leg_inputs_from_commands, leg_inputs_from_encoders
from ..legged.joints import DeflectionProfile
from ..legged.params import SOFT_MOUNT_ACCEL, LeggedEkfParams
from ..legged.results import LeggedResults
from ..logio.topics import CONTROL_BLOCK, LEGS_BLOCK
from ..types import ControlSeries, ImuSeries, LegSensorSeries
from .base import Estimate, EstimateInfo, EstimatorConfig, prepare_imu

__all__ = [
    "DEFAULT_PROFILE",
    "LeggedEstimator",
    "make_legged",
    "make_legged_soft_mount",
    "require_control",
    "tuning_for",
]

DEFAULT_PROFILE = CHEETAH_CUB_DIR / "robot_description.deflection_trot_2p5hz.toml"
"""The commanded-angle deflection profile fitted on the training seeds of the 2.5 Hz trot."""


def require_control(control: ControlSeries | None, where: str) -> ControlSeries:
    """``control``, or a one-line error naming the missing topic and what to do."""
    if control is None or len(control) < 2:
        raise InputError(
            f"no {CONTROL_BLOCK} channel (servo commands and CPG phase), which the legged "
            "filter needs",
            where,
            "simulate a cheetah_run with `trotlab simulate ... -o LOG.mcap` (it logs them) or "
            "record the controller's commands; other filters need only the IMU",
        )
    return control


def _in_servo_order(
    values: np.ndarray, names: tuple[str, ...], desc: RobotDescription, what: str, where: str
) -> np.ndarray:
    """The columns of ``values`` (named ``names``) in the description's servo order."""
    have = list(names)
    missing = [n for n in desc.servo_order if n not in have]
    if missing:
        raise InputError(
            f"{what} lacks {missing} (has {have})",
            where,
            "log every servo (joint) of the robot description",
        )
    return values[:, [have.index(n) for n in desc.servo_order]]


def _command_columns(control: ControlSeries, desc: RobotDescription, where: str) -> np.ndarray:
    """The command columns in the description's servo order."""
    return _in_servo_order(
        control.command_rad, control.servo_names, desc, f"{CONTROL_BLOCK} (servos)", where
    )


def _joint_columns(legs: LegSensorSeries, desc: RobotDescription, where: str) -> np.ndarray:
    """The encoder columns in the description's servo order."""
    assert legs.joint_pos_rad is not None
    return _in_servo_order(
        legs.joint_pos_rad, legs.joint_names, desc, f"{LEGS_BLOCK} (joints)", where
    )


def tuning_for(legs: LegSensorSeries | None, soft_mount: bool = False) -> LeggedEkfParams:
    """The tuning for the inputs a log has: :meth:`LeggedEkfParams.encoders` with encoders,
    else the commanded-angle defaults; ``soft_mount`` adds
    :meth:`LeggedEkfParams.soft_mount`'s accelerometer changes (on the encoder tuning its
    bias random walk and white noise only: the encoders' flat ground is already tight)."""
    if legs is not None and legs.joint_pos_rad is not None:
        return LeggedEkfParams.encoders(**(SOFT_MOUNT_ACCEL if soft_mount else {}))
    return LeggedEkfParams.soft_mount() if soft_mount else LeggedEkfParams()


class LeggedEstimator:
    """:class:`~estimation.legged.filter.LeggedEkf` on a log's IMU and control channels.

    Joint angles: the commands through the servo model and the deflection profile, or, when
    ``legs`` has encoder columns, the measured angles. Contact: the CPG phase's windows (with
    the encoder windows of :meth:`ContactParams.for_encoders` when the angles are measured),
    joined by the touch sensors when ``legs`` has them.

    Args:
        control: the controller's commands and CPG phase.
        params: filter tuning (default :func:`tuning_for` the inputs).
        description: the robot (default the shipped Cheetah-cub).
        profile: the deflection profile (default :data:`DEFAULT_PROFILE`).
        name: the estimator's name.
        legs: measured joint angles and touch flags, or None.
    """

    streaming = False

    def __init__(
        self,
        control: ControlSeries,
        params: LeggedEkfParams | None = None,
        description: RobotDescription | None = None,
        profile: DeflectionProfile | None = None,
        name: str = "legged",
        legs: LegSensorSeries | None = None,
    ) -> None:
        self.name = name
        self.control = control.validate("ControlSeries")
        self.legs = legs.validate("LegSensorSeries") if legs is not None else None
        self.params = params if params is not None else tuning_for(self.legs)
        self.description = description if description is not None else load_robot_description()
        if profile is None:
            profile = DeflectionProfile.load(str(DEFAULT_PROFILE))
        self.profile = profile

    @property
    def inputs(self) -> str:
        """What the filter runs on: ``commanded`` or ``encoders``, ``+touch`` with touch
        sensors."""
        legs = self.legs
        base = "encoders" if legs is not None and legs.joint_pos_rad is not None else "commanded"
        return base + ("+touch" if legs is not None and legs.touch is not None else "")

    def params_dict(self) -> dict[str, float]:
        """See :class:`~estimation.estimators.base.Estimator`."""
        return self.params.to_dict()

    def run_results(self, imu: ImuSeries) -> LeggedResults:
        """The filter's full output (velocities, covariances, leg use) on ``imu``."""
        arrays = prepare_imu(imu)
        c, sensors, desc = self.control, self.legs, self.description
        touch = None
        if sensors is not None and sensors.touch is not None:
            touch = (sensors.t_s, sensors.touch > 0.5)
        if sensors is not None and sensors.joint_pos_rad is not None:
            legs = leg_inputs_from_encoders(
                arrays.t_s, sensors.t_s, _joint_columns(sensors, desc, self.name),
                c.t_s, c.phase_rad, c.amplitude, desc, touch=touch,
            )  # fmt: skip
        else:
            legs = leg_inputs_from_commands(
                arrays.t_s, c.t_s, _command_columns(c, desc, self.name), c.phase_rad,
                c.amplitude, desc, profile=self.profile, touch=touch,
            )  # fmt: skip
        ekf = LeggedEkf(self.params, self.description)
        return ekf.run(
            arrays.gyro_rad_s, arrays.accel_mps2, arrays.dt_s, legs.joints_rad, legs.trust,
            t_s=arrays.t_s,
        )  # fmt: skip

    def run(self, imu: ImuSeries) -> Estimate:
        """See :class:`~estimation.estimators.base.Estimator`; rows at the estimated instants."""
        res = self.run_results(imu)
        t = np.asarray(imu.t_s, dtype=np.float64)
        age = res.age_s[np.isfinite(res.age_s)]
        t_rows = np.where(np.isfinite(res.t_s), res.t_s, t - (age[0] if len(age) else 0.0))
        gyro = np.asarray(imu.gyro_rad_s, dtype=np.float64)
        details: dict[str, Any] = {
            "rows_describe": "accelerometer sample instants (stamp - estimated age)",
            # The rows carry their own instants: an evaluation must not shift the reference
            # by the IMU's lag again (estimation.evaluation.log.own_instants).
            "own_instants": True,
            "age_s_median": float(np.median(age)) if len(age) else float("nan"),
            "legs_rejected_share": float(np.mean(res.legs_rejected != 0)),
            "control_topic": CONTROL_BLOCK,
            "inputs": self.inputs,
        }
        return Estimate(
            name=self.name,
            t_s=t_rows,
            q_ws=res.q_ws,
            omega_s_rad_s=gyro - res.gyro_bias_rad_s,
            p_w_m=res.p_w_m,
            v_w_mps=res.v_w_mps,
            info=EstimateInfo(
                params=self.params_dict(),
                skipped_samples=int(np.sum(~np.all(np.isfinite(res.q_ws), axis=1))),
                details=details,
            ),
        )


def make_legged(config: EstimatorConfig) -> LeggedEstimator:
    """Registry factory: the legged filter on ``config.control`` (required) and the leg
    sensors ``config.legs`` if any."""
    control = require_control(config.control, "estimator legged")
    return LeggedEstimator(control, legs=config.legs)


def make_legged_soft_mount(config: EstimatorConfig) -> LeggedEstimator:
    """Registry factory: the legged filter tuned for an IMU on a compliant mount
    (:meth:`~estimation.legged.params.LeggedEkfParams.soft_mount`)."""
    control = require_control(config.control, "estimator legged_soft_mount")
    params = tuning_for(config.legs, soft_mount=True)
    return LeggedEstimator(control, params, name="legged_soft_mount", legs=config.legs)
