"""Tables of the IMU mount (issue 10) and of the MoCap alignment, ours beside the report's.

No I/O, no plotting, no simulation here (like :mod:`.tables`).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..document import Table, fmt
from . import published
from .diagnostics import implied_gain
from .results import MeanStd, MountResult, MountSignature, SignalScores
from .summary import ShiftedStats, SignalStats

__all__ = ["alignment_table", "mount_table"]

_FILTERS = ("lowpass", "median", "kalman")


def _peaks(p: tuple[float, float, float, int]) -> str:
    return f"{fmt(p[0], 2)} / {fmt(p[1], 2)} / {fmt(p[2], 2)} (n = {p[3]})"


def mount_table(mount: MountResult) -> Table:
    """The mount's signature on cheetah_run1: the reproduction's model beside the rigid one."""
    sigs: tuple[MountSignature, MountSignature] = (mount.default, mount.rigid)
    amp = published.ATTITUDE_AMPLITUDE_DEG
    rows = (
        ("touchdown peak at the IMU board (g): median / 95 % / max",
         *(_peaks(s.board_touchdown_g) for s in sigs), "–"),
        ("touchdown peak at the trunk under it (g): median / 95 % / max",
         *(_peaks(s.trunk_touchdown_g) for s in sigs), "–"),
        ("board forward variance above the output's Nyquist frequency",
         *(f"{100 * s.board_fwd_power_above_nyquist:.2f} %" for s in sigs), "–"),
        ("board − trunk forward specific force, RMS (m/s²)",
         *(fmt(s.board_minus_trunk_fwd_rms_mps2, 2) for s in sigs), "–"),
        ("roll oscillation, trunk / IMU board (± °)",
         *(f"{fmt(s.roll_amp_deg, 2)} / {fmt(s.imu_roll_amp_deg, 2)}" for s in sigs),
         f"≈ {amp['roll']:g} (IMU and MoCap alike)"),
        ("pitch oscillation, trunk / IMU board (± °)",
         *(f"{fmt(s.pitch_amp_deg, 2)} / {fmt(s.imu_pitch_amp_deg, 2)}" for s in sigs),
         f"≈ {amp['pitch']:g} (IMU and MoCap alike)"),
        ("pitch-rate peaks (99 %), trunk / IMU board (rad/s)",
         *(f"{fmt(s.pitch_rate_p99_rad_s, 2)} / {fmt(s.imu_pitch_rate_p99_rad_s, 2)}"
           for s in sigs), f"up to {published.PITCH_RATE_PEAK_RAD_S:g}"),
    )  # fmt: skip
    return Table(
        key="mount",
        title="The IMU mount on cheetah_run1 (same seed streams on both models)",
        columns=("quantity", f"{mount.default.variant} (ours)", "rigid (ours)", "report"),
        rows=rows,
        note="Touchdown peak: largest |specific force − its median| within 30 ms after a foot "
        "touchdown, steady gait. Report: §6.3.1 (amplitudes), §6.4 (pitch rate).",
    )


def _gain_cell(corr: float, snr_db: float, rmse: float) -> str:
    g = implied_gain(corr, snr_db, rmse)
    return f"{fmt(g.gain, 2)} / {fmt(g.uncorrelated_rms, 2)}"


def _scores_row(label: str, raw: SignalStats, f: Sequence[SignalStats]) -> tuple[str, ...]:
    cells = [f"{fmt(s.corr.mean, 2)} / {fmt(s.snr_db.mean, 2)} / {fmt(s.rmse.mean, 2)}"
             for s in (raw, *f)]  # fmt: skip
    kf = f[-1]
    return (label, *cells, _gain_cell(raw.corr.mean, raw.snr_db.mean, raw.rmse.mean),
            _gain_cell(kf.corr.mean, kf.snr_db.mean, kf.rmse.mean))  # fmt: skip


def _timing_label(s: ShiftedStats) -> str:
    if s.clock_error_percent:
        return f"IMU clock {s.clock_error_percent:g} % slow"
    return f"MoCap {s.shift_ms:+g} ms"


def alignment_table(
    fitted_raw: SignalScores, fitted: Sequence[SignalStats], shifts: Sequence[ShiftedStats]
) -> Table:
    """Tables 6.3/6.4 against MoCap at the fitted alignment and shifted ones, and the report.

    Args:
        fitted_raw: the unfiltered forward scores at the fitted alignment (Table 6.4, mean).
        fitted: low-pass, median and KF statistics at the fitted alignment (Table 6.3).
        shifts: the same at shifted alignments.
    """
    rows = [
        _scores_row(
            "fitted (cross-correlation)",
            SignalStats(*(MeanStd(v, float("nan")) for v in vars(fitted_raw).values())),
            fitted,
        )
    ]
    for s in shifts:
        f = s.filters
        rows.append(_scores_row(_timing_label(s), s.raw, (f.lowpass, f.median, f.kalman)))
    rep_raw = published.TABLE_6_4["y"]
    rep = [rep_raw] + [{m: published.TABLE_6_3[k][m][0] for m in rep_raw} for k in _FILTERS]
    rows.append(
        ("report (aligned by hand)",
         *(f"{r['corr']:.2f} / {r['snr_db']:.2f} / {r['rmse']:.2f}" for r in rep),
         *(_gain_cell(r["corr"], r["snr_db"], r["rmse"]) for r in (rep[0], rep[-1])))
    )  # fmt: skip
    return Table(
        key="alignment",
        title="Forward acceleration vs MoCap with a timing error: the MoCap alignment shifted, "
        "the IMU's time base off (corr / SNR dB / RMSE m/s², mean over runs)",
        columns=(
            "alignment",
            "unfiltered",
            "low-pass",
            "median",
            "Kalman",
            "unfiltered: gain g / uncorrelated error (m/s²)",
            "Kalman: gain g / uncorrelated error (m/s²)",
        ),  # fmt: skip
        rows=tuple(rows),
        note="Positive shift: the MoCap reference taken that much later than the fitted offset. "
        "IMU clock slow: the MoCap clock stretched about the run's middle, so the misalignment "
        "grows to ε·T/2 at the ends. g and the error solve corr, SNR and RMSE for est = g·ref + "
        "e (e uncorrelated with ref); vibration or noise leave g = 1, a lag τ at the trot's "
        "5 Hz gives g ≈ cos 2π·5·τ. Out-of-band vibration is what the Kalman filter removes; "
        "a timing error it cannot, so its g stays near the unfiltered one.",
    )
