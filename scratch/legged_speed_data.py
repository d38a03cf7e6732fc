"""SCRATCH: inputs for the legged-kernel speed work (scratch/legged_kernel_speed.py), saved once:
the bench's data (cheetah_run seed 0, 20 s, commanded, tiled to 100 000 rows), a 30 s
cheetah_run with commanded angles (as the bench builds them) and the same 30 s run with
encoders and touch (scratch.legged_eval.prepare; exercises the gate and the drift test).

    PYTHONPATH=. MUJOCO_GL=egl python -m scratch.legged_speed_data /tmp/legged5/data.npz
"""

from __future__ import annotations

import sys

import numpy as np

from estimation.legged.contact import ContactParams
from trotlab.commands.bench_legged import _data

from .legged_data import simulate
from .legged_eval import prepare


def main() -> None:
    out: dict[str, np.ndarray] = {}
    for name, d in (("bench", _data(100_000, 0, 20.0)), ("cmd30", _data(1500, 0, 30.0))):
        for k, v in d.items():
            out[f"{name}_{k}"] = v
    inp = prepare(
        simulate(0, 30.0), inputs="encoders", touch=True, contact=ContactParams.for_encoders()
    )
    for k in ("gyro", "accel", "dt", "joints", "trust"):
        out[f"enc30_{'accel' if k == 'accel' else k}"] = np.ascontiguousarray(getattr(inp, k))
    np.savez(sys.argv[1], **out)


if __name__ == "__main__":
    main()
