"""The push reflex (issue 12, push_run): trigger, posture, release, and that it saves a run.

Synthetic observations drive :class:`BraceReflex` on a bare CPG; one short closed-loop run on
a tuning seed (≥ 100) shows the brace, not the rest of the controller, keeps the robot up.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.closed_loop.controllers import (
    BraceParams,
    BraceReflex,
    ControllerSum,
    SpeedHold,
    SpeedHoldParams,
    SpeedProfile,
)
from sim.closed_loop.feedback import Observation
from sim.closed_loop.run import ControlConfig, run_closed_loop
from sim.closed_loop.scenarios import PUSH_FORCE_N, get_cl_scenario
from sim.closed_loop.speed_map import load_speed_map
from sim.cpg import Cpg, load_preset, preset_path
from trotlab.experiments.closed_loop.report import Cell, falls_ci, falls_p_value
from trotlab.experiments.sweep.stats import mean_ci

DT = 0.01


def _cpg() -> Cpg:
    return Cpg(load_preset(preset_path("trot_2p5hz")).cpg, np.random.default_rng(0))


def _rocking(t_s: float) -> float:
    """The trot's own roll: ±4° at the gait frequency about an estimator offset of −1.5°."""
    return math.radians(-1.5 + 4.0 * math.sin(2.0 * math.pi * 2.5 * t_s))


def _drive(brace: BraceReflex, cpg: Cpg, roll, t0: float, t1: float, age_s: float = 0.0):
    """Feed ``roll(t)`` observations (``age_s`` old) at each tick in [t0, t1); the offsets."""
    out = []
    for k in range(round((t1 - t0) / DT)):
        t = t0 + k * DT
        obs = Observation(t_s=t, valid=True, roll_rad=roll(t - age_s), age_s=age_s)
        out.append(brace.act(obs, cpg).copy())
        cpg.step(DT)
    return np.array(out)


def test_the_gaits_rocking_and_an_estimator_offset_do_not_trigger() -> None:
    brace, cpg = BraceReflex(BraceParams(), DT), _cpg()
    offsets = _drive(brace, cpg, _rocking, 0.0, 4.0)
    assert brace.triggers_s == [] and brace.level == 0.0
    assert np.all(offsets == 0.0)
    assert brace.baseline_rad == pytest.approx(math.radians(-1.5), abs=math.radians(0.5))
    # A rocking of twice the size does trigger: the test can tell the two apart.
    big = BraceReflex(BraceParams(), DT)
    _drive(big, _cpg(), lambda t: 2.0 * _rocking(t), 0.0, 4.0)
    assert big.triggers_s


@pytest.mark.parametrize("age_s", [0.0, 0.02])
def test_a_roll_run_away_triggers_early_through_its_rate(age_s: float) -> None:
    """A push's roll at 150°/s from 2.0 s: the brace starts before the roll deviation alone
    passes the 7° trigger (the rate leads it by 50 ms), also from an observation 20 ms old."""
    p = BraceParams()
    brace, cpg = BraceReflex(p, DT), _cpg()
    rate = math.radians(150.0)

    def roll(t: float) -> float:
        return _rocking(t) + (rate * (t - 2.0) if t > 2.0 else 0.0)

    _drive(brace, cpg, roll, 0.0, 2.5, age_s)
    assert len(brace.triggers_s) == 1
    t_trig = brace.triggers_s[0]
    t_angle_alone = 2.0 + p.trigger_rad / rate + age_s  # ≈ 2.047 s (+ the age)
    assert 2.0 < t_trig < t_angle_alone
    # The same with the rate ignored triggers only later.
    slow = BraceReflex(BraceParams(lead_s=0.0), DT)
    _drive(slow, _cpg(), roll, 0.0, 2.5, age_s)
    assert slow.triggers_s[0] > t_trig


def test_brace_posture_and_release() -> None:
    """Braced: hip amplitude and swing flexion at 0 (four feet down), every knee +0.3 rad;
    after the hold and the release the gait's amplitudes are back."""
    p = BraceParams()
    brace, cpg = BraceReflex(p, DT), _cpg()
    hip0, knee0 = cpg.hip_amplitude_rad, cpg.knee_amplitude_rad
    _drive(brace, cpg, _rocking, 0.0, 2.0)
    kick = math.radians(12.0)
    off = _drive(brace, cpg, lambda t: _rocking(t) + kick, 2.0, 2.05)
    assert brace.level == 1.0  # rise_s = 20 ms: two ticks
    assert cpg.hip_amplitude_rad == 0.0 and np.all(cpg.knee_amplitude_rad == 0.0)
    assert np.all(off[-1, 4:] == pytest.approx(p.knee_flex_rad)) and np.all(off[-1, :4] == 0.0)
    # In the full brace the set-points are the stance pose: hips at their offsets, no swing.
    sp = cpg.setpoints()
    amp = cpg.amp
    assert np.allclose(sp[4:], 0.0)
    assert np.allclose(sp[:4], amp * np.array([-0.09, -0.09, 0.09, 0.09]))
    # Level again: the hold (0.4 s) and the release (0.3 s) later everything is back.
    off = _drive(brace, cpg, _rocking, 2.05, 2.05 + p.hold_s + p.release_s + 0.05)
    assert brace.level == 0.0 and len(brace.triggers_s) == 1
    assert cpg.hip_amplitude_rad == pytest.approx(hip0)
    assert np.allclose(cpg.knee_amplitude_rad, knee0)
    assert np.all(off[-1] == 0.0)
    # The release is gradual: half-way through it the gait is half back.
    mid = round((2.05 + p.hold_s + 0.5 * p.release_s - 2.05) / DT)
    assert 0.1 < off[mid, 4] / p.knee_flex_rad < 0.9


def test_the_speed_hold_keeps_commanding_the_gait_under_the_brace() -> None:
    """The brace scales whatever hip amplitude the speed hold sets each tick, and gives the
    hold's value back after it (not a value it wrote itself)."""
    hold = SpeedHold(SpeedHoldParams(), load_speed_map(), SpeedProfile((0.0,), (0.3,)), DT)
    brace = BraceReflex(BraceParams(), DT)
    both, cpg = ControllerSum(hold, brace), _cpg()
    kick = math.radians(12.0)
    for k in range(300):
        t = k * DT
        roll = _rocking(t) + (kick if 2.0 <= t < 2.05 else 0.0)
        both.act(Observation(t_s=t, valid=True, roll_rad=roll, forward_speed_mps=0.3), cpg)
        if t == pytest.approx(2.2):
            assert cpg.hip_amplitude_rad == 0.0
        cpg.step(DT)
    _, amp = hold.map.command(hold.command_mps)
    assert brace.level == 0.0 and cpg.hip_amplitude_rad == pytest.approx(amp)


def test_without_feedback_the_gait_is_untouched() -> None:
    brace, cpg = BraceReflex(BraceParams(), DT), _cpg()
    hip0, knee0 = cpg.hip_amplitude_rad, cpg.knee_amplitude_rad
    for k in range(300):
        out = brace.act(Observation(t_s=k * DT, valid=False), cpg)
        assert np.all(out == 0.0)
        cpg.step(DT)
    assert cpg.hip_amplitude_rad == hip0 and np.array_equal(cpg.knee_amplitude_rad, knee0)


def test_bad_brace_params_and_knee_amplitudes() -> None:
    with pytest.raises(ValueError, match="hold_s"):
        BraceParams(hold_s=-1.0)
    with pytest.raises(ValueError, match="trigger_rad"):
        BraceParams(trigger_rad=0.0)
    cpg = _cpg()
    cpg.set_knee_amplitude_rad(np.array([0.1, 0.2, 0.3, 0.4]))
    assert np.array_equal(cpg.knee_amplitude_rad, [0.1, 0.2, 0.3, 0.4])
    for bad in ([0.1, 0.2, 0.3], [0.1, -0.2, 0.3, 0.4], [0.1, math.nan, 0.3, 0.4]):
        with pytest.raises(ValueError, match="knee amplitudes"):
            cpg.set_knee_amplitude_rad(np.array(bad))


def test_swing_flexion_zero_keeps_the_feet_down() -> None:
    cpg = _cpg()
    cpg.t_s = 5.0  # past the stand: the gait's amplitude ramps in
    swing = [cpg.step(DT)[4:].copy() for _ in range(200)]
    assert np.max(swing) > 0.3  # the knees flex in swing
    cpg.set_knee_amplitude_rad(np.zeros(4))
    assert np.all(np.array([cpg.step(DT)[4:].copy() for _ in range(50)]) == 0.0)


def test_the_push_reflex_runs_in_push_run_only() -> None:
    assert get_cl_scenario("push_run").push_reflex
    others = ("speed_steps", "slope_run", "slope_run_5deg", "rough_run")
    assert not any(get_cl_scenario(s).push_reflex for s in others)
    assert PUSH_FORCE_N == 3.0


def test_the_brace_saves_a_run_the_gait_alone_loses() -> None:
    """Tuning seed 104, first push 3.45 N to the right at 2.55 s: open loop and the
    truth-fed controller without the push reflex fall; with it the robot braces ~80 ms
    after the push starts and stays up (measured 2026-12-18, 4 s runs)."""
    r = run_closed_loop("push_run", "truth", 104, duration_s=4.0)
    assert not r.scores.fell
    push = r.pushes[0].start_s
    assert push < r.brace_triggers_s[0] < push + 0.15
    assert r.document()["brace_triggers_s"][0] == pytest.approx(r.brace_triggers_s[0], abs=1e-3)
    off = ControlConfig(brace_on=False)
    assert run_closed_loop("push_run", "truth", 104, duration_s=4.0, control=off).scores.fell
    assert run_closed_loop("push_run", "open", 104, duration_s=4.0).scores.fell


def test_report_falls_interval_and_fisher_test() -> None:
    low, high = falls_ci(1, 20)
    assert 0.0 < low < 0.05 < high < 0.3  # Wilson: [0.009, 0.236]
    assert falls_ci(0, 20)[0] == 0.0 and falls_ci(20, 20)[1] == 1.0
    m = mean_ci([1.0, 2.0])
    a, b = Cell("x", "open", m, m, 6, 20), Cell("x", "estimate", m, m, 1, 20)
    assert falls_p_value(a, b) == pytest.approx(0.0915, abs=1e-3)
    assert falls_p_value(a, a) == pytest.approx(1.0)
