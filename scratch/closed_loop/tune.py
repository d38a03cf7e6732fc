"""Gain tuning on seeds >= 100 (issue 12).

    python scratch/closed_loop/tune.py SCENARIO MODES SEEDS '{json overrides}'

Overrides: {"speed": {SpeedHoldParams fields}, "reflex": {ReflexParams fields},
"brace": {BraceParams fields}, "reflex_on": bool, "speed_hold_on": bool, "brace_on": bool,
"push_force": N, "duration_s": s}

The push strength of push_run (wave 4): open-loop falls on seeds 100-119 at each strength,
    for f in 2.5 2.75 3.0 3.25 3.5; do python scratch/closed_loop/tune.py push_run open 100-119 \
        "{\"push_force\": $f}"; done
gave 3 / 6 / 8 / 13 / 19 of 20 (3.0 N adopted); with the push reflex at 3.0 N truth 2/20,
estimate 2/20 (``push_run truth,estimate 100-119``).
Prints per-mode mean speed RMSE, tilt RMS, falls.
"""

import json
import sys
from dataclasses import replace

import numpy as np

from sim.closed_loop.run import ControlConfig, run_closed_loop

name, modes, seeds = sys.argv[1], sys.argv[2].split(","), sys.argv[3]
lo, hi = (int(v) for v in seeds.split("-"))
ov = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
cfg = ControlConfig()
cfg = replace(
    cfg,
    speed=replace(cfg.speed, **ov.get("speed", {})),
    reflex=replace(cfg.reflex, **ov.get("reflex", {})),
    brace=replace(cfg.brace, **ov.get("brace", {})),
    reflex_on=ov.get("reflex_on", True),
    brace_on=ov.get("brace_on", True),
    speed_hold_on=ov.get("speed_hold_on", True),
)
dur = ov.get("duration_s")
if "push_force" in ov:
    import sim.closed_loop.scenarios as S

    S.PUSH_FORCE_N = ov["push_force"]
for mode in modes:
    rm, tl, falls, sp = [], [], 0, []
    for s in range(lo, hi + 1):
        r = run_closed_loop(name, mode, s, control=cfg, duration_s=dur).scores
        rm.append(r.speed_tracking_rmse_mps)
        tl.append(r.trunk_tilt_rms_deg)
        falls += r.fell
        sp.append(r.mean_speed_mps)
    print(
        f"{name} {mode:8s} rmse {np.mean(rm):.4f} tilt {np.mean(tl):.2f} "
        f"falls {falls}/{hi - lo + 1} speed {np.mean(sp):.3f}  rmse/seed {np.round(rm, 3)} ",
        flush=True,
    )
