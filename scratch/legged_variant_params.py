"""SCRATCH: the legged filter's defaults against candidate parameters on one robot variant.

30 s ``cheetah_run``s (seed_2012 IMU at 50 Hz, commanded angles with the deflection profile,
contact from the CPG phase), scored at each row's own instant as ``scratch/legged_table.py``
does. Each ``--cand`` is one candidate, ``name=value,name=value``.

    TROTLAB_LEGGED_CACHE=/tmp/legged_cache PYTHONPATH=. python -m scratch.legged_variant_params \
        --variant velcro --seeds 0 1 2 3 --cand accel_bias_rw_mps2_sqrt_s=0.1
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os

import numpy as np

from estimation.legged.contact import ContactParams
from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams

from .fit_deflection import OUT as PROFILE_PATH
from .legged_data import simulate
from .legged_eval import prepare, score

KEYS = (
    "forward_speed_rmse_mps", "up_speed_rmse_mps", "forward_speed_error_slope_mps_per_s",
    "distance_error_pct", "body_roll_rmse_deg", "body_pitch_rmse_deg", "nees_in_band_share",
)  # fmt: skip
SHORT = ("fwd", "up", "slope", "dist%", "roll", "pitch", "nees")


def parse(cand: str) -> dict[str, float]:
    return {k: float(v) for k, v in (kv.split("=") for kv in cand.split(",") if kv)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--variant", default="velcro")
    ap.add_argument("--cand", nargs="*", default=[])
    ap.add_argument("--json", default=None)
    ap.add_argument("--encoders", action="store_true", help="encoders (0.5°) + touch sensors")
    args = ap.parse_args()
    os.environ["TROTLAB_LEGGED_VARIANT"] = args.variant
    prof = DeflectionProfile.load(str(PROFILE_PATH))
    cands = {"defaults": {}} | {c: parse(c) for c in args.cand}
    rows: dict[str, dict[str, dict[str, float]]] = {c: {} for c in cands}
    for seed in args.seeds:
        run = simulate(seed, 30.0)
        if args.encoders:
            inp = prepare(run, inputs="encoders", touch=True, contact=ContactParams.for_encoders())
        else:
            inp = prepare(run, profile=prof, contact=ContactParams())
        for name, over in cands.items():
            p = (LeggedEkfParams.encoders() if args.encoders else LeggedEkfParams()).replace(**over)
            res = LeggedEkf(p).run(inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust, t_s=inp.t_s)
            t_own = np.where(np.isfinite(res.t_s), res.t_s, inp.t_s)
            own = dataclasses.replace(inp, t_true_s=t_own)
            sc = score(own, run, res.v_w_mps, res.q_wb, res.q_ws, res.cov_v)
            rows[name][str(seed)] = {k: sc[k] for k in KEYS}
    print(f"{args.variant}, seeds {args.seeds} (means):")
    for name, per in rows.items():
        mean = [float(np.mean([v[k] for v in per.values()])) for k in KEYS]
        print(f"  {name:50s} " + " ".join(f"{s} {m:.4f}" for s, m in zip(SHORT, mean, strict=True)))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"variant": args.variant, "seeds": args.seeds, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
