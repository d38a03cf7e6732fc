"""SCRATCH: the legged filter's sample-age states against the true ages (issue 11 pitch).

True age of a read's sample = latency + (read time − latency − chip clock start) mod period,
from the IMU's seed_info chip phases; the filter's estimate less its DLPF group delay.

    TROTLAB_LEGGED_CACHE=/tmp/c PYTHONPATH=. python -m scratch.legged_age_probe --seeds 0 1
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from estimation.legged.contact import ContactParams
from estimation.legged.filter import LeggedEkf
from estimation.legged.joints import DeflectionProfile
from estimation.legged.params import LeggedEkfParams, lowpass_group_delay_s

from .fit_deflection import OUT as PROFILE_PATH
from .legged_data import sensors, simulate
from .legged_eval import imu_params, prepare, score


def true_ages(run, rate_hz: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    p = imu_params(rate_hz)
    sr = sensors(run, p)
    st = sr.imu.state
    info = st.seed_info
    t0 = float(run.truth.t_s[0])
    out = []
    for chip, odr in (("gyro", p.gyro.effective_odr_hz), ("accel", p.accel.odr_hz)):
        per = 1.0 / odr
        start = t0 + info[f"{chip}_chip_phase"] * per
        t_av = st.t_s - p.latency_s
        out.append(p.latency_s + np.mod(t_av - start, per))
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--inputs", default="commanded")
    ap.add_argument("--fixed-ages", action="store_true", help="filter given the true mean ages")
    ap.add_argument("--set", nargs="*", default=[], help="LeggedEkfParams overrides name=value")
    args = ap.parse_args()
    enc = args.inputs == "encoders"
    prm = LeggedEkfParams.encoders() if enc else LeggedEkfParams()
    prm = prm.replace(**{k: float(v) for k, v in (a.split("=") for a in args.set)})
    for seed in args.seeds:
        run = simulate(seed)
        prof = None if enc else DeflectionProfile.load(str(PROFILE_PATH))
        inp = prepare(
            run, inputs=args.inputs, profile=prof,
            contact=ContactParams.for_encoders() if enc else ContactParams(),
        )  # fmt: skip
        ag, aa = true_ages(run)
        if args.fixed_ages:
            k = inp.t_s > 1.0
            prm = prm.replace(
                gyro_fixed_delay_s=float(np.median(ag[k])) - 0.01 + lowpass_group_delay_s(256.0),
                accel_fixed_delay_s=float(np.median(aa[k])) - 0.01 + lowpass_group_delay_s(37.0),
                delay_fixed_sigma_s=0.0,
                delay_phase_sigma=0.0,
            )
        res = LeggedEkf(prm).run(inp.gyro, inp.accel, inp.dt, inp.joints, inp.trust, t_s=inp.t_s)
        own = dataclasses.replace(inp, t_true_s=np.where(np.isfinite(res.t_s), res.t_s, inp.t_s))
        eg = res.gyro_delay_s - lowpass_group_delay_s(256.0)
        ea = res.age_s - lowpass_group_delay_s(37.0)
        s = score(own, run, res.v_w_mps, res.q_wb, res.q_ws, res.cov_v)
        k = inp.t_s > 5.0
        print(
            f"seed {seed}: gyro age true {np.median(ag[k]) * 1e3:.2f} (p5-95 "
            f"{np.percentile(ag[k], 5) * 1e3:.1f}-{np.percentile(ag[k], 95) * 1e3:.1f}) est "
            f"{np.nanmedian(eg[k]) * 1e3:.2f} ms | accel true {np.median(aa[k]) * 1e3:.2f} (p5-95 "
            f"{np.percentile(aa[k], 5) * 1e3:.1f}-{np.percentile(aa[k], 95) * 1e3:.1f}) est "
            f"{np.nanmedian(ea[k]) * 1e3:.2f} ms | body pitch {s['body_pitch_rmse_deg']:.3f} "
            f"roll {s['body_roll_rmse_deg']:.3f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
