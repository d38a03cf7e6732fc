"""EXPERIMENT SCRIPT (issue #10, not project code): per-seed table of the forward-acceleration
scores (corr / RMSE / SNR per filter) and the attitude RMSE of the EKF and VQF, from the JSON
files scratch/realism4_timebase.sh keeps. ``python scratch/realism4_table.py OUT``"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

FILTERS = ("raw", "lowpass", "median", "kalman")
HEAD = (
    "| seed | raw | low-pass | median | KF | order | RMSE raw / KF m/s² "
    "| EKF roll / pitch ° | VQF roll / pitch ° |"
)


def main() -> None:
    root = Path(sys.argv[1])
    for preset in sorted(p.name for p in root.iterdir() if p.is_dir()):
        files = sorted((root / preset).glob("seed_*.json"), key=lambda p: int(p.stem[5:]))
        print(f"\n## {preset}\n")
        print(HEAD)
        print("|---|---|---|---|---|---|---|---|---|")
        corr, att = [], []
        for f in files:
            d = json.loads(f.read_text())["estimates"]
            fa = d["ekf"]["forward_accel"]
            c = [fa[k]["corr"] for k in FILTERS]
            a = [d[e][k] for e in ("ekf", "vqf") for k in ("roll_rmse_deg", "pitch_rmse_deg")]
            corr.append(c + [fa["raw"]["rmse"], fa["kalman"]["rmse"]])
            att.append(a)
            ok = "yes" if c[0] < c[2] < c[3] else "no"
            rmse = f"{fa['raw']['rmse']:.2f} / {fa['kalman']['rmse']:.2f}"
            cells = " | ".join(f"{x:.3f}" for x in c)
            angles = f"{a[0]:.2f} / {a[1]:.2f} | {a[2]:.2f} / {a[3]:.2f}"
            print(f"| {f.stem[5:]} | {cells} | {ok} | {rmse} | {angles} |")
        m = np.mean(corr, axis=0)
        s = np.std(corr, axis=0, ddof=1)
        am = np.mean(att, axis=0)
        n_ok = sum(r[0] < r[2] < r[3] for r in corr)
        cells = " | ".join(f"{m[i]:.2f} ± {s[i]:.2f}" for i in range(4))
        angles = f"{am[0]:.2f} / {am[1]:.2f} | {am[2]:.2f} / {am[3]:.2f}"
        print(f"| mean ± sd | {cells} | {n_ok}/{len(corr)} | {m[4]:.2f} / {m[5]:.2f} | {angles} |")


if __name__ == "__main__":
    main()
