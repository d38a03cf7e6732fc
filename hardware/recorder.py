"""Timed recording loop: one reader cycle per period, host stamps, drop/jitter accounting.

The loop keeps an absolute schedule ``t_k = t_0 + k·T`` (``T = 1 / rate_hz``) on
``time.monotonic_ns`` and sleeps until each slot, so lateness never accumulates: a cycle that
overruns its slot delays only itself, and slots that passed entirely without a read are counted as
drops (the schedule jumps forward instead of bursting to catch up). The sample stamp is the
reader's host time right after the gyro read; its lateness against the slot is the jitter.

Samples go to a *sink* (:class:`SampleSink`): ``write_sample(reading, estimate)``,
``write_control(frames)`` (the servo frames the controller sent over
:mod:`hardware.control_link`, drained after each sample) and ``close()``. The MCAP sink
(:class:`hardware.log_sink.LogSink`) plugs in there; :class:`MemorySink` keeps everything in
lists for tests and benchmarks. With ``estimator`` set, the streaming
attitude EKF runs inside the loop and each estimate is passed along with its sample.

SIGINT/SIGTERM (see :func:`install_stop_signals`) only set a flag; the loop finishes the sample in
hand, leaves, and the sink is closed, so everything read before the signal reaches the log. Any
exception out of the loop (a bus that failed, a KeyboardInterrupt outside the stop handler)
*aborts* the sink instead: the log keeps what was recorded but is marked unfinished, never
published as complete.
"""

from __future__ import annotations

import gc
import os
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from estimation.estimators.base import StreamingFilter
from estimation.logio._logfile import stop_reason

from .control_link import ControlFrame, ControlReceiver
from .reader import Rmg146Reader
from .reading import ImuReading


@dataclass(frozen=True)
class LiveEstimate:
    """One output of the in-loop attitude filter.

    Attributes:
        stamp_ns: stamp of the sample it belongs to (host ns).
        q_ws: ``(4,)`` sensor → world quaternion, scalar first.
        gyro_bias_rad_s: ``(3,)`` gyro bias estimate (rad/s).
        latency_ns: host time from the sample stamp to the end of the filter update (ns).
    """

    stamp_ns: int
    q_ws: NDArray[np.float64]
    gyro_bias_rad_s: NDArray[np.float64]
    latency_ns: int


class SampleSink(Protocol):
    """Where the recorder sends samples."""

    def write_sample(self, reading: ImuReading, estimate: LiveEstimate | None) -> None:
        """Store one sample (and the filter output for it, if any)."""
        ...

    def write_control(self, frames: list[ControlFrame]) -> None:
        """Store servo frames the controller sent (:mod:`hardware.control_link`)."""
        ...

    def close(self) -> None:
        """Finish the log; must leave a complete, valid file."""
        ...

    def abort(self, reason: str) -> None:
        """End the log early (an exception stopped the loop): keep what was written, marked
        unfinished with ``reason``."""
        ...


@dataclass
class MemorySink:
    """Keeps samples and estimates in lists (tests, benchmarks)."""

    readings: list[ImuReading] = field(default_factory=list)
    estimates: list[LiveEstimate | None] = field(default_factory=list)
    control: list[ControlFrame] = field(default_factory=list)
    closed: bool = False
    aborted: str | None = None

    def write_sample(self, reading: ImuReading, estimate: LiveEstimate | None) -> None:
        """See :class:`SampleSink`."""
        self.readings.append(reading)
        self.estimates.append(estimate)

    def write_control(self, frames: list[ControlFrame]) -> None:
        """See :class:`SampleSink`."""
        self.control.extend(frames)

    def close(self) -> None:
        """See :class:`SampleSink`."""
        self.closed = True

    def abort(self, reason: str) -> None:
        """See :class:`SampleSink`."""
        self.aborted = reason


@dataclass
class RecordingStats:
    """Timing and data-quality summary of one recording.

    Attributes:
        n_samples: samples written.
        rate_hz: nominal loop rate (Hz).
        duration_s: first to last sample stamp (s).
        achieved_rate_hz: ``(n − 1) / duration``.
        drops: schedule slots that passed with no read.
        period_mean_s, period_std_s, period_max_s: intervals between consecutive stamps (s).
        lateness_mean_s, lateness_p99_s, lateness_max_s: stamp minus its slot time (s).
        lateness_trend_s_per_s: least-squares slope of the lateness over the recording (s/s);
            about 0 when latency does not grow.
        missing_gyro: samples whose gyro could not be read.
        flags: how many samples had each flag set.
        faults: reader counters per chip.
        estimate_latency_p99_s: 99th percentile of the filter latency (s), NaN without filter.
        stopped_by: ``"duration"``, ``"signal"`` or ``"limit"``.
    """

    n_samples: int
    rate_hz: float
    duration_s: float
    achieved_rate_hz: float
    drops: int
    period_mean_s: float
    period_std_s: float
    period_max_s: float
    lateness_mean_s: float
    lateness_p99_s: float
    lateness_max_s: float
    lateness_trend_s_per_s: float
    missing_gyro: int
    flags: dict[str, int]
    faults: dict[str, Any]
    estimate_latency_p99_s: float
    stopped_by: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return dict(self.__dict__)


class Recorder:
    """Runs the reader at a fixed rate into a sink.

    Args:
        reader: a started :class:`hardware.reader.Rmg146Reader`.
        sink: where samples go; closed when :meth:`run` returns or raises.
        rate_hz: loop rate (Hz).
        duration_s: stop after this much schedule time, or run until :meth:`request_stop`.
        max_samples: stop after this many samples (``None``: no limit).
        estimator: streaming filter run on every sample, or ``None``.
        clock_ns: host clock (ns).
        sleep: sleep function (s).
        on_status: called about every ``status_interval_s`` with the latest sample and estimate
            (the CLI prints the attitude from it).
        status_interval_s: period of ``on_status`` (s).
        control: the controller link, drained after every sample (and once more at the end)
            into the sink, or ``None``.
    """

    def __init__(
        self,
        reader: Rmg146Reader,
        sink: SampleSink,
        rate_hz: float,
        *,
        duration_s: float | None = None,
        max_samples: int | None = None,
        estimator: StreamingFilter | None = None,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        sleep: Callable[[float], None] = time.sleep,
        on_status: Callable[[ImuReading, LiveEstimate | None], None] | None = None,
        status_interval_s: float = 0.5,
        control: ControlReceiver | None = None,
    ) -> None:
        self.reader = reader
        self.sink = sink
        self.rate_hz = float(rate_hz)
        self.duration_s = duration_s
        self.max_samples = max_samples
        self.estimator = estimator
        self.clock_ns = clock_ns
        self.sleep = sleep
        self.on_status = on_status
        self.status_interval_s = status_interval_s
        self.control = control
        self._stop = False
        self._stopped_by = "duration"

    def request_stop(self, reason: str = "signal") -> None:
        """Ask the loop to end after the sample in hand (safe from a signal handler)."""
        self._stopped_by = reason
        self._stop = True

    def _estimate(self, reading: ImuReading, prev_stamp_ns: int | None) -> LiveEstimate | None:
        if self.estimator is None or reading.gyro_missing:
            return None
        dt_s = (
            1.0 / self.rate_hz
            if prev_stamp_ns is None
            else (reading.stamp_ns - prev_stamp_ns) * 1e-9
        )
        est = self.estimator.update(reading.gyro_rad_s, reading.accel_mps2, dt_s)
        return LiveEstimate(
            stamp_ns=reading.stamp_ns,
            q_ws=np.asarray(est.q_ws, dtype=np.float64),
            gyro_bias_rad_s=np.asarray(est.gyro_bias_rad_s, dtype=np.float64),
            latency_ns=self.clock_ns() - reading.stamp_ns,
        )

    def _drain_control(self) -> None:
        if self.control is not None:
            frames = self.control.poll()
            if frames:
                self.sink.write_control(frames)

    def run(self) -> RecordingStats:
        """Record until the duration, the sample limit or a stop request, then close the sink;
        an exception aborts the sink (the log stays unfinished) and propagates."""
        period_ns = int(round(1e9 / self.rate_hz))
        end_ns = None if self.duration_s is None else int(round(self.duration_s * 1e9))
        stamps: list[int] = []
        lateness: list[int] = []
        latencies: list[int] = []
        flag_counts: dict[str, int] = {}
        drops = 0
        missing = 0
        prev_gyro_stamp: int | None = None
        last_status_ns = 0
        k = 0
        gc.collect()
        gc.freeze()  # start-up objects leave the collector's view: shorter GC pauses in the loop
        t0 = self.clock_ns()
        try:
            while not self._stop:
                slot = t0 + k * period_ns
                if end_ns is not None and slot - t0 >= end_ns:
                    self._stopped_by = "duration"
                    break
                now = self.clock_ns()
                if slot > now:
                    self.sleep((slot - now) * 1e-9)
                reading = self.reader.read()
                estimate = self._estimate(reading, prev_gyro_stamp)
                if not reading.gyro_missing:
                    prev_gyro_stamp = reading.stamp_ns
                self.sink.write_sample(reading, estimate)
                self._drain_control()
                stamps.append(reading.stamp_ns)
                lateness.append(reading.stamp_ns - slot)
                if estimate is not None:
                    latencies.append(estimate.latency_ns)
                if reading.gyro_missing:
                    missing += 1
                for name in reading.flag_list:
                    flag_counts[name] = flag_counts.get(name, 0) + 1
                if (
                    self.on_status is not None
                    and reading.stamp_ns - last_status_ns >= self.status_interval_s * 1e9
                ):
                    last_status_ns = reading.stamp_ns
                    self.on_status(reading, estimate)
                k += 1
                if self.max_samples is not None and len(stamps) >= self.max_samples:
                    self._stopped_by = "limit"
                    break
                behind = self.clock_ns() - (t0 + k * period_ns)
                if behind >= period_ns:  # whole slots passed without a read
                    skipped = behind // period_ns
                    drops += int(skipped)
                    k += int(skipped)
            self._drain_control()
        except BaseException as exc:
            gc.unfreeze()
            self.sink.abort(stop_reason(exc))
            raise
        gc.unfreeze()
        self.sink.close()
        return self._stats(stamps, lateness, latencies, drops, missing, flag_counts)

    def _stats(
        self,
        stamps: list[int],
        lateness: list[int],
        latencies: list[int],
        drops: int,
        missing: int,
        flag_counts: dict[str, int],
    ) -> RecordingStats:
        s = np.asarray(stamps, dtype=np.int64)
        periods = np.diff(s) * 1e-9
        late = np.asarray(lateness, dtype=np.float64) * 1e-9
        duration = float((s[-1] - s[0]) * 1e-9) if s.size > 1 else 0.0
        nan = float("nan")
        return RecordingStats(
            n_samples=int(s.size),
            rate_hz=self.rate_hz,
            duration_s=duration,
            achieved_rate_hz=(s.size - 1) / duration if duration > 0 else nan,
            drops=drops,
            period_mean_s=float(periods.mean()) if periods.size else nan,
            period_std_s=float(periods.std()) if periods.size else nan,
            period_max_s=float(periods.max()) if periods.size else nan,
            lateness_mean_s=float(late.mean()) if late.size else nan,
            lateness_p99_s=float(np.percentile(late, 99)) if late.size else nan,
            lateness_max_s=float(late.max()) if late.size else nan,
            lateness_trend_s_per_s=(
                float(np.polyfit((s - s[0]) * 1e-9, late, 1)[0])
                if duration > 0 and s.size > 2
                else nan
            ),
            missing_gyro=missing,
            flags=flag_counts,
            faults=self.reader.stats(),
            estimate_latency_p99_s=float(np.percentile(latencies, 99)) * 1e-9 if latencies else nan,
            stopped_by=self._stopped_by,
        )


def request_realtime(priority: int) -> str | None:
    """Ask Linux for SCHED_FIFO at ``priority`` (1–99) for this process.

    Returns:
        ``None`` on success, else the reason it was refused (e.g. missing CAP_SYS_NICE); the
        recording then runs with the normal scheduler.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError, ValueError) as exc:
        return str(exc)
    return None


@contextmanager
def install_stop_signals(recorder: Recorder) -> Iterator[None]:
    """SIGINT and SIGTERM call ``recorder.request_stop()`` while the context is active.

    Must be entered from the main thread (Python delivers signals there).
    """

    def handler(signum: int, _frame: Any) -> None:
        recorder.request_stop(signal.Signals(signum).name)

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
