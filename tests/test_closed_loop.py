"""Closed-loop simulation (issue 12): scenarios, feedback modes, controllers, loop, determinism.

Runs are short (a few simulated seconds); seeds ≥ 100 are the controllers' tuning seeds.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from estimation.errors import InputError
from estimation.serialization import dumps_json
from sim.closed_loop.controllers import (
    AttitudeReflex,
    ControllerSum,
    ReflexParams,
    SpeedHold,
    SpeedHoldParams,
    SpeedProfile,
)
from sim.closed_loop.disturbances import Disturbances, PayloadDrop, Push
from sim.closed_loop.feedback import Observation
from sim.closed_loop.loop import run_loop
from sim.closed_loop.run import ControlConfig, run_closed_loop
from sim.closed_loop.scenarios import get_cl_scenario, scenario_names
from sim.closed_loop.speed_map import SpeedMap, load_speed_map
from sim.closed_loop.terrain import ground_height_m, ramp, rough
from sim.closed_loop.truth_feedback import OpenFeedback
from sim.cpg import Cpg, load_preset, preset_path
from sim.scenarios.base import RunRequest
from sim.scenarios.trot import run_trot, trot_world
from sim.servo import ServoBank
from sim.truth import TruthRecorder
from sim.variant_spec import Payload, variant_preset
from sim.variants import compile_variant
from sim.world import SERVO_ACTUATORS

_SHORT_S = {"push_run": 3.0}  # long enough for the first push (from 2.3 s)


@pytest.mark.parametrize("mode", ["open", "truth", "estimate"])
@pytest.mark.parametrize("scenario", scenario_names())
def test_each_scenario_and_mode_steps_warning_free(scenario: str, mode: str) -> None:
    r = run_closed_loop(scenario, mode, 100, duration_s=_SHORT_S.get(scenario, 2.0))
    assert r.mujoco_warnings == {}
    doc = r.document()
    for key in ("speed_tracking_rmse_mps", "trunk_tilt_rms_deg", "fell", "feedback", "seed",
                "scenario", "variant", "imu_mount"):  # fmt: skip
        assert key in doc
    assert doc["feedback"] == mode and doc["imu_mount"] == "velcro"
    assert math.isfinite(doc["speed_tracking_rmse_mps"])
    assert r.trace.obs_valid.any() == (mode != "open")
    if mode == "truth":  # the ideal sensor is the truth row of the last physics step
        assert np.all(r.trace.obs_age_s[1:] <= r.world.dt_s + 1e-12)


@pytest.mark.parametrize("mode", ["truth", "estimate"])
def test_same_seed_same_run(mode: str) -> None:
    a = run_closed_loop("push_run", mode, 101, duration_s=2.6)
    b = run_closed_loop("push_run", mode, 101, duration_s=2.6)
    c = run_closed_loop("push_run", mode, 102, duration_s=2.6)
    assert np.array_equal(a.truth.q_wb, b.truth.q_wb)
    assert np.array_equal(a.trace.command_rad, b.trace.command_rad)
    assert dumps_json(a.document()) == dumps_json(b.document())  # NaN fall time as null
    assert not np.array_equal(a.truth.q_wb, c.truth.q_wb)


def test_loop_without_control_is_the_open_loop_trot() -> None:
    """Zero offsets and an untouched CPG: the closed loop is run_trot, bit for bit."""

    class Nothing:
        def act(self, obs: Observation, cpg: Cpg) -> np.ndarray:
            return np.zeros(8)

    preset = load_preset(preset_path("trot_2p5hz"))
    variant = variant_preset("velcro")
    ref = run_trot(RunRequest(103, 1.5, preset, variant)).truth
    rng = np.random.default_rng(103)
    world = trot_world(preset, variant)
    world.perturb_start((0.0, rng.normal(0.0, 0.002), 0.0), rng.normal(0.0, 0.01))
    cpg = Cpg(preset.cpg, rng)
    servos = ServoBank(preset.servo, np.zeros(len(SERVO_ACTUATORS)))
    rec = TruthRecorder(world, len(ref))
    dist = Disturbances(world, variant)
    run_loop(world, cpg, servos, OpenFeedback(), Nothing(), dist, rec, len(ref))
    assert np.array_equal(rec.truth().q_wb, ref.q_wb)
    assert np.array_equal(rec.truth().p_wb_m, ref.p_wb_m)


def test_speed_hold_with_truth_tracks_better_than_open_loop() -> None:
    """speed_steps to the 0.4 m/s step and the end of the uphill section: the feed-forward
    map alone falls behind, the hold fed the truth does not (tuning seed 100; measured
    open 0.034 vs truth 0.018 m/s)."""
    o = run_closed_loop("speed_steps", "open", 100, duration_s=7.0).scores
    t = run_closed_loop("speed_steps", "truth", 100, duration_s=7.0).scores
    assert t.speed_tracking_rmse_mps < 0.75 * o.speed_tracking_rmse_mps, (o, t)


def test_reflex_levels_the_trunk_on_the_10deg_ramp() -> None:
    """Tilt RMS on the ramp's first metres (seed 100; measured open 12.2°, truth 7.2°)."""
    o = run_closed_loop("slope_run", "open", 100, duration_s=4.5).scores
    t = run_closed_loop("slope_run", "truth", 100, duration_s=4.5).scores
    assert t.trunk_tilt_rms_deg < 0.8 * o.trunk_tilt_rms_deg, (o, t)


def _smap() -> SpeedMap:
    return SpeedMap((0.1, 0.3, 0.5), (2.5, 2.5, 2.5), (0.1, 0.2, 0.3))


def test_speed_map_interpolates_and_holds_its_ends() -> None:
    m = _smap()
    assert m.command(0.2) == pytest.approx((2.5, 0.15))
    assert m.command(9.0) == (2.5, 0.3) and m.command(-1.0) == (2.5, 0.1)
    shipped = load_speed_map()
    assert shipped.min_speed_mps < 0.2 and shipped.max_speed_mps > 0.4  # the targets fit
    assert "speed_map.py" in shipped.source  # provenance


def test_bad_speed_map_file_is_an_input_error(tmp_path) -> None:
    p = tmp_path / "m.toml"
    p.write_text(
        "[points]\nspeed_mps = [0.3, 0.1]\nfrequency_hz = [2, 2]\nhip_amplitude_rad = [0.1, 0.2]\n"
    )
    with pytest.raises(InputError, match="increase"):
        load_speed_map(p)
    p.write_text("x = 1\n")
    with pytest.raises(InputError, match="points"):
        load_speed_map(p)


def _cpg() -> Cpg:
    return Cpg(load_preset(preset_path("trot_2p5hz")).cpg, np.random.default_rng(0))


def test_speed_hold_anti_windup_and_limits() -> None:
    """A robot that never moves: the command climbs to the map's end at the slew limit and
    the integral stops at the correction limit instead of winding up."""
    p = SpeedHoldParams(kp=0.2, ki=2.0, max_correction_mps=0.1, slew_mps_per_s=0.5, start_s=0.0)
    hold = SpeedHold(p, _smap(), SpeedProfile((0.0,), (0.45,)), 0.01)
    cpg = _cpg()
    commands = []
    for k in range(1000):
        hold.act(Observation(t_s=0.01 * k, valid=True, forward_speed_mps=0.0), cpg)
        commands.append(hold.command_mps)
        cpg.step(0.01)
    assert np.all(np.diff(commands) <= 0.5 * 0.01 + 1e-12)
    assert commands[-1] == pytest.approx(0.5)  # the map's end
    assert hold.integral_mps <= 0.1 + 1e-12
    assert cpg.hip_amplitude_rad == pytest.approx(0.3)
    # Open loop (invalid observations): the feed-forward alone.
    ff = SpeedHold(p, _smap(), SpeedProfile((0.0,), (0.2,)), 0.01)
    ff.act(Observation(t_s=5.0, valid=False), cpg)
    assert ff.command_mps == pytest.approx(0.2) and cpg.hip_amplitude_rad == pytest.approx(0.15)


def test_speed_hold_averages_over_one_gait_cycle() -> None:
    hold = SpeedHold(SpeedHoldParams(start_s=0.0), _smap(), SpeedProfile((0.0,), (0.3,)), 0.01)
    cpg = _cpg()
    for k in range(300):  # a speed oscillating at the gait frequency averages to its mean
        v = 0.3 + 0.1 * math.sin(2 * math.pi * 2.5 * 0.01 * k)
        hold.act(Observation(t_s=0.01 * k, valid=True, forward_speed_mps=v), cpg)
        cpg.step(0.01)
    assert hold.cycle_speed_mps() == pytest.approx(0.3, abs=0.02)


def test_reflex_signs() -> None:
    """Nose down (positive pitch): the rear knees flex; left side up (positive roll): the
    left knees flex; nothing inside the deadbands."""
    p = ReflexParams(lowpass_s=0.0, kp_roll=1.0)
    cpg = _cpg()
    r = AttitudeReflex(p, 0.01)
    for k in range(50):
        out = r.act(Observation(t_s=0.01 * k, valid=True, pitch_rad=0.2, roll_rad=0.0), cpg)
    assert np.all(out[:4] == 0.0)
    assert out[6] > 0.05 and out[7] > 0.05 and out[4] == 0.0 and out[5] == 0.0
    r = AttitudeReflex(p, 0.01)
    out = r.act(Observation(t_s=0.0, valid=True, pitch_rad=0.0, roll_rad=0.3), cpg)
    assert out[4] > 0 and out[6] > 0 and out[5] == 0 and out[7] == 0
    r = AttitudeReflex(p, 0.01)
    out = r.act(Observation(t_s=0.0, valid=True, pitch_rad=0.03, roll_rad=0.05), cpg)
    assert np.all(out == 0.0)
    assert np.all(r.act(Observation(t_s=0.0, valid=False), cpg) == 0.0)
    both = ControllerSum(r, r)
    assert both.act(Observation(t_s=0.0, valid=False), cpg).shape == (8,)


def test_cpg_setters() -> None:
    cpg = _cpg()
    cpg.set_frequency_hz(3.0)
    cpg.set_hip_amplitude_rad(0.2)
    assert cpg.frequency_hz == pytest.approx(3.0) and cpg.hip_amplitude_rad == 0.2
    with pytest.raises(ValueError):
        cpg.set_frequency_hz(0.0)
    with pytest.raises(ValueError):
        cpg.set_hip_amplitude_rad(-0.1)


def test_payload_drop_and_push() -> None:
    preset = load_preset(preset_path("trot_2p5hz"))
    variant = variant_preset("velcro")
    world = trot_world(preset, variant)
    trunk = world.model.body("trunk").id
    m0 = float(world.model.body_mass[trunk])
    push = Push(0.1, 0.2, (0.0, 5.0, 0.0), height_m=0.02)
    d = Disturbances(world, variant, (push,), (PayloadDrop(0.5, Payload(0.3)),))
    d.apply(0.0)
    assert float(world.model.body_mass[trunk]) == m0 and not world.data.xfrc_applied.any()
    d.apply(0.15)
    assert world.data.xfrc_applied[trunk, 1] == 5.0
    assert world.data.xfrc_applied[trunk, 3] == pytest.approx(-0.1)  # r × F about x
    d.apply(0.6)
    assert not world.data.xfrc_applied.any()
    loaded = compile_variant(replace(variant, payload=Payload(0.3), name="x")).model
    assert float(world.model.body_mass[trunk]) == pytest.approx(m0 + 0.3)
    assert float(world.model.body_mass[trunk]) == float(loaded.body_mass[trunk])
    assert push.impulse_n_s == pytest.approx(1.0)


def test_terrain() -> None:
    hf = ramp(math.radians(10.0), start_x_m=0.3)
    x = np.array([-1.0, 0.3, 1.3])
    assert ground_height_m(hf, x, np.zeros(3)) == pytest.approx(
        [0.0, 0.0, math.tan(math.radians(10.0))], abs=1e-9
    )
    a = rough(np.random.default_rng([5, 4]), 0.01)
    b = rough(np.random.default_rng([5, 4]), 0.01)
    c = rough(np.random.default_rng([6, 4]), 0.01)
    assert a == b and a != c
    grid = np.asarray(a.elevation_m)
    assert 0.005 < float(np.std(grid)) < 0.012
    assert get_cl_scenario("rough_run").variant(5) == get_cl_scenario("rough_run").variant(5)


def test_profile_and_bad_input() -> None:
    p = SpeedProfile((0.0, 4.5, 7.5), (0.2, 0.4, 0.3))
    assert p.at(1.0) == 0.2 and p.at(4.5) == 0.4 and p.at(100.0) == 0.3
    assert list(p.over(np.array([0.0, 5.0, 8.0]))) == [0.2, 0.4, 0.3]
    with pytest.raises(InputError, match="scenario"):
        run_closed_loop("nope", "truth", 0)
    with pytest.raises(InputError, match="feedback"):
        run_closed_loop("push_run", "ideal", 0)
    with pytest.raises(InputError, match="seed"):
        run_closed_loop("push_run", "truth", -1)
    with pytest.raises(InputError, match="duration"):
        run_closed_loop("push_run", "truth", 0, duration_s=0.0)
    off = ControlConfig(reflex_on=False, speed_hold_on=False)
    r = run_closed_loop("push_run", "truth", 0, duration_s=1.0, control=off)
    assert np.all(r.trace.offsets_rad == 0.0)


def test_render_replays_a_closed_loop_run_on_its_own_terrain() -> None:
    """``trotlab render`` rebuilds the run's model from its log record: a closed-loop run's
    scenario robot with the seed's terrain, a simulate run's named variant, else the shipped
    scene."""
    from sim.closed_loop.scenarios import get_cl_scenario
    from sim.variant_spec import variant_preset
    from trotlab.experiments.render import run_variant

    record = {"scenario": "rough_run", "seed": 3, "imu_mount": "velcro"}
    got = run_variant({"trotlab.run": {"closed_loop": record}})
    assert got == get_cl_scenario("rough_run").variant(3, "velcro")
    assert got != get_cl_scenario("rough_run").variant(4, "velcro")  # the seed's own ground
    named = {"trotlab.run": {"model_variant": {"name": "velcro_uphill_5deg"}}}
    assert run_variant(named) == variant_preset("velcro_uphill_5deg")
    assert run_variant({"trotlab.run": {"model_variant": {"name": "made_up"}}}) is None
    assert run_variant({}) is None
