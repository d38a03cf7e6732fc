"""SCRATCH: what the stance-drift test costs the legged kernel in batch (samples/s with
``drift_gate`` 0 and the default, timed alternately in one process on ``trotlab bench legged``'s
data; best of five).

    PYTHONPATH=. python -m scratch.legged_drift_cost
"""

from __future__ import annotations

import time

from estimation.legged.filter import LeggedEkf
from estimation.legged.params import LeggedEkfParams
from trotlab.commands.bench_legged import _data


def main() -> None:
    d = _data(100_000, 0, 20.0)
    args = (d["gyro"], d["accel"], d["dt"], d["joints"], d["trust"])
    cases = {"off": LeggedEkfParams(drift_gate=0.0), "on": LeggedEkfParams()}
    LeggedEkf().run(*(a[:100] for a in args))  # compile or load the cache
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(5):
        for name, params in cases.items():
            t0 = time.perf_counter()
            LeggedEkf(params).run(*args)
            best[name] = min(best[name], time.perf_counter() - t0)
    n = len(args[0])
    rates = {name: round(n / s) for name, s in best.items()}
    print(rates, f"on/off {best['off'] / best['on']:.3f}")


if __name__ == "__main__":
    main()
