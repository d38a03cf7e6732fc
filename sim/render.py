"""Replay a ground truth in MuJoCo offscreen, with a ghost trunk at an estimated attitude.

:class:`Replay` poses the Cheetah-cub from truth rows (trunk pose and every joint angle, by
joint name), adds a translucent red *ghost trunk* drawn with an estimated attitude and renders
frames with :class:`mujoco.Renderer` from a camera tracking the trunk. :func:`ghost_quat` gives
the ghost's attitude: the estimate's roll and pitch with the true heading, since a
gravity-only filter has no heading.

Importing this module does not touch ``MUJOCO_GL``: MuJoCo picks its OpenGL backend when it is
first imported, so a caller that wants headless rendering sets ``MUJOCO_GL=egl`` (or
``osmesa``) before importing anything that imports MuJoCo (``trotlab render`` does).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
from numpy.typing import NDArray

from estimation.conventions import (
    Q_BS_NOMINAL,
    euler_to_quat,
    quat_conj,
    quat_mul,
    quat_to_euler,
    quat_to_mat,
)
from estimation.errors import InputError
from estimation.types import TruthSeries

from .variant_spec import ModelVariant
from .variants import compile_variant
from .world import World

__all__ = ["Replay", "ghost_quat"]

FloatArray = NDArray[np.float64]
_GHOST_RGBA = np.array([0.9, 0.15, 0.1, 0.35], dtype=np.float32)
_GHOST_SCALE = 1.15  # Ghost box slightly larger than the trunk so it shows around it.
_TRUNK_HALF_M = np.array([0.1, 0.045, 0.02])  # Ghost half-size if the model has no trunk geom.
_CAMERA = {"distance": 0.75, "azimuth": 135.0, "elevation": -20.0}  # m, degrees, degrees


def ghost_quat(q_ws_est: FloatArray, q_wb_true: FloatArray) -> FloatArray:
    """(N, 4) body attitude with the estimate's roll/pitch and the truth's yaw.

    Args:
        q_ws_est: (N, 4) estimated sensor → world attitudes (nominal mounting).
        q_wb_true: (N, 4) true body → world attitudes at the same times.
    """
    est = quat_to_euler(quat_mul(q_ws_est, quat_conj(Q_BS_NOMINAL)), "zyx")
    true = quat_to_euler(q_wb_true, "zyx")
    return euler_to_quat(np.stack([true[:, 0], est[:, 1], est[:, 2]], axis=1), "zyx")


class Replay:
    """The robot model, a tracking camera and an offscreen renderer of ``width × height``.

    ``variant``: the model variant the run used (:mod:`sim.variants`; its terrain is drawn),
    or None for the shipped scene.

    Raises:
        InputError: no OpenGL context can be made (``MUJOCO_GL`` unset or not usable).
    """

    def __init__(self, width: int, height: int, variant: ModelVariant | None = None) -> None:
        if variant is None:
            world = World()
        else:  # the run's own model: its terrain, mount and payload body are drawn
            compiled = compile_variant(variant)
            world = World(model=compiled.model, source=compiled.label)
        self.model, self.data = world.model, world.data
        self.model.vis.global_.offwidth = max(int(self.model.vis.global_.offwidth), width)
        self.model.vis.global_.offheight = max(int(self.model.vis.global_.offheight), height)
        trunk_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "trunk")
        self._half = self.model.geom_size[trunk_geom].copy() if trunk_geom >= 0 else _TRUNK_HALF_M
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self.camera.distance = _CAMERA["distance"]
        self.camera.azimuth = _CAMERA["azimuth"]
        self.camera.elevation = _CAMERA["elevation"]
        try:
            self._renderer = mujoco.Renderer(self.model, height, width)
        except (RuntimeError, mujoco.FatalError, ImportError, AttributeError) as exc:
            gl = os.environ.get("MUJOCO_GL", "unset")
            raise InputError(
                f"cannot open a headless MuJoCo renderer ({exc})",
                where=f"MUJOCO_GL={gl}",
                fix="set MUJOCO_GL=egl (GPU or Mesa EGL) or MUJOCO_GL=osmesa",
            ) from None

    def set_pose(self, truth: TruthSeries, k: int) -> None:
        """Write truth row ``k`` into ``qpos`` by joint name (free joint = trunk pose)."""
        model, data = self.model, self.data
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root")
        adr = int(model.jnt_qposadr[root])
        data.qpos[adr : adr + 3] = truth.p_wb_m[k]
        data.qpos[adr + 3 : adr + 7] = truth.q_wb[k]
        if truth.joint_pos_rad is not None:
            for j, name in enumerate(truth.joint_names):
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if jid >= 0:
                    data.qpos[int(model.jnt_qposadr[jid])] = truth.joint_pos_rad[k, j]
        mujoco.mj_forward(model, data)

    def _add_ghost(self, pos: FloatArray, q_wb: FloatArray) -> None:
        scene = self._renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_BOX,
            self._half * _GHOST_SCALE,
            pos,
            quat_to_mat(q_wb).reshape(9),
            _GHOST_RGBA,
        )
        scene.ngeom += 1

    def frame(
        self, truth: TruthSeries, k: int, ghost_q_wb: FloatArray | None = None
    ) -> NDArray[np.uint8]:
        """(height, width, 3) image of truth row ``k``, with the ghost trunk if given."""
        self.set_pose(truth, k)
        self._renderer.update_scene(self.data, camera=self.camera)
        if ghost_q_wb is not None:
            self._add_ghost(truth.p_wb_m[k], ghost_q_wb)
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()
