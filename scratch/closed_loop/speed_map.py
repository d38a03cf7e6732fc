"""Measure the open-loop speed map shipped as sim/closed_loop/speed_map.toml (issue 12).

    nice python scratch/closed_loop/speed_map.py   # ~2 min on one core

Open-loop trots on flat ground (velcro variant, the cheetah_run default robot), 4 s each,
seeds 100-102 (tuning seeds; reports use 0-19), frequency × hip amplitude grid below.
"""

import sys

import numpy as np

from sim.closed_loop.speed_map import DEFAULT_MAP_PATH, choose_points, measure_grid
from sim.cpg import load_preset, preset_path
from sim.variant_spec import variant_preset

FREQS = [2.5]
AMPS = [round(float(a), 2) for a in np.arange(0.12, 0.401, 0.02)]
SEEDS = [100, 101, 102]
DURATION_S = 4.0

grid = measure_grid(
    load_preset(preset_path("trot_2p5hz")), variant_preset("velcro"), FREQS, AMPS, SEEDS, DURATION_S
)
for p in grid:
    print(p, file=sys.stderr)
source = (
    "nice python scratch/closed_loop/speed_map.py: open-loop trot_2p5hz on flat ground, "
    f"variant velcro, {DURATION_S:g} s, seeds {SEEDS}, frequencies {FREQS} Hz, "
    f"hip amplitudes {AMPS} rad"
)
smap = choose_points(grid, source)
DEFAULT_MAP_PATH.write_text(smap.to_toml())
print(smap.to_toml())
