"""Quick look at closed-loop runs: python scratch/closed_loop/try_run.py SCENARIO SEED [modes]."""

import sys
import time

from sim.closed_loop.run import run_closed_loop

name = sys.argv[1]
seed = int(sys.argv[2])
modes = sys.argv[3].split(",") if len(sys.argv) > 3 else ["open", "truth"]
for mode in modes:
    t0 = time.time()
    r = run_closed_loop(name, mode, seed)
    d = r.document()
    print(
        mode,
        {
            k: (round(v, 4) if isinstance(v, float) else v)
            for k, v in d.items()
            if k not in ("pushes",)
        },
        f"wall {time.time() - t0:.1f}s loop {r.wall_time_s:.1f}s",
        flush=True,
    )
