"""The recorder's MCAP sink: each reader cycle as log messages, fault counters at close."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from estimation.logio import LogWriter
from estimation.logio._logfile import stop_reason
from estimation.types import SampleFlag, flag_names, slice_series

from . import codec
from . import registers as reg
from .config import ImuConfig
from .control_link import ControlFrame, ControlReceiver, frames_to_series
from .reader import Rmg146Reader
from .reading import ImuReading, apply_backfill
from .recorder import LiveEstimate

__all__ = ["CONTROL_BLOCK_ROWS", "LIVE_ESTIMATE_NAME", "METADATA_HARDWARE", "LogSink"]

LIVE_ESTIMATE_NAME = "ekf_live"  # /estimate/ekf_live
METADATA_HARDWARE = "trotlab.hardware"  # fault counters and per-sample fault events
# Flags that are fault events, also listed (counter, names) in the trotlab.hardware metadata as a
# quick index; every sample carries all its flags in ImuRaw.flags (uint16).
_EVENT_FLAGS = (
    SampleFlag.MISSING
    | SampleFlag.MAG_MISSING
    | SampleFlag.ACCEL_OVERRUN
    | SampleFlag.MAG_STUCK
    | SampleFlag.GYRO_STUCK
    | SampleFlag.ACCEL_STUCK
    | SampleFlag.RETRIED
    | SampleFlag.REINIT
)
_MAX_EVENTS = 100_000
CONTROL_BLOCK_ROWS = 1000  # servo frames per /control/block message (10 s at 100 Hz)


def chip_settings(
    config: ImuConfig, accel_variant: reg.AccelVariant = reg.ACCEL_DLH
) -> dict[str, float]:
    """Chip settings of a recording, as the ``/imu/raw`` channel stores them: ranges, rates,
    the DLPF register and the SI value of one count (the names the simulator's logs use), for
    the accelerometer variant in use."""
    return {
        "accel_range_g": config.accel.range_g,
        "accel_odr_hz": config.accel.rate_hz,
        "accel_mps2_per_count": float(
            codec.accel_counts_to_mps2(1.0, accel_variant.fs[config.accel.range_g][1])
        ),
        "gyro_range_dps": config.gyro.range_dps,
        "gyro_odr_hz": config.gyro.rate_hz,
        "gyro_dlpf_cfg": float(reg.GYRO_DLPF[config.gyro.dlpf_hz][0]),
        "gyro_rad_s_per_count": float(
            codec.gyro_counts_to_rad_s(1.0, reg.GYRO_FS[config.gyro.range_dps][1])
        ),
        "mag_range_gauss": config.mag.range_gauss,
        "mag_odr_hz": config.mag.rate_hz,
    }


def _event(reading: ImuReading) -> dict[str, Any]:
    """The metadata entry of a sample with fault flags: its counter, flags and missing chips."""
    event: dict[str, Any] = {
        "counter": reading.counter,
        "flags": flag_names(reading.flags & _EVENT_FLAGS),
    }
    gone = (("gyro", reading.gyro_missing), ("accel", reading.accel_missing))
    missing = [chip for chip, is_missing in gone if is_missing]
    if missing:
        event["missing"] = missing
    return event


class LogSink:
    """Writes samples to an MCAP log with :class:`estimation.logio.LogWriter` (live mode).

    Per sample: ``/imu/data_raw`` (SI, ``valid=False`` when the gyro or accel read failed or the
    gyro value cannot be used, with NaN values; an accelerometer value that cannot be used is
    NaN in a valid sample), ``/imu/temperature``, ``/imu/mag`` (the newest magnetometer sample, held
    between mag samples as the simulator's log does; ``mag_stale`` in ``ImuRaw.flags`` marks a
    held value, and after a failed mag read it is NaN until the next new sample),
    ``/imu/raw`` (counts, reader counter, flags, chip settings) and, with a live filter,
    ``/estimate/ekf_live``. Times are host ``monotonic_ns`` stamps relative to ``t0_ns`` (s).
    On close: the truth of a fake run (trimmed to the recorded span) and a
    ``trotlab.hardware`` metadata record with the reader's fault counters, flag counts and the
    list of samples that had fault events (counter, flag names, missing chips).

    Samples reach the file :attr:`~hardware.reader.Rmg146Reader.max_backfill_cycles` cycles
    late: a stuck or stopped output found on a later cycle marks the earlier samples of its run
    before they are written (:class:`~hardware.reading.Backfill`), so none of them is in the
    log as valid. Closing writes the samples held back.

    Args:
        path: output ``.mcap``.
        config: reader configuration (chip settings of the raw channel).
        metadata: run metadata for ``trotlab.run``.
        t0_ns: host time of t = 0 (ns).
        truth: ground truth of a fake run on the same clock, or ``None``.
        reader: the reader, for its counters at close.
        control: the controller link whose frames :meth:`write_control` gets, for its servo
            names and counters; its frames go to ``/control/block`` in blocks of
            :data:`CONTROL_BLOCK_ROWS` (the rest at close, or when the recording aborts).
    """

    def __init__(
        self,
        path: str,
        config: ImuConfig,
        metadata: dict[str, Any],
        *,
        t0_ns: int,
        truth: Any = None,
        reader: Rmg146Reader | None = None,
        control: ControlReceiver | None = None,
    ) -> None:
        self.writer = LogWriter(path, metadata=metadata, live=True)
        self.control = control
        self._frames: list[ControlFrame] = []
        self.control_before_start = 0
        self.t0_ns = int(t0_ns)
        self.truth = truth
        self.reader = reader
        variant = reader.accel_variant if reader is not None else reg.ACCEL_DLH
        self.settings = chip_settings(config, variant)
        self.depth = reader.max_backfill_cycles if reader is not None else 0
        self.backfill_missed = 0
        self._held: deque[tuple[ImuReading, LiveEstimate | None]] = deque()
        self.events: list[dict[str, Any]] = []
        self.flag_counts: dict[str, int] = {}
        self._t_first: float | None = None
        self._t_last: float | None = None
        self._mag_T = np.full(3, np.nan)

    def _time_s(self, stamp_ns: int) -> float:
        """Log time of a host stamp, kept strictly increasing (ns rounding)."""
        t_s = (stamp_ns - self.t0_ns) * 1e-9
        if self._t_last is not None and t_s <= self._t_last:
            t_s = self._t_last + 1e-9
        self._t_first = t_s if self._t_first is None else self._t_first
        self._t_last = t_s
        return t_s

    def write_sample(self, reading: ImuReading, estimate: LiveEstimate | None) -> None:
        """See :class:`hardware.recorder.SampleSink` (the sample is written ``depth`` cycles
        later, its backfills applied to the samples held before it)."""
        if reading.backfill:
            self.backfill_missed += apply_backfill([r for r, _ in self._held], reading)
        self._held.append((reading, estimate))
        while len(self._held) > self.depth:
            self._write(*self._held.popleft())

    def write_control(self, frames: list[ControlFrame]) -> None:
        """See :class:`hardware.recorder.SampleSink`; frames sent before the log's t = 0 (the
        recording had not started) are counted, not logged."""
        kept = [f for f in frames if f.stamp_ns >= self.t0_ns]
        self.control_before_start += len(frames) - len(kept)
        self._frames.extend(kept)
        if len(self._frames) >= CONTROL_BLOCK_ROWS:
            self._flush_control()

    def _flush_control(self) -> None:
        if self._frames and self.control is not None:
            frames, self._frames = self._frames, []
            series = frames_to_series(frames, self.t0_ns, self.control.servo_names)
            self.writer.write_control_series(series)

    def _write(self, reading: ImuReading, estimate: LiveEstimate | None) -> None:
        w = self.writer
        t_s = self._time_s(reading.stamp_ns)
        f = reading.flags
        if reading.mag_new:
            self._mag_T = reading.mag_T
        elif f & SampleFlag.MAG_MISSING:
            self._mag_T = np.full(3, np.nan)  # a failed read is never covered by an old value
        w.write_imu(
            t_s,
            reading.gyro_rad_s,
            reading.accel_mps2,
            mag_T=self._mag_T,
            temp_C=reading.temp_C,
            valid=reading.valid,
            saturated=bool(f & (SampleFlag.GYRO_SATURATED | SampleFlag.ACCEL_SATURATED)),
        )
        w.write_raw(
            t_s,
            reading.counter,
            reading.accel_counts,
            reading.gyro_counts,
            mag_counts=reading.mag_counts,
            temp_counts=reading.temp_counts,
            flags=int(f),
            settings=self.settings,
        )
        if estimate is not None:
            w.write_estimate(LIVE_ESTIMATE_NAME, t_s, estimate.q_ws)
        for name in flag_names(f):
            self.flag_counts[name] = self.flag_counts.get(name, 0) + 1
        if f & _EVENT_FLAGS and len(self.events) < _MAX_EVENTS:
            self.events.append(_event(reading))

    def close(self) -> None:
        """Write the held samples, truth and fault metadata, then finish the MCAP (renamed
        from ``.partial``)."""
        try:
            while self._held:
                self._write(*self._held.popleft())
            self._flush_control()
            if self.truth is not None and self._t_first is not None and self._t_last is not None:
                t = self.truth.t_s
                keep = (t >= self._t_first - 0.1) & (t <= self._t_last + 0.1)
                truth = slice_series(self.truth, keep)
                if len(truth) > 1:
                    self.writer.write_truth_series(truth)
            self.writer.add_metadata(
                METADATA_HARDWARE,
                {
                    "faults": self.reader.stats() if self.reader is not None else {},
                    "flag_counts": self.flag_counts,
                    "events": self.events,
                    "events_truncated": len(self.events) >= _MAX_EVENTS,
                    "backfill_missed": self.backfill_missed,
                    **(
                        {
                            "control": self.control.stats.to_dict()
                            | {"before_start": self.control_before_start}
                        }
                        if self.control is not None
                        else {}
                    ),
                },
            )
        except BaseException as exc:
            self.writer.abort(stop_reason(exc))
            raise
        self.writer.close()

    def abort(self, reason: str) -> None:
        """See :class:`hardware.recorder.SampleSink`: the log stays ``.partial``, marked
        unfinished with ``reason`` (what was recorded is kept, the samples held back for a
        backfill included)."""
        try:
            while self._held:
                self._write(*self._held.popleft())
            self._flush_control()
        finally:
            self.writer.abort(reason)
