"""EXPERIMENT SCRIPT (issue #10, not project code): candidate realism causes as variants.

``candidate("velcro+rough=2,L=20")``: a preset (``realism2_scan.parse_variant`` syntax) with
extra parts: ``rough=H`` a random floor of H mm RMS height, correlation length ``L`` mm
(Gaussian-filtered white noise on a 5 mm grid, fixed generator seed 7); ``load=X,Y`` a 50 g
mass off centre at (X, Y) mm on the back.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
from realism2_scan import parse_variant
from scipy import ndimage

import sim.variants as _variants
from sim.model_edits import build_mjcf as _build_mjcf
from sim.variant_spec import Heightfield, ModelVariant, Payload


def _build_with_posts(v: ModelVariant):
    """``posts=H`` in the name: every marker site raised by H mm (markers on posts)."""
    root = _build_mjcf(v)
    for part in v.name.split("+"):
        if part.startswith("posts="):
            dz = float(part.split("=")[1].split(",")[0]) * 1e-3
            for site in root.find_all("site"):
                if site.name and site.name.startswith("marker_"):
                    site.pos = [site.pos[0], site.pos[1], site.pos[2] + dz]
    return root


_variants.build_mjcf = _build_with_posts


@cache
def rough_floor(rms_mm: float, corr_mm: float, cell_mm: float = 5.0) -> Heightfield:
    half = (2.0, 0.4)
    cols, rows = int(2 * half[0] * 1000 / cell_mm) + 1, int(2 * half[1] * 1000 / cell_mm) + 1
    rng = np.random.default_rng(7)
    z = ndimage.gaussian_filter(rng.normal(size=(rows, cols)), corr_mm / cell_mm, mode="wrap")
    z *= rms_mm * 1e-3 / z.std()
    return Heightfield.from_array(z - z.mean(), half_size_m=half)


def candidate(text: str) -> ModelVariant:
    base, *extra = text.split("+")
    v = parse_variant(base)
    for part in extra:
        kw = dict(o.split("=") for o in part.split(","))
        # posts=H: handled by the patched build_mjcf (by name).
        if "rough" in kw:
            v = replace(v, terrain=rough_floor(float(kw["rough"]), float(kw.get("L", 20))))
        if "load" in kw:
            x, y = (float(a) * 1e-3 for a in kw["load"].split(":"))
            v = replace(v, payload=Payload(0.05, pos_b_m=(x, y, 0.035)))
    return replace(v, name=text)
