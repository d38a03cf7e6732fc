"""The simulated RM-G146 in the simulation loop: each read produced once the physics has passed it.

:func:`sim.imu.simulate_imu` runs the sensor chain over a recorded truth. Everything in that
chain except the true signal itself depends only on the truth's *times* (the draws, the read
times with their jitter, the chips' clocks, biases, noise, drops: :class:`sim.imu.ImuPlan`), and
the part that reads the signal is causal (the chips' low-pass filters) or local (interpolation
between the two physics rows around a chip sample). So :class:`ImuStream` makes the plan before
the physics runs, from the times it will record, then takes the truth rows as they come, a
control period at a time: it filters them carrying the filters' state, computes each chip
sample once the row after it exists, and hands out each driver read (gyro and accelerometer)
once the simulation clock has reached the read's time and its samples exist; the
magnetometer, which no estimator in the loop reads, keeps the orientation rows it needs and is
made at the end. Every operation is row by row, so the reads
are the offline chain's to the last bit (``tests/test_imu_stream.py``), and :meth:`finish`
returns the same :class:`~sim.imu.ImuSimResult` that ``simulate_imu`` gives on the full truth.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from estimation.conventions import quat_mul
from estimation.errors import InputError

from .imu import ImuPlan, ImuSimResult, assemble, plan_imu
from .imu_chain import (
    ChipOutput,
    ChipPlan,
    ChipSpec,
    accel_spec,
    chip_filter,
    filter_start,
    gyro_spec,
    rows_times,
)
from .imu_kernels import advance_chip
from .imu_mag import MagOutput, bracketing_rows, mag_values
from .imu_params import ImuParams

__all__ = ["ImuReads", "ImuStream", "planned_times"]

FloatArray = NDArray[np.float64]


def planned_times(t0_s: float, dt_s: float, nstep: int) -> FloatArray:
    """The times a truth recorder will see over ``nstep`` physics steps from ``t0_s``.

    MuJoCo advances ``data.time`` by adding the time step once per step, so the k-th row is
    ``t0`` plus ``dt`` added k times (not ``t0 + k·dt``, which rounds differently); the
    accumulation here is the same sequence of additions.
    """
    out = np.empty(int(nstep))
    t = float(t0_s)
    for k in range(int(nstep)):
        out[k] = t
        t += dt_s
    return out


class ImuReads(NamedTuple):
    """Driver reads handed out by one :meth:`ImuStream.push`, oldest first.

    Attributes:
        index: (R,) read numbers (0 = the run's first read).
        t_s: (R,) reported stamps, s (the driver's clock).
        t_read_s: (R,) true read times on the simulation clock, s.
        gyro_rad_s, accel_mps2: (R, 3) readings in the sensor frame, NaN when not ``valid``.
        valid: (R,) the read returned data (not dropped, not before the chips' first sample).
        saturated: (R,) a gyro or accel axis at its range.
    """

    index: NDArray[np.intp]
    t_s: FloatArray
    t_read_s: FloatArray
    gyro_rad_s: FloatArray
    accel_mps2: FloatArray
    valid: NDArray[np.bool_]
    saturated: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.index.shape[0])


class _ChipState:
    """One chip's progress: its filter state and the samples computed so far."""

    def __init__(self, spec: ChipSpec, plan: ChipPlan, t_s: FloatArray, imu: ImuPlan) -> None:
        self.spec = spec
        self.plan = plan
        k = len(plan.grid.t_s)
        # The physics row after each chip sample (the interpolation's right neighbour).
        self.need_row = np.minimum(np.searchsorted(t_s, plan.grid.t_s, side="right"), len(t_s) - 1)
        sos = chip_filter(spec, imu.fs_hz, imu.params)
        self.sos = np.zeros((0, 6)) if sos is None else np.ascontiguousarray(sos)
        self.zi = np.zeros((self.sos.shape[0], 2, 3))
        self.r = np.ascontiguousarray(imu.r_sn_sa)
        self.raw_matrix = np.ascontiguousarray(plan.raw_matrix)
        self.bias_c = np.asarray(plan.calibration.bias, dtype=np.float64)
        self.noise = np.zeros((0, 3)) if plan.noise is None else plan.noise
        self.flags = (imu.params.on("saturation"), imu.params.on("quantisation"))
        self.true_at = np.empty((k, 3))
        self.si = np.empty((k, 3))
        self.counts = np.empty((k, 3), dtype=np.int16)
        self.saturated = np.empty(k, dtype=bool)
        self.done = 0  # samples computed
        self.tail = np.zeros(3)  # the last filtered row of the previous push

    def advance(self, t_s: FloatArray, start: int, x_new: FloatArray) -> None:
        """Take the truth rows from ``start`` on and compute the samples whose right
        neighbour row is among them (:func:`sim.imu_kernels.advance_chip`)."""
        x = np.ascontiguousarray(x_new, dtype=np.float64)
        if start == 0 and self.sos.shape[0]:  # the filter starts at steady state on row 0
            self.zi[:] = filter_start(self.sos, rows_times(x[:1], self.r)[0])
        spec, plan = self.spec, self.plan
        self.done = advance_chip(
            t_s, start, x, self.r, self.sos, self.zi, self.tail, self.need_row, self.done,
            plan.grid.t_s, self.raw_matrix, self.bias_c, plan.bias_t, self.noise,
            float(spec.lsb), int(spec.max_counts), self.flags[0], self.flags[1],
            self.true_at, self.si, self.counts, self.saturated,
        )  # fmt: skip

    def output(self) -> ChipOutput:
        p = self.plan
        return ChipOutput(
            p.grid, self.true_at, p.calibration, p.bias_t, self.si, self.counts, self.saturated
        )


class ImuStream:
    """The simulated RM-G146 fed truth rows while the physics runs (module docstring).

    Args:
        t_s: (M,) the times the truth recorder will record (:func:`planned_times`).
        params: chip and driver parameters.
        rng: the run's IMU generator (``default_rng([seed, 1])``, as the offline path).

    Raises:
        InputError: the times are too short or not increasing.
    """

    def __init__(self, t_s: FloatArray, params: ImuParams, rng: np.random.Generator) -> None:
        self.plan = plan_imu(np.asarray(t_s, dtype=np.float64), params, rng)
        t = self.plan.t_s
        self._gyro = _ChipState(gyro_spec(params), self.plan.gyro, t, self.plan)
        self._accel = _ChipState(accel_spec(params), self.plan.accel, t, self.plan)
        # The magnetometer is not read by the estimators in the loop: the orientation rows
        # its samples interpolate between are kept as they pass, and its values made at the
        # end (:meth:`finish`), as :func:`sim.imu_mag.run_mag` makes them offline.
        self._mag_rows = (
            bracketing_rows(t, self.plan.mag.grid.t_s) if self.plan.mag is not None else None
        )
        self._mag_q = np.empty((0 if self._mag_rows is None else len(self._mag_rows), 4))
        self.rows_seen = 0
        self.reads_out = 0

    @property
    def n_reads(self) -> int:
        """Reads in the whole run."""
        return int(self.plan.t_read.shape[0])

    def push(
        self,
        gyro_s_rad_s: FloatArray,
        specific_force_s_mps2: FloatArray,
        q_ws: FloatArray,
        t_now_s: float,
    ) -> ImuReads:
        """Take the next truth rows and return the reads the driver has made by ``t_now_s``.

        Args:
            gyro_s_rad_s: (k, 3) true angular rate at the IMU, nominal sensor frame.
            specific_force_s_mps2: (k, 3) true specific force there.
            q_ws: (k, 4) the sensor frame's orientation in the world.
            t_now_s: the simulation clock after these rows (the next row's time).

        Raises:
            InputError: more rows than the plan has.
        """
        k = int(gyro_s_rad_s.shape[0])
        t = self.plan.t_s
        start, stop = self.rows_seen, self.rows_seen + k
        if stop > len(t):
            raise InputError(
                f"{stop} truth rows pushed, the stream was planned for {len(t)}",
                "ImuStream.push",
                "plan the stream with the run's number of physics steps",
            )
        self.rows_seen = stop
        self._gyro.advance(t, start, gyro_s_rad_s)
        self._accel.advance(t, start, specific_force_s_mps2)
        if self._mag_rows is not None:
            lo, hi = np.searchsorted(self._mag_rows, (start, stop))
            self._mag_q[lo:hi] = np.asarray(q_ws)[self._mag_rows[lo:hi] - start]
        return self._reads(t_now_s)

    def _reads(self, t_now_s: float) -> ImuReads:
        plan = self.plan
        g, a = self._gyro, self._accel
        end = min(
            int(np.searchsorted(g.plan.grid.index, g.done, side="left")),
            int(np.searchsorted(a.plan.grid.index, a.done, side="left")),
            int(np.searchsorted(plan.t_read, t_now_s, side="right")),
        )
        if self.rows_seen == len(plan.t_s):
            end = self.n_reads  # the run is over: every read has its samples
        end = max(end, self.reads_out)
        idx = np.arange(self.reads_out, end)
        self.reads_out = end
        lost = plan.dropped[idx]
        gyro = g.si[g.plan.grid.index[idx]]
        accel = a.si[a.plan.grid.index[idx]]
        gyro[lost] = np.nan
        accel[lost] = np.nan
        sat = (g.saturated[g.plan.grid.index[idx]] | a.saturated[a.plan.grid.index[idx]]) & ~lost
        return ImuReads(idx, plan.t_report[idx], plan.t_read[idx], gyro, accel, ~lost, sat)

    def finish(self) -> ImuSimResult:
        """The whole run as :func:`sim.imu.simulate_imu` returns it (after the last row).

        Raises:
            InputError: rows are still missing.
        """
        if self.rows_seen != len(self.plan.t_s):
            raise InputError(
                f"{self.rows_seen} of {len(self.plan.t_s)} truth rows pushed",
                "ImuStream.finish",
                "push every row of the run first",
            )
        mag = None
        plan = self.plan
        if plan.mag is not None and self._mag_rows is not None:
            q_actual = quat_mul(self._mag_q, plan.q_sn_sa)
            si, counts, over = mag_values(
                plan.mag, slice(None), plan.t_s[self._mag_rows], q_actual, plan.params,
                plan.hard_T, plan.soft,
            )  # fmt: skip
            mag = MagOutput(plan.mag.grid, si, counts, over)
        return assemble(self.plan, self._gyro.output(), self._accel.output(), mag)
