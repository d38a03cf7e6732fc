"""SCRATCH: score candidate LeggedEkfParams on the training seeds only (commanded angles + profile,
50 Hz, each row scored at its own instant); how the leg-noise defaults were chosen.

    TROTLAB_LEGGED_CACHE=/tmp/legged_runs PYTHONPATH=. python -m scratch.legged_tune \\
        '[{"foot_slip_mps": 0.14, "foot_slip_z_mps": 0.1, "hip_rate_noise_rad_s": 1.0}]' [held-out]
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np

from estimation.legged.contact import ContactParams
from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams

from .fit_deflection import OUT as PROFILE_PATH
from .fit_deflection import TRAIN_SEEDS
from .legged_data import simulate
from .legged_eval import prepare, score
from .legged_table import HELD_OUT_SEEDS

KEYS = (
    "forward_speed_rmse_mps",
    "up_speed_rmse_mps",
    "distance_error_pct",
    "body_roll_rmse_deg",
    "body_pitch_rmse_deg",
    "roll_rmse_deg",
    "pitch_rmse_deg",
    "nees_in_band_share",
    "nees_mean",
    "nees_above_share",
)


def main() -> None:
    candidates = json.loads(sys.argv[1])
    # A second argument "held-out" scores the chosen set once on seeds 4-11 (never tuned on).
    seeds = HELD_OUT_SEEDS if sys.argv[2:] == ["held-out"] else TRAIN_SEEDS
    profile = DeflectionProfile.load(str(PROFILE_PATH))
    inputs = {}
    for seed in seeds:
        run = simulate(seed, 30.0)
        inp = prepare(run, inputs="commanded", profile=profile, contact=ContactParams())
        inputs[seed] = (run, inp)
    for cand in candidates:
        params = LeggedEkfParams(**cand)
        rows = []
        for run, inp in inputs.values():
            res = LeggedEkf(params).run(
                inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust, t_s=inp.t_s
            )
            t_own = np.where(np.isfinite(res.t_s), res.t_s, inp.t_s)
            own = dataclasses.replace(inp, t_true_s=t_own)
            rows.append(score(own, run, res.v_w_mps, res.q_wb, res.q_ws, res.cov_v))
        means = {k: float(np.mean([r[k] for r in rows])) for k in KEYS}
        print(json.dumps({"params": cand, **means}), flush=True)


if __name__ == "__main__":
    main()
