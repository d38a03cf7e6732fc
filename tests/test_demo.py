"""``trotlab demo`` end to end into a temporary folder (short trot), against golden values."""

from __future__ import annotations

import json

import pytest

from estimation.logio import read_log
from trotlab.cli import main

# Golden values of `trotlab demo --duration 3 --seed 1 --json`, re-measured when cheetah_run's
# default model became `velcro` (issue 10, branch realism2; first measured at 66b7a4e on the
# rigid model). Tolerance: 5 % of the standard deviation of the same number over seeds 0–4
# (3 s demos, measured at 66b7a4e on the rigid model; not re-measured on velcro): a change a
# twentieth of that seed-to-seed spread fails.
GOLDEN = {
    "ekf_roll_rmse_deg": (1.2340948998673986, 0.021),
    "ekf_pitch_rmse_deg": (1.8674076550904266, 0.019),
    "gyro_only_roll_rmse_deg": (0.7415368677967077, 0.049),
    "gyro_only_pitch_rmse_deg": (1.2253543821891446, 0.064),
    "speed_error_end_mps": (0.4488680656525762, 0.0084),
    "distance_m": (0.766013374325778, 0.00008),
}
GOLDEN_CORR = {  # forward acceleration vs truth, from the gait start
    "low-pass": (0.7438562495774524, 0.0013),
    "median": (0.6085438691477552, 0.0020),
    "Kalman": (0.862202032911904, 0.00085),
}
GOLDEN_RAW_CORR = (0.6094285915232426, 0.00058)


def test_demo_writes_log_report_and_figures(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out), "--duration", "3", "--seed", "1", "--json"]) == 0
    h = json.loads(capsys.readouterr().out)
    for key, (value, tol) in GOLDEN.items():
        assert h[key] == pytest.approx(value, abs=tol), key
    assert set(h["fwd_acc_corr"]) == set(GOLDEN_CORR)
    for key, (value, tol) in GOLDEN_CORR.items():
        assert h["fwd_acc_corr"][key] == pytest.approx(value, abs=tol), key
    raw_corr, raw_tol = GOLDEN_RAW_CORR
    assert h["fwd_acc_unfiltered"]["corr"] == pytest.approx(raw_corr, abs=raw_tol)
    assert h["seed"] == 1 and h["duration_s"] == 3.0 and h["fell"] is False
    assert h["imu"] == {"preset": "seed_2012", "rate_hz": 50.0, "gyro_range_dps": 2000,
                        "gyro_dlpf_hz": 256.0}  # fmt: skip
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "trotlab render trot.mcap" in md and "Roll/pitch error against truth" in md
    assert f"| attitude EKF | {h['ekf_roll_rmse_deg']:.2f} |" in md
    assert (out / "report.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    for png in ("attitude.png", "forward_accel.png", "speed.png"):
        assert (out / "figures" / png).read_bytes()[:4] == b"\x89PNG"
    log = read_log(out / "trot.mcap")
    assert log.truth is not None and log.imu is not None and log.mocap is not None
    assert {"ekf", "gyro_only", "legged_soft_mount"} <= set(log.estimates)
    assert len(log.estimates["ekf"]) == len(log.imu)
    # Beyond the report: the legged filter's speed does not drift as the integration's does
    # (3 s demo, seed 1: 0.45 m/s off at the end by integration).
    assert log.control is not None and log.estimates["legged_soft_mount"].v_w_mps is not None
    assert h["legged_speed_error_end_mps"] < 0.25 * h["speed_error_end_mps"]
    assert h["legged_forward_rmse_mps"] < 0.2 and h["legged_up_rmse_mps"] < 0.2
    assert h["legged_pitch_rmse_deg"] < h["ekf_pitch_rmse_deg"]
    assert "Beyond the report" in md and "| legged filter (`legged_soft_mount`) |" in md
    from estimation.evaluation.log import own_instants

    assert own_instants(log, "legged_soft_mount") and not own_instants(log, "ekf")


def test_demo_rejects_bad_duration(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["demo", "-o", str(tmp_path), "--duration", "-1"])
    assert exc.value.code == 2
    assert "between 2 and 120 s" in capsys.readouterr().err
