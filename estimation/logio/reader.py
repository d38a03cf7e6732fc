"""The one reader that turns an MCAP log into numpy arrays per channel.

``read_log(path)`` returns a :class:`Log` with ``imu`` (:class:`ImuSeries`), ``raw``
(:class:`ImuRawSeries`), ``mocap`` (:class:`MocapSeries`), ``truth`` (:class:`TruthSeries`),
``control`` (:class:`ControlSeries`), ``legs`` (:class:`LegSensorSeries`: joint encoders and
foot touch sensors, when the robot has them), ``estimates[name]`` (:class:`EstimateSeries`),
``metadata``, per-channel statistics and ``health`` (:class:`~.health.LogHealth`: what is
missing or damaged). Logs written by :mod:`.writer` come back bit for bit. Generic ROS 2 bags
work too: the first ``sensor_msgs/msg/Imu`` channel (or the one named by ``imu_topic``) becomes
``log.imu``, and ``MagneticField``/``Temperature`` channels with the same ``frame_id`` join it
when they have the same stamps.

The file is read chunk by chunk (:mod:`._scan`): every chunk's CRC is checked and a damaged
chunk costs only its own messages; without a usable summary (a ``.partial`` left by a
crashed recorder, a cut copy) the records are read front to back up to the last one that is
whole. A *damaged* log (bytes that are not what the writer wrote: a bad chunk CRC, a broken
LZ4 frame, damaged metadata) is refused with one line saying what is damaged, unless
``allow_damaged=True``; an *unfinished* one (a ``.partial``, a file cut short, a writer that
stopped early) reads as far as it goes. Either way ``log.health`` says what is missing, and
:func:`~.health.require_complete` is the stricter check commands apply to their inputs.
Messages with the fixed layouts of the writer decode with one ``np.frombuffer`` per
channel; anything else falls back to ``mcap_ros2``'s decoder.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..errors import InputError
from ..types import (
    ControlSeries,
    ImuRawSeries,
    ImuSeries,
    LegSensorSeries,
    MocapSeries,
    TruthSeries,
)
from . import topics as T
from ._decode import ChannelData, frame_of
from ._decode_imu import read_imu
from ._decode_series import (
    BlockColumns,
    EstimateSeries,
    is_block,
    is_viewer_only,
    read_blocks,
    read_control,
    read_estimate,
    read_leg_sensors,
    read_mocap,
    read_truth,
    stamp_stats,
)
from ._facts import OnChunk, ScanFacts
from ._records import ChunkContent, Damaged, chunk_head, chunk_records, split_chunk
from ._scan import scan_file
from ._summary import read_summary
from .health import LogHealth, RunAndHealth, assess, require_undamaged

__all__ = ["ChannelInfo", "EstimateSeries", "Log", "open_scan", "read_log", "read_truth_blocks"]


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log: topic, message type, messages read, and rate from its stamps."""

    topic: str
    datatype: str
    count: int
    rate_hz: float
    t0_s: float
    t1_s: float


@dataclass
class Log(RunAndHealth):
    """A log as arrays. Absent channels are None (estimates: empty dict)."""

    path: Path
    imu: ImuSeries | None = None
    raw: ImuRawSeries | None = None
    mocap: MocapSeries | None = None
    truth: TruthSeries | None = None
    control: ControlSeries | None = None
    legs: LegSensorSeries | None = None
    estimates: dict[str, EstimateSeries] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    profile: str = ""
    health: LogHealth = field(default_factory=LogHealth)


def _scan_path(f: IO[bytes], path: Path, on_chunk: OnChunk, skip: Any) -> ScanFacts:
    try:
        facts = scan_file(f, os.fstat(f.fileno()).st_size, on_chunk, skip)
    except Damaged as exc:
        raise InputError(f"not a readable MCAP file ({exc})", where=str(path)) from None
    found = facts.channels or facts.metadata or facts.read_counts
    if not found and (facts.unreadable or facts.summary is None):
        why = facts.unreadable[0].reason if facts.unreadable else facts.summary_problem
        raise InputError(f"not a readable MCAP file ({why})", where=str(path))
    return facts


def open_scan(path: str | Path, on_chunk: OnChunk, skip: Any = lambda topics: set()) -> ScanFacts:
    """Scan the MCAP file ``path`` chunk by chunk (see :func:`._scan.scan_file`).

    Raises:
        InputError: missing, unreadable or not an MCAP file.
    """
    path = Path(path)
    if not path.is_file():
        what = "is a folder, not a log file" if path.is_dir() else "log file not found"
        raise InputError(what, where=str(path), fix="check the path")
    try:
        with open(path, "rb") as f:
            return _scan_path(f, path, on_chunk, skip)
    except PermissionError:
        raise InputError("cannot read log (permission denied)", where=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read log ({exc.strerror})", where=str(path)) from None


def read_log(
    path: str | Path,
    *,
    imu_topic: str | None = None,
    all_channels: bool = False,
    allow_damaged: bool = False,
    truth_fields: tuple[str, ...] | Callable[[frozenset[str]], Iterable[str]] | None = None,
    skip_topics: Callable[[set[str]], set[str]] | None = None,
) -> Log:
    """Read a log (ours or a generic ROS 2 MCAP bag) into arrays.

    Args:
        path: ``.mcap`` file (also a ``.partial`` left by an interrupted writer).
        imu_topic: topic to use as ``log.imu`` (default ``/imu/data_raw``, else the first
            ``sensor_msgs/msg/Imu`` channel).
        all_channels: also decode the viewer-only copies (``/mocap/pose``, ``/truth/odom``)
            so every entry of ``log.channels`` has a measured rate; by default their chunks
            are only checked and counted (they hold nothing the arrays need).
        allow_damaged: return what could be read from a damaged log (``log.health`` says
            what was lost) instead of refusing it.
        truth_fields: the :class:`TruthSeries` fields to keep (``t_s`` always); the others
            are None in ``log.truth`` (a partial truth, for a caller that reads only these:
            a 1 h log's whole truth is 1.6 GB). None = every field. Or a function of the
            truth channel's column names that returns the fields to keep.
        skip_topics: given the topics of the log's (intact) summary, those whose messages
            are not decoded either (checked and counted like the viewer copies; their
            series are None), e.g. the MoCap when the truth is the reference.

    The SeriesBlock channels (``/truth/block``, ``/mocap/markers``) are decoded chunk by
    chunk as they are read, so their bytes are never held all at once.

    Raises:
        InputError: missing/unreadable file, not an MCAP file, or (unless
            ``allow_damaged``) a damaged log, with what is damaged.
    """
    path = Path(path)
    payloads: dict[int, list[bytes]] = {}
    blocks: dict[int, BlockColumns] = {}
    keep = {
        T.TRUTH_BLOCK: truth_fields
        if truth_fields is None or callable(truth_fields)
        else frozenset(truth_fields)
    }

    def on_chunk(content: ChunkContent, facts: ScanFacts) -> None:
        for cid, data in content.payloads.items():
            chan = facts.channels.get(cid)
            topic = chan.topic if chan is not None else ""
            if topic not in _DECODED_AS_READ or not data:
                payloads.setdefault(cid, []).extend(data)
                continue
            acc = blocks.get(cid)
            if acc is None:
                st = facts.summary.statistics if facts.summary is not None else None
                count = st.channel_message_counts.get(cid, 0) if st is not None else 0
                acc = blocks[cid] = BlockColumns(topic, keep.get(topic), count)
                payloads[cid] = [data[0]]
            for message in data:
                acc.add(message)

    def skip(topics: set[str]) -> set[str]:
        extra = skip_topics(topics) if skip_topics is not None else set()
        if all_channels:
            return set(extra)
        return {t for t in topics if is_viewer_only(t, topics)} | set(extra)

    facts = open_scan(path, on_chunk, skip)
    log = Log(path=path, metadata=facts.metadata, profile=facts.profile)
    log.health = assess(facts, path)
    require_undamaged(log.health, where=str(path), allow_damaged=allow_damaged)
    chans = _channel_data(facts, payloads, blocks)
    _fill(log, facts, chans, imu_topic, skip({c.topic for c in facts.channels.values()}))
    return log


def read_truth_blocks(path: str | Path, joint_names: tuple[str, ...]) -> Iterator[TruthSeries]:
    """The ``/truth/block`` messages of a complete log one at a time, each as the
    :class:`TruthSeries` of its rows (what :func:`read_log` returns, a message at a time):
    for copying a truth into another log without holding it (``trotlab estimate``).

    Only the chunks the summary lists as holding truth are read, their CRCs checked.

    Raises:
        InputError: the log has no intact summary, or a truth chunk is damaged (read it
            with :func:`read_log`, which recovers what it can).
    """
    path = Path(path)
    meta = {"truth": {"joint_names": list(joint_names)}}
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        summary, problem, _ = read_summary(f, size, require_crc=False)
        if summary is None:
            raise InputError(f"no intact summary ({problem})", where=str(path))
        cids = {cid for cid, c in summary.channels.items() if c.topic == T.TRUTH_BLOCK}
        chunks = [c for c in summary.chunk_indexes if cids & c.message_index_offsets.keys()]
        for ci in sorted(chunks, key=lambda c: c.chunk_start_offset):
            try:
                head = chunk_head(f, ci.chunk_start_offset, summary.start)
                content = split_chunk(chunk_records(f, head, require_crc=False), cids)
            except Damaged as exc:
                raise InputError(f"truth chunk damaged ({exc})", where=str(path)) from None
            for cid in sorted(content.payloads):
                for data in content.payloads[cid]:
                    acc = BlockColumns(T.TRUTH_BLOCK)
                    acc.add(data)
                    chan = ChannelData(T.TRUTH_BLOCK, _SERIES_BLOCK, None, [data], acc)
                    yield read_truth(chan, meta)


_SERIES_BLOCK = "trotlab_msgs/msg/SeriesBlock"
# Block channels decoded chunk by chunk (the reader knows their columns).
_DECODED_AS_READ = frozenset({T.TRUTH_BLOCK, T.MOCAP_MARKERS})


def _channel_data(
    facts: ScanFacts, payloads: dict[int, list[bytes]], blocks: dict[int, BlockColumns]
) -> dict[int, ChannelData]:
    out = {}
    for cid, c in facts.channels.items():
        schema = facts.schemas.get(c.schema_id)
        name = schema.name if schema else ""
        acc = blocks.get(cid) if name == _SERIES_BLOCK else None
        out[cid] = ChannelData(c.topic, name, schema, payloads.get(cid, []), acc)
    return out


def _channel_meta(metadata: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in metadata.items():
        if name.startswith(T.METADATA_CHANNELS + ".") and isinstance(value, dict):
            extra = value.get("value")
            if isinstance(extra, dict):
                out[name[len(T.METADATA_CHANNELS) + 1 :]] = extra
    return out


def _fill(
    log: Log,
    facts: ScanFacts,
    chans: dict[int, ChannelData],
    imu_topic: str | None,
    skipped: set[str],
) -> None:
    by_topic = {c.topic: c for c in chans.values()}
    meta = _channel_meta(facts.metadata)
    _read_imu_channels(log, chans, by_topic, imu_topic, meta, facts.written_by_trotlab)
    exact = facts.written_by_trotlab
    log.mocap = read_mocap(by_topic.get(T.MOCAP_POSE), by_topic.get(T.MOCAP_MARKERS), exact)
    block_c = by_topic.get(T.TRUTH_BLOCK)
    if block_c is not None and block_c.data:
        log.truth = read_truth(block_c, meta)
    control_c = by_topic.get(T.CONTROL_BLOCK)
    if control_c is not None and control_c.data:
        log.control = read_control(control_c, meta)
    legs_c = by_topic.get(T.LEGS_BLOCK)
    if legs_c is not None and legs_c.data:
        log.legs = read_leg_sensors(legs_c, meta)
    est_meta = meta.get("estimates", {}) or {}
    for topic, c in by_topic.items():
        if topic.startswith(T.ESTIMATE_PREFIX) and c.data:
            name = topic[len(T.ESTIMATE_PREFIX) :]
            log.estimates[name] = read_estimate(c, est_meta.get(name), exact)
    log.channels = _channel_infos(log, chans, facts, skipped)


def _read_imu_channels(
    log: Log,
    chans: dict[int, ChannelData],
    by_topic: dict[str, ChannelData],
    imu_topic: str | None,
    meta: dict[str, Any],
    ours: bool,
) -> None:
    imu_c = by_topic.get(imu_topic) if imu_topic else by_topic.get(T.IMU)
    if imu_topic and imu_c is None:
        raise InputError(f"no channel '{imu_topic}' in the log", where=str(log.path))
    if imu_c is None:
        imu_c = next((c for c in chans.values() if c.datatype == "sensor_msgs/msg/Imu"), None)
    if imu_c is None or not imu_c.data:
        return
    if imu_c.topic == T.IMU:
        mag_c, temp_c = by_topic.get(T.IMU_MAG), by_topic.get(T.IMU_TEMPERATURE)
        raw_c = by_topic.get(T.IMU_RAW)
    else:
        frame = frame_of(imu_c.data[0])

        def same_frame(datatype: str) -> ChannelData | None:
            for c in chans.values():
                if c.datatype == datatype and c.data and frame_of(c.data[0]) == frame:
                    return c
            return None

        mag_c = same_frame("sensor_msgs/msg/MagneticField")
        temp_c = same_frame("sensor_msgs/msg/Temperature")
        raw_c = None
    require_raw = ours and imu_c.topic == T.IMU  # our writer records /imu/raw per sample
    log.imu, log.raw = read_imu(imu_c, mag_c, temp_c, raw_c, meta, require_raw)


def _channel_infos(
    log: Log, chans: dict[int, ChannelData], facts: ScanFacts, skipped: set[str]
) -> dict[str, ChannelInfo]:
    """Per channel: messages read; rate and span from its stamps (block channels: of their
    rows; skipped channels: NaN)."""
    nan = float("nan")
    out: dict[str, ChannelInfo] = {}
    for cid, c in chans.items():
        count = int(facts.read_counts.get(cid, 0))
        rate, t0, t1 = (nan, nan, nan) if c.topic in skipped else stamp_stats(c)
        if is_block(c) and c.data:
            t = _block_times(log, c)
            if len(t) > 1:
                rate, t0, t1 = float(1.0 / np.median(np.diff(t))), float(t[0]), float(t[-1])
        out[c.topic] = ChannelInfo(c.topic, c.datatype, count, rate, t0, t1)
    return out


def _block_times(log: Log, c: ChannelData) -> Any:
    if c.topic == T.TRUTH_BLOCK and log.truth is not None:
        return log.truth.t_s
    if c.topic == T.MOCAP_MARKERS and log.mocap is not None:
        return log.mocap.t_s
    if c.topic == T.CONTROL_BLOCK and log.control is not None:
        return log.control.t_s
    if c.topic == T.LEGS_BLOCK and log.legs is not None:
        return log.legs.t_s
    return read_blocks(c).get("t_s", np.zeros((0, 1)))[:, 0]
