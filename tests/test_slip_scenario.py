"""The ``cheetah_slip`` scenario: cheetah_run across a low-friction sheet (issue 11's slip test)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.control_replay import control_series
from sim.scenarios import run_scenario, scenario_names
from sim.scenarios.slip import DEFAULT_PATCH, SlipPatch


@pytest.fixture(scope="module")
def runs():
    slip = run_scenario("cheetah_slip", seed=3, duration_s=7.5, variant="rigid")
    run = run_scenario("cheetah_run", seed=3, duration_s=7.5, variant="rigid")
    return slip, run


def test_registered_with_its_controller_log(runs) -> None:
    slip, _ = runs
    assert "cheetah_slip" in scenario_names()
    control = control_series(slip)  # `trotlab simulate` logs /control/block for it
    assert control is not None and len(control) > 700


def test_the_patch_is_in_the_model_with_its_own_friction(runs) -> None:
    slip, _ = runs
    m = slip.world.model
    g = m.geom("slip_patch")
    assert g.friction[0] == pytest.approx(DEFAULT_PATCH.friction)
    assert g.priority[0] > m.geom("FL_foot").priority[0]  # its friction wins the contact
    top = g.pos[2] + g.size[2]
    assert top == pytest.approx(DEFAULT_PATCH.thickness_m)
    with pytest.raises(ValueError, match="friction"):
        SlipPatch(friction=0.0)


def test_same_gait_until_the_patch_then_the_feet_slide(runs) -> None:
    slip, run = runs
    t0, t1 = slip.summary["patch_start_s"], slip.summary["patch_end_s"]
    # Measured (seeds 0-7, rigid): the first foot reaches x = 1.5 m at 4.74-4.77 s, the last
    # leaves it at 6.39-6.70 s.
    assert 4.0 < t0 < 5.5 and t0 + 1.0 < t1 < t0 + 2.5
    before = slip.truth.t_s < t0 - 0.05
    np.testing.assert_array_equal(slip.truth.p_wb_m[before], run.truth.p_wb_m[before])
    after = slip.truth.t_s > t0 + 0.5
    gap = np.abs(slip.truth.p_wb_m[after, :2] - run.truth.p_wb_m[after, :2]).max()
    assert gap > 0.02  # slipping stances change the path (seeds 3, 5: 0.070, 0.039 m)
    assert slip.summary["mujoco_warnings"] == {}
