"""The reproduction's table builders, claims and report text on real result objects.

A small seeded reproduction (one cheetah_run, short hand-held runs) gives a real
:class:`ReproductionSummary`; each test replaces the few numbers it is about with
:func:`dataclasses.replace` and checks that tables, verdicts and sentences follow them.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from estimation.conventions import GRAVITY_W, Q_BS_NOMINAL, quat_rotate_inverse
from estimation.evaluation import SignalScores
from estimation.types import TruthSeries
from trotlab.experiments.document import (
    Block,
    Table,
    best_index,
    fmt,
    fmt_pm,
    render_html,
    render_markdown,
)
from trotlab.experiments.reproduce import published, tables
from trotlab.experiments.reproduce.ablation_tables import ablation_accel_table, ablation_table
from trotlab.experiments.reproduce.ablations import noisy_accel_density
from trotlab.experiments.reproduce.claims import CLAIMS, evaluate_claims
from trotlab.experiments.reproduce.claims_attitude import GYRO_FACTOR
from trotlab.experiments.reproduce.config import ReproduceConfig
from trotlab.experiments.reproduce.diagnostics import gain_phase, power_fraction_above
from trotlab.experiments.reproduce.differs import what_differs
from trotlab.experiments.reproduce.pipeline import run_reproduction
from trotlab.experiments.reproduce.report import simulation_assumptions
from trotlab.experiments.reproduce.results import (
    AblationMetrics,
    AblationRow,
    AttitudeVsTruth,
    AxisBias,
    AxisScores,
    CheetahResult,
    DriftSlopes,
    FilterResponse,
    FilterScores,
    GainPhase,
    GyroErrorRow,
    MeanStd,
    QTuning,
    ReferenceCheck,
    RollPitch,
    RollPitchYaw,
    RunSpeed,
    Slope,
)
from trotlab.experiments.reproduce.summary import FilterStats, SignalStats, summary_json
from trotlab.experiments.reproduce.verdicts import Verdict

NAN = float("nan")


@pytest.fixture(scope="module")
def base():
    """A real summary of a small seeded reproduction (about 10 s)."""
    cfg = replace(
        ReproduceConfig.make(seed=5, quick=True),
        n_cheetah_runs=1,
        static_recordings=2,
        calib_duration_s=30.0,
        orient_duration_s=30.0,
    )
    return run_reproduction(cfg).summary


def _filters(kalman: float, lowpass: float, median: float) -> FilterStats:
    """Correlation/SNR = value, RMSE = 3 − value: the highest value is best everywhere."""

    def one(v: float) -> SignalStats:
        return SignalStats(MeanStd(v, 0.01), MeanStd(v, 0.1), MeanStd(3.0 - v, 0.05))

    return FilterStats(one(lowpass), one(median), one(kalman))


def _metrics(**values: float) -> AblationMetrics:
    fields = AblationMetrics.__dataclass_fields__
    return AblationMetrics(**{k: values.get(k, NAN) for k in fields})


def _row(name: str, std: dict | None = None, **values: float) -> AblationRow:
    return AblationRow(name, name, _metrics(**values), _metrics(**(std or {})))


def _summary(base, kalman_corr: float, gyro_factor: float):
    """The base summary with the numbers the claims read set by hand."""
    orient = replace(
        base.orient_run,
        ekf_rmse_deg=RollPitchYaw(1.0, 2.0, NAN),
        gyro_only_rmse_deg=RollPitch(gyro_factor, 2.0 * gyro_factor),
        gyro_only_raw_rmse_deg=RollPitch(NAN, NAN),
        ekf_rmse_truth_deg=RollPitchYaw(NAN, NAN, NAN),
    )
    f = _filters(kalman=kalman_corr, lowpass=0.3, median=0.5)
    return replace(
        base,
        orient_run=orient,
        table_6_3_mocap=f,
        table_6_3_truth=f,
        table_6_4_mocap=AxisScores(SignalScores(0.4, -1.0, 3.0), SignalScores(-0.2, -3.0, 9.0)),
        speed=replace(
            base.speed, end_error_mps=MeanStd(1.0, 0.1), mocap_mean_speed_mps=MeanStd(0.4, 0.01)
        ),  # fmt: skip
        table_3_1={m: AxisBias(*(MeanStd(0.1, 0.2),) * 3) for m in ("none", "A", "B", "C")},
        ablations=(),
    )


def _verdicts(s) -> dict[str, Verdict]:
    return {c.key: c.verdict for c in evaluate_claims(s)}


def test_fmt_handles_nan_none_and_pairs() -> None:
    assert fmt(None) == "–" and fmt(NAN) == "–" and fmt(1.23456, 2) == "1.23"
    assert fmt_pm(MeanStd(1.0, 0.25), 2) == "1.00 ± 0.25"
    assert fmt_pm((1.0, NAN), 1) == "1.0" and fmt_pm(None) == "–"


def test_best_index_direction_and_nan() -> None:
    assert best_index([0.1, 0.5, NAN], higher_is_better=True) == 1
    assert best_index([0.1, 0.5, None], higher_is_better=False) == 0
    assert best_index([None, NAN], True) is None


def test_table_6_3_bolds_the_best_filter_per_row_and_shows_report() -> None:
    t_mocap, t_truth = tables.table_6_3(
        _filters(kalman=0.7, lowpass=0.2, median=0.5), _filters(kalman=0.1, lowpass=0.9, median=0.5)
    )
    # Column order: metric, LPF ours, LPF report, median ours, median report, KF ours, KF report.
    for row in t_mocap.rows:
        assert row[5].startswith("**") and not row[1].startswith("**")
        assert row[6].startswith("**")  # the report's best values are all Kalman
    assert "0.59 ± 0.04" in t_mocap.rows[0][6] and t_mocap.rows[0][5] == "**0.700 ± 0.010**"
    assert len(t_truth.columns) == 4  # no report column against truth
    for row in t_truth.rows:
        assert row[1].startswith("**") and not row[3].startswith("**")


def test_table_6_3_rmse_lower_is_better() -> None:
    f = _filters(kalman=0.5, lowpass=0.5, median=0.5)
    f = replace(f, median=replace(f.median, rmse=MeanStd(0.5, 0.0)),
                kalman=replace(f.kalman, rmse=MeanStd(9.0, 0.0)))  # fmt: skip
    rmse_row = tables.table_6_3(f)[0].rows[2]
    assert rmse_row[3].startswith("**") and not rmse_row[5].startswith("**")


def test_table_3_1_layout_and_values() -> None:
    ours = {m: AxisBias(*(MeanStd(0.01 * i, 0.1),) * 3) for i, m in enumerate("none A B C".split())}
    ours["C"] = replace(ours["C"], y=MeanStd(-0.001, 0.1))
    t = tables.table_3_1(ours)
    assert len(t.columns) == 9 and len(t.rows) == 3 and t.rows[1][0] == "Y axis"
    assert t.rows[0][1].startswith("**")  # smallest |mean| on X: "none" (0.000)
    assert "-0.427 ± 0.178" in t.rows[1][2] and t.rows[1][7] == "-0.001 ± 0.100"
    assert t.rows[1][1] == "**0.000 ± 0.100**"  # |0.000| beats C's |-0.001| on Y


def test_table_6_2_pairs_runs_with_the_reports_runs() -> None:
    slopes = DriftSlopes(Slope(0.1, -0.2), Slope(0.5, -0.6), Slope(-2.0, 3.0))
    t = tables.table_6_2({"cheetah_run1": slopes, "cheetah_run2": slopes})
    assert len(t.rows) == 6
    assert t.rows[0][0] == "cheetah_run1" and t.rows[1][0] == ""
    assert t.rows[0][3] == "-0.2416"  # report's cheetah_run1 Kalman roll slope
    assert t.rows[3][3] == "0.2802"  # report's cheetah_run2
    assert t.rows[0][2].startswith("**") and t.rows[0][4].startswith("**")


def test_table_6_4_and_orient_run(base) -> None:
    ours = AxisScores(SignalScores(0.5, 1.0, 2.0), SignalScores(0.1, -2.0, 5.0))
    t = tables.table_6_4(ours, ours)
    assert t.rows[2][1:5] == ("2.000", "3.08", "5.000", "9.35") and len(t.columns) == 7
    o = tables.orient_run_table(
        replace(
            base.orient_run,
            ekf_rmse_deg=RollPitchYaw(1.0, 2.0, 3.0),
            gyro_only_rmse_deg=RollPitch(4.0, 5.0),
        )  # fmt: skip
    )
    assert ("EKF RMSE vs MoCap", "yaw", "3.00", "5.62") in o.rows
    assert ("gyro-only RMSE vs MoCap", "roll", "4.00", "6.40") in o.rows


def test_markdown_escapes_pipes_and_html_keeps_them() -> None:
    t = Table("k", "T", ("a", "|x|"), (("**1**", "|2|"),))
    md = t.markdown
    assert "\\|x\\|" in md and md.count("\n|") == 3
    page = render_html([Block("table", table=t)], "title")
    assert "<th>|x|</th>" in page and "<strong>1</strong>" in page


def test_ablation_table_bolds_per_column() -> None:
    rows = [
        _row("baseline", kalman_corr=0.5, z_rmse=2.0, drift_pitch_deg_s=0.3),
        _row("rate_200", kalman_corr=0.8, z_rmse=1.0, drift_pitch_deg_s=0.5),
    ]
    t = ablation_table(rows)
    corr_col = t.columns.index("fwd acc corr (KF)")
    z_col = t.columns.index("Z acc RMSE (m/s²)")
    drift_col = t.columns.index("|pitch drift| (°/s)")
    assert t.rows[1][corr_col] == "**0.800**" and t.rows[1][z_col].startswith("**")
    assert t.rows[0][drift_col].startswith("**")


def test_claims_follow_the_numbers(base) -> None:
    good = _verdicts(_summary(base, 0.7, 4.0))
    bad = _verdicts(_summary(base, 0.1, 0.9))
    assert good["gyro_factor"] == Verdict.CONFIRMED and bad["gyro_factor"] == Verdict.NOT_CONFIRMED
    assert good["filters"] == Verdict.CONFIRMED and bad["filters"] == Verdict.NOT_CONFIRMED
    assert good["speed"] == Verdict.CONFIRMED
    # Z unusable (corr −0.2) but the cause (ablations) was not tested.
    assert good["z_axis"] == Verdict.PARTLY
    assert good["sampling"] == Verdict.NOT_MEASURED  # needs the ablation rows
    assert [c.key for c in CLAIMS] == list(good)


def test_a_verdict_is_decided_from_its_numbers_alone() -> None:
    """What the verdicts over seeds (issue 13) rely on: decide() needs no summary."""
    n = {"ratio_roll": 4.0, "ratio_pitch": 3.5, "ratio_mean": 3.75}
    assert GYRO_FACTOR.decide(n) == Verdict.CONFIRMED
    assert GYRO_FACTOR.decide({**n, "ratio_mean": 8.0}) == Verdict.PARTLY
    assert GYRO_FACTOR.decide({**n, "ratio_roll": NAN}) == Verdict.NOT_MEASURED


def test_claim_numbers_and_json(base) -> None:
    result = GYRO_FACTOR.judge(_summary(base, 0.7, 4.0))
    assert result.numbers["ratio_roll"] == pytest.approx(4.0)
    doc = result.as_dict()
    assert doc["key"] == "gyro_factor" and doc["verdict"] == "confirmed"
    assert "(6.4°/7.5° over 1.77°/2.27°)" in doc["evidence"]


def test_z_claim_uses_ablation_rows(base) -> None:
    s = _summary(base, 0.7, 4.0)
    rows = (_row("baseline", z_rmse=4.0), _row("coriolis", z_rmse=1.0),
            _row("truth_attitude", z_rmse=2.0))  # fmt: skip
    assert _verdicts(replace(s, ablations=rows))["z_axis"] == Verdict.CONFIRMED
    rows = (rows[0], _row("coriolis", z_rmse=5.0), _row("truth_attitude", z_rmse=3.9))
    claim = evaluate_claims(replace(s, ablations=rows))[3]
    assert claim.verdict == Verdict.PARTLY and "4.00 → 5.00" in claim.evidence
    # A usable Z axis (corr 0.8, positive SNR) does not confirm the claim.
    usable = replace(s, ablations=rows, table_6_4_mocap=replace(
        s.table_6_4_mocap, z=SignalScores(0.8, 3.0, 2.0)))  # fmt: skip
    assert _verdicts(usable)["z_axis"] == Verdict.NOT_CONFIRMED


def test_what_differs_quotes_both_numbers(base) -> None:
    text = " ".join(what_differs(_summary(base, 0.7, 4.0)))
    assert "0.427 m/s² in the report" in text and "0.100 m/s²" in text  # ours
    assert "±0.04 m/s²" in text and "(11× that)" in text  # the §3.2 vs Table 3.1 contradiction
    assert "(report 0.59), median" in text and "the report's 9.35 and 3.08 m/s²" in text


def test_render_markdown_and_html_have_the_same_text() -> None:
    blocks = [Block("h1", "Title"), Block("p", "a **b** c"), Block("ul", items=("x", "y"))]
    md = render_markdown(blocks)
    page = render_html(blocks, "T")
    assert md.startswith("# Title") and "- x\n- y" in md
    assert "<h1>Title</h1>" in page and "<strong>b</strong>" in page and "<li>y</li>" in page
    with pytest.raises(ValueError):
        render_markdown([Block("bogus")])


def test_summary_json_is_plain_json_with_nan_as_null(base) -> None:
    doc = json.loads(summary_json(base))
    assert doc["meta"]["seed"] == 5 and doc["ablations"] == []
    assert doc["orient_run"]["residual_gyro_bias_deg_s"].keys() == {"x", "y", "z"}
    assert doc["table_3_1"]["C"]["x"] == list(base.table_3_1["C"].x)  # MeanStd → [mean, std]
    nan_row = json.loads(summary_json(replace(base, accel_delay_ms=(NAN,))))
    assert nan_row["accel_delay_ms"] == [None]


def test_gain_phase_recovers_a_known_lag_and_gain() -> None:
    t = np.arange(0.0, 6.0, 0.02)
    ref = 3.0 * np.sin(2 * np.pi * 5.0 * t)
    est = 1.5 * np.sin(2 * np.pi * 5.0 * (t - 0.01)) + 0.2  # half the gain, 10 ms late
    gain, phase = gain_phase(t, est, ref, 5.0)
    assert gain == pytest.approx(0.5, rel=1e-6)
    assert phase == pytest.approx(-18.0, abs=1e-6)  # 10 ms at 5 Hz = 18° of lag


def test_power_fraction_above_splits_two_tones() -> None:
    t = np.arange(0.0, 10.0, 0.02)
    x = np.sin(2 * np.pi * 5.0 * t) + 0.5 * np.sin(2 * np.pi * 10.0 * t)
    assert power_fraction_above(x, 50.0, 6.0) == pytest.approx(0.25 / 1.25, abs=1e-3)


def test_accel_delay_is_found_on_a_shifted_signal() -> None:
    from estimation.evaluation import accel_lag_s

    t = np.arange(0.0, 6.0, 0.001)
    rng = np.random.default_rng(0)
    a_w = np.stack([np.sin(2 * np.pi * k * t + rng.uniform(0, 6)) for k in (5, 7, 11)], 1)
    n = len(t)
    q = np.tile(Q_BS_NOMINAL, (n, 1))
    f_s = quat_rotate_inverse(q, a_w - GRAVITY_W)
    truth = TruthSeries(t, np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)), np.zeros((n, 3)),
                        np.zeros((n, 3)), q, np.zeros((n, 3)), f_s, a_w)  # fmt: skip
    t_imu = np.arange(0.1, 5.9, 0.02)
    acc = np.stack([np.interp(t_imu - 0.017, t, f_s[:, i]) for i in range(3)], 1)
    assert accel_lag_s(t_imu, acc, truth) == pytest.approx(0.017, abs=1e-9)


def _cheetah(unfiltered_corr: float, truth_fwd_rms: float) -> CheetahResult:
    """A cheetah_run result with only the numbers ``noisy_accel_density`` reads."""
    s = SignalScores(NAN, NAN, NAN)
    gp = GainPhase(NAN, NAN)
    return CheetahResult(
        name="r", slopes=DriftSlopes(*(Slope(NAN, NAN),) * 3),
        vs_mocap=FilterScores(s, s, s), vs_truth=FilterScores(s, s, s),
        axes_mocap=AxisScores(s, s),
        axes_truth=AxisScores(SignalScores(unfiltered_corr, NAN, NAN), s),
        speed=RunSpeed(*(NAN,) * 6), attitude_truth=AttitudeVsTruth(*(NAN,) * 5),
        response=FilterResponse(gp, gp, gp, gp),
        reference=ReferenceCheck(NAN, NAN, NAN, truth_fwd_rms, NAN),
        time_offset_error_ms=NAN, stand_bias_deg_s=NAN, imu_delay_ms=NAN,
        y_corr_truth_no_delay=NAN, accel_delay_ms=NAN, accel_repeats=0,
    )  # fmt: skip


def test_noisy_accel_density_inverts_the_correlation_loss() -> None:
    runs = [_cheetah(0.88, 2.0)]
    d = noisy_accel_density(runs, 50.0, target_corr=0.44)  # c0/c = 2 → σ = s·√3
    assert d == pytest.approx(2.0 * math.sqrt(3.0) / math.sqrt(50.0))
    assert noisy_accel_density(runs, 50.0, target_corr=0.95) == 0.0
    assert noisy_accel_density(runs, 50.0) == pytest.approx(  # default: the report's 0.44
        2.0 * math.sqrt((0.88 / published.TABLE_6_4["y"]["corr"]) ** 2 - 1) / math.sqrt(50.0)
    )


def test_ablation_accel_table_bolds_the_best_treatment_per_row() -> None:
    rows = [
        _row("baseline", unfiltered_corr=0.9, lowpass_corr=0.6, median_corr=0.8, kalman_corr=0.85),
        _row("accel_noisy", unfiltered_corr=0.44, lowpass_corr=0.4, median_corr=0.38,
             kalman_corr=0.6),
    ]  # fmt: skip
    t = ablation_accel_table(rows)
    assert t.rows[0][1].startswith("**") and not t.rows[0][4].startswith("**")
    assert t.rows[1][4] == "**0.600**"


def _sampling_rows(g50: float, g200: float) -> tuple[AblationRow, ...]:
    base = {"gyro_only_rmse_deg": 1.2, "kalman_corr": 0.80, "z_rmse": 0.8, "pitch_rmse_deg": 2.0}
    std = {"gyro_only_rmse_deg": 0.1, "kalman_corr": 0.01}
    return (
        _row("baseline", std, **base),
        _row("rate_200", std, **{**base, "gyro_only_rmse_deg": 0.6, "kalman_corr": 0.9}),
        _row("ideal_50", std, **{**base, "gyro_only_rmse_deg": g50, "gyro_only_end_deg": 2.0}),
        _row("ideal_200", std, **{**base, "gyro_only_rmse_deg": g200, "gyro_only_end_deg": 0.5}),
    )


def test_sampling_claim_needs_the_ablation_rows(base) -> None:
    s = _summary(base, 0.7, 4.0)
    claim = evaluate_claims(replace(s, ablations=_sampling_rows(0.8, 0.2)))[4]
    assert claim.verdict == Verdict.CONFIRMED
    assert "0.80° at 50 Hz vs 0.20° at 200 Hz" in claim.evidence
    assert "forward-acc corr (KF) 0.80 → 0.90" in claim.evidence
    # 200 Hz still helps the KF, but an error-free sensor barely gains: partly.
    assert _verdicts(replace(s, ablations=_sampling_rows(0.3, 0.25)))["sampling"] == Verdict.PARTLY


def test_drift_claim_counts_run_axes(base) -> None:
    s = replace(
        _summary(base, 0.7, 4.0),
        table_6_2={
            "r1": DriftSlopes(Slope(0.1, 0.2), Slope(0.5, 0.6), Slope(1.0, 1.0)),
            "r2": DriftSlopes(Slope(0.9, 0.2), Slope(0.5, 0.6), Slope(0.4, 1.0)),
        },
    )
    claim = evaluate_claims(s)[5]
    assert "3/4 run-axes (report 5/6)" in claim.evidence
    assert "smaller than raw in 3/4 (report 6/6)" in claim.evidence
    assert claim.verdict == Verdict.PARTLY


def test_gyro_claim_reports_both_bias_handlings_and_sources(base) -> None:
    s = _summary(base, 0.7, 1.5)
    s = replace(
        s,
        orient_run=replace(s.orient_run, gyro_only_raw_rmse_deg=RollPitch(14.0, 28.0)),
        gyro_error_sources={
            "orient_run": {
                "scale": GyroErrorRow(4.0, 4.0, 1.0),
                "sampling": GyroErrorRow(0.1, 0.1, 0.1),
            }
        },  # fmt: skip
    )
    claim = evaluate_claims(s)[0]
    assert claim.verdict == Verdict.PARTLY
    assert "14.0×/14.0×" in claim.evidence and "between our two chains" in claim.evidence
    assert claim.evidence.index("scale-factor error 4.00°") < claim.evidence.index("sampling at")


def test_simulation_assumptions_come_from_the_sensor_record() -> None:
    from sim.imu_params import preset
    from trotlab.experiments.reproduce.device import sensor_assumptions

    items = simulation_assumptions(
        sensor_assumptions(preset("seed_2012").replace(gyro__dlpf_cfg=3))
    )
    assert "DLPF 42 Hz at 1000 Hz internal" in items[0]
    assert "Every error term is switched on." in items[3]
    assert "11 still recordings" in items[2] and "0.6 °/s at ±2000 °/s" in items[2]
    assert "low-passed at 18 Hz like the report (Butterworth, order 4" in items[5]


def test_q_tuning_claim_compares_both_references(base) -> None:
    s = replace(_summary(base, 0.7, 4.0), q_tuning={})
    assert _verdicts(s)["q_tuning"] == Verdict.NOT_MEASURED
    small = QTuning(0.0005, 1.0, 1.0)
    s = replace(s, q_tuning={"Q small": small, "Q large": QTuning(0.05, 2.0, 2.0)})
    assert _verdicts(s)["q_tuning"] == Verdict.CONFIRMED
    s = replace(s, q_tuning={"Q small": small, "Q large": QTuning(0.05, 1.02, 0.99)})
    claim = evaluate_claims(s)[6]
    assert claim.verdict == Verdict.NOT_CONFIRMED and "less than 10 %" in claim.evidence


def test_what_differs_explains_a_reference_fitted_to_the_ekf(base) -> None:
    s = _summary(base, 0.7, 4.0)  # EKF vs MoCap 1.0°/2.0°
    worse = replace(s.orient_run, ekf_rmse_truth_deg=RollPitchYaw(2.0, 4.0, NAN))
    assert "fitted to the EKF's own output" in " ".join(what_differs(replace(s, orient_run=worse)))
    better = replace(s.orient_run, ekf_rmse_truth_deg=RollPitchYaw(0.5, 1.0, NAN))
    assert "reference's own error" in " ".join(what_differs(replace(s, orient_run=better)))


def test_stretched_clock_keeps_the_middle_and_moves_the_ends() -> None:
    from estimation.types import MocapSeries
    from trotlab.experiments.reproduce.cheetah import stretched_clock

    t = np.linspace(1.0, 7.0, 1501)
    m = MocapSeries(t, np.zeros((len(t), 3)), np.tile([1.0, 0, 0, 0], (len(t), 1)))
    s = stretched_clock(m, 2.0)
    assert s.t_s[750] == pytest.approx(4.0)  # the middle: no error
    assert s.t_s[0] == pytest.approx(1.0 - 0.06) and s.t_s[-1] == pytest.approx(7.0 + 0.06)
    assert s.p_wm_m is m.p_wm_m and s.q_wm is m.q_wm


def test_alignment_table_has_the_clock_rows_and_the_kalman_gain(base) -> None:
    from trotlab.experiments.reproduce.cheetah import CLOCK_ERRORS_PERCENT
    from trotlab.experiments.reproduce.diagnostics import implied_gain
    from trotlab.experiments.reproduce.differs_mount import alignment_text
    from trotlab.experiments.reproduce.mount_tables import alignment_table

    clocks = [a for a in base.alignment_shifts if a.clock_error_percent]
    assert [a.clock_error_percent for a in clocks] == list(CLOCK_ERRORS_PERCENT)
    t = base.table_6_3_mocap
    table = alignment_table(base.table_6_4_mocap.y, (t.lowpass, t.median, t.kalman),
                            base.alignment_shifts)  # fmt: skip
    rows = {r[0]: r for r in table.rows}
    kf = clocks[-1].filters.kalman
    g = implied_gain(kf.corr.mean, kf.snr_db.mean, kf.rmse.mean)
    assert rows["IMU clock 2 % slow"][-1] == f"{fmt(g.gain, 2)} / {fmt(g.uncorrelated_rms, 2)}"
    # The report's Kalman filter (Table 6.3): in-phase gain 0.49, 1.69 m/s² uncorrelated.
    assert rows["report (aligned by hand)"][-1] == "0.49 / 1.69"
    # A time base 2 % off (±60 ms at the ends of 6 s) costs the Kalman filter's correlation.
    assert kf.corr.mean < t.kalman.corr.mean
    text = alignment_text(base)
    assert "time base 2 % slow" in text and f"Kalman {kf.corr.mean:.2f}" in text
