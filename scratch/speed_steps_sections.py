"""SCRATCH: speed_steps tracking error by section, truth-fed against estimate-fed (issue 12).

Sections: the 6° slope (x from 0.3 to 1.6 m), the flat ground before the payload (8.5 s) and
the flat ground with it; the error is the scorer's (stride-averaged forward speed − target,
settling windows and any time after a fall left out). Each cell: RMS (mean, share of time).

    PYTHONPATH=. python scratch/speed_steps_sections.py 0 1 2 3
"""

from __future__ import annotations

import sys

import numpy as np

from sim.closed_loop.metrics import SETTLE_S, trunk_speeds, window_average
from sim.closed_loop.run import run_closed_loop
from sim.closed_loop.scenarios import get_cl_scenario

PAYLOAD_T_S = 8.5


def _cell(e: np.ndarray, m: np.ndarray, k: np.ndarray) -> str:
    if not m.any():
        return "-"
    rms = float(np.sqrt(np.mean(e[m] ** 2)))
    return f"{rms:.3f}({e[m].mean():+.3f},{100 * m.sum() / k.sum():.0f}%)"


def main() -> None:
    spec = get_cl_scenario("speed_steps")
    for seed in [int(s) for s in sys.argv[1:]]:
        for mode in ("truth", "estimate"):
            r = run_closed_loop("speed_steps", mode, seed)
            tr = r.truth
            t = tr.t_s
            fwd, _ = trunk_speeds(tr.q_wb, tr.v_w_mps)
            e = window_average(fwd, float(np.median(np.diff(t)))) - spec.profile.over(t)
            k = t >= spec.scored_from_s
            for ts in spec.profile.times_s[1:]:
                k &= ~((t >= ts) & (t < ts + SETTLE_S))
            if r.scores.fell:
                k &= t < r.scores.fall_time_s
            x = tr.p_wb_m[:, 0]
            slope = k & (x > 0.3) & (x < 1.6)
            flat = k & ~slope
            print(
                f"seed {seed} {mode:8s} score {r.scores.speed_tracking_rmse_mps:.3f} "
                f"fell {r.scores.fell} | slope {_cell(e, slope, k)} "
                f"flat {_cell(e, flat & (t <= PAYLOAD_T_S), k)} "
                f"payload {_cell(e, flat & (t > PAYLOAD_T_S), k)}",
                flush=True,
            )


if __name__ == "__main__":
    main()
