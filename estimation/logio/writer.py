"""MCAP log writer: streaming (sample by sample, for the live recorder) and batch helpers.

One file per run, ROS 2 profile, CDR messages (topics in :mod:`.topics`, schemas in
:mod:`.msgdefs`). Per-sample standard messages are encoded by the vectorised fixed layouts
of :mod:`._layouts` (byte-identical to ``mcap_ros2``'s encoder, see the tests); the
encoding itself lives in :mod:`._encode`, the file handling (``.partial`` until a clean
close, what an interruption leaves) in :mod:`._logfile`.

Exact round trip: every float64 array comes back bit for bit. Message stamps are integer
nanoseconds, so the project channels carry the exact float64 time beside them
(``ImuRaw.t_s`` for the IMU, the ``t_s`` column of the ``/mocap/markers`` and
``/truth/block`` SeriesBlocks); estimator outputs (standard Odometry only) come back to
the nanosecond. The IMU channels are written by :class:`._write_imu.ImuWriter`, the base
of :class:`LogWriter`.

Ground truth at physics rate goes to ``/truth/block`` (``SeriesBlock``: many rows per
message, the fast layout) and, decimated to ``truth_odom_rate_hz``, to the standard
``/truth/odom`` for viewers; ``truth_odom_rate_hz=None`` writes every physics step as
Odometry too (``trotlab bench log`` measures both).

Speed: per-sample channels go to the file as whole blocks of MCAP message records
(:class:`._mcapfast.BlockWriter`, byte-identical to the ``mcap`` writer's per-message path);
chunks holding only the float64 block channels (``/truth/block``, ``/mocap/markers``) are
stored uncompressed, the others use lz4.

Same input, same bytes: two runs that write the same series and metadata produce identical
files (metadata JSON has sorted keys; no times of day, no random ids).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..types import (
    ControlSeries,
    ImuRawSeries,
    ImuSeries,
    LegSensorSeries,
    MocapSeries,
    TruthSeries,
    slice_series,
)
from . import _encode as E
from . import topics as T
from ._cdr import seconds_to_ns
from ._layouts import joint_state_layout
from ._versions import package_versions
from ._write_imu import ImuWriter

__all__ = ["LogWriter", "package_versions", "write_log"]

_MOCAP_PART_FRAMES = 25_000  # MoCap frames encoded at a time (rounded to whole blocks)


class LogWriter(ImuWriter):
    """Writes one MCAP log; use as a context manager (see :mod:`._logfile` for what an
    error or a signal inside the ``with`` leaves).

    Args:
        path: final file name (``.mcap``); written as ``<path>.partial`` until closed.
        metadata: run metadata (scenario, seed, parameters); stored as JSON in the
            ``trotlab.run`` record together with package versions.
        live: streaming recorder mode (small chunks, flushed every second).
        truth_odom_rate_hz: rate of the standard ``/truth/odom`` copy of the truth, Hz;
            None = every truth sample.
        truth_block_rows: rows per ``/truth/block`` message.
        mocap_block_rows: MoCap frames per ``/mocap/markers`` message.
        imu_frame: ``frame_id`` of the IMU messages.
        compression: ``"lz4"``, ``"zstd"`` or ``"none"``.
        input_incomplete: what was missing from the input this log is made from (one line),
            or None; the log is then marked incomplete as well.

    Raises:
        InputError: the file cannot be created, or ``<path>.partial`` exists.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        metadata: Mapping[str, Any] | None = None,
        live: bool = False,
        truth_odom_rate_hz: float | None = 50.0,
        truth_block_rows: int = 1000,
        mocap_block_rows: int = 250,
        imu_frame: str = T.FRAME_IMU,
        compression: str = "lz4",
        input_incomplete: str | None = None,
    ) -> None:
        self.truth_odom_rate_hz = truth_odom_rate_hz
        self.truth_block_rows = int(truth_block_rows)
        self.mocap_block_rows = int(mocap_block_rows)
        self._truth_rows: list[NDArray[np.float64]] = []
        self._mocap_rows: list[NDArray[np.float64]] = []
        self._mocap_spec: E.ColumnSpec | None = None
        self._truth_spec: E.ColumnSpec | None = None
        self._truth_last_odom_t = -math.inf
        run = dict(metadata or {})
        if "versions" not in run:
            run["versions"] = package_versions()
        super().__init__(
            path,
            imu_frame=imu_frame,
            run_metadata=run,
            live=live,
            compression=compression,
            input_incomplete=input_incomplete,
        )

    def _flush_buffers(self) -> None:
        """Write what streaming calls left buffered: the pending raw sample, block rows."""
        self._flush_pending_raw()
        self._flush_truth_rows()
        self._flush_mocap_rows()

    def __enter__(self) -> LogWriter:
        return self

    # ------------------------------------------------------------------ MoCap
    def write_mocap_series(self, mocap: MocapSeries) -> None:
        """Write all MoCap frames: PoseStamped plus exact times and markers.

        Encoded :data:`_MOCAP_PART_FRAMES` frames at a time (the same messages in the same
        order: every pose, then the marker blocks), so a long recording costs no whole-run
        message tables.
        """
        self._check_open()
        mocap.validate("write_mocap_series")
        n = len(mocap)
        step = max(1, _MOCAP_PART_FRAMES // self.mocap_block_rows) * self.mocap_block_rows
        parts = [slice(i0, min(n, i0 + step)) for i0 in range(0, n, step)] or [slice(0, 0)]
        spec, _ = E.mocap_block_rows(slice_series(mocap, slice(0, 1)))
        if self._mocap_spec is not None and self._mocap_spec != spec:
            raise InputError("MoCap marker count changed during the log", where="write_mocap")
        self._mocap_spec = spec
        self._set_channel_meta("mocap", {"has_markers": mocap.markers_w_m is not None})
        for part in parts:
            piece = slice_series(mocap, part)
            t_ns = seconds_to_ns(piece.t_s)
            rec = E.pose_records(piece, t_ns)
            self._emit(T.MOCAP_POSE, T.TOPIC_TYPES[T.MOCAP_POSE], t_ns, rec.tobytes())
        if self._mocap_rows or n < self.mocap_block_rows:
            self._mocap_rows.extend(E.mocap_block_rows(mocap)[1])
            if len(self._mocap_rows) >= self.mocap_block_rows:
                self._flush_mocap_rows()
            return
        for part in parts:
            rows = E.mocap_block_rows(slice_series(mocap, part))[1]
            for i0 in range(0, len(rows), self.mocap_block_rows):
                block = rows[i0 : i0 + self.mocap_block_rows]
                self._write_block(T.MOCAP_MARKERS, "mocap", T.FRAME_MOCAP, spec, block)

    def write_mocap(
        self,
        t_s: float,
        p_wm_m: ArrayLike,
        q_wm: ArrayLike,
        markers_w_m: ArrayLike | None = None,
    ) -> None:
        """Write one MoCap frame (position m, orientation scalar first, markers (K, 3) m)."""
        markers = None if markers_w_m is None else np.asarray(markers_w_m, float)[None]
        self.write_mocap_series(
            MocapSeries(
                t_s=np.array([float(t_s)]),
                p_wm_m=np.asarray(p_wm_m, dtype=np.float64).reshape(1, 3),
                q_wm=np.asarray(q_wm, dtype=np.float64).reshape(1, 4),
                markers_w_m=markers,
            )
        )

    def _flush_mocap_rows(self) -> None:
        if self._mocap_rows and self._mocap_spec is not None:
            rows = np.stack(self._mocap_rows)
            self._mocap_rows = []
            self._write_block(T.MOCAP_MARKERS, "mocap", T.FRAME_MOCAP, self._mocap_spec, rows)

    # ------------------------------------------------------------------ truth
    def write_truth_series(self, truth: TruthSeries) -> None:
        """Write the whole truth: the block channel at full rate, Odometry decimated."""
        self._check_open()
        truth.validate("write_truth_series")
        spec, data = E.truth_table(truth)
        self._set_truth_spec(spec, truth.joint_names)
        rows = self.truth_block_rows
        for i0 in range(0, len(truth), rows):
            self._write_truth_block(data[i0 : i0 + rows])
        self._write_truth_odom(truth, E.truth_odom_index(truth.t_s, self.truth_odom_rate_hz))

    def write_truth_blocks(self, blocks: Callable[[], Iterable[TruthSeries]]) -> None:
        """Write a truth that comes as consecutive blocks of rows, holding one block at a
        time: the same messages, hence the same bytes, as :meth:`write_truth_series` of the
        whole truth.

        Args:
            blocks: gives a fresh iterator over the blocks each time it is called; it is
                called twice (the ``/truth/block`` rows, then the ``/truth/odom`` rows, which
                follow all of them in the file).
        """
        self._check_open()
        rows = self.truth_block_rows
        carry: NDArray[np.float64] | None = None
        times: list[NDArray[np.float64]] = []
        for block in blocks():
            block.validate("write_truth_blocks")
            spec, data = E.truth_table(block)
            if not times:
                self._set_truth_spec(spec, block.joint_names)
            elif spec != self._truth_spec:
                raise InputError("truth columns changed between blocks", where="write_truth")
            times.append(block.t_s.copy())
            if carry is not None:
                data = np.concatenate([carry, data])
            whole = len(data) - len(data) % rows
            for i0 in range(0, whole, rows):
                self._write_truth_block(data[i0 : i0 + rows])
            carry = data[whole:].copy() if whole < len(data) else None
        if carry is not None:
            self._write_truth_block(carry)
        if not times:
            return
        t_all = np.concatenate(times)
        idx = E.truth_odom_index(t_all, self.truth_odom_rate_hz)
        del t_all, times
        i0 = 0
        for block in blocks():
            n = len(block)
            lo, hi = np.searchsorted(idx, [i0, i0 + n])
            if hi > lo:
                self._write_truth_odom(block, idx[lo:hi] - i0)
            i0 += n

    def _set_truth_spec(self, spec: E.ColumnSpec, joint_names: tuple[str, ...]) -> None:
        if self._truth_spec is not None and self._truth_spec != spec:
            raise InputError("truth columns changed during the log", where="write_truth")
        self._truth_spec = spec
        self._set_channel_meta("truth", {"joint_names": list(joint_names)})

    def _write_truth_block(self, rows: NDArray[np.float64]) -> None:
        assert self._truth_spec is not None
        self._write_block(T.TRUTH_BLOCK, "truth", T.FRAME_WORLD, self._truth_spec, rows)

    def _write_block(
        self, topic: str, series: str, frame: str, spec: E.ColumnSpec, rows: NDArray[np.float64]
    ) -> None:
        """One SeriesBlock message; column 0 must be ``t_s`` (its first value = stamp)."""
        stamp = int(seconds_to_ns(rows[:1, 0])[0])
        data = np.ascontiguousarray(rows, dtype="<f8")
        head = E.series_block_head(stamp, frame, series, tuple(spec), len(rows), data.size)
        # The float64 rows go to the file from their own buffer (no copy into the message).
        self._emit_one(
            topic, "trotlab_msgs/msg/SeriesBlock", stamp, [head, memoryview(data).cast("B")]
        )

    def _write_truth_odom(self, truth: TruthSeries, idx: NDArray[np.intp]) -> None:
        t_ns = seconds_to_ns(truth.t_s[idx])
        rec = E.truth_odom_records(truth, idx, t_ns)
        self._emit(T.TRUTH_ODOM, T.TOPIC_TYPES[T.TRUTH_ODOM], t_ns, rec.tobytes())

    def write_truth(self, t_s: float, **fields: ArrayLike) -> None:
        """Write one truth row (fields of :class:`TruthSeries`, e.g. ``q_wb=...``).

        Rows are buffered into ``/truth/block`` messages of ``truth_block_rows``.
        """
        self._check_open()
        values: dict[str, Any] = {"t_s": np.array([float(t_s)])}
        joint_names = tuple(fields.pop("joint_names", ()))  # type: ignore[arg-type]
        values.update({k: np.asarray(v)[None] for k, v in fields.items()})
        missing = [r for r in E.TRUTH_REQUIRED if r not in values]
        if missing:
            raise InputError(f"truth row lacks {missing}", where="write_truth")
        truth = TruthSeries(joint_names=joint_names, **values)
        spec, row = E.truth_table(truth)
        if self._truth_spec is None:
            self._set_truth_spec(spec, joint_names)
        elif spec != self._truth_spec:
            raise InputError("truth columns changed during the log", where="write_truth")
        self._truth_rows.append(row[0])
        if len(self._truth_rows) >= self.truth_block_rows:
            self._flush_truth_rows()
        rate = self.truth_odom_rate_hz
        if rate is None or t_s - self._truth_last_odom_t >= 1.0 / rate - 1e-9:
            self._write_truth_odom(truth, np.arange(1))
            self._truth_last_odom_t = float(t_s)

    def _flush_truth_rows(self) -> None:
        if self._truth_rows:
            rows = np.stack(self._truth_rows)
            self._truth_rows = []
            self._write_truth_block(rows)

    # ------------------------------------------------------------------ control
    def write_control_series(self, control: ControlSeries) -> None:
        """Write the controller's commands and CPG phase (``/control/block``, exact rows), and
        the commands as ``sensor_msgs/JointState`` (``/control/joint_commands``)."""
        self._check_open()
        control.validate("write_control_series")
        legs = control.phase_rad.shape[1]
        spec: E.ColumnSpec = [
            ("t_s", 1, "f8"),
            ("command_rad", len(control.servo_names), "f8"),
            ("phase_rad", legs, "f8"),
            ("amplitude", legs, "f8"),
        ]
        rows = np.concatenate(
            [control.t_s[:, None], control.command_rad, control.phase_rad, control.amplitude], 1
        )
        self._set_channel_meta("control", {"servo_names": list(control.servo_names)})
        for i0 in range(0, len(control), self.truth_block_rows):
            self._write_block(
                T.CONTROL_BLOCK,
                "control",
                T.FRAME_BODY,
                spec,
                rows[i0 : i0 + self.truth_block_rows],
            )
        # The commanded positions also as standard messages, one per frame, for viewers.
        layout = joint_state_layout(T.FRAME_BODY, tuple(control.servo_names))
        t_ns = seconds_to_ns(control.t_s)
        rec = layout.empty(len(control), t_ns)
        rec["position"] = control.command_rad
        self._emit(T.CONTROL_JOINTS, T.TOPIC_TYPES[T.CONTROL_JOINTS], t_ns, rec.tobytes())

    def write_leg_sensors(self, legs: LegSensorSeries) -> None:
        """Write measured joint angles and foot touch flags (``/legs/block``, exact rows; only
        the columns the series has)."""
        self._check_open()
        legs.validate("write_leg_sensors")
        spec: E.ColumnSpec = [("t_s", 1, "f8")]
        cols = [legs.t_s[:, None]]
        if legs.joint_pos_rad is not None:
            spec.append(("joint_pos_rad", len(legs.joint_names), "f8"))
            cols.append(legs.joint_pos_rad)
        if legs.touch is not None:
            spec.append(("touch", len(legs.leg_names), "f8"))
            cols.append(legs.touch)
        rows = np.concatenate(cols, 1)
        names = {"joint_names": list(legs.joint_names), "leg_names": list(legs.leg_names)}
        self._set_channel_meta("legs", names)
        for i0 in range(0, len(legs), self.truth_block_rows):
            self._write_block(
                T.LEGS_BLOCK, "legs", T.FRAME_BODY, spec, rows[i0 : i0 + self.truth_block_rows]
            )

    # ------------------------------------------------------------------ estimates
    def write_estimate_series(
        self,
        name: str,
        t_s: ArrayLike,
        q: ArrayLike,
        p_w_m: ArrayLike | None = None,
        v_w_mps: ArrayLike | None = None,
        omega_rad_s: ArrayLike | None = None,
        *,
        child_frame: str = T.FRAME_IMU,
    ) -> None:
        """Write an estimator's output as ``/estimate/<name>`` Odometry (times to the ns).

        Args:
            name: estimator name (letters, digits, ``_``).
            t_s: (N,) times, s.
            q: (N, 4) orientation of ``child_frame`` in the world, scalar first.
            p_w_m, v_w_mps: (N, 3) position and velocity in the world (zeros if None).
            omega_rad_s: (N, 3) angular rate in the child frame (zeros if None).
            child_frame: frame the estimate describes (``imu`` or ``base_link``).
        """
        self._check_open()
        E.check_estimate_name(name)
        t_ns = seconds_to_ns(np.asarray(t_s, dtype=np.float64).reshape(-1))
        rec = E.estimate_records(t_ns, q, p_w_m, v_w_mps, omega_rad_s, child_frame)
        est = dict(self._channel_meta.get("estimates", {}))
        fields = {
            "child_frame": child_frame,
            "has_p": p_w_m is not None,
            "has_v": v_w_mps is not None,
            "has_omega": omega_rad_s is not None,
        }
        if est.get(name) != fields:
            est[name] = fields
            self._set_channel_meta("estimates", est)  # before the data it describes
        self._emit(T.estimate_topic(name), "nav_msgs/msg/Odometry", t_ns, rec.tobytes())

    def write_estimate(
        self,
        name: str,
        t_s: float,
        q: ArrayLike,
        p_w_m: ArrayLike | None = None,
        v_w_mps: ArrayLike | None = None,
        omega_rad_s: ArrayLike | None = None,
        *,
        child_frame: str = T.FRAME_IMU,
    ) -> None:
        """Write one estimator output (see :meth:`write_estimate_series`)."""

        def one(x: ArrayLike | None, k: int) -> NDArray[np.float64] | None:
            return None if x is None else np.asarray(x, dtype=np.float64).reshape(1, k)

        self.write_estimate_series(
            name,
            [t_s],
            one(q, 4),
            one(p_w_m, 3),
            one(v_w_mps, 3),
            one(omega_rad_s, 3),
            child_frame=child_frame,
        )


def write_log(
    path: str | Path,
    *,
    imu: ImuSeries | None = None,
    raw: ImuRawSeries | None = None,
    mocap: MocapSeries | None = None,
    truth: TruthSeries | None = None,
    control: ControlSeries | None = None,
    legs: LegSensorSeries | None = None,
    estimates: Mapping[str, Mapping[str, Any]] | None = None,
    metadata: Mapping[str, Any] | None = None,
    truth_odom_rate_hz: float | None = 50.0,
    input_incomplete: str | None = None,
    truth_blocks: Callable[[], Iterable[TruthSeries]] | None = None,
) -> Path:
    """Batch helper: write whole series to one log (see :class:`LogWriter`).

    ``truth_blocks`` (instead of ``truth``): the truth as consecutive blocks, written with
    :meth:`LogWriter.write_truth_blocks` (the same bytes, one block in memory at a time).

    ``estimates`` maps a name to keyword arguments of
    :meth:`LogWriter.write_estimate_series` (``t_s``, ``q``, optional ``p_w_m``, ...);
    ``input_incomplete`` marks the log as made from an incomplete input (what was missing).
    """
    with LogWriter(
        path,
        metadata=metadata,
        truth_odom_rate_hz=truth_odom_rate_hz,
        input_incomplete=input_incomplete,
    ) as w:
        if imu is not None:
            w.write_imu_series(imu, raw)
        if mocap is not None:
            w.write_mocap_series(mocap)
        if truth is not None:
            w.write_truth_series(truth)
        elif truth_blocks is not None:
            w.write_truth_blocks(truth_blocks)
        if control is not None:
            w.write_control_series(control)
        if legs is not None:
            w.write_leg_sensors(legs)
        for name, kwargs in (estimates or {}).items():
            w.write_estimate_series(name, **kwargs)
    return Path(path)
