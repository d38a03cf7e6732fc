"""What ``trotlab bench sim`` adds after its loop (issue 10), part by part: the fastest of 15
passes of each sensor model and log-writing step on a 3 s ``cheetah_run`` truth. Not project
code. ``python scratch/pipeline_bench_parts.py``"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from estimation.logio import LogWriter
from sim import sensors
from sim.control_replay import control_series
from sim.cpg import Cpg, control_step, load_preset, preset_path
from sim.imu import simulate_imu
from sim.imu_params import preset as imu_preset
from sim.mocap import MocapParams, simulate_mocap
from sim.scenarios import get_scenario, resolve_variant
from sim.servo import ServoBank
from trotlab.bench.sim import _full_run


def main() -> None:
    model = resolve_variant(get_scenario("cheetah_run"), None)
    gait = load_preset(preset_path("trot_2p5hz"))
    control_step(Cpg(gait.cpg, np.random.default_rng(0)), ServoBank(gait.servo, np.zeros(8)))()
    rate, result = _full_run(gait, model, 3000)
    tmp = Path(tempfile.mkdtemp())
    best: dict[str, float] = {}

    def tick(name: str, t0: float) -> float:
        t = time.perf_counter()
        best[name] = min(best.get(name, 1e9), t - t0)
        return t

    markers = np.array(list(result.world.marker_offsets_b().values()))
    for i in range(15):
        t = time.perf_counter()
        params = imu_preset("seed_2012")
        t = tick("imu_preset", t)
        imu = simulate_imu(result.truth, params, np.random.default_rng([0, 1]))
        t = tick("simulate_imu", t)
        mres = simulate_mocap(result.truth, markers, MocapParams(), np.random.default_rng([0, 2]))
        t = tick("simulate_mocap", t)
        seeds = {"truth": 0, "imu": [0, 1], "mocap": [0, 2]}
        run = sensors.SensorRun(imu, mres, params, MocapParams(), seeds)
        meta = sensors.run_metadata(result, run)
        t = tick("run_metadata", t)
        w = LogWriter(tmp / f"x{i}.mcap", metadata=meta)
        t = tick("writer_init (metadata JSON)", t)
        w.write_imu_series(imu.imu, imu.raw)
        t = tick("write_imu", t)
        w.write_mocap_series(mres.mocap)
        t = tick("write_mocap", t)
        w.write_truth_series(result.truth)
        t = tick("write_truth", t)
        control = control_series(result)
        t = tick("control_replay", t)
        w.write_control_series(control)
        t = tick("write_control", t)
        w.close()
        tick("close", t)
    total = sum(best.values())
    for name, value in best.items():
        print(f"{name:28s} {value * 1e3:7.2f} ms  {value / total:5.1%}")
    print(f"total {total * 1e3:.1f} ms; loop 3000 steps at {rate:.0f}/s = {3e6 / rate:.0f} ms")


if __name__ == "__main__":
    main()
