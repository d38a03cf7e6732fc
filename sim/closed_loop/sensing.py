"""The ``estimate`` feedback source: the simulated RM-G146 read at its own times and the streaming
legged-inertial filter on it, inside the simulation loop.

Per control period the new truth rows go to the in-loop IMU (:class:`sim.imu_stream.ImuStream`,
the offline chain's reads to the last bit); each read the driver has made by the end of the
period goes, with the controller's frames, to :class:`estimation.legged.stream.LeggedStream`
(the same filter and inputs as ``trotlab estimate --filter legged``); the controller sees the
latest estimate at its next tick. Roll and pitch come from the filter's trunk attitude, forward
and upward speed from its trunk-origin velocity. The IMU's generator is the offline path's
(``default_rng([seed, 1])``, :mod:`sim.sensors`), so a closed-loop log and an offline
``simulate`` of the same truth hold the same IMU samples.

How good the speed is depends on the gait (``scratch/in_loop_speed_bias.py``: 12 s open-loop
trots, seed 11, speed averaged over a gait cycle, after 3 s; measured with the stance-drift test
on). The filter's deflection profile was fitted on the 2.5 Hz trot, so with the CPG at 2.0 / 3.0
Hz the estimate is biased by +0.041 / −0.030 m/s (rigid), +0.033 / −0.027 m/s (velcro), while
with the hip amplitude at 0.2-0.4 rad and 2.5 Hz the bias stays within +0.045 m/s
(cycle-averaged RMSE 0.017-0.053 rigid, 0.016-0.088 velcro; the velcro trot at 0.4 rad falls
over, and a filter whose robot lies on its side has nothing valid to report). A speed controller
fed the estimate should act on the hip amplitude.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from estimation.conventions import quat_to_rpy
from estimation.estimators.legged import DEFAULT_PROFILE
from estimation.legged.contact import ContactParams
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams
from estimation.legged.results import LeggedEstimate
from estimation.legged.stream import LeggedStream

from ..imu import ImuSimResult
from ..imu_params import ImuParams, preset
from ..imu_stream import ImuReads, ImuStream, planned_times
from ..world import TRUTH_JOINTS, World
from .feedback import Observation

__all__ = ["EstimateFeedback", "observation_of", "unknown_terrain_params"]

_IMU_SENSORS = ("imu_gyro", "imu_accel", "imu_quat")
_ENCODER_NOISE_RAD = math.radians(0.5)  # issue 11's encoders


def unknown_terrain_params() -> LeggedEkfParams:
    """The legged filter's tuning for a robot that does not know its terrain: the defaults
    without the flat-ground measurement (two standing feet at one height). On flat ground that
    measurement makes the attitude better (issue 11); on the closed-loop scenarios' slopes it
    pulls the estimated pitch towards the ground's and biased the forward speed by +0.13 m/s
    (``speed_steps``, 6° section) and +0.33 m/s (``slope_run``, 10°), against +0.05 and
    +0.08 m/s without it (seeds 0-1; rough ground +0.02 either way)."""
    return LeggedEkfParams().replace(flat_ground_m=0.0, flat_ground_standing_m=0.0)


def observation_of(est: LeggedEstimate, t_s: float, t_est_s: float) -> Observation:
    """A controller's view of a legged-filter estimate describing the instant ``t_est_s``."""
    q = est.q_wb
    vx, vy, vz = est.v_w_mps.tolist()
    roll, pitch, yaw = quat_to_rpy(q)
    ok = all(math.isfinite(x) for x in (roll, pitch, yaw, vx, vy, vz))
    return Observation(
        t_s=t_s,
        valid=ok,
        roll_rad=roll,
        pitch_rad=pitch,
        forward_speed_mps=math.cos(yaw) * vx + math.sin(yaw) * vy,
        up_speed_mps=vz,
        age_s=max(0.0, t_s - t_est_s),
    )


class EstimateFeedback:
    """The ``estimate`` :class:`~sim.closed_loop.feedback.FeedbackSource` (module docstring).

    Args:
        world: the world the loop runs (already reset; its clock is the first row's time).
        seed: the run's seed (the IMU draws from ``default_rng([seed, 1])``).
        nstep: physics steps the run will make.
        imu_params: IMU parameters (default the ``seed_2012`` preset).
        filter_params: legged-filter tuning (default :func:`unknown_terrain_params`, or
            :meth:`~estimation.legged.params.LeggedEkfParams.encoders` without the flat
            ground with ``encoders``).
        encoders: the filter reads the joint angles (the truth's, 0.5° noise, at each IMU
            read's true time; ``default_rng([seed, 3])``) instead of the commanded set-points,
            with the encoder contact windows: a robot with joint encoders.
    """

    mode = "estimate"

    def __init__(
        self,
        world: World,
        *,
        seed: int,
        nstep: int,
        imu_params: ImuParams | None = None,
        filter_params: LeggedEkfParams | None = None,
        encoders: bool = False,
    ) -> None:
        params = imu_params if imu_params is not None else preset("seed_2012")
        self.imu = ImuStream(
            planned_times(float(world.data.time), world.dt_s, nstep),
            params,
            np.random.default_rng([int(seed), 1]),
        )
        self.encoders = bool(encoders)
        if self.encoders:
            self.filter = LeggedStream(
                filter_params
                if filter_params is not None
                else LeggedEkfParams.encoders(flat_ground_m=0.0),
                contact=ContactParams.for_encoders(),
                rate_hz=float(params.rate_hz),
            )
            # Every row's servo-driven joint angles (an in-loop run is short, ≤ 2 min), read
            # at each IMU read's true time with 0.5° white noise (as scratch/legged_eval.py).
            names = list(TRUTH_JOINTS)
            slices = world.joint_pos_slices
            self._joint_cols = np.array(
                [slices[names.index(n)].start for n in self.filter.description.servo_order]
            )
            self._joints = np.empty((int(nstep), len(self._joint_cols)))
            self._joint_rows = 0
            self._encoder_rng = np.random.default_rng([int(seed), 3])
        else:
            self.filter = LeggedStream(
                filter_params if filter_params is not None else unknown_terrain_params(),
                profile=DeflectionProfile.load(str(DEFAULT_PROFILE)),
                rate_hz=float(params.rate_hz),
            )
        self._dt_s = world.dt_s
        self._nstep = int(nstep)
        # The truth columns the IMU reads, in one fancy index: gyro (3), accel (3), q_ws (4).
        self._cols = np.concatenate(
            [np.arange(world.sensordata.shape[0])[world.sensor_slice(n)] for n in _IMU_SENSORS]
        )
        self._clock = world.sensor_slice("clock").start
        self._pending: list[NDArray[np.float64]] = []
        self._next_read_s = float(self.imu.plan.t_read[0])
        self._latest: Observation | None = None
        self.reads = 0

    def on_command(
        self,
        t_s: float,
        command_rad: NDArray[np.float64],
        phase_rad: NDArray[np.float64],
        amplitude: NDArray[np.float64],
    ) -> None:
        """See :class:`~sim.closed_loop.feedback.FeedbackSource`."""
        self.filter.on_frame(t_s, command_rad, phase_rad, amplitude)

    def after_physics(self, rows: NDArray[np.float64]) -> None:
        """See :class:`~sim.closed_loop.feedback.FeedbackSource`. The rows wait until the
        driver's next read is due (the IMU has nothing to hand out before), then go to the
        in-loop IMU together: the same reads, fewer calls."""
        self._pending.append(rows[:, self._cols])  # fancy indexing: a copy
        if self.encoders:
            k = rows.shape[0]
            self._joints[self._joint_rows : self._joint_rows + k] = rows[:, self._joint_cols]
            self._joint_rows += k
        t_now = float(rows[-1, self._clock]) + self._dt_s
        if t_now >= self._next_read_s or self.imu.rows_seen + self._pending_rows() >= self._nstep:
            self._flush(t_now)

    def _pending_rows(self) -> int:
        return sum(len(p) for p in self._pending)

    def _flush(self, t_now: float) -> None:
        if not self._pending:
            return
        block = self._pending[0] if len(self._pending) == 1 else np.vstack(self._pending)
        self._pending.clear()
        g, a, q = block[:, :3], block[:, 3:6], block[:, 6:10]
        self._consume(self.imu.push(g, a, q, t_now))
        plan = self.imu.plan
        out = self.imu.reads_out
        self._next_read_s = float(plan.t_read[out]) if out < len(plan.t_read) else float("inf")

    def _encoders_at(self, t_read_s: float) -> NDArray[np.float64]:
        """The encoders' reading at a true read time: the joint angles interpolated between
        the two physics rows around it, plus 0.5° white noise."""
        t = self.imu.plan.t_s
        n = self._joint_rows
        j = min(max(int(np.searchsorted(t[:n], t_read_s, side="right")) - 1, 0), n - 2)
        u = min(max((t_read_s - t[j]) / (t[j + 1] - t[j]), 0.0), 1.0)
        q = self._joints[j] + u * (self._joints[j + 1] - self._joints[j])
        return q + self._encoder_rng.normal(0.0, _ENCODER_NOISE_RAD, q.shape)

    def _consume(self, reads: ImuReads) -> None:
        for k in range(len(reads)):
            joints = self._encoders_at(float(reads.t_read_s[k])) if self.encoders else None
            est = self.filter.on_imu(
                float(reads.t_s[k]), reads.gyro_rad_s[k], reads.accel_mps2[k], joints
            )
            if est is not None:
                self._latest = observation_of(
                    est, float(reads.t_read_s[k]), float(reads.t_s[k]) - float(est.age_s)
                )
        self.reads += len(reads)

    def observe(self, t_s: float) -> Observation:
        """See :class:`~sim.closed_loop.feedback.FeedbackSource`: the latest estimate, with
        its age at ``t_s``."""
        last = self._latest
        if last is None:
            return Observation(t_s=t_s, valid=False)
        return Observation(
            t_s=t_s,
            valid=last.valid,
            roll_rad=last.roll_rad,
            pitch_rad=last.pitch_rad,
            forward_speed_mps=last.forward_speed_mps,
            up_speed_mps=last.up_speed_mps,
            age_s=last.age_s + (t_s - last.t_s),
        )

    def imu_result(self) -> ImuSimResult:
        """The run's IMU as :func:`sim.imu.simulate_imu` returns it (after the last row)."""
        self._flush(float("inf"))
        return self.imu.finish()
