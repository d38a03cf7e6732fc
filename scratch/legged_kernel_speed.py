"""SCRATCH: the legged kernel against a baseline commit's (default 168cf90, before
``_nrt=False``): differences on recorded test calls and on three runs, and batch speed timed
alternately (base, new, base, new, ...) on ``trotlab bench legged``'s data in one process.

    PYTHONPATH=. python -m scratch.legged_kernel_speed [--calls /tmp/legged5/calls_base.pkl]
        [--data /tmp/legged5/data.npz] [--repeats 7] [--no-time] [--base 168cf90]

The recorded calls come from scratch/legged_capture.py (run on the baseline); the data from
scratch/legged_speed_data.py. The baseline kernel is the commit's kernel.py, its relative
imports made absolute, written to /tmp/legged_kernel_base/ (numba caches it there).
"""

from __future__ import annotations

import argparse
import importlib
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from estimation.legged import kernel as new
from estimation.legged.filter import LeggedEkf
from estimation.legged.layout import O_LEN, O_QB, O_V, S_LEN, S_PREV_F, S_PREV_U

base = None  # the baseline kernel module (_load_base)


def _load_base(commit: str):
    """The kernel of ``commit`` as an importable module with absolute imports."""
    src = subprocess.run(
        ["git", "show", f"{commit}:estimation/legged/kernel.py"],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    for rel, absolute in (
        ("from ..", "from estimation."),
        ("from . import", "from estimation.legged import"),
        ("from .", "from estimation.legged."),
    ):
        src = src.replace(rel, absolute)
    d = Path("/tmp/legged_kernel_base")
    d.mkdir(exist_ok=True)
    path = d / f"legged_kernel_{commit}.py"
    if not path.exists() or path.read_text() != src:
        path.write_text(src)
    sys.path.insert(0, str(d))
    return importlib.import_module(path.stem)


def _call(kern, *args) -> None:
    """``run_kernel`` of either version (the new one takes its work space)."""
    if hasattr(kern, "N_WORK"):
        kern.run_kernel(*args, np.zeros(new.N_WORK), np.zeros(4, dtype=np.bool_))
    else:
        kern.run_kernel(*args)


def _diff(a: np.ndarray, b: np.ndarray) -> tuple[int, float]:
    """(number of elements not bit-identical, max |a − b| / max(1, |a|)) (NaNs equal)."""
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    bad = int((~same).sum())
    if bad == 0:
        return 0, 0.0
    d = np.abs(a - b)[~same] / np.maximum(1.0, np.abs(a[~same]))
    return bad, float(np.nanmax(d)) if np.isfinite(d).any() else float("inf")


def replay(path: str) -> None:
    """Each recorded call again from its recorded state: the output rows and P against the
    recorded ones, and s without the slots read only while a leg is valid (the last step's
    foot vectors and orientations: work space at the base)."""
    with open(path, "rb") as fh:
        calls = pickle.load(fh)
    keep = np.ones(S_LEN, dtype=bool)
    keep[S_PREV_U : S_PREV_U + 12] = False
    keep[S_PREV_F : S_PREV_F + 36] = False
    stats = {"out": [0, 0.0], "P": [0, 0.0], "s": [0, 0.0]}
    for c in calls:
        s, P, prm, geo, legs, g, a, dt, j, w, out_ref, s_ref, P_ref = c
        s = s.copy()
        P = P.copy()
        out = np.empty_like(out_ref)
        _call(new, s, P, prm, geo, legs, g, a, dt, j, w, out)
        for name, x, y in (("out", out_ref, out), ("s", s_ref[keep], s[keep]), ("P", P_ref, P)):
            b, d = _diff(x, y)
            stats[name][0] += b
            stats[name][1] = max(stats[name][1], d)
    print(
        f"recorded calls: {len(calls)}, samples {sum(c[5].shape[0] for c in calls)}; "
        + "; ".join(f"{k}: {v[0]} elements differ, max rel {v[1]:.3g}" for k, v in stats.items())
    )


def _run(kern, f: LeggedEkf, g, a, dt, j, w) -> np.ndarray:
    out = np.empty((len(dt), O_LEN))
    _call(kern, f._s, f._P, f._prm, f._geo, f._legs, g, a, dt, j, w, out)
    return out


def compare_runs(data) -> None:
    for name in ("bench", "cmd30", "enc30"):
        args = [data[f"{name}_{k}"] for k in ("gyro", "accel", "dt", "joints", "trust")]
        fa = LeggedEkf()
        fb = LeggedEkf()
        oa = _run(base, fa, *args)
        ob = _run(new, fb, *args)
        b, d = _diff(oa, ob)
        # v_w and q_wb relative to their own scale
        dv = np.nanmax(np.abs(oa[:, O_V : O_V + 3] - ob[:, O_V : O_V + 3])) / np.nanmax(
            np.abs(oa[:, O_V : O_V + 3])
        )
        dq = np.nanmax(np.abs(oa[:, O_QB : O_QB + 4] - ob[:, O_QB : O_QB + 4]))
        print(
            f"{name}: rows {len(oa)}, out elements differing {b}, max rel {d:.3g}; "
            f"v_w max|Δ|/max|v| {dv:.3g}, q_wb max|Δ| {dq:.3g}; "
            f"P differing {_diff(fa._P, fb._P)[0]}, "
            f"s differing {_diff(fa._s[:S_PREV_F], fb._s[:S_PREV_F])[0]}+"
            f"{_diff(fa._s[S_PREV_F + 36 :], fb._s[S_PREV_F + 36 :])[0]}"
        )


def timing(data, repeats: int) -> None:
    args = [data[f"bench_{k}"] for k in ("gyro", "accel", "dt", "joints", "trust")]
    n = len(args[2])
    out = np.empty((n, O_LEN))
    best = {"base": np.inf, "new": np.inf}
    for kern in (base, new):
        f = LeggedEkf()
        _call(kern, f._s, f._P, f._prm, f._geo, f._legs, *(x[:100] for x in args), out[:100])
    for _ in range(repeats):
        for name, kern in (("base", base), ("new", new)):
            f = LeggedEkf()
            t0 = time.perf_counter()
            _call(kern, f._s, f._P, f._prm, f._geo, f._legs, *args, out)
            best[name] = min(best[name], time.perf_counter() - t0)
    print(
        f"kernel only, best of {repeats}: base {n / best['base'] / 1e3:.0f} k/s, "
        f"new {n / best['new'] / 1e3:.0f} k/s, new/base {best['base'] / best['new']:.3f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", default="/tmp/legged5/calls_base.pkl")
    ap.add_argument("--data", default="/tmp/legged5/data.npz")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--no-time", action="store_true")
    ap.add_argument("--base", default="168cf90")
    args = ap.parse_args()
    global base
    base = _load_base(args.base)
    data = np.load(args.data)
    replay(args.calls)
    compare_runs(data)
    if not args.no_time:
        timing(data, args.repeats)


if __name__ == "__main__":
    main()
