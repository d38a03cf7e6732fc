"""Vectorised little-endian CDR (XCDR1, as ROS 2 uses) for fixed-layout messages.

A ROS 2 message whose strings are constant over a channel (``frame_id``, ``child_frame_id``)
and whose sequences have a constant length has the same byte layout in every message. Such
a layout is a numpy structured dtype with explicit offsets, so a whole channel encodes with
one array assignment and decodes with one ``np.frombuffer``. Layout rules (OMG CDR, as in
``mcap_ros2._cdr``): 4-byte encapsulation header ``00 01 00 00``; each primitive is aligned
to its own size counted from the end of that header; strings are a uint32 length including
the NUL terminator, then the bytes and the NUL; fixed arrays have no length prefix,
sequences a uint32 count. Tests compare the bytes with ``mcap_ros2``'s own encoder.

Variable messages (``SeriesBlock``) use the small :class:`CdrWriter` / :class:`CdrReader`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CdrReader",
    "CdrWriter",
    "FixedLayout",
    "ns_to_stamp",
    "stamp_to_ns",
]

ENCAPSULATION = b"\x00\x01\x00\x00"
_SIZES = {"f8": 8, "f4": 4, "u4": 4, "i4": 4, "u2": 2, "i2": 2, "u1": 1, "b1": 1}


@dataclass(frozen=True)
class _Field:
    name: str
    kind: str  # numpy code from _SIZES, "str" (constant string) or "seq" (constant length)
    count: int = 1  # element count (fixed array or sequence length)
    text: str = ""  # value of a constant string


class FixedLayout:
    """Byte layout of a header-first ROS 2 message with constant strings.

    Args:
        frame_id: the constant ``header.frame_id``.
        fields: after the header, ``(name, kind, count)`` with kind a numpy code
            (``f8 f4 u4 i4 u2 i2 u1 b1``), ``("name", "str", text)`` for a constant string, or
            ``("name", "seq:f8", count)`` for a sequence of constant length,
            ``("name", "strseq", texts)`` for a sequence of constant strings.
    """

    def __init__(self, frame_id: str, fields: list[tuple[str, str, object]]) -> None:
        names: list[str] = ["encap"]
        formats: list[object] = [("u1", (4,))]
        offsets: list[int] = [0]
        off = 4

        def place(name: str, fmt: object, size: int, align: int) -> None:
            nonlocal off
            off += (-(off - 4)) % align
            names.append(name)
            formats.append(fmt)
            offsets.append(off)
            off += size

        self.constants: dict[str, object] = {}

        def const_string(name: str, text: str) -> None:
            data = text.encode("utf-8") + b"\0"
            place(f"{name}__len", "<u4", 4, 4)
            place(name, f"S{len(data)}", len(data), 1)
            self.constants[f"{name}__len"] = len(data)
            self.constants[name] = data

        place("sec", "<i4", 4, 4)
        place("nanosec", "<u4", 4, 4)
        const_string("frame_id", frame_id)
        self.value_fields: list[str] = []
        for name, kind, arg in fields:
            if kind == "str":
                const_string(name, str(arg))
                continue
            if kind == "strseq":  # a sequence of constant strings
                texts = tuple(arg)  # type: ignore[call-overload]
                place(f"{name}__len", "<u4", 4, 4)
                self.constants[f"{name}__len"] = len(texts)
                for i, text in enumerate(texts):
                    const_string(f"{name}__{i}", str(text))
                continue
            seq = kind.startswith("seq:")
            code = kind[4:] if seq else kind
            count = int(arg)  # type: ignore[call-overload]
            if seq:
                place(f"{name}__len", "<u4", 4, 4)
                self.constants[f"{name}__len"] = count
                if count == 0:
                    continue
            size = _SIZES[code]
            np_code = "u1" if code == "b1" else f"<{code}"
            fmt: object = np_code if count == 1 and not seq else (np_code, (count,))
            place(name, fmt, size * count, size)
            self.value_fields.append(name)
        self.dtype = np.dtype(
            {"names": names, "formats": formats, "offsets": offsets, "itemsize": off}
        )
        self.size = off

    def empty(self, n: int, stamps_ns: NDArray[np.int64]) -> NDArray[np.void]:
        """Zeroed records with header, constants and stamps filled in."""
        arr = np.zeros(n, dtype=self.dtype)
        arr["encap"] = np.frombuffer(ENCAPSULATION, dtype=np.uint8)
        for key, value in self.constants.items():
            arr[key] = value
        sec, nsec = ns_to_stamp(stamps_ns)
        arr["sec"] = sec
        arr["nanosec"] = nsec
        return arr

    def matches(self, data: bytes) -> bool:
        """Whether one message has exactly this layout (length and constant fields)."""
        if len(data) != self.size or data[:4] != ENCAPSULATION:
            return False
        rec = np.frombuffer(data, dtype=self.dtype, count=1)
        return self.constants_match(rec)

    def constants_match(self, arr: NDArray[np.void]) -> bool:
        """Whether every record of ``arr`` has this layout's constant fields."""
        for key, value in self.constants.items():
            want = np.array(value, dtype=self.dtype[key])
            if not np.all(arr[key] == want):
                return False
        return True

    def decode(self, blob: bytes, n: int) -> NDArray[np.void]:
        """``n`` concatenated messages as a structured array (a view on ``blob``)."""
        return np.frombuffer(blob, dtype=self.dtype, count=n)


def ns_to_stamp(ns: NDArray[np.int64]) -> tuple[NDArray[np.int32], NDArray[np.uint32]]:
    """builtin_interfaces/Time (sec, nanosec) of integer nanoseconds (floor division)."""
    ns = np.asarray(ns, dtype=np.int64)
    sec = np.floor_divide(ns, 1_000_000_000)
    return sec.astype(np.int32), (ns - sec * 1_000_000_000).astype(np.uint32)


def stamp_to_ns(sec: NDArray[np.integer], nanosec: NDArray[np.integer]) -> NDArray[np.int64]:
    """Integer nanoseconds of (sec, nanosec)."""
    return np.asarray(sec, dtype=np.int64) * 1_000_000_000 + np.asarray(nanosec, dtype=np.int64)


def seconds_to_ns(t_s: NDArray[np.float64]) -> NDArray[np.int64]:
    """Nearest integer nanoseconds of times in seconds."""
    return np.rint(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)


class CdrWriter:
    """Incremental little-endian CDR encoder for variable messages."""

    def __init__(self, start_offset: int = 0, encapsulation: bool = True) -> None:
        """Start a message (with its encapsulation header) or, with ``encapsulation=False``,
        a piece that continues a message at ``start_offset`` bytes after that header."""
        self._parts: list[bytes] = [ENCAPSULATION] if encapsulation else []
        self._off = int(start_offset)  # offset after the encapsulation header

    def _align(self, size: int) -> None:
        pad = (-self._off) % size
        if pad:
            self._parts.append(b"\0" * pad)
            self._off += pad

    def _raw(self, data: bytes) -> None:
        self._parts.append(data)
        self._off += len(data)

    def u4(self, value: int) -> None:
        self._align(4)
        self._raw(struct.pack("<I", value))

    def i4(self, value: int) -> None:
        self._align(4)
        self._raw(struct.pack("<i", value))

    def f8(self, value: float) -> None:
        self._align(8)
        self._raw(struct.pack("<d", value))

    def string(self, text: str) -> None:
        data = text.encode("utf-8")
        self.u4(len(data) + 1)
        self._raw(data + b"\0")

    def strings(self, texts: list[str]) -> None:
        self.u4(len(texts))
        for s in texts:
            self.string(s)

    def array(self, values: NDArray[np.generic], code: str) -> None:
        """A sequence: uint32 count then the elements (``code`` like ``<f8`` or ``<u4``)."""
        arr = np.ascontiguousarray(values, dtype=np.dtype(code))
        self.sequence_header(arr.size, arr.dtype.itemsize)
        if arr.size:
            self._raw(arr.tobytes())

    def sequence_header(self, count: int, itemsize: int) -> None:
        """The uint32 count of a sequence and the padding before its first element; the
        caller appends the ``count × itemsize`` element bytes (e.g. from a numpy buffer)."""
        self.u4(count)
        if count:
            self._align(itemsize)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        sec, nsec = ns_to_stamp(np.array([stamp_ns]))
        self.i4(int(sec[0]))
        self.u4(int(nsec[0]))
        self.string(frame_id)

    def bytes(self) -> bytes:
        return b"".join(self._parts)


class CdrReader:
    """Incremental little-endian CDR decoder matching :class:`CdrWriter`."""

    def __init__(self, data: bytes) -> None:
        if data[:2] != ENCAPSULATION[:2]:
            raise ValueError("not little-endian plain CDR")
        self._data = memoryview(data)
        self._pos = 4

    def _align(self, size: int) -> None:
        self._pos += (-(self._pos - 4)) % size

    def u4(self) -> int:
        self._align(4)
        (v,) = struct.unpack_from("<I", self._data, self._pos)
        self._pos += 4
        return int(v)

    def i4(self) -> int:
        self._align(4)
        (v,) = struct.unpack_from("<i", self._data, self._pos)
        self._pos += 4
        return int(v)

    def f8(self) -> float:
        self._align(8)
        (v,) = struct.unpack_from("<d", self._data, self._pos)
        self._pos += 8
        return float(v)

    def string(self) -> str:
        n = self.u4()
        text = bytes(self._data[self._pos : self._pos + n - 1]).decode("utf-8")
        self._pos += n
        return text

    def strings(self) -> list[str]:
        return [self.string() for _ in range(self.u4())]

    def array(self, code: str) -> NDArray[np.generic]:
        n = self.u4()
        dt = np.dtype(code)
        if n == 0:
            return np.zeros(0, dtype=dt)
        self._align(dt.itemsize)
        out = np.frombuffer(self._data, dtype=dt, count=n, offset=self._pos).copy()
        self._pos += n * dt.itemsize
        return out

    def header(self) -> tuple[int, str]:
        sec = self.i4()
        nsec = self.u4()
        return int(stamp_to_ns(np.array([sec]), np.array([nsec]))[0]), self.string()
