"""MoCap, truth and estimate channels -> series; per-channel statistics from stamps."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..types import ControlSeries, LegSensorSeries, MocapSeries, TruthSeries
from . import topics as T
from ._cdr import ENCAPSULATION, CdrReader, FixedLayout, stamp_to_ns
from ._decode import ChannelData, decode_fixed, decode_generic, msg_stamp_ns, stamps_ns
from ._layouts import odom_layout, pose_layout

__all__ = [
    "BlockColumns",
    "EstimateSeries",
    "block_rows",
    "is_block",
    "is_viewer_only",
    "read_blocks",
    "read_control",
    "read_leg_sensors",
    "read_estimate",
    "read_mocap",
    "read_truth",
    "stamp_stats",
]

FloatArray = NDArray[np.float64]
_WXYZ = [3, 0, 1, 2]  # ROS (x, y, z, w) -> (w, x, y, z)


@dataclass(frozen=True)
class EstimateSeries:
    """Estimator output read back from ``/estimate/<name>``.

    Attributes:
        t_s: (N,) times, s (nanosecond resolution).
        q: (N, 4) orientation of ``child_frame`` in the world, scalar first.
        p_w_m, v_w_mps: (N, 3) position and velocity in the world, or None.
        omega_rad_s: (N, 3) angular rate in the child frame, or None.
        child_frame: the frame described (``imu``, ``base_link``).
    """

    t_s: FloatArray
    q: FloatArray
    p_w_m: FloatArray | None = None
    v_w_mps: FloatArray | None = None
    omega_rad_s: FloatArray | None = None
    child_frame: str = T.FRAME_IMU

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def _xyz(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _wxyz(q: Any) -> list[float]:
    return [q.w, q.x, q.y, q.z]


def block_rows(data: bytes) -> tuple[list[str], NDArray[np.generic], list[str], FloatArray]:
    """Columns, widths, dtypes and the (rows, Σ widths) float64 data of one SeriesBlock."""
    r = CdrReader(data)
    r.header()
    r.string()
    cols = r.strings()
    wid = r.array("<u4")
    dts = r.strings()
    rows = r.u4()
    flat = r.array("<f8")
    return cols, wid, dts, flat.reshape(rows, int(np.sum(wid)))


def _column(block: FloatArray, dt: str) -> NDArray[np.generic]:
    return block != 0.0 if dt == "b1" else block.astype(np.dtype(dt))


class BlockColumns:
    """A SeriesBlock channel decoded message by message as its chunks are read, so the
    messages' bytes need not be kept: the columns named by ``keep`` (all when None, always
    ``t_s``) are copied out, the rest dropped. :meth:`columns` gives what
    :func:`read_blocks` gives for the kept columns (the same values).

    Memory: each kept column is one array the rows are copied into as they come, sized
    from ``messages`` (the channel's message count in the summary) times the first message's
    rows; pages never written cost no memory, so an overestimate (lost chunks, a short last
    block) is free. Without a count, or when a message holds more rows than the first, the
    array grows by doubling. Joining per-message parts at the end instead would hold the
    channel twice (the parts' freed memory stays with the process).
    """

    def __init__(
        self,
        topic: str,
        keep: frozenset[str] | Callable[[frozenset[str]], Iterable[str]] | None = None,
        messages: int = 0,
    ) -> None:
        self.topic = topic
        # ``keep`` may also be a function of the channel's column names (called once, on the
        # first message): e.g. fields wanted only when others are absent.
        self._keep_for = keep if callable(keep) else None
        self.keep: frozenset[str] | None = None if callable(keep) else keep
        self.messages = max(0, int(messages))
        self.first: tuple[list[str], NDArray[np.generic], list[str]] | None = None
        self.buffers: dict[str, NDArray[np.generic]] = {}
        self.rows = 0
        self.error: InputError | None = None

    def _reserve(self, rows: int) -> None:
        """Room for ``rows`` more rows in every kept column."""
        need = self.rows + rows
        have = min((len(b) for b in self.buffers.values()), default=0)
        if need <= have:
            return
        size = max(need, 2 * have, self.messages * rows)
        for name, buf in self.buffers.items():
            grown = np.empty((size, *buf.shape[1:]), dtype=buf.dtype)
            grown[: self.rows] = buf[: self.rows]
            self.buffers[name] = grown

    def add(self, data: bytes) -> None:
        """Decode one message (a block of rows)."""
        if self.error is not None:
            return
        cols, wid, dts, rows = block_rows(data)
        if self.first is None:
            self.first = (cols, wid, dts)
            if self._keep_for is not None:
                self.keep = frozenset(self._keep_for(frozenset(cols)))
            for name, w, dt in zip(cols, wid, dts, strict=True):
                if self.keep is None or name == "t_s" or name in self.keep:
                    self.buffers[name] = np.empty((0, int(w)), dtype=np.dtype(dt))
        elif (cols, dts) != self.first[::2] or not np.array_equal(wid, self.first[1]):
            self.error = InputError("block columns change inside the log", where=self.topic)
            return
        n = len(rows)
        self._reserve(n)
        c0 = 0
        for name, w in zip(cols, wid, strict=True):
            buf = self.buffers.get(name)
            if buf is not None:
                part = rows[:, c0 : c0 + int(w)]
                out = buf[self.rows : self.rows + n]
                if buf.dtype == np.bool_:
                    np.not_equal(part, 0.0, out=out)
                else:
                    np.copyto(out, part, casting="unsafe")
            c0 += int(w)
        self.rows += n

    def columns(self) -> dict[str, NDArray[np.generic]]:
        """The kept columns over the whole channel, (rows, width) each."""
        if self.error is not None:
            raise self.error
        return {name: buf[: self.rows] for name, buf in self.buffers.items()}


def read_blocks(chan: ChannelData) -> dict[str, NDArray[np.generic]]:
    """Columns of a SeriesBlock channel, (rows, width) each, in their stored dtype."""
    if isinstance(chan.blocks, BlockColumns):
        return chan.blocks.columns()
    first: tuple[list[str], NDArray[np.generic], list[str]] | None = None
    parts: list[FloatArray] = []
    for data in chan.data:
        cols, wid, dts, rows = block_rows(data)
        if first is None:
            first = (cols, wid, dts)
        elif cols != first[0] or dts != first[2] or not np.array_equal(wid, first[1]):
            raise InputError("block columns change inside the log", where=chan.topic)
        parts.append(rows)
    if first is None:
        return {}
    data_all = np.concatenate(parts, axis=0)
    out: dict[str, NDArray[np.generic]] = {}
    c0 = 0
    for name, w, dt in zip(first[0], first[1], first[2], strict=True):
        out[name] = _column(data_all[:, c0 : c0 + int(w)], dt)
        c0 += int(w)
    return out


def _pose_arrays(chan: ChannelData) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    arr = decode_fixed(chan, pose_layout)
    if arr is not None:
        return stamps_ns(arr), np.array(arr["position"]), np.array(arr["orientation"])[:, _WXYZ]
    msgs = decode_generic(chan)
    p = np.array([_xyz(m.pose.position) for m in msgs]).reshape(-1, 3)
    q = np.array([_wxyz(m.pose.orientation) for m in msgs]).reshape(-1, 4)
    return msg_stamp_ns(msgs), p, q


def read_mocap(
    pose_c: ChannelData | None, markers_c: ChannelData | None, exact_only: bool = False
) -> MocapSeries | None:
    """The MoCap from ``/mocap/markers`` (exact times, markers) or else ``/mocap/pose``.

    ``exact_only`` (trotlab logs, which always write the block channel): never fall back to
    the viewer copy's nanosecond stamps, e.g. when the blocks were lost to damage.
    """
    cols = read_blocks(markers_c) if markers_c is not None and markers_c.data else {}
    if "p_wm_m" in cols and "q_wm" in cols:
        # Our fast layout: exact times and pose in the block, the PoseStamped is for viewers.
        t_s = np.ascontiguousarray(cols["t_s"][:, 0])
        p = np.ascontiguousarray(cols["p_wm_m"])
        q = np.ascontiguousarray(cols["q_wm"])
    elif pose_c is not None and pose_c.data:
        t_ns, p, q = _pose_arrays(pose_c)
        t_s = t_ns * 1e-9
        if len(cols.get("t_s", ())) == len(t_s):
            t_s = np.ascontiguousarray(cols["t_s"][:, 0])
        elif exact_only:
            return None
        else:
            cols = {}
    else:
        return None
    markers = None
    mk = cols.get("markers_w_m")
    if mk is not None and mk.shape[1] > 0:
        markers = np.ascontiguousarray(mk.reshape(len(t_s), -1, 3))
    return MocapSeries(t_s=t_s, p_wm_m=p, q_wm=q, markers_w_m=markers)


def read_truth(block_c: ChannelData, meta: dict) -> TruthSeries:
    """The physics-rate truth from ``/truth/block`` (fields the reader was told not to keep
    are None: a partial truth, see :func:`~.reader.read_log`)."""
    out: dict[str, Any] = {}
    for name, block in read_blocks(block_c).items():
        out[name] = np.ascontiguousarray(block[:, 0] if name == "t_s" else block)
    keep = block_c.blocks.keep if isinstance(block_c.blocks, BlockColumns) else None
    if keep is not None:
        for name in dataclasses.fields(TruthSeries):
            if name.name not in keep and name.name not in out and name.name != "joint_names":
                out[name.name] = None
    joint_names = tuple(meta.get("truth", {}).get("joint_names", ()))
    return TruthSeries(joint_names=joint_names, **out)


def read_control(block_c: ChannelData, meta: dict) -> ControlSeries | None:
    """The controller's commands and CPG phase from ``/control/block`` (None if incomplete)."""
    cols = read_blocks(block_c)
    if not all(k in cols for k in ("t_s", "command_rad", "phase_rad", "amplitude")):
        return None
    names = tuple(meta.get("control", {}).get("servo_names", ()))
    if len(names) != cols["command_rad"].shape[1]:
        names = tuple(f"servo{i}" for i in range(cols["command_rad"].shape[1]))
    return ControlSeries(
        t_s=np.ascontiguousarray(cols["t_s"][:, 0]),
        command_rad=np.ascontiguousarray(cols["command_rad"]),
        phase_rad=np.ascontiguousarray(cols["phase_rad"]),
        amplitude=np.ascontiguousarray(cols["amplitude"]),
        servo_names=names,
    )


def read_leg_sensors(block_c: ChannelData, meta: dict) -> LegSensorSeries | None:
    """Measured joint angles and foot touch flags from ``/legs/block`` (None if incomplete)."""
    cols = read_blocks(block_c)
    if "t_s" not in cols or not ({"joint_pos_rad", "touch"} & set(cols)):
        return None
    names = meta.get("legs", {})
    q, touch = cols.get("joint_pos_rad"), cols.get("touch")
    joints = tuple(names.get("joint_names", ()))
    legs = tuple(names.get("leg_names", ()))
    if q is not None and len(joints) != q.shape[1]:
        joints = tuple(f"joint{i}" for i in range(q.shape[1]))
    if touch is not None and len(legs) != touch.shape[1]:
        legs = tuple(f"leg{i}" for i in range(touch.shape[1]))
    return LegSensorSeries(
        t_s=np.ascontiguousarray(cols["t_s"][:, 0]),
        joint_pos_rad=None if q is None else np.ascontiguousarray(q),
        touch=None if touch is None else np.ascontiguousarray(touch),
        joint_names=joints if q is not None else (),
        leg_names=legs if touch is not None else (),
    )


def _odom_generic(msgs: list[Any]) -> tuple[FloatArray, ...]:
    q = np.array([_wxyz(m.pose.pose.orientation) for m in msgs]).reshape(-1, 4)
    p = np.array([_xyz(m.pose.pose.position) for m in msgs]).reshape(-1, 3)
    v = np.array([_xyz(m.twist.twist.linear) for m in msgs]).reshape(-1, 3)
    w = np.array([_xyz(m.twist.twist.angular) for m in msgs]).reshape(-1, 3)
    return q, p, v, w


def read_estimate(chan: ChannelData, fields: dict | None, ours: bool = False) -> EstimateSeries:
    """An ``/estimate/<name>`` Odometry channel as an :class:`EstimateSeries`.

    ``fields``: which quantities the writer provided (its channel metadata). Without it, a
    foreign Odometry provides all of them; a trotlab log whose metadata was lost keeps only
    the orientation (the others may be zeros that were never data).
    """
    if fields is None:
        fields = dict.fromkeys(("has_p", "has_v", "has_omega"), not ours)

    def make(frame: str) -> FixedLayout:
        child = CdrReader(chan.data[0])
        child.header()
        return odom_layout(frame, child.string())

    arr = decode_fixed(chan, make)
    if arr is not None:
        t_ns = stamps_ns(arr)
        q = np.array(arr["orientation"])[:, _WXYZ]
        p, v, w = np.array(arr["position"]), np.array(arr["linear"]), np.array(arr["angular"])
        r = CdrReader(chan.data[0])
        r.header()
        child_frame = r.string()
    else:
        msgs = decode_generic(chan)
        t_ns = msg_stamp_ns(msgs)
        q, p, v, w = _odom_generic(msgs)
        child_frame = msgs[0].child_frame_id if msgs else ""
    return EstimateSeries(
        t_s=t_ns * 1e-9,
        q=q,
        p_w_m=p if fields.get("has_p", True) else None,
        v_w_mps=v if fields.get("has_v", True) else None,
        omega_rad_s=w if fields.get("has_omega", True) else None,
        child_frame=child_frame,
    )


def stamp_stats(chan: ChannelData) -> tuple[float, float, float]:
    """Median rate (Hz), first and last stamp (s) of a channel's header stamps (NaN if the
    messages have no CDR header)."""
    nan = float("nan")
    if not chan.data or any(d[:2] != ENCAPSULATION[:2] or len(d) < 12 for d in chan.data):
        return nan, nan, nan
    stamps = np.frombuffer(
        b"".join([d[4:12] for d in chan.data]), dtype=[("sec", "<i4"), ("nanosec", "<u4")]
    )
    t = stamp_to_ns(stamps["sec"], stamps["nanosec"]) * 1e-9
    dt = np.diff(t)
    med = float(np.median(dt)) if len(dt) else 0.0
    return (1.0 / med if med > 0.0 else nan), float(t[0]), float(t[-1])


def is_block(chan: ChannelData) -> bool:
    """A SeriesBlock channel (rates are those of its rows, not of its messages)."""
    return chan.datatype == "trotlab_msgs/msg/SeriesBlock"


def is_viewer_only(topic: str, topics: set[str]) -> bool:
    """Standard channels that duplicate a fast-layout channel of our own logs."""
    if topic == T.MOCAP_POSE:
        return T.MOCAP_MARKERS in topics
    if topic == T.TRUTH_ODOM:
        return T.TRUTH_BLOCK in topics
    return False
