"""Scenario runner, registry, determinism and the ``trotlab simulate`` command."""

from __future__ import annotations

import json
import math
from dataclasses import fields, replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from estimation.errors import InputError
from estimation.types import TruthSeries
from sim.cpg import Cpg, GaitPreset, control_step, load_preset, preset_path
from sim.scenarios import (
    SCENARIOS,
    ScenarioSpec,
    get_scenario,
    run_scenario,
    run_trot,
    scenario_names,
    trot_loop,
)
from sim.servo import ServoBank
from sim.truth import TruthRecorder
from sim.variant_spec import VELCRO_MOUNT
from sim.world import SERVO_ACTUATORS, World
from trotlab.cli import main


def test_short_trot_walks_forward_without_falling(cheetah_run) -> None:
    s = cheetah_run.summary
    assert s["fell"] is False
    assert s["min_trunk_height_m"] > 0.1
    assert 0.2 < s["mean_speed_mps"] < 0.6
    assert s["distance_m"] > 0.4
    assert s["gait_freq_hz"] == pytest.approx(2.5, abs=0.15)
    assert s["mujoco_warnings"] == {}
    truth = cheetah_run.truth
    assert isinstance(truth, TruthSeries)
    assert len(truth) == 3000
    # Contacts: trot alternates the diagonal pairs, so FL and RR are mostly together.
    c = truth.contacts[1500:]
    assert np.mean(c[:, 0] == c[:, 3]) > np.mean(c[:, 0] == c[:, 1])


@pytest.mark.parametrize("seed", [0, 11])
def test_six_second_run_matches_the_report(seed: int) -> None:
    # 2012 report: trot at 2.5 Hz (§6.1), ≈ 0.4 m/s (§6.3.2), roll ±3°, pitch ±5° (§6.3.1),
    # acceleration at twice the gait frequency (§5.1). Bands from issue #2.
    s = run_scenario("cheetah_run", seed=seed, duration_s=6.0).summary
    assert s["fell"] is False
    assert 0.3 <= s["mean_speed_mps"] <= 0.5
    assert 2.0 <= s["roll_amp_deg"] <= 4.0
    assert 3.0 <= s["pitch_amp_deg"] <= 7.0
    # The trunk under the board moves at twice the gait frequency; the board on its Velcro pad
    # (the default model) rings at the pad's shear resonance in the forward direction.
    assert s["trunk_accel_z_peak_hz"] == pytest.approx(5.0, abs=0.2)
    assert s["trunk_accel_x_peak_hz"] == pytest.approx(5.0, abs=0.2)
    # The share of 2f in the trunk's vertical power: 0.48 on the shipped model (seed 0); the hard
    # feet and hip-gear strikes of the default model add broadband power (0.36 / 0.39 on seeds
    # 0 / 11, measured when the trunk fields were added).
    assert s["trunk_accel_z_2f_share"] > 0.3
    assert s["accel_z_peak_hz"] == pytest.approx(5.0, abs=0.2)
    assert s["accel_x_peak_hz"] == pytest.approx(VELCRO_MOUNT.shear_freq_hz, abs=1.5)


@pytest.mark.slow
def test_thirty_second_run_stays_upright() -> None:
    s = run_scenario("cheetah_run", seed=0, duration_s=30.0).summary
    assert s["fell"] is False
    assert s["min_trunk_height_m"] > 0.12
    assert s["mean_speed_mps"] > 0.3


# Seed 7, 3 s: the conftest fixture (cheetah_run's default model, velcro), measured on the commit
# that made velcro the default (issue 10). Seeds 8, 9 and 10 give distances 0.7649 … 0.7671 m,
# roll 2.60 … 2.91°, pitch 4.76 … 5.14° and 2f shares 0.59 … 0.69 (z) / 0.28 … 0.29 (x), so a
# relative tolerance of 1e-3 (a third of the seed-to-seed spread of the distance, far less for
# the rest) tells a change of behaviour from float noise of another CPU or MuJoCo build.
_GOLDEN_SEED7_3S = {
    "distance_m": 0.7651383139605417,
    "mean_speed_mps": 0.3982669599463355,
    "roll_amp_deg": 2.9579200839166786,
    "pitch_amp_deg": 5.331177140107762,
    "accel_z_2f_share": 0.5638692925094655,
    "accel_x_2f_share": 0.2559132683523353,
    "min_trunk_height_m": 0.13879838604614453,
    "imu_pitch_amp_deg": 5.458314953599562,
}
# The same run on the rigid (shipped) model. Before the start-from-rest fix of issue 10 (the
# CPG's offsets ramp in with the gait) this test held 0.710385 m, 0.374545 m/s, 2.8991°,
# 5.4170°, 0.62594, 0.58385, 0.142698 m: the fix moved them by +0.4 %, −3.2 %, +7.1 %, −4.5 %,
# −3.2 %, +5.9 % and −0.8 %. Seeds 8–10: distances 0.7138 … 0.7191 m, roll 2.98 … 3.26°.
_GOLDEN_SEED7_3S_RIGID = {
    "distance_m": 0.7133992686996369,
    "mean_speed_mps": 0.3625930979081901,
    "roll_amp_deg": 3.103559137453159,
    "pitch_amp_deg": 5.1749569528492625,
    "accel_z_2f_share": 0.6062185134813554,
    "accel_x_2f_share": 0.6184747486939863,
    "min_trunk_height_m": 0.14159665646171857,
}


def test_seeded_trot_matches_its_golden_summary(cheetah_run) -> None:
    s = cheetah_run.summary
    assert s["model_variant"] == "velcro"
    for key, value in _GOLDEN_SEED7_3S.items():
        assert s[key] == pytest.approx(value, rel=1e-3), key
    assert s["gait_freq_hz"] == pytest.approx(2.5, abs=0.01)


def test_seeded_rigid_trot_matches_its_golden_summary() -> None:
    s = run_scenario("cheetah_run", seed=7, duration_s=3.0, variant="rigid").summary
    assert s["model_variant"] == "rigid"
    for key, value in _GOLDEN_SEED7_3S_RIGID.items():
        assert s[key] == pytest.approx(value, rel=1e-3), key
    # On a rigid mount the IMU's oscillation is the trunk's.
    assert s["imu_pitch_amp_deg"] == s["pitch_amp_deg"]


def test_same_seed_gives_identical_truth(cheetah_run) -> None:
    again = run_scenario("cheetah_run", seed=7, duration_s=3.0).truth
    for f in fields(TruthSeries):
        a, b = getattr(cheetah_run.truth, f.name), getattr(again, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
    other = run_scenario("cheetah_run", seed=8, duration_s=3.0).truth
    assert not np.array_equal(other.p_wb_m, cheetah_run.truth.p_wb_m)


def test_metadata_records_seed_and_parameters(cheetah_run) -> None:
    meta = cheetah_run.metadata()
    assert meta["seed"] == 7 and meta["scenario"] == "cheetah_run"
    assert meta["cpg"]["frequency_hz"] == 2.5
    assert meta["duration_s"] == 3.0 and meta["physics_dt_s"] == 0.001
    back = json.loads(json.dumps(meta))  # plain JSON: tuples come back as lists
    assert back["cpg"]["phase_offsets_rad"] == list(meta["cpg"]["phase_offsets_rad"])
    assert {k: v for k, v in back.items() if k not in ("cpg", "servo")} == {
        k: v for k, v in meta.items() if k not in ("cpg", "servo")
    }


def test_summary_holds_no_wall_clock_figure(cheetah_run) -> None:
    """The summary goes into the log: only the seed and parameters may decide it."""
    assert "realtime_factor" not in cheetah_run.summary
    assert cheetah_run.realtime_factor == pytest.approx(3.0 / cheetah_run.wall_time_s)


class _ReferenceController:
    """The CPG and servo equations of sim/cpg.py and sim/servo.py, written out in plain Python.

    One call is one control period: Euler step of the coupled phase oscillators and the
    critically damped amplitudes, the duty-factor phase warp, the hip/knee set-points, then
    the servo deadband and speed limit. Same operation order as the compiled kernel.
    """

    def __init__(self, preset: GaitPreset, rng: np.random.Generator) -> None:
        c, s = preset.cpg, preset.servo
        self.c = c
        theta = list(c.phase_offsets_rad)
        jitter = rng.normal(0.0, c.phase_jitter_rad, 4)
        self.phase = [theta[i] + float(jitter[i]) for i in range(4)]
        self.psi = [[theta[j] - theta[i] for j in range(4)] for i in range(4)]
        self.amp, self.rate, self.t_s = [0.0] * 4, [0.0] * 4, 0.0
        self.hip_off = [c.hip_offset_front_rad] * 2 + [c.hip_offset_rear_rad] * 2
        self.knee_amp = [c.knee_amplitude_front_rad] * 2 + [c.knee_amplitude_rear_rad] * 2
        self.dt_s = 1.0 / s.command_rate_hz
        self.deadband, self.max_step = s.deadband_rad, s.max_speed_rad_s * self.dt_s
        self.accepted, self.setpoint = [0.0] * 8, [0.0] * 8

    def __call__(self) -> np.ndarray:
        c, dt = self.c, self.dt_s
        target = 0.0 if self.t_s < c.stand_s else 1.0
        omega = 2.0 * math.pi * c.frequency_hz
        dphi = []
        for i in range(4):
            coupling = sum(
                self.amp[j] * math.sin(self.phase[j] - self.phase[i] - self.psi[i][j])
                for j in range(4)
                if j != i
            )
            dphi.append(omega + c.coupling_weight * coupling)
        a = c.amplitude_gain
        for i in range(4):
            self.phase[i] += dt * dphi[i]
            self.rate[i] += dt * a * (0.25 * a * (target - self.amp[i]) - self.rate[i])
            self.amp[i] += dt * self.rate[i]
        self.t_s += dt
        command = [0.0] * 8
        for i in range(4):
            u = (self.phase[i] / (2.0 * math.pi)) % 1.0
            d = c.duty_factor
            vt = math.pi * u / d if u < d else math.pi + math.pi * (u - d) / (1.0 - d)
            r = self.amp[i]
            command[i] = r * (self.hip_off[i] - c.hip_amplitude_rad * math.cos(vt))
            command[4 + i] = r * (c.knee_offset_rad + self.knee_amp[i] * max(0.0, -math.sin(vt)))
        for i, cmd in enumerate(command):
            if abs(cmd - self.accepted[i]) > self.deadband:
                self.accepted[i] = cmd
            step = self.accepted[i] - self.setpoint[i]
            self.setpoint[i] += min(self.max_step, max(-self.max_step, step))
        return np.array(self.setpoint)


def _presets() -> list[GaitPreset]:
    base = load_preset(preset_path("trot_2p5hz"))
    odd = replace(
        base.cpg,
        frequency_hz=3.5,
        duty_factor=0.65,
        coupling_weight=9.0,
        phase_jitter_rad=0.8,
        stand_s=0.05,
        knee_offset_rad=0.1,
    )
    fast_servo = replace(base.servo, max_speed_rad_s=30.0, deadband_rad=0.0)
    return [
        base,
        GaitPreset(cpg=replace(base.cpg, frequency_hz=2.0), servo=base.servo),
        GaitPreset(cpg=odd, servo=fast_servo),
    ]


@pytest.mark.parametrize("which", [0, 1, 2])
def test_controller_kernel_matches_the_reference_equations(which: int) -> None:
    preset = _presets()[which]
    ref = _ReferenceController(preset, np.random.default_rng(which))
    cpg = Cpg(preset.cpg, np.random.default_rng(which))
    servos = ServoBank(preset.servo, np.zeros(8))
    fused = control_step(cpg, servos)
    out = np.array([fused().copy() for _ in range(400)])
    expected = np.array([ref() for _ in range(400)])
    # The kernel does the reference's operations in the same order: equal to the last bit.
    np.testing.assert_array_equal(out, expected)
    np.testing.assert_array_equal(cpg.phase_rad, ref.phase)
    np.testing.assert_array_equal(cpg.amp, ref.amp)
    np.testing.assert_array_equal(servos.accepted_rad, ref.accepted)
    assert np.ptp(expected[200:, 0]) > 0.1  # the gait is running, not a trivial comparison


def test_trot_loop_matches_a_plain_loop() -> None:
    preset = _presets()[0]
    nstep = 800  # 0.5 s standing, then the gait starts

    def world() -> World:
        w = World()
        w.set_servo_gains(SERVO_ACTUATORS, preset.servo.kp_n_m_rad, preset.servo.torque_n_m)
        w.reset_home()
        return w

    # Plain loop: reference controller every 10 steps, one numpy row copy per step.
    w_ref = world()
    ref = _ReferenceController(preset, np.random.default_rng(4))
    rows_ref = np.empty((nstep, w_ref.nsensordata))
    for k in range(nstep):
        if k % 10 == 0:
            w_ref.set_servo_targets(ref())
        mujoco.mj_step(w_ref.model, w_ref.data)
        rows_ref[k] = w_ref.sensordata
    w = world()
    cpg = Cpg(preset.cpg, np.random.default_rng(4))
    servos = ServoBank(preset.servo, np.zeros(8))
    recorder = TruthRecorder(w, nstep)
    trot_loop(w, cpg, servos, recorder, 550)
    trot_loop(w, cpg, servos, recorder, 250)  # appends to the same recorder
    assert recorder.count == nstep
    np.testing.assert_array_equal(recorder.rows, rows_ref)
    # Without a recorder the physics is the same.
    w_bare = world()
    cpg_bare = Cpg(preset.cpg, np.random.default_rng(4))
    trot_loop(w_bare, cpg_bare, ServoBank(preset.servo, np.zeros(8)), None, nstep)
    np.testing.assert_array_equal(w_bare.data.qpos, w_ref.data.qpos)
    with pytest.raises(ValueError, match="room"):
        trot_loop(w, cpg, servos, recorder, 1)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"name": "cheetah_fly"}, "unknown scenario 'cheetah_fly'"),
        ({"duration_s": -1.0}, "duration"),
        ({"duration_s": float("nan")}, "duration"),
        ({"seed": -3}, "seed"),
    ],
)
def test_bad_input_raises_input_error(kwargs: dict, needle: str) -> None:
    name = kwargs.pop("name", "cheetah_run")
    with pytest.raises(InputError, match=needle):
        run_scenario(name, **kwargs)


def test_registry_lists_every_scenario_and_is_extended_by_copy() -> None:
    names = (
        "calib_run",
        "cheetah_run",
        "cheetah_slip",
        "orient_run",
        "six_position",
        "static_bias",
    )
    assert scenario_names() == names == SCENARIOS.names()
    assert [spec.name for spec in SCENARIOS] == [  # the order the registry module lists them
        "cheetah_run",
        "cheetah_slip",
        "calib_run",
        "six_position",
        "static_bias",
        "orient_run",
    ]
    with pytest.raises(ValueError, match="listed twice"):
        SCENARIOS.with_specs(ScenarioSpec("cheetah_run", run_trot))
    spec = ScenarioSpec(
        "test_tiny_trot", lambda req: run_trot(req, "test_tiny_trot"), default_duration_s=0.2
    )
    mine = SCENARIOS.with_specs(spec)
    assert get_scenario("test_tiny_trot", mine) is spec and len(mine) == len(SCENARIOS) + 1
    assert "test_tiny_trot" not in SCENARIOS  # the default registry never changes
    with pytest.raises(InputError, match="unknown scenario 'test_tiny_trot'"):
        run_scenario("test_tiny_trot", seed=1)
    res = run_scenario("test_tiny_trot", seed=1, registry=mine)
    assert res.scenario == "test_tiny_trot" and len(res.truth) == 200


def test_cli_simulate_json_and_npz(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "truth.npz"
    argv = ["simulate", "cheetah_run", "--seed", "2", "--duration", "2", "-o", str(out), "--json"]
    code = main(argv)
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    for key in (
        "distance_m",
        "mean_speed_mps",
        "gait_freq_hz",
        "roll_amp_deg",
        "pitch_amp_deg",
        "fell",
        "realtime_factor",
        "seed",
        "scenario",
        "duration_s",
    ):
        assert key in summary
    assert summary["seed"] == 2 and summary["duration_s"] == 2.0
    assert summary["realtime_factor"] > 0  # wall clock: printed, never logged
    with np.load(out) as z:
        assert z["p_wb_m"].shape == (2000, 3)
        assert z["q_ws"].shape == (2000, 4)
        assert json.loads(str(z["metadata_json"]))["seed"] == 2


def _err_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


def test_cli_unknown_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "no_such_run", "--duration", "1"]) == 2
    assert "unknown scenario" in _err_line(capsys)


def test_cli_negative_duration(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "cheetah_run", "--duration", "-2"]) == 2
    assert "duration" in _err_line(capsys)


def test_cli_broken_toml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "broken.toml"
    bad.write_text("[cpg\nfrequency_hz = 2.5\n")
    assert main(["simulate", "cheetah_run", "--duration", "1", "--config", str(bad)]) == 2
    err = _err_line(capsys)
    assert "broken.toml" in err and "TOML" in err


def test_cli_bad_output_suffix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = str(tmp_path / "x.csv")
    assert main(["simulate", "cheetah_run", "--duration", "0.1", "-o", bad]) == 2
    assert ".npz" in _err_line(capsys)


def test_cli_sweep(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "cheetah_run", "--duration", "2", "--sweep", "2.0,3.0", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["cpg_frequency_hz"] for r in rows] == [2.0, 3.0]
    assert main(["simulate", "cheetah_run", "--sweep", "fast"]) == 2
    _err_line(capsys)


def test_bench_sim_prints_both_rates_and_ratio(capsys: pytest.CaptureFixture[str]) -> None:
    # Runs the benchmark briefly to check its output; no speed is asserted here.
    assert main(["bench", "sim", "--json", "--duration", "0.05", "--repeats", "1"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["bare_steps_per_s"] > 0 and res["full_steps_per_s"] > 0
    assert res["ratio"] == pytest.approx(res["full_steps_per_s"] / res["bare_steps_per_s"])
    assert res["nstep"] == 50
    # Sensors and the log add their cost to the loop's: the combined rate is the harmonic sum.
    per_step = 1.0 / res["full_steps_per_s"] + (res["sensors_s"] + res["log_write_s"]) / 50
    assert res["full_with_sensors_log_steps_per_s"] == pytest.approx(1.0 / per_step)
    assert res["ratio_with_sensors_log_vs_trot_physics"] == pytest.approx(
        res["full_with_sensors_log_steps_per_s"] / res["trot_physics_steps_per_s"]
    )
    assert len(res["trot_physics_rates"]) == 1
    assert 0 < res["ratio_with_sensors_log"] < res["ratio"]
    # The estimate-fed closed loop (issue 12) against the bare loop of its own robot.
    assert res["in_loop_nstep"] == 50 and res["in_loop_scenario"] == "speed_steps"
    assert res["ratio_in_loop"] == pytest.approx(
        res["in_loop_steps_per_s"] / res["bare_steps_per_s_in_loop_variant"]
    )
    assert res["in_loop_realtime_factor"] == pytest.approx(res["in_loop_steps_per_s"] * 1e-3)
    assert main(["bench", "sim", "--duration", "0.05", "--repeats", "1", "--no-in-loop"]) == 0
    assert "ratio_in_loop" not in capsys.readouterr().out


def test_same_seed_writes_byte_identical_logs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two ``simulate`` runs with one seed give the same file, byte for byte (the wall-clock
    realtime factor is only in the printed summary)."""
    paths = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    for path in paths:
        argv = ["simulate", "cheetah_run", "--seed", "3", "--duration", "1", "-o", str(path)]
        assert main([*argv, "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["realtime_factor"] > 0
    assert paths[0].read_bytes() == paths[1].read_bytes()
    from estimation.logio import read_log

    assert "realtime_factor" not in read_log(paths[0]).run["summary"]


def test_library_errors_name_fields_and_the_cli_names_its_options(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(InputError) as info:
        run_scenario("cheetah_run", seed=-1)
    assert info.value.where == "seed" and "--" not in str(info.value)
    with pytest.raises(InputError) as info:
        run_scenario("cheetah_run", duration_s=0.0)
    assert info.value.where == "duration_s" and "--" not in str(info.value)
    assert main(["simulate", "cheetah_run", "--seed", "-1"]) == 2
    assert _err_line(capsys).startswith("trotlab: error: --seed: seed must be")


def test_run_log_holds_the_run_and_its_sensors(cheetah_run, cheetah_sensors, cheetah_log) -> None:
    """The seeded run's log (``sim.sensors.write_run_log``) reads back complete: every sample of
    the IMU, MoCap and truth, the seeds of each and every parameter, and the summary."""
    from estimation.logio import read_log
    from sim.imu_params import ImuParams

    log = read_log(cheetah_log, all_channels=True)
    assert log.complete
    # 3 s at 50 Hz reads (the first read is 20 ms in), 250 Hz MoCap frames, 1 kHz truth.
    counts = {c.topic: c.count for c in log.channels.values()}
    assert counts["/imu/data_raw"] == counts["/imu/raw"] == 149
    assert counts["/mocap/pose"] == 750 and len(log.truth) == 3000
    np.testing.assert_array_equal(log.imu.gyro_rad_s, cheetah_sensors.imu.imu.gyro_rad_s)
    np.testing.assert_array_equal(log.raw.flags, cheetah_sensors.imu.raw.flags)
    np.testing.assert_array_equal(log.truth.q_ws, cheetah_run.truth.q_ws)
    assert log.run["seeds"] == {"truth": 7, "imu": [7, 1], "mocap": [7, 2]}
    assert ImuParams.from_dict(log.run["imu_params"]) == cheetah_sensors.imu_params
    assert log.run["summary"]["distance_m"] == cheetah_run.summary["distance_m"]
    assert "realtime_factor" not in log.run["summary"]
