"""The controller → recorder link: servo frames as UDP datagrams on the robot's own host.

The legged-inertial filter (:mod:`estimation.legged`) needs what the controller sent: every
servo frame's commanded angles and the CPG's phase and amplitude per leg, on the IMU's clock.
The controller sends each frame, when it sends it to the servos, as one datagram to the
recorder (``trotlab record --control-port PORT``, bound to 127.0.0.1); the recorder drains its
socket once per IMU cycle, never blocking, and logs the frames as ``/control/block``
(:meth:`estimation.logio.LogWriter.write_control_series`), exactly as ``trotlab simulate``
does for a simulated trot.

Wire format (little-endian, :data:`HEADER` then three float64 arrays; 148 bytes for the
Cheetah-cub's 8 servos and 4 legs)::

    magic     4 bytes  b"TLC1"
    sequence  uint32   frame counter of the sender, +1 per frame (wraps at 2³²)
    stamp_ns  int64    CLOCK_MONOTONIC of the send, ns (Python: time.monotonic_ns())
    n_servos  uint16   J, the robot description's servo order
    n_legs    uint16   L
    command   J × f8   commanded angles, rad
    phase     L × f8   CPG phase per leg, rad, in [0, 2π)
    amplitude L × f8   CPG amplitude per leg (0 standing, 1 full gait)

The stamp is the sender's: the recorder stamps IMU samples on the same host's monotonic clock,
so the two need no alignment (a controller on another computer must send its stamps in this
host's clock). A datagram that is not a frame (wrong magic, size or counts, a non-finite value,
a phase outside [0, 2π)) is dropped and counted, as is a frame older than the last one kept
(reordered or repeated); a jump in the sequence counts the frames lost between.
:func:`encode_frame` is the sender's half, for a controller written in Python and for tests.
"""

from __future__ import annotations

import math
import socket
import struct
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation.errors import InputError
from estimation.types import ControlSeries

__all__ = [
    "HEADER",
    "MAGIC",
    "ControlFrame",
    "ControlLinkStats",
    "ControlReceiver",
    "decode_frame",
    "encode_frame",
    "frames_to_series",
]

FloatArray = NDArray[np.float64]

MAGIC = b"TLC1"
HEADER = struct.Struct("<4sIqHH")
"""magic, sequence, stamp_ns, n_servos, n_legs."""
_MAX_DATAGRAM = 65_507  # largest UDP payload over IPv4
_SEQ_MOD = 1 << 32


@dataclass(frozen=True)
class ControlFrame:
    """One servo frame as the controller sent it."""

    sequence: int
    stamp_ns: int
    command_rad: FloatArray
    phase_rad: FloatArray
    amplitude: FloatArray


def encode_frame(
    sequence: int,
    stamp_ns: int,
    command_rad: ArrayLike,
    phase_rad: ArrayLike,
    amplitude: ArrayLike,
) -> bytes:
    """The datagram of one frame (module docstring)."""
    cmd = np.asarray(command_rad, dtype="<f8").ravel()
    ph = np.asarray(phase_rad, dtype="<f8").ravel()
    amp = np.asarray(amplitude, dtype="<f8").ravel()
    if ph.shape != amp.shape:
        raise ValueError(f"phase {ph.shape} and amplitude {amp.shape} differ in length")
    head = HEADER.pack(MAGIC, int(sequence) % _SEQ_MOD, int(stamp_ns), cmd.size, ph.size)
    return head + cmd.tobytes() + ph.tobytes() + amp.tobytes()


def decode_frame(data: bytes, n_servos: int, n_legs: int) -> ControlFrame:
    """The frame in ``data``.

    Raises:
        ValueError: not a frame of this robot (the reason in one line).
    """
    if len(data) < HEADER.size or data[:4] != MAGIC:
        raise ValueError("not a trotlab control frame (magic)")
    _, seq, stamp, j, legs = HEADER.unpack_from(data)
    if (j, legs) != (n_servos, n_legs):
        raise ValueError(f"{j} servos / {legs} legs, the robot has {n_servos} / {n_legs}")
    if len(data) != HEADER.size + 8 * (j + 2 * legs):
        raise ValueError(f"{len(data)} bytes for {j} servos and {legs} legs")
    values = np.frombuffer(data, dtype="<f8", offset=HEADER.size).astype(np.float64)
    if not np.all(np.isfinite(values)):
        raise ValueError("non-finite value")
    phase = values[j : j + legs]
    if np.any(phase < 0.0) or np.any(phase >= 2.0 * math.pi):
        raise ValueError("phase outside [0, 2π)")
    return ControlFrame(int(seq), int(stamp), values[:j], phase, values[j + legs :])


@dataclass
class ControlLinkStats:
    """Counters of a control link (the ``trotlab.hardware`` metadata's ``control``)."""

    received: int = 0
    kept: int = 0
    malformed: int = 0
    out_of_order: int = 0
    lost: int = 0
    last_error: str = ""

    def to_dict(self) -> dict[str, int | str]:
        """JSON-friendly dict."""
        return dict(self.__dict__)


@dataclass
class ControlReceiver:
    """The recorder's end of the link: a non-blocking UDP socket on ``host:port``.

    Args:
        servo_names: the robot's servos, in the order of the frames' commands.
        n_legs: legs per frame.
        port: UDP port (0 = any free one, see :attr:`address`).
        host: address to bind (default loopback: the controller runs on the robot).

    Raises:
        InputError: the port cannot be bound (in use, not allowed).
    """

    servo_names: tuple[str, ...]
    n_legs: int = 4
    port: int = 0
    host: str = "127.0.0.1"
    stats: ControlLinkStats = field(default_factory=ControlLinkStats)

    def __post_init__(self) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((self.host, int(self.port)))
        except OSError as exc:
            self._sock.close()
            raise InputError(
                f"cannot listen for control frames on {self.host}:{self.port} ({exc.strerror})",
                "--control-port",
                "choose a free port (or 0 for any)",
            ) from exc
        self._sock.setblocking(False)
        self._last_seq: int | None = None
        self._last_stamp: int | None = None

    @property
    def address(self) -> tuple[str, int]:
        """``(host, port)`` the socket listens on."""
        host, port = self._sock.getsockname()
        return str(host), int(port)

    def _accept(self, frame: ControlFrame) -> bool:
        if self._last_stamp is not None and frame.stamp_ns <= self._last_stamp:
            self.stats.out_of_order += 1
            return False
        if self._last_seq is not None:
            gap = (frame.sequence - self._last_seq) % _SEQ_MOD
            self.stats.lost += max(0, gap - 1) if gap < _SEQ_MOD // 2 else 0
        self._last_seq, self._last_stamp = frame.sequence, frame.stamp_ns
        return True

    def poll(self) -> list[ControlFrame]:
        """Every frame waiting on the socket, in arrival order (never blocks)."""
        frames: list[ControlFrame] = []
        while True:
            try:
                data = self._sock.recv(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return frames
            self.stats.received += 1
            try:
                frame = decode_frame(data, len(self.servo_names), self.n_legs)
            except ValueError as exc:
                self.stats.malformed += 1
                self.stats.last_error = str(exc)
                continue
            if self._accept(frame):
                self.stats.kept += 1
                frames.append(frame)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


def frames_to_series(
    frames: list[ControlFrame], t0_ns: int, servo_names: tuple[str, ...]
) -> ControlSeries:
    """The frames as a :class:`~estimation.types.ControlSeries` on the log's clock
    (``t_s = (stamp_ns − t0_ns) · 1e-9``)."""
    stamps = np.array([f.stamp_ns for f in frames], dtype=np.int64)
    return ControlSeries(
        t_s=(stamps - int(t0_ns)) * 1e-9,
        command_rad=np.stack([f.command_rad for f in frames]),
        phase_rad=np.stack([f.phase_rad for f in frames]),
        amplitude=np.stack([f.amplitude for f in frames]),
        servo_names=tuple(servo_names),
    )
