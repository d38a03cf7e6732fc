"""A log's summary in bounded memory: channels, counts, rates, spans, health.

:func:`inspect_log` is what ``trotlab info`` prints. It reads the MCAP summary and statistics
and checks every chunk's CRC (so it can say which chunks, channels and time ranges are
damaged), one chunk at a time: messages are counted and timed from their records, never
collected, so memory does not grow with the log. Only the SeriesBlock headers (rows and
times of block channels) and the IMU flags are decoded, chunk by chunk.

Rates here are the median over chunks of each chunk's median interval between log times
(for block channels: between row times); ``read_log(...).channels`` gives the median over
all stamps instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import topics as T
from ._decode import ChannelData
from ._decode_imu import imu_arrays, raw_rows
from ._decode_series import block_rows
from ._facts import ScanFacts
from ._layouts import SERIES_INVALID, SERIES_SATURATED
from ._records import ChunkContent
from .health import LogHealth, RunAndHealth, assess
from .reader import ChannelInfo, open_scan

__all__ = ["LogInfo", "inspect_log"]

_BLOCK = "trotlab_msgs/msg/SeriesBlock"
_IMU = "sensor_msgs/msg/Imu"
_RAW = "trotlab_msgs/msg/ImuRaw"
_DECODED = frozenset({_BLOCK, _IMU, _RAW})  # types whose payloads are looked at


@dataclass(frozen=True)
class LogInfo(RunAndHealth):
    """What ``trotlab info`` shows about a log.

    Attributes:
        path: the file.
        profile: MCAP profile (``ros2``).
        metadata: the metadata records (JSON values).
        channels: per topic: type, messages read, rate, first and last time.
        health: what is missing or damaged.
        samples: rows read per series (``imu``, ``raw``, ``mocap``, ``truth``).
        estimates: samples read per estimate name.
        imu_invalid, imu_saturated: flagged IMU samples (None where the log has no flag).
    """

    path: Path
    profile: str
    metadata: dict[str, Any]
    channels: dict[str, ChannelInfo]
    health: LogHealth
    samples: dict[str, int]
    estimates: dict[str, int]
    imu_invalid: int | None
    imu_saturated: int | None


@dataclass
class _Channel:
    """Running totals of one channel."""

    t0: float = np.inf
    t1: float = -np.inf
    medians: list[float] = field(default_factory=list)  # per chunk (or block message)
    rows: int = 0
    invalid: int = 0
    saturated: int = 0

    def times(self, t: Any) -> None:
        if len(t):
            self.t0, self.t1 = min(self.t0, float(t[0])), max(self.t1, float(t[-1]))
        if len(t) > 1:
            self.medians.append(float(np.median(np.diff(t))))

    def info(self, topic: str, datatype: str, count: int) -> ChannelInfo:
        nan = float("nan")
        med = float(np.median(self.medians)) if self.medians else 0.0
        rate = 1.0 / med if med > 0.0 else nan
        t0, t1 = (self.t0, self.t1) if self.t0 <= self.t1 else (nan, nan)
        return ChannelInfo(topic, datatype, count, rate, t0, t1)


class _Inspector:
    """Chunk callback: per-channel times, block rows and IMU flags."""

    def __init__(self) -> None:
        self.acc: dict[int, _Channel] = {}

    def __call__(self, content: ChunkContent, facts: ScanFacts) -> None:
        ids = np.asarray(content.channel_ids, dtype=np.int64)
        times = np.asarray(content.log_times_ns, dtype=np.uint64)
        for cid in np.unique(ids).tolist():
            acc = self.acc.setdefault(cid, _Channel())
            datatype = _datatype(facts, cid)
            if datatype != _BLOCK:
                acc.times(times[ids == cid] * 1e-9)
            data = content.payloads.get(cid)
            if data and datatype in _DECODED:
                self._decode(acc, ChannelData("", datatype, _schema(facts, cid), data))

    @staticmethod
    def _decode(acc: _Channel, chan: ChannelData) -> None:
        if chan.datatype == _BLOCK:
            for data in chan.data:
                _, _, _, rows = block_rows(data)
                acc.rows += len(rows)
                acc.times(rows[:, 0] if rows.shape[1] else rows[:0, 0])
        elif chan.datatype == _RAW:
            rr = raw_rows(chan)
            if rr is not None:
                flags = np.asarray(rr["series_flags"])
                acc.invalid += int(np.count_nonzero(flags & SERIES_INVALID))
                acc.saturated += int(np.count_nonzero(flags & SERIES_SATURATED))
        else:
            acc.invalid += int(np.count_nonzero(imu_arrays(chan)[3]))


def _datatype(facts: ScanFacts, cid: int) -> str:
    schema = _schema(facts, cid)
    return schema.name if schema is not None else ""


def _schema(facts: ScanFacts, cid: int) -> Any:
    c = facts.channels.get(cid)
    return None if c is None else facts.schemas.get(c.schema_id)


def _skip(topics: set[str]) -> set[str]:
    """Payloads are kept for the channels looked at; the others are only counted (their
    types are not known from the topics alone, so keep the IMU and project channels)."""
    keep = {T.IMU, T.IMU_RAW, T.TRUTH_BLOCK, T.MOCAP_MARKERS, T.CONTROL_BLOCK, T.LEGS_BLOCK}
    return {t for t in topics if t not in keep and not t.startswith("/imu")}


def inspect_log(path: str | Path) -> LogInfo:
    """Summarise a log without holding its messages (see the module docstring).

    Raises:
        InputError: missing or unreadable file, not an MCAP file.
    """
    path = Path(path)
    inspector = _Inspector()
    facts = open_scan(path, inspector, _skip)
    topics = {cid: c.topic for cid, c in facts.channels.items()}
    channels = {
        c.topic: inspector.acc.get(cid, _Channel()).info(
            c.topic, _datatype(facts, cid), int(facts.read_counts.get(cid, 0))
        )
        for cid, c in facts.channels.items()
    }
    by_topic = {topics[cid]: acc for cid, acc in inspector.acc.items() if cid in topics}
    invalid, saturated = _imu_flags(facts, channels, by_topic)
    return LogInfo(
        path=path,
        profile=facts.profile,
        metadata=facts.metadata,
        channels=channels,
        health=assess(facts, path),
        samples=_samples(channels, by_topic),
        estimates={
            t[len(T.ESTIMATE_PREFIX) :]: c.count
            for t, c in channels.items()
            if t.startswith(T.ESTIMATE_PREFIX)
        },
        imu_invalid=invalid,
        imu_saturated=saturated,
    )


def _imu_topic(channels: dict[str, ChannelInfo]) -> str | None:
    if T.IMU in channels:
        return T.IMU
    return next((t for t, c in channels.items() if c.datatype == _IMU), None)


def _samples(channels: dict[str, ChannelInfo], acc: dict[str, _Channel]) -> dict[str, int]:
    def count(topic: str | None) -> int:
        return channels[topic].count if topic in channels else 0

    markers = acc.get(T.MOCAP_MARKERS)
    truth = acc.get(T.TRUTH_BLOCK)
    return {
        "imu": count(_imu_topic(channels)),
        "raw": count(T.IMU_RAW),
        "mocap": markers.rows if markers is not None else count(T.MOCAP_POSE),
        "truth": truth.rows if truth is not None else 0,
    }


def _imu_flags(
    facts: ScanFacts, channels: dict[str, ChannelInfo], acc: dict[str, _Channel]
) -> tuple[int | None, int | None]:
    """Invalid and saturated IMU samples, where the log says it records them."""
    topic = _imu_topic(channels)
    if topic is None:
        return None, None
    meta = facts.metadata.get(f"{T.METADATA_CHANNELS}.imu")
    imu_meta = meta.get("value", {}) if isinstance(meta, dict) else {}
    imu_meta = imu_meta if isinstance(imu_meta, dict) else {}
    raw = acc.get(T.IMU_RAW) if topic == T.IMU else None
    source = raw if raw is not None else acc.get(topic, _Channel())
    invalid = source.invalid if imu_meta.get("has_valid", True) else None
    saturated = raw.saturated if raw is not None and imu_meta.get("has_saturated") else None
    return invalid, saturated
