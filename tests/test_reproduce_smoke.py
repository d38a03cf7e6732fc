"""``trotlab reproduce --quick`` end to end, against golden values of the seeded run."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from trotlab.cli import main

# Golden values of `trotlab reproduce --quick --seed 3 --json` at commit 66b7a4e (arch-exp),
# with their tolerance: 5 % of the standard deviation of the same number over the quick runs
# of seeds 3–7 (measured at that commit), so a change a twentieth of the seed-to-seed spread
# fails while floating-point noise (≈1e-13) passes. The cheetah_run values (tables 6.2–6.4,
# speed) were re-measured when cheetah_run's default model became `velcro` (issue 10, branch
# realism2), same command; their tolerances are still the ones measured on the rigid model
# (the seed spread on velcro was not re-measured). The hand-held values did not change.
GOLDEN = {
    ("table_6_3", "kalman", "corr"): (0.7788764622939284, 0.0025),
    ("table_6_3_vs_truth", "kalman", "rmse"): (1.490854041281889, 0.0011),
    ("table_6_3_vs_truth", "median", "corr"): (0.5882630572440205, 0.0006),
    ("orient_run", "ekf_rmse_deg", "roll"): (0.6445303950830696, 0.0042),
    ("orient_run", "ekf_rmse_deg", "pitch"): (0.3540881891733577, 0.0020),
    ("orient_run", "gyro_only_rmse_deg", "pitch"): (4.141049574715103, 0.23),
    ("table_6_4", "z", "corr"): (0.8085733782135734, 0.0029),
    ("speed", "end_error_mps", 0): (0.8178210103771062, 0.0047),
    ("table_3_1", "C", "y", 0): (0.005527125969812189, 0.00044),
    ("gyro_bias", "spread_deg_s"): (0.6579140115725326, 0.0076),
}
GOLDEN_SLOPE = (-0.2960104653558616, 0.0029)  # cheetah_run1, Kalman chain, pitch (°/s)
# Verdicts of seed 3, in claim order (seeds 4–7 differ on `filters` or `drift` only; on velcro
# the drift claim of seed 3 is partly confirmed).
GOLDEN_VERDICTS = [
    "partly confirmed", "confirmed", "confirmed", "not confirmed", "not measured",
    "partly confirmed", "not confirmed",
]  # fmt: skip


def _at(doc, path):
    for key in path:
        doc = doc[key]
    return doc


def test_reproduce_quick_end_to_end(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    assert main(["reproduce", "-o", str(out), "--quick", "--seed", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for path, (value, tol) in GOLDEN.items():
        assert _at(doc, path) == pytest.approx(value, abs=tol), path
    slope = doc["table_6_2"]["cheetah_run1"]["kalman_bias_corrected"][1]
    assert slope == pytest.approx(GOLDEN_SLOPE[0], abs=GOLDEN_SLOPE[1])
    assert [c["verdict"] for c in doc["claims"]] == GOLDEN_VERDICTS
    assert doc["claims"][0]["numbers"]["ratio_pitch"] == pytest.approx(
        doc["orient_run"]["gyro_only_rmse_deg"]["pitch"]
        / doc["orient_run"]["ekf_rmse_deg"]["pitch"]
    )
    md = (out / "report.md").read_text(encoding="utf-8")
    page = (out / "report.html").read_text(encoding="utf-8")
    for title in ("Table 3.1", "Table 6.2", "Table 6.3", "Table 6.4", "What differs",
                  "Beyond the report"):  # fmt: skip
        assert title in md and title in page
    figs = sorted((out / "figures").glob("*.png"))
    # The report's eight, the IMU-mount spectrum (issue 10), the legged filters' speed (11).
    assert len(figs) == 10
    for fig in figs:
        assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 10_000
        assert f"figures/{fig.name}" in md
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["meta"]["seed"] == 3 and summary["meta"]["quick"] is True
    assert summary["orient_run"]["ekf_rmse_deg"] == doc["orient_run"]["ekf_rmse_deg"]
    assert not list(out.glob("*.partial"))
    # Beyond the report: per cheetah_run the report's chain, then the two legged filters,
    # whose speed no longer drifts (the report's integration ends ≈ 0.8 m/s off here).
    assert [r["run"] for r in doc["beyond"]] == [f"cheetah_run{i + 1}" for i in range(3)]
    for run in doc["beyond"]:
        report, *legged = run["rows"]
        assert [r["estimator"] for r in legged] == ["legged", "legged_soft_mount"]
        assert report["up_speed_rmse_mps"] is None  # the report integrated forward only
        for r in legged:
            assert r["forward_speed_rmse_mps"] < 0.2 * report["forward_speed_rmse_mps"]
            assert r["end_error_mps"] < 0.1 and r["pitch_rmse_deg"] < report["pitch_rmse_deg"]


def test_reproduce_bad_output_is_an_input_error(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", "-o", str(f), "--quick"]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_same_seed_same_numbers() -> None:
    from trotlab.experiments.reproduce.config import ReproduceConfig
    from trotlab.experiments.reproduce.pipeline import run_reproduction
    from trotlab.experiments.reproduce.summary import summary_json

    cfg = replace(
        ReproduceConfig.make(seed=5, quick=True),
        n_cheetah_runs=1,
        static_recordings=2,
        calib_duration_s=30.0,
        orient_duration_s=30.0,
    )

    def numbers(c: ReproduceConfig) -> dict:
        s = run_reproduction(c).summary
        return json.loads(summary_json(replace(s, meta=replace(s.meta, runtime_s=0.0))))

    a, b = numbers(cfg), numbers(cfg)
    assert a == b
    assert numbers(replace(cfg, seed=6))["table_6_2"] != a["table_6_2"]


def test_reproduce_imu_preset_option(tmp_path, capsys) -> None:
    """``--imu`` picks the IMU preset of every recording; an unknown one is a one-line error
    naming the option and the presets; ``--imu`` with ``--seeds`` is refused."""
    from trotlab.experiments.reproduce.config import ReproduceConfig

    assert ReproduceConfig.make(quick=True, imu_preset="report_2012").imu_preset == "report_2012"
    assert ReproduceConfig.make().imu_preset == "seed_2012"
    assert main(["reproduce", "-o", str(tmp_path / "a"), "--quick", "--imu", "nope"]) == 2
    err = capsys.readouterr().err
    assert "--imu" in err and "report_2012" in err and err.count("\n") == 1
    args = ["reproduce", "-o", str(tmp_path / "b"), "--seeds", "0-1", "--imu", "report_2012"]
    assert main(args) == 2
    assert "--imu" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
