"""EXPERIMENT SCRIPT (issue #10, not project code): why the locomotion KF scores so high.

For each seed: ``cheetah_run`` (6 s) on a variant, the log as ``trotlab simulate -o`` writes it,
``trotlab estimate --filter ekf``, then :func:`estimation.evaluation.evaluate_log` against MoCap
in-process so that the aligned arrays are at hand. Prints, per seed:

- the scores (raw, low-pass, median, KF) as ``trotlab evaluate --json`` gives them;
- ``ceil``: the KF run on the MoCap reference itself, scored against it: what a 5 Hz sine
  model can reach on this gait with no sensor error at all (the model's ceiling);
- the share of the reference's variance near 5 Hz (4.5–5.5 Hz), near 2.5 Hz, above 6 Hz;
- the share of the raw error's (IMU − MoCap) variance near 5 Hz (error the KF cannot reject).

Usage: python scratch/realism3_kf_probe.py SEEDS VARIANT [VARIANT ...]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from realism2_scan import _cli, parse_seeds
from realism3_candidates import candidate
from scipy import signal

from estimation.evaluation import EvaluationOptions, SignalScores, evaluate_log
from estimation.kf_locomotion import LocomotionKF, LocomotionKFParams
from estimation.logio import read_log
from sim.scenarios import run_scenario
from trotlab.commands.simulate import write_mcap_output


def band_share(x: np.ndarray, fs: float, lo: float, hi: float) -> float:
    f, p = signal.periodogram(x - x.mean(), fs)
    return float(p[(f >= lo) & (f < hi)].sum() / p.sum())


def probe(seed: int, text: str, tmp: Path) -> dict[str, float]:
    res = run_scenario("cheetah_run", seed=seed, duration_s=6.0, variant=candidate(text))
    run, est = tmp / "run.mcap", tmp / "est.mcap"
    for p in (run, est):
        p.unlink(missing_ok=True)
    write_mcap_output(res, run)
    _cli(["estimate", str(run), "-o", str(est), "--filter", "ekf"])
    ev = evaluate_log(read_log(est), EvaluationOptions(reference="mocap"))
    fa = ev.estimates["ekf"].forward_accel
    t, z, ref = fa.t_s, fa.forward_mps2, fa.ref_forward_mps2
    fs = 1.0 / float(np.median(np.diff(t)))
    kf_ref = LocomotionKF(LocomotionKFParams(), dt_s=1 / fs).run(ref, t).accel_mps2
    err = z - ref
    out = {k: fa.filters[k].corr for k in ("raw", "lowpass", "median", "kalman")}
    out["ceil"] = SignalScores.of(kf_ref, ref).corr
    out["ref5"] = band_share(ref, fs, 4.5, 5.5)
    out["ref2.5"] = band_share(ref, fs, 2.0, 3.0)
    out["ref>6"] = band_share(ref, fs, 6.0, fs / 2 + 1)
    out["err5"] = band_share(err, fs, 4.5, 5.5)
    out["err_rms"] = float(np.std(err))
    out["ref_rms"] = float(np.std(ref))
    return out


def main() -> None:
    seeds = parse_seeds(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        for text in sys.argv[2:]:
            rows = []
            for s in seeds:
                r = probe(s, text, Path(tmp))
                rows.append(r)
                print(f"{text:24} {s:4d} " + " ".join(f"{k} {v:.3f}" for k, v in r.items()),
                      flush=True)  # fmt: skip
            m = {k: np.mean([r[k] for r in rows]) for k in rows[0]}
            order = sum(r["raw"] < r["median"] < r["kalman"] for r in rows)
            print(f"{text:24} mean " + " ".join(f"{k} {v:.3f}" for k, v in m.items())
                  + f" order {order}/{len(rows)}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
