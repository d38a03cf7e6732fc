"""The slip scenario ``cheetah_slip``: the ``cheetah_run`` trot across a low-friction patch.

Issue 11 asks the legged filter's contact check to reject a foot that slips. The robot trots
as in ``cheetah_run`` (same preset, model variant, random draws and controller, so a seed
gives the same gait up to the patch) and crosses a slippery sheet lying on the floor: a thin
box (:class:`SlipPatch`, default 1 mm thick, 0.4 m long, across the whole path) whose sliding
friction (0.1, a plastic sheet on a smooth floor or a wet tile) replaces the feet's 0.9. It is
added to the variant's MJCF tree with PyMJCF and given contact ``priority`` so its friction,
not the larger of the two geoms', applies. Standing feet on it slide under the trot's
horizontal forces; the robot still crosses it (the next stance lands beyond).

The summary adds ``patch_start_s`` and ``patch_end_s``: the first and last instant a foot
centre is over the patch (from the truth's foot sites, at physics rate), the interval the
slip measurement is about.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from ..cpg import Cpg
from ..model_edits import LEGS, build_mjcf, start_pose_offset
from ..servo import ServoBank
from ..settle import settle_home
from ..truth import GaitSignals, TruthRecorder, steady_rows
from ..variant_spec import ModelVariant
from ..world import SERVO_ACTUATORS, World
from .base import RunRequest, ScenarioResult
from .trot import _steady_from_s, _summary, trot_loop

__all__ = ["DEFAULT_PATCH", "SlipPatch", "run_slip", "slip_world"]


@dataclass(frozen=True)
class SlipPatch:
    """A slippery sheet on the floor, across the walking direction (+x).

    Attributes:
        start_x_m: world x of its near edge, m.
        length_m: its extent along x, m.
        half_width_m: its half extent along y, m.
        thickness_m: its height above the floor, m (a sheet: the feet step up onto it).
        friction: sliding friction coefficient on it (the feet have 0.9).
    """

    start_x_m: float = 1.5
    length_m: float = 0.4
    half_width_m: float = 0.6
    thickness_m: float = 0.001
    friction: float = 0.1

    def __post_init__(self) -> None:
        for name in ("length_m", "half_width_m", "thickness_m", "friction"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"SlipPatch.{name} must be > 0, got {getattr(self, name)}")

    @property
    def end_x_m(self) -> float:
        """World x of its far edge, m."""
        return self.start_x_m + self.length_m


DEFAULT_PATCH = SlipPatch()


@lru_cache(maxsize=4)
def _compiled(variant: ModelVariant, patch: SlipPatch) -> mujoco.MjModel:
    root = build_mjcf(variant)
    half_t = 0.5 * patch.thickness_m
    root.worldbody.add(
        "geom",
        name="slip_patch",
        type="box",
        size=[0.5 * patch.length_m, patch.half_width_m, half_t],
        pos=[patch.start_x_m + 0.5 * patch.length_m, 0.0, half_t],
        friction=[patch.friction, 0.005, 0.0001],
        priority=1,
        rgba=[0.3, 0.6, 0.9, 1.0],
    )
    dz_m, pitch_rad = start_pose_offset(variant.terrain)
    # The patch lies ahead of the standing feet: the variant's own keyframe still holds.
    settled = settle_home(
        root, keep_keyframe=variant.is_shipped, start_dz_m=dz_m, start_pitch_rad=pitch_rad
    )
    return settled.model


def slip_world(request: RunRequest, patch: SlipPatch = DEFAULT_PATCH) -> World:
    """The trot world of ``request``'s variant and preset with the slip patch added."""
    model = _compiled(request.variant, patch)
    world = World(model=model, source=f"cheetah_cub[{request.variant.name}]+slip_patch")
    preset = request.preset
    world.set_servo_gains(SERVO_ACTUATORS, preset.servo.kp_n_m_rad, preset.servo.torque_n_m)
    world.reset_home()
    return world


def _feet_over_patch(
    t_s: np.ndarray, foot_x: np.ndarray, foot_y: np.ndarray, patch: SlipPatch
) -> tuple[float, float]:
    """First and last time a foot centre is over the patch (NaN, NaN: never)."""
    over = (
        (foot_x >= patch.start_x_m)
        & (foot_x <= patch.end_x_m)
        & (np.abs(foot_y) <= patch.half_width_m)
    )
    rows = np.flatnonzero(np.any(over, axis=1))
    if rows.size == 0:
        return float("nan"), float("nan")
    return float(t_s[rows[0]]), float(t_s[rows[-1]])


def run_slip(request: RunRequest, scenario: str = "cheetah_slip") -> ScenarioResult:
    """Trot across the slip patch (module docstring).

    The generator draws as :func:`sim.scenarios.trot.run_trot` does (start offset, start yaw,
    CPG phase jitter), so the gait matches ``cheetah_run``'s of the same seed until a foot
    reaches the patch.
    """
    patch = DEFAULT_PATCH
    rng = np.random.default_rng(request.seed)
    world = slip_world(request, patch)
    world.perturb_start((0.0, rng.normal(0.0, 0.002), 0.0), rng.normal(0.0, 0.01))
    cpg = Cpg(request.preset.cpg, rng)
    servos = ServoBank(request.preset.servo, np.zeros(len(SERVO_ACTUATORS)))
    nstep = max(1, round(request.duration_s / world.dt_s))
    recorder = TruthRecorder(world, nstep)
    # Foot centres (world x, y) at every physics step, for the patch interval.
    sites = [world.model.site(f"{leg}_foot").id for leg in LEGS]
    foot_x = np.empty((nstep, len(LEGS)))
    foot_y = np.empty((nstep, len(LEGS)))
    t0 = time.perf_counter()
    per_ctrl = max(1, round(servos.dt_s / world.dt_s))
    done = 0
    while done < nstep:
        k = min(per_ctrl, nstep - done)
        trot_loop(world, cpg, servos, recorder, k)
        xs = world.data.site_xpos[sites]
        foot_x[done : done + k] = xs[:, 0]
        foot_y[done : done + k] = xs[:, 1]
        done += k
    wall = time.perf_counter() - t0
    truth = recorder.truth()
    signals = GaitSignals.of(truth, steady_rows(truth.t_s, _steady_from_s(request)))
    # The gait summary exactly as cheetah_run's (sim.scenarios.trot), plus the patch.
    summary = _summary(request, scenario, world, truth.t_s, signals)
    start_s, end_s = _feet_over_patch(truth.t_s, foot_x, foot_y, patch)
    summary.update(
        patch_start_x_m=patch.start_x_m,
        patch_end_x_m=patch.end_x_m,
        patch_friction=patch.friction,
        patch_start_s=start_s,
        patch_end_s=end_s,
    )
    return ScenarioResult(
        scenario=scenario,
        seed=request.seed,
        duration_s=request.duration_s,
        truth=truth,
        preset=request.preset,
        wall_time_s=wall,
        summary=summary,
        world=world,
        variant=request.variant,
    )
