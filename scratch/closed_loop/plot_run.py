"""Diagnostic plot of closed-loop runs (issue 12).

python scratch/closed_loop/plot_run.py SCENARIO SEED OUT.png ['{json overrides}']
"""

import json
import sys
from dataclasses import replace

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from estimation.conventions import quat_to_euler
from sim.closed_loop.metrics import window_average
from sim.closed_loop.run import ControlConfig, run_closed_loop
from sim.closed_loop.scenarios import get_cl_scenario
from sim.closed_loop.truth_feedback import trunk_speeds

name, seed, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
ov = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
modes = ov.pop("modes", ["open", "truth"])
if "push_force" in ov:
    import sim.closed_loop.scenarios as S

    S.PUSH_FORCE_N = ov["push_force"]
cfg = ControlConfig()
cfg = replace(
    cfg,
    speed=replace(cfg.speed, **ov.get("speed", {})),
    reflex=replace(cfg.reflex, **ov.get("reflex", {})),
    reflex_on=ov.get("reflex_on", True),
    speed_hold_on=ov.get("speed_hold_on", True),
)
fig, ax = plt.subplots(5, 1, figsize=(10, 12), sharex=True)
spec = get_cl_scenario(name)
for mode in modes:
    r = run_closed_loop(name, mode, seed, control=cfg)
    t = r.truth.t_s
    fwd, _ = trunk_speeds(r.truth.q_wb, r.truth.v_w_mps)
    ax[0].plot(
        t,
        window_average(fwd, 0.001),
        label=f"{mode} rmse {r.scores.speed_tracking_rmse_mps:.3f} fell {r.scores.fell}",
    )
    ax[1].plot(r.trace.t_s, r.trace.hip_amplitude_rad, label=mode)
    if mode == "estimate":
        ok = r.trace.obs_valid
        ax[0].plot(
            r.trace.t_s[ok],
            window_average(r.trace.obs_forward_mps[ok], 0.01),
            ":",
            label="estimate seen",
        )
    e = np.degrees(quat_to_euler(r.truth.q_wb, "zyx"))
    ax[2].plot(t, e[:, 1], label=f"{mode} pitch")
    ax[3].plot(t, e[:, 2], label=f"{mode} roll")
    ax[4].plot(r.trace.t_s, r.trace.offsets_rad[:, 4:], lw=0.8)
ax[0].plot(t, spec.profile.over(t), "k--", label="target")
for a in ax:
    a.legend(fontsize=7)
    a.grid(alpha=0.3)
ax[0].set_ylabel("fwd m/s")
ax[1].set_ylabel("hip amp rad")
ax[2].set_ylabel("pitch deg")
ax[3].set_ylabel("roll deg")
ax[4].set_ylabel("knee offs")
fig.tight_layout()
fig.savefig(out, dpi=70)
