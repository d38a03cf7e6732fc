"""SCRATCH: is the stance feet's backward slide on speed_steps' slope MuJoCo's soft-friction creep?

Runs truth-fed speed_steps with the shipped contact options and with elliptic cones and a
high impratio (what MuJoCo Menagerie's quadrupeds use), and prints the true forward speed of
the stance feet (true contacts) on and off the slope.

    PYTHONPATH=. python -m scratch.slope_creep_probe --seeds 0 1 --impratio 1 100
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

import sim.closed_loop.run as clrun
from sim.scenarios.trot import trot_world as _trot_world

from .legged_slope_probe import true_foot_forward


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--impratio", type=float, nargs="+", default=[1.0, 100.0])
    ap.add_argument("--mode", default="truth")
    ap.add_argument("--noslip", type=int, default=0)
    args = ap.parse_args()
    for imp in args.impratio:

        def patched(preset, variant, imp=imp):
            w = _trot_world(preset, variant)
            if args.noslip:
                w.model.opt.noslip_iterations = args.noslip
            if imp != 1.0:
                w.model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
                w.model.opt.impratio = imp
            return w

        clrun.trot_world = patched
        for seed in args.seeds:
            res = clrun.run_closed_loop("speed_steps", args.mode, seed)
            tr = res.truth
            t = tr.t_s[::20]
            vf = true_foot_forward(tr, t)
            x = np.interp(t, tr.t_s, tr.p_wb_m[:, 0])
            c = np.asarray(tr.contacts)[::20] > 0
            slope = (x > 0.3) & (x < 1.6) & (t > 1.5)
            flat = ~slope & (t > 1.5)
            vs = [np.median(vf[sel[:, None] & c]) for sel in (slope, flat)]
            print(
                f"impratio {imp:g} seed {seed}: stance foot fwd speed slope {vs[0]:+.4f} "
                f"flat {vs[1]:+.4f} m/s; scores {res.scores}",
                flush=True,
            )


if __name__ == "__main__":
    main()
