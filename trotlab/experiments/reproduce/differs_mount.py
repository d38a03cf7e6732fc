""" "What differs" sentences of the IMU mount and of the MoCap alignment (issue 10).

Same contract as :mod:`.differs`: each function returns one sentence chosen by the numbers, or
``""`` when the topic was not measured.
"""

from __future__ import annotations

import math

from . import published
from .diagnostics import implied_gain
from .summary import ReproductionSummary
from .verdicts import finite

__all__ = ["alignment_text", "mount_text"]

_T63 = published.TABLE_6_3
_T64 = published.TABLE_6_4
_FILTERS = ("lowpass", "median", "kalman")


def mount_text(s: ReproductionSummary) -> str:
    """What the IMU mount adds (the board against the trunk and the rigid model)."""
    m = s.mount
    if m is None or m.default.variant == "rigid":
        return ""
    d, r = m.default, m.rigid
    return (
        f"The IMU mount (`{d.variant}`, cheetah_run1 on both models): touchdown peaks "
        f"{d.board_touchdown_g.median:.2f} g (median) at the board against "
        f"{d.trunk_touchdown_g.median:.2f} g at the trunk under it and "
        f"{r.board_touchdown_g.median:.2f} g on the rigid model; the board's forward specific "
        f"force differs from the trunk's by {d.board_minus_trunk_fwd_rms_mps2:.2f} m/s² RMS "
        f"while its roll/pitch oscillate ±{d.imu_roll_amp_deg:.1f}°/±{d.imu_pitch_amp_deg:.1f}° "
        f"against the trunk's ±{d.roll_amp_deg:.1f}°/±{d.pitch_amp_deg:.1f}° (the report's IMU "
        "and MoCap both saw about ±3°/±5°). Only "
        f"{100 * d.board_fwd_power_above_nyquist:.2f} % of the board's forward variance lies "
        f"above the 50 Hz output's Nyquist frequency ({100 * r.board_fwd_power_above_nyquist:.1f}"
        " % on the rigid model): the pad isolates the board above its shear resonance and "
        "rings at it in band, so the vibration reaches the samples directly, not by aliasing."
    )


def alignment_text(s: ReproductionSummary) -> str:
    """The unfiltered forward scores as gain and error, and what a MoCap alignment error does."""
    y = s.table_6_4_mocap.y
    ours = implied_gain(y.corr, y.snr_db, y.rmse)
    rep = implied_gain(_T64["y"]["corr"], _T64["y"]["snr_db"], _T64["y"]["rmse"])
    shift = next((a for a in s.alignment_shifts if a.shift_ms == 30.0), None)
    if not finite(ours.gain, rep.gain):
        return ""
    lag_ms = 1e3 * math.acos(min(1.0, rep.gain)) / (2.0 * math.pi * 2.0 * published.GAIT_FREQ_HZ)
    out = (
        f"Unfiltered forward acceleration vs MoCap: corr {y.corr:.2f} and RMSE {y.rmse:.2f} "
        f"m/s² (report {_T64['y']['corr']} and {_T64['y']['rmse']}). Solved for est = g·ref + "
        f"e, the report's corr, SNR and RMSE give g = {rep.gain:.2f} and {rep.uncorrelated_rms:.2f}"
        f" m/s² of uncorrelated error, ours g = {ours.gain:.2f} and "
        f"{ours.uncorrelated_rms:.2f} m/s²: vibration, noise or bad samples add error and leave "
        "g near 1, so reaching the report's correlation with them alone takes more error than "
        "the report had. A timing error lowers g: at the trot's 5 Hz, g = "
        f"{rep.gain:.2f} is a lag of {lag_ms:.0f} ms, and the report aligned its MoCap by hand "
        "(§6.2)."
    )
    kf = s.table_6_3_mocap.kalman
    ours_kf = implied_gain(kf.corr.mean, kf.snr_db.mean, kf.rmse.mean)
    k63 = _T63["kalman"]
    rep_kf = implied_gain(k63["corr"][0], k63["snr_db"][0], k63["rmse"][0])
    if finite(ours_kf.gain, rep_kf.gain):
        out += (
            f" The Kalman filter, solved the same way: report g = {rep_kf.gain:.2f} and "
            f"{rep_kf.uncorrelated_rms:.2f} m/s², ours g = {ours_kf.gain:.2f} and "
            f"{ours_kf.uncorrelated_rms:.2f} m/s²: it removes out-of-band error, so what its "
            "correlation keeps above the report's is in-phase gain, which only an error in band "
            "(near 5 Hz: timing, not vibration) takes away."
        )
    clock = next((a for a in s.alignment_shifts if a.clock_error_percent == 2.0), None)
    if clock is not None:
        f = clock.filters
        out += (
            f" With the IMU's time base 2 % slow (off by up to ±"
            f"{1e-2 * clock.clock_error_percent * published.CHEETAH_RUN_S / 2 * 1e3:.0f} ms at "
            f"the ends of one of the report's {published.CHEETAH_RUN_S:g} s runs): unfiltered "
            f"{clock.raw.corr.mean:.2f}, low-pass {f.lowpass.corr.mean:.2f}, median "
            f"{f.median.corr.mean:.2f}, Kalman {f.kalman.corr.mean:.2f}."
        )
    if shift is not None:
        f = shift.filters
        out += (
            f" With our MoCap taken 30 ms late: unfiltered {shift.raw.corr.mean:.2f}, low-pass "
            f"{f.lowpass.corr.mean:.2f}, median {f.median.corr.mean:.2f}, Kalman "
            f"{f.kalman.corr.mean:.2f} (RMSE {shift.raw.rmse.mean:.2f}, "
            f"{f.lowpass.rmse.mean:.2f}, {f.median.rmse.mean:.2f}, {f.kalman.rmse.mean:.2f} "
            f"m/s²), against the report's {_T64['y']['corr']}, "
            + ", ".join(f"{_T63[k]['corr'][0]:.2f}" for k in _FILTERS)
            + f" ({_T64['y']['rmse']}, "
            + ", ".join(f"{_T63[k]['rmse'][0]:.2f}" for k in _FILTERS)
            + " m/s²)."
        )
    return out
