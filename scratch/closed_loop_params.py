"""SCRATCH: estimate-fed closed-loop scores with other in-loop legged-filter parameters (issue 12).

    PYTHONPATH=. python scratch/closed_loop_params.py "flat_ground_m=0.03" 0 20

Args: comma-separated ``LeggedEkfParams`` overrides of
``sim.closed_loop.sensing.unknown_terrain_params`` (empty: none), the first seed and the last
seed + 1. Prints per scenario the mean speed RMSE, its 95 % CI half-width, tilt RMS and falls.
"""

from __future__ import annotations

import sys

import numpy as np

import sim.closed_loop.sensing as sensing
from sim.closed_loop.run import run_closed_loop

SCENARIOS = ("speed_steps", "slope_run", "push_run", "rough_run", "slope_run_5deg")


def main() -> None:
    text = sys.argv[1] if len(sys.argv) > 1 else ""
    over = {k: float(v) for k, v in (kv.split("=") for kv in text.split(",") if kv)}
    base = sensing.unknown_terrain_params
    sensing.unknown_terrain_params = lambda: base().replace(**over)
    seeds = range(int(sys.argv[2]), int(sys.argv[3]))
    for scen in SCENARIOS:
        res = [run_closed_loop(scen, "estimate", s).scores for s in seeds]
        sp = np.array([r.speed_tracking_rmse_mps for r in res])
        tilt = np.array([r.trunk_tilt_rms_deg for r in res])
        ci = 1.96 * sp.std(ddof=1) / np.sqrt(len(sp))
        print(
            f"{scen:15s} {over} seeds {seeds.start}-{seeds.stop - 1}: speed {sp.mean():.4f} "
            f"± {ci:.4f} tilt {tilt.mean():.2f} falls {sum(r.fell for r in res)}",
            flush=True,
        )


if __name__ == "__main__":
    main()
