"""SCRATCH: record every ``run_kernel`` call of the legged EKF (inputs, state before, outputs,
state after) while pytest runs, for a bit-identity replay of a changed kernel
(:mod:`scratch.legged_kernel_speed`).

    PYTHONPATH=. LEGGED_CAPTURE=/tmp/calls.pkl python -m pytest -q -p scratch.legged_capture \
        tests/ -k legged
"""

from __future__ import annotations

import os
import pickle

import estimation.legged.filter as _filter

_CALLS: list[tuple] = []
_ORIG = _filter.run_kernel


def _recording(s, P, prm, geo, legs, gyro, acc, dt, joints, trust, out) -> None:
    before = (s.copy(), P.copy())
    _ORIG(s, P, prm, geo, legs, gyro, acc, dt, joints, trust, out)
    _CALLS.append(
        (*before, prm.copy(), geo.copy(), legs.copy(), gyro.copy(), acc.copy(), dt.copy(),
         joints.copy(), trust.copy(), out.copy(), s.copy(), P.copy())
    )  # fmt: skip


def pytest_configure(config) -> None:
    if os.environ.get("LEGGED_CAPTURE"):
        _filter.run_kernel = _recording


def pytest_unconfigure(config) -> None:
    path = os.environ.get("LEGGED_CAPTURE")
    if path:
        with open(path, "wb") as fh:
            pickle.dump(_CALLS, fh)
