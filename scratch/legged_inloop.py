"""SCRATCH: the in-loop estimate-fed ``speed_steps`` with candidate legged-filter parameters
(on top of :func:`sim.closed_loop.sensing.unknown_terrain_params`), against the truth-fed run:
tracking RMSE and the estimate's forward-speed bias on the slope section and off it.

    PYTHONPATH=. python -m scratch.legged_inloop --seeds 0 1 --set drift_gate=9
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import sim.closed_loop.sensing as sensing
from estimation.conventions import quat_to_mat
from sim.closed_loop.run import run_closed_loop

from .legged_slip import parse_overrides

_BASE = sensing.unknown_terrain_params


def bias(res) -> dict[str, float]:
    """Mean (estimate − truth) forward speed seen by the controller, on and off the slope."""
    tr, tc = res.truth, res.trace
    h = quat_to_mat(tr.q_wb)[:, :2, 0]
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    fwd = np.sum(tr.v_w_mps[:, :2] * h, 1)
    v_t = np.interp(tc.t_s, tr.t_s, fwd)
    x = np.interp(tc.t_s, tr.t_s, tr.p_wb_m[:, 0])
    e = tc.obs_forward_mps - v_t
    ok = np.isfinite(e) & (tc.t_s > 1.5)
    slope = ok & (x > 0.3) & (x < 1.6)
    return {
        "bias_slope_mps": float(np.mean(e[slope])),
        "bias_flat_mps": float(np.mean(e[ok & ~slope])),
        "rmse_obs_mps": float(np.sqrt(np.mean(e[ok] ** 2))),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--set", nargs="*", default=[])
    ap.add_argument("--scenario", default="speed_steps")
    args = ap.parse_args()
    over = parse_overrides(args.set)
    sensing.unknown_terrain_params = lambda: _BASE().replace(**over)
    for seed in args.seeds:
        res = run_closed_loop(args.scenario, "estimate", seed)
        out = {"seed": seed, "set": over, "tracking_rmse_mps": res.scores.speed_tracking_rmse_mps}
        out.update(bias(res))
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
