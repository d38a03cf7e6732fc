"""The one MuJoCo adapter of trotlab: loads the Cheetah-cub scene and resolves names once.

Nothing else in the project indexes ``MjData.sensordata`` or ``qpos`` by number: other modules
ask this class for a sensor by name (:meth:`World.sensor_slice`) or use the semantic accessors
(:meth:`World.imu_site_pose_w`, :meth:`World.trunk_pose_w`, ...). Frames and quaternion order
follow :mod:`estimation.conventions` (MuJoCo is scalar first, so no conversion is needed).
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation.errors import InputError
from models import scene_path

__all__ = ["LEGS", "SERVO_ACTUATORS", "TRUTH_JOINTS", "World"]

LEGS = ("FL", "FR", "RL", "RR")
# Actuator order used by every controller: four hip servos, then four knee servos.
SERVO_ACTUATORS = tuple(f"{leg}_hip" for leg in LEGS) + tuple(f"{leg}_knee" for leg in LEGS)
# Joint angles recorded in the ground truth, in this column order.
TRUTH_JOINTS = tuple(f"{leg}_{j}" for leg in LEGS for j in ("hip", "knee", "ankle", "knee_servo"))
_TOUCH_THRESHOLD_N = 0.05  # Normal force above which a foot counts as in contact (N).


class World:
    """A loaded Cheetah-cub scene with name-resolved accessors.

    Args:
        path: MJCF scene file; default the shipped ``models/cheetah_cub/scene.xml``.
        model: an already compiled model instead (a model variant, :mod:`sim.variants`); the
            world works on its own copy, so a cached model is never changed.
        source: what ``model`` is, recorded as :attr:`path` (e.g. ``cheetah_cub[velcro]``).

    Attributes:
        path: the scene file, or the ``source`` of a given model.
        model: the compiled ``mujoco.MjModel``.
        data: its ``mujoco.MjData``.
        dt_s: physics time step, s.
        imu_on_board: the ``imu`` site sits on a body of its own (a compliantly mounted
            board, :mod:`sim.variants`), not on the trunk.
    """

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        model: mujoco.MjModel | None = None,
        source: str = "compiled model",
    ) -> None:
        if model is not None:
            self.path: Path | str = source
            self.model = copy.copy(model)
        else:
            path = Path(path) if path is not None else scene_path()
            if not path.is_file():
                raise InputError(f"model file not found: {path}", fix="pass an existing MJCF file")
            self.path = path
            self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)
        self.dt_s = float(self.model.opt.timestep)
        m = self.model
        self._sensor: dict[str, slice] = {}
        for i in range(m.nsensor):
            adr, dim = int(m.sensor_adr[i]), int(m.sensor_dim[i])
            self._sensor[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i)] = slice(
                adr, adr + dim
            )
        self._act_ids = np.array(
            [self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in SERVO_ACTUATORS]
        )
        self._imu_site = self._id(mujoco.mjtObj.mjOBJ_SITE, "imu")
        # Where the IMU is mounted on the trunk: the ``imu_mount`` trunk site of a model
        # variant (its ``imu`` site may sit on a compliantly mounted board), else ``imu``.
        mount = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "imu_mount")
        self._imu_mount_site = int(mount) if mount >= 0 else self._imu_site
        trunk = self._id(mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self.imu_on_board = int(m.site_bodyid[self._imu_site]) != trunk
        self._key_home = self._id(mujoco.mjtObj.mjOBJ_KEY, "home")
        self._marker_ids = [
            i
            for i in range(m.nsite)
            if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i).startswith("marker_")
        ]
        self.joint_pos_slices = tuple(self._sensor[f"{j}_pos"] for j in TRUTH_JOINTS)
        self._touch = [self._sensor[f"{leg}_touch"] for leg in LEGS]

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise InputError(
                f"model has no {kind.name.removeprefix('mjOBJ_').lower()} named '{name}'",
                where=str(self.path),
                fix="use the shipped Cheetah-cub model or add the element",
            )
        return int(i)

    # --- set-up -------------------------------------------------------------------------------
    def reset_home(self) -> None:
        """Reset to the ``home`` keyframe (standing, legs home) and run ``mj_forward``."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._key_home)
        mujoco.mj_forward(self.model, self.data)

    def perturb_start(self, dp_w_m: ArrayLike, dyaw_rad: float) -> None:
        """Shift the free joint of the trunk by ``dp_w_m`` (3,) m and turn it by ``dyaw_rad``."""
        q = self.data.qpos
        q[0:3] += np.asarray(dp_w_m, dtype=float)
        half = 0.5 * dyaw_rad
        qz = np.array([np.cos(half), 0.0, 0.0, np.sin(half)])
        res = np.zeros(4)
        mujoco.mju_mulQuat(res, qz, q[3:7].copy())
        q[3:7] = res
        mujoco.mj_forward(self.model, self.data)

    def set_servo_gains(self, actuators: tuple[str, ...], kp: float, torque_n_m: float) -> None:
        """Set stiffness ``kp`` (N·m/rad) and torque limit (N·m) of position actuators."""
        for name in actuators:
            i = self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            self.model.actuator_gainprm[i, 0] = kp
            self.model.actuator_biasprm[i, 1] = -kp
            self.model.actuator_forcerange[i] = (-torque_n_m, torque_n_m)
            self.model.actuator_forcelimited[i] = 1

    # --- stepping -----------------------------------------------------------------------------
    @property
    def servo_actuator_ids(self) -> NDArray[np.intp]:
        """Actuator indices of the 8 servos, in the order of ``SERVO_ACTUATORS``."""
        return self._act_ids

    def set_servo_targets(self, targets_rad: NDArray[np.float64]) -> None:
        """Write the 8 servo set-points (order of ``SERVO_ACTUATORS``), rad."""
        self.data.ctrl[self._act_ids] = targets_rad

    def step(self, nstep: int = 1) -> None:
        """Advance the physics by ``nstep`` time steps."""
        mujoco.mj_step(self.model, self.data, nstep)

    # --- name-resolved reading ----------------------------------------------------------------
    @property
    def nsensordata(self) -> int:
        """Length of one ``sensordata`` row."""
        return int(self.model.nsensordata)

    @property
    def sensordata(self) -> NDArray[np.float64]:
        """The live ``sensordata`` row (a view; copy it to keep it)."""
        return self.data.sensordata

    def sensor_slice(self, name: str) -> slice:
        """Columns of sensor ``name`` in a ``sensordata`` row."""
        try:
            return self._sensor[name]
        except KeyError:
            raise InputError(f"model has no sensor named '{name}'", where=str(self.path)) from None

    def sensor(self, name: str) -> NDArray[np.float64]:
        """Current value of sensor ``name`` (a copy)."""
        return self.data.sensordata[self.sensor_slice(name)].copy()

    def contacts_from_rows(self, rows: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Foot contact flags (N, 4) FL, FR, RL, RR from recorded ``sensordata`` rows (N, S)."""
        return np.stack([rows[:, s][:, 0] > _TOUCH_THRESHOLD_N for s in self._touch], axis=1)

    def joint_pos_from_rows(self, rows: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint angles (N, J) in the order of ``TRUTH_JOINTS`` from recorded rows, rad."""
        return np.stack([rows[:, s][:, 0] for s in self.joint_pos_slices], axis=1)

    def imu_site_pose_w(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position (3,) m and orientation ``q_ws`` (4,) of the ``imu`` site in the world."""
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self._imu_site])
        return self.data.site_xpos[self._imu_site].copy(), quat

    def trunk_pose_w(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Trunk position (3,) m and orientation ``q_wb`` (4,) in the world."""
        return self.data.qpos[0:3].copy(), self.data.qpos[3:7].copy()

    def imu_site_offset_b(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Nominal mounting of the IMU on the trunk: position (3,) m and ``q_bs`` (4,).

        The pose of the ``imu_mount`` trunk site when the model has one (model variants),
        else of the ``imu`` site; on a compliant mount the board moves about this pose.
        """
        return (
            self.model.site_pos[self._imu_mount_site].copy(),
            self.model.site_quat[self._imu_mount_site].copy(),
        )

    def marker_offsets_b(self) -> dict[str, NDArray[np.float64]]:
        """MoCap marker positions (3,) in the trunk frame, m, by site name."""
        m = self.model
        return {
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i): m.site_pos[i].copy()
            for i in self._marker_ids
        }

    @property
    def total_mass_kg(self) -> float:
        """Total mass of the robot, kg."""
        return float(np.sum(self.model.body_mass))

    def warnings(self) -> dict[str, int]:
        """Non-zero MuJoCo warning counters by name (empty when the run was clean)."""
        out = {}
        for i, w in enumerate(self.data.warning):
            if w.number:
                out[mujoco.mjtWarning(i).name] = int(w.number)
        return out
