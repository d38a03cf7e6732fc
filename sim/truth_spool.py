"""Ground truth of a long run kept on disk: the physics-rate rows spooled block by block.

A 1 h trot is 3.6 million physics steps of 56 ``sensordata`` values (1.6 GB as float64), more
than a run should hold in memory. :class:`TruthSpool` is the recorder of
:func:`sim.scenarios.trot_loop` for such runs: the loop fills a block of rows, the spool
appends it to an anonymous temporary file and the block is reused. Afterwards the truth is
read back block by block (:meth:`TruthSpool.blocks`, each a
:class:`~estimation.types.TruthSeries` of consecutive rows) or as a few whole columns
(:meth:`TruthSpool.columns`, what the IMU and MoCap models need). The file is read with
plain ``readinto`` calls, not mapped, so what was read does not stay in the process's memory.

Values are the rows the loop recorded, bit for bit: blocks and columns equal the slices of
:func:`sim.truth.truth_from_rows` of all rows.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from estimation.types import TruthSeries

from .truth import truth_from_rows
from .world import World

__all__ = ["DEFAULT_BLOCK_ROWS", "SpooledField", "TruthColumns", "TruthSpool"]

DEFAULT_BLOCK_ROWS = 10_000  # rows per spooled block (10 s at 1 kHz, 4.5 MB); a multiple of 1000


@dataclass(frozen=True)
class TruthColumns:
    """Some fields of a truth, whole-run arrays (the others None); the attribute names are
    those of :class:`~estimation.types.TruthSeries`, so the sensor models read it alike."""

    t_s: NDArray[np.float64]
    p_wb_m: NDArray[np.float64] | SpooledField | None = None
    q_wb: NDArray[np.float64] | SpooledField | None = None
    q_ws: NDArray[np.float64] | SpooledField | None = None
    imu_gyro_s_rad_s: NDArray[np.float64] | SpooledField | None = None
    imu_specific_force_s_mps2: NDArray[np.float64] | SpooledField | None = None

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


class TruthSpool:
    """Truth rows of one run in a temporary file, written block by block.

    The recorder interface of :func:`sim.scenarios.trot_loop`: ``rows`` (the block being
    filled) and ``count`` (rows filled); :meth:`flush` appends the filled rows to the file.

    Args:
        world: the world whose ``sensordata`` rows are recorded.
        block_rows: rows per block (the loop is run one block at a time).
        folder: where the temporary file goes (default: the system's temporary folder); it
            has no name and disappears when the spool is closed or the process ends.
    """

    def __init__(
        self, world: World, block_rows: int = DEFAULT_BLOCK_ROWS, folder: str | Path | None = None
    ) -> None:
        self.world = world
        self.rows = np.empty((int(block_rows), world.nsensordata))
        self.count = 0
        self.total = 0  # rows in the file
        self._file: IO[bytes] = tempfile.TemporaryFile(dir=folder)

    @property
    def block_rows(self) -> int:
        """Rows per block."""
        return int(self.rows.shape[0])

    def __len__(self) -> int:
        return self.total

    def flush(self) -> None:
        """Append the filled rows to the file and start an empty block."""
        if self.count:
            self._file.seek(0, 2)
            self._file.write(memoryview(self.rows[: self.count]).cast("B"))
            self.total += self.count
            self.count = 0

    def close(self) -> None:
        """Remove the file (the spool cannot be read afterwards)."""
        self._file.close()

    def __enter__(self) -> TruthSpool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def raw_blocks(self, rows: int | None = None) -> Iterator[NDArray[np.float64]]:
        """The spooled ``sensordata`` rows, ``rows`` at a time (default one block). Each
        block is a view of one buffer that the next block overwrites: copy what you keep."""
        self.flush()
        n = int(rows or self.block_rows)
        buf = np.empty((n, self.world.nsensordata))
        row_nb = buf.itemsize * buf.shape[1]
        self._file.seek(0)
        done = 0
        while done < self.total:
            k = min(n, self.total - done)
            view = memoryview(buf).cast("B")[: k * row_nb]
            got = self._file.readinto(view)
            if got != k * row_nb:
                raise OSError(f"truth spool ended after {done} of {self.total} rows")
            done += k
            yield buf[:k]

    def read_rows(self, start: int, count: int) -> NDArray[np.float64]:
        """The spooled ``sensordata`` rows ``start … start + count − 1`` (a new array)."""
        self.flush()
        if start < 0 or count < 0 or start + count > self.total:
            raise IndexError(f"rows {start}+{count} out of range for a spool of {self.total}")
        out = np.empty((count, self.world.nsensordata))
        row_nb = out.itemsize * out.shape[1]
        self._file.seek(start * row_nb)
        if self._file.readinto(memoryview(out).cast("B")) != count * row_nb:
            raise OSError(f"truth spool ended before row {start + count} of {self.total}")
        return out

    def blocks(self, rows: int | None = None) -> Iterator[TruthSeries]:
        """The truth, consecutive blocks of ``rows`` rows (default one block) as
        :class:`TruthSeries` (their arrays are copies)."""
        for raw in self.raw_blocks(rows):
            yield truth_from_rows(self.world, raw)

    def rows_of(self, field: str) -> SpooledField:
        """One field whose rows are read from the file when indexed (for a model that needs
        only some rows, e.g. the magnetometer's orientation at its own sample times)."""
        return SpooledField(self, field)

    def columns(self, *fields: str) -> TruthColumns:
        """``t_s`` and the named fields of :class:`TruthColumns` over the whole run."""
        out: dict[str, NDArray[np.float64]] = {}
        done = 0
        for block in self.blocks():
            k = len(block)
            for name in ("t_s", *fields):
                part = getattr(block, name)
                if name not in out:
                    out[name] = np.empty((self.total, *part.shape[1:]), dtype=part.dtype)
                out[name][done : done + k] = part
            done += k
        return TruthColumns(**out)


class SpooledField:
    """A field of a spooled truth, indexed by rows: ``field[rows]`` (an index array) reads
    the blocks that hold them and returns those rows only, (len(rows), width); ``field[k]``
    one row."""

    def __init__(self, spool: TruthSpool, name: str) -> None:
        self.spool = spool
        self.name = name

    def __len__(self) -> int:
        return len(self.spool)

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> NDArray[Any]:
        """The whole field, read block by block: made only where an expression needs it
        (e.g. ``field @ matrix``) and released with that expression's temporaries."""
        out: NDArray[Any] | None = None
        done = 0
        for block in self.spool.blocks():
            part = getattr(block, self.name)
            if out is None:
                out = np.empty((len(self.spool), *part.shape[1:]), dtype=part.dtype)
            out[done : done + len(part)] = part
            done += len(part)
        if out is None:
            raise IndexError("the truth spool is empty")
        return out if dtype is None else out.astype(dtype)

    def __getitem__(self, rows: int | slice | NDArray[np.intp]) -> NDArray[np.float64]:
        if isinstance(rows, slice):
            return self[np.arange(len(self))[rows]]
        if np.ndim(rows) == 0:
            return self[np.array([rows])][0]
        idx = np.asarray(rows, dtype=np.intp).reshape(-1)
        n = len(self.spool)
        if n == 0:
            raise IndexError("the truth spool is empty")
        if idx.size and (idx.min() < -n or idx.max() >= n):
            raise IndexError(f"row out of range for a truth of {n} rows")
        idx = np.where(idx < 0, idx + n, idx)
        order = np.argsort(idx, kind="stable")
        sorted_idx = idx[order]
        size = self.spool.block_rows
        out: NDArray[np.float64] | None = None
        # Only the blocks that hold the rows asked for are read (a few, for rows close
        # together), each converted as the whole-run truth is.
        blocks = np.unique(sorted_idx // size) if idx.size else np.zeros(1, dtype=np.intp)
        for b in blocks:
            i0 = int(b) * size
            raw = self.spool.read_rows(i0, min(size, n - i0))
            values = getattr(truth_from_rows(self.spool.world, raw), self.name)
            if out is None:
                out = np.empty((len(idx), *values.shape[1:]), dtype=values.dtype)
            lo, hi = np.searchsorted(sorted_idx, [i0, i0 + len(raw)])
            if hi > lo:
                out[order[lo:hi]] = values[sorted_idx[lo:hi] - i0]
        assert out is not None
        return out
