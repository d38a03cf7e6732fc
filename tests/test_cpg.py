"""CPG oscillators, the preset loader and the RC-servo model."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from estimation.errors import InputError
from sim.cpg import (
    Cpg,
    CpgParams,
    GaitPreset,
    control_frames,
    control_step,
    load_preset,
    preset_path,
)
from sim.servo import ServoBank, ServoParams

DT_S = 0.01


def _run(params: CpgParams, seconds: float, seed: int = 0) -> tuple[Cpg, np.ndarray]:
    cpg = Cpg(params, np.random.default_rng(seed))
    out = np.array([cpg.step(DT_S).copy() for _ in range(int(round(seconds / DT_S)))])
    return cpg, out


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + math.pi) % (2.0 * math.pi) - math.pi


def test_trot_phases_converge_from_jittered_start() -> None:
    params = CpgParams(phase_jitter_rad=0.6, stand_s=0.2)
    cpg, _ = _run(params, 4.0, seed=5)
    ph = cpg.phase_rad
    # Diagonal pairs in phase, pairs in anti-phase (FL, FR, RL, RR).
    assert abs(_wrap(ph[0] - ph[3])) < 0.02
    assert abs(_wrap(ph[1] - ph[2])) < 0.02
    assert abs(abs(_wrap(ph[0] - ph[1])) - math.pi) < 0.02


def test_without_coupling_the_jitter_stays() -> None:
    params = CpgParams(phase_jitter_rad=0.6, coupling_weight=0.0)
    cpg0 = Cpg(params, np.random.default_rng(5))
    start = cpg0.phase_rad
    cpg, _ = _run(params, 4.0, seed=5)
    np.testing.assert_allclose(_wrap(cpg.phase_rad - start - 2 * math.pi * 2.5 * 4.0), 0, atol=1e-6)


def test_frequency_and_stand_phase() -> None:
    params = CpgParams(
        frequency_hz=2.5,
        stand_s=0.5,
        phase_jitter_rad=0.0,
        hip_offset_front_rad=-0.09,
        hip_offset_rear_rad=0.09,
        knee_offset_rad=0.05,
    )
    cpg, out = _run(params, 3.0)
    n_stand = int(0.5 / DT_S)
    # Standing: every set-point is the home pose (amplitude still zero), offsets included:
    # the model's home keyframe is the equilibrium with every servo at 0 (no start kick).
    np.testing.assert_array_equal(out[:n_stand], 0.0)
    # The offsets ramp in with the gait and are reached once the amplitude has settled.
    np.testing.assert_allclose(np.mean(out[-200:, :2]), -0.09, atol=0.01)
    np.testing.assert_allclose(np.mean(out[-200:, 2:4]), 0.09, atol=0.01)
    assert cpg.amp == pytest.approx(np.ones(4), abs=0.02)
    # Dominant frequency of the hip set-point in the last 2 s equals the CPG frequency.
    hip = out[-200:, 0] - np.mean(out[-200:, 0])
    f = np.fft.rfftfreq(hip.size, DT_S)
    assert f[np.argmax(np.abs(np.fft.rfft(hip)))] == pytest.approx(2.5, abs=0.01)


@pytest.mark.parametrize("duty", [0.4, 0.5, 0.65])
def test_duty_factor_is_the_stance_share(duty: float) -> None:
    params = CpgParams(duty_factor=duty, stand_s=0.0, amplitude_gain=20.0, phase_jitter_rad=0)
    _, out = _run(params, 4.0)
    hip = out[-200:, 0]
    knee = out[-200:, 4]
    retracting = np.diff(hip) > 0  # stance: the leg sweeps backwards
    assert np.mean(retracting) == pytest.approx(duty, abs=0.03)
    # The knee flexes only while the leg swings forward.
    assert np.all(knee[1:][retracting] <= params.knee_offset_rad + 1e-9)
    peak = params.knee_offset_rad + params.knee_amplitude_front_rad
    assert np.max(knee) == pytest.approx(peak, abs=0.01)


def test_shipped_preset_loads() -> None:
    preset = load_preset(preset_path("trot_2p5hz"))
    assert isinstance(preset, GaitPreset)
    assert preset.cpg.frequency_hz == 2.5
    assert preset.cpg.phase_offsets_rad == pytest.approx((0.0, math.pi, math.pi, 0.0))
    assert 50.0 <= preset.servo.command_rate_hz <= 100.0


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[cpg]\nfrequency_hz = \n", "not valid TOML"),
        ("[cpg]\nfrequncy_hz = 2.0\n", "unknown field 'frequncy_hz'"),
        ("[cpg]\nfrequency_hz = 'fast'\n", "must be a number"),
        ("[cpg]\nfrequency_hz = -1.0\n", "frequency_hz must be in"),
        ("[cpg]\nphase_offsets_rad = [0, 1]\n", "4 values"),
        ("[gait]\nfrequency_hz = 2.0\n", "unknown table '[gait]'"),
        ("[servo]\ntorque_n_m = 0\n", "torque_n_m must be > 0"),
    ],
)
def test_bad_preset_raises_input_error(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_preset(path)
    message = str(info.value)
    assert needle in message
    assert str(path) in message
    assert "\n" not in message


def test_broken_toml_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[cpg]\nduty_factor = 0.5\nfrequency_hz = = 2\n")
    with pytest.raises(InputError, match="line 3"):
        load_preset(path)


def test_missing_preset_file_and_unknown_name(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="gait preset file not found"):
        load_preset(tmp_path / "nope.toml")
    with pytest.raises(InputError, match="is a folder"):
        load_preset(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    with pytest.raises(InputError, match="not UTF-8 text"):  # was a UnicodeDecodeError
        load_preset(tmp_path / "bin.toml")
    with pytest.raises(InputError, match="trot_2p5hz"):
        preset_path("gallop")


def test_servo_speed_limit_and_deadband() -> None:
    params = ServoParams(command_rate_hz=100.0, max_speed_rad_s=5.0, deadband_rad=0.01)
    bank = ServoBank(params, np.zeros(2))
    # A 1 rad step is followed at 5 rad/s: 0.05 rad per 10 ms frame.
    sp = [bank.update(np.array([1.0, 0.0])).copy() for _ in range(10)]
    np.testing.assert_allclose(sp[0], [0.05, 0.0])
    np.testing.assert_allclose(sp[9], [0.5, 0.0])
    # A change inside the deadband is ignored, a larger one is taken.
    bank = ServoBank(params, np.zeros(1))
    assert bank.update(np.array([0.008]))[0] == 0.0
    assert bank.update(np.array([0.02]))[0] == pytest.approx(0.02)
    with pytest.raises(ValueError):
        ServoParams(max_speed_rad_s=0.0)


def test_params_are_frozen() -> None:
    params = CpgParams()
    with pytest.raises(AttributeError):
        params.frequency_hz = 3.0  # type: ignore[misc]
    assert replace(params, frequency_hz=3.0).frequency_hz == 3.0


def test_setpoints_do_not_advance_and_time_is_kept() -> None:
    cpg = Cpg(CpgParams(stand_s=0.0), np.random.default_rng(3))
    for _ in range(50):
        out = cpg.step(DT_S)
    first = out.copy()
    phase = cpg.phase_rad
    np.testing.assert_array_equal(cpg.setpoints(), first)
    np.testing.assert_array_equal(cpg.phase_rad, phase)
    assert cpg.t_s == pytest.approx(50 * DT_S, abs=1e-12)
    # Warped phase: stance in [0, π), swing in [π, 2π), and the knee flexes only in swing.
    vt = cpg.warped_phase_rad()
    assert np.all((vt >= 0.0) & (vt < 2.0 * math.pi))
    knee_flexed = first[4:] > cpg.params.knee_offset_rad + 1e-12
    assert np.all(vt[knee_flexed] > math.pi)


def test_fused_control_step_equals_cpg_then_servos() -> None:
    preset = load_preset(preset_path("trot_2p5hz"))
    cpg_a = Cpg(preset.cpg, np.random.default_rng(9))
    cpg_b = Cpg(preset.cpg, np.random.default_rng(9))
    bank_a = ServoBank(preset.servo, np.zeros(8))
    bank_b = ServoBank(preset.servo, np.zeros(8))
    fused = control_step(cpg_b, bank_b)
    for _ in range(300):
        separate = bank_a.update(cpg_a.step(bank_a.dt_s))
        np.testing.assert_array_equal(fused(), separate)
    np.testing.assert_array_equal(cpg_a.phase_rad, cpg_b.phase_rad)
    np.testing.assert_array_equal(bank_a.accepted_rad, bank_b.accepted_rad)
    assert cpg_b.t_s == pytest.approx(3.0, abs=1e-9)


def test_servo_bank_checks_the_command_shape() -> None:
    bank = ServoBank(ServoParams(), np.zeros(3))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        bank.update(np.zeros(4))
    # The returned array is internal: changing it does not change the servo state.
    out = bank.update(np.array([1.0, 0.0, -1.0]))
    out[:] = 7.0
    assert np.all(np.abs(bank.setpoint_rad) < 1.0)
    with pytest.raises(ValueError, match="8 servos"):
        control_step(Cpg(CpgParams(), np.random.default_rng(0)), bank)


def test_control_frames_equal_the_frame_by_frame_calls():
    """The compiled frame recorder (sim.control_replay's replay) keeps exactly what a loop of
    Cpg.step, ServoBank.update, warped_phase_rad and amp gives, frame by frame."""
    gait = load_preset(preset_path("trot_2p5hz"))
    params = replace(gait.cpg, stand_s=0.3)
    a_cpg, a_srv = Cpg(params, np.random.default_rng(4)), ServoBank(gait.servo, np.zeros(8))
    b_cpg, b_srv = Cpg(params, np.random.default_rng(4)), ServoBank(gait.servo, np.zeros(8))
    cmd, srv, phase, amp = control_frames(a_cpg, a_srv, 250)
    for k in range(250):
        sp = b_cpg.step(b_srv.dt_s)
        np.testing.assert_array_equal(cmd[k], sp)
        np.testing.assert_array_equal(srv[k], b_srv.update(sp))
        np.testing.assert_array_equal(phase[k], b_cpg.warped_phase_rad())
        np.testing.assert_array_equal(amp[k], b_cpg.amp)
    np.testing.assert_array_equal(a_cpg.buf, b_cpg.buf)
    np.testing.assert_array_equal(a_srv.buf, b_srv.buf)
    assert np.ptp(amp) > 0.5 and np.ptp(srv) > 0.1  # the frames cover the start and the gait
