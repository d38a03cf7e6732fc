"""``trotlab evaluate LOG [--json]``: score the estimates in a log against its reference.

The reference is the simulator truth when the log has it, otherwise MoCap: MoCap is then put
on the IMU clock (:func:`estimation.alignment.estimate_time_offset`) and into the sensor frame
(rate-based relative rotation, independent of the estimates). For every ``/estimate/<name>``
it prints roll/pitch RMSE, peak error and drift slopes (report §6.3.1, Table 6.2), and — when
the log has IMU samples — the forward-acceleration scores of raw, low-pass, median and the
locomotion Kalman filter (Table 6.3) plus raw forward vs up (Table 6.4). The scoring is
:func:`estimation.evaluation.evaluate_log`, the same reference construction and scores as
``trotlab reproduce``.

Roll and pitch are those of the **body** (x forward), not of the sensor (Y forward):
``q_wb = q_ws ⊗ q_bs*``. ``q_bs`` is the log's true chip mounting (``imu_truth.q_bs`` of a
simulated log, nominal mounting plus its mounting error) when scoring against truth, else the
nominal :data:`~estimation.conventions.Q_BS_NOMINAL` (``--mounting`` overrides). With a
``gyro`` estimate in the log (``trotlab estimate --filter gyro``), ``gyro_ratio`` gives the
gyro-only RMSE over every other estimate's, per axis and for roll + pitch (the report's
"gyro alone is about 4× worse" comparison, §4.1).

The simulated comparison of issue #4 (seed_2012 IMU, seeds 0–2)::

    trotlab simulate cheetah_run --seed 0 -o run.mcap          # and orient_run
    trotlab estimate run.mcap -o a.mcap --filter ekf,ekf-smoother,gyro,vqf
    trotlab estimate a.mcap -o b.mcap --filter ekf,ekf-smoother --params rm-g146
    trotlab evaluate b.mcap --json
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from estimation.errors import InputError

from ._checks import check_number
from ._incomplete import add_allow_incomplete_option, read_input_log, warn


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="roll/pitch RMSE, drift slopes and acceleration scores of a log's estimates",
        description=__doc__,
    )
    p.add_argument("log", type=Path, help="MCAP log with /estimate/* and truth or MoCap")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--gait-hz", type=float, default=2.5, help="gait frequency (default 2.5 Hz)")
    p.add_argument(
        "--skip-s",
        type=float,
        default=0.5,
        help="seconds at the start left out of the scores (filter convergence; default 0.5)",
    )
    p.add_argument(
        "--reference",
        choices=["auto", "truth", "mocap"],
        default="auto",
        help="what to score against (auto: truth if the log has it, else MoCap)",
    )
    p.add_argument(
        "--q-sm",
        type=float,
        nargs=4,
        metavar=("W", "X", "Y", "Z"),
        default=None,
        help="fixed MoCap-body → IMU rotation (e.g. 'alignment.q_sm' of an orient_run) "
        "instead of fitting it on this log",
    )
    p.add_argument(
        "--mounting",
        default="auto",
        metavar="auto|nominal|log|identity|W,X,Y,Z",
        help="sensor → body rotation for body roll/pitch: the log's true chip mounting "
        "(imu_truth.q_bs of a simulated log), the nominal one (sensor Y forward), auto "
        "(the log's when it has one and the reference is truth), identity, or a quaternion "
        "(the last two with --reference-topic: sensor → the posed frame)",
    )
    p.add_argument(
        "--reference-topic",
        default=None,
        metavar="TOPIC",
        help="score against this pose topic (PoseStamped, TransformStamped or Odometry) at "
        "the bag's stamps: inclination RMSE (BROAD) and body roll/pitch; default mounting "
        "identity",
    )
    p.add_argument(
        "--mask-topic",
        default=None,
        metavar="TOPIC",
        help="with --reference-topic: a std_msgs/msg/Bool topic, score only where it is true "
        "(e.g. BROAD's movement)",
    )
    p.add_argument(
        "--no-time-align",
        action="store_true",
        help="compare with the truth at the IMU stamps instead of aligning it to the gyro lag",
    )
    add_allow_incomplete_option(p)
    p.set_defaults(func=run)


def _fmt(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.2f}×"


def _print_header(ev: Any) -> None:
    info = ev.reference
    print(f"{ev.log}: reference = {info.kind}, first {ev.skip_s:g} s not scored")
    print(f"  body angles with the {info.mounting_source} mounting q_bs")
    if info.alignment is not None:
        print(f"  time_offset_s: {info.alignment.offset_s:.6g}")
        print(f"  rate_correlation: {info.alignment.correlation:.6g}")
    if info.rotation_residual_rad_s is not None:
        print(f"  relative_rotation_residual_rad_s: {info.rotation_residual_rad_s:.6g}")
    if info.q_sm is not None:
        print(f"  q_sm_source: {info.q_sm_source}")
        print(f"  q_sm: [{', '.join(f'{x:.6f}' for x in info.q_sm)}]")


def _print_table(ev: Any) -> None:
    _print_header(ev)
    head = f"{'estimate':<22}{'roll RMSE':>10}{'pitch RMSE':>11}{'roll max':>10}{'pitch max':>10}"
    head += f"{'roll drift':>12}{'pitch drift':>12}"
    print(head + "   (deg, deg/s of the error)")
    for name, e in ev.estimates.items():
        s = e.attitude.scores
        print(
            f"{name:<22}{s.roll_rmse_deg:>10.3f}{s.pitch_rmse_deg:>11.3f}"
            f"{s.roll_max_abs_deg:>10.2f}{s.pitch_max_abs_deg:>10.2f}"
            f"{s.roll_error_slope_deg_s:>12.4f}{s.pitch_error_slope_deg_s:>12.4f}"
        )
    for name, r in ev.gyro_ratio.items():
        print(
            f"gyro-only / {name}: roll {_fmt(r.roll)}, pitch {_fmt(r.pitch)}, "
            f"roll+pitch {_fmt(r.roll_pitch)}"
        )
    for name, e in ev.estimates.items():
        fa = e.forward_accel
        if fa is None:
            continue
        print(f"forward acceleration with attitude '{name}' (corr, SNR dB, RMSE m/s²):")
        for filt, m in fa.filters.items():
            print(f"  {filt:<16}{m.corr:>8.3f}{m.snr_db:>8.2f}{m.rmse:>8.3f}")
        print(f"  raw up axis     {fa.up.corr:>8.3f}{fa.up.snr_db:>8.2f}{fa.up.rmse:>8.3f}")


def _check_args(args: argparse.Namespace) -> Any:
    """The argument checks that need no log; returns the normalised ``--q-sm`` (or None)."""
    import numpy as np

    if not args.log.exists():
        raise InputError("file not found", where=str(args.log))
    if not (math.isfinite(args.skip_s) and args.skip_s >= 0.0):
        raise InputError(f"must be a number >= 0, got {args.skip_s}", where="--skip-s")
    check_number(args.gait_hz, "--gait-hz", low=0.0, high=20.0, low_open=True, unit="Hz")
    if args.q_sm is None:
        return None
    q_sm = np.asarray(args.q_sm, dtype=np.float64)
    n = float(np.linalg.norm(q_sm))
    if not (math.isfinite(n) and n > 0.0):
        raise InputError("quaternion must be finite and non-zero", where="--q-sm")
    return q_sm / n


def _check_log(log: Any, args: argparse.Namespace) -> None:
    """The argument checks against the log, naming the flag (the library names none)."""
    from estimation.evaluation import recorded_mounting

    if not log.estimates:
        raise InputError(
            "the log has no /estimate/* channels",
            where=str(log.path),
            fix="run 'trotlab estimate LOG -o OUT.mcap' first",
        )
    if args.mounting == "log" and recorded_mounting(log) is None:
        raise InputError(
            "the log records no chip mounting (run metadata imu_truth.q_bs)",
            where=f"{log.path}: --mounting log",
            fix="use --mounting nominal (or auto)",
        )
    spans = [float(e.t_s[-1] - e.t_s[0]) for e in log.estimates.values() if len(e.t_s) > 1]
    if spans and args.skip_s >= max(spans):
        raise InputError(
            f"skipping {args.skip_s:g} s leaves nothing to score (estimates span "
            f"{max(spans):.3g} s)",
            where="--skip-s",
            fix="give a smaller value",
        )


def _truth_expected(log: Any) -> str | None:
    """Why the log should hold truth that it does not (None: it never had any)."""
    from estimation.logio.topics import TRUTH_BLOCK

    if TRUTH_BLOCK in log.health.lost_topics:
        return "its truth was lost (damaged)"
    if TRUTH_BLOCK in log.channels:
        return "its truth channel holds no readable rows"
    if "imu_truth" in log.run and not log.health.complete:
        return "it is from a simulated run but its truth is missing (the log is incomplete)"
    return None


def reference_change(log: Any, ev: Any, wanted: str) -> dict[str, str] | None:
    """``{"from", "to", "reason"}`` when the reference is not what the log was made with
    (truth → MoCap because the truth is missing or lost), else None."""
    if wanted != "auto" or ev.reference.kind != "mocap" or log.truth is not None:
        return None
    reason = _truth_expected(log)
    return None if reason is None else {"from": "truth", "to": "mocap", "reason": reason}


def unscored_truth(log: Any, ev: Any) -> list[list[float]]:
    """Spans of estimate time (s) with no truth to score against: lost truth rows, and
    estimates before or after the truth (a cut log)."""
    info = ev.reference
    if info.truth_span_s is None:
        return []
    lag = info.alignment.offset_s if info.alignment is not None else 0.0
    spans = [[a + lag, b + lag] for a, b in info.truth_gaps_s]
    times = [float(e.t_s[k]) for e in log.estimates.values() if len(e.t_s) for k in (0, -1)]
    if times:
        t0, t1 = info.truth_span_s[0] + lag, info.truth_span_s[1] + lag
        if t0 > min(times) + ev.skip_s:  # (the skipped start is not scored anyway)
            spans.insert(0, [min(times), t0])
        if max(times) > t1:
            spans.append([t1, max(times)])
    return spans


def _announce(path: Path, change: dict[str, str] | None, unscored: list[list[float]]) -> None:
    if change is not None:
        warn(f"{path}: reference changed from truth to MoCap: {change['reason']}")
    if unscored:
        shown = ", ".join(f"{a:.3f}–{b:.3f} s" for a, b in unscored[:4])
        more = f" (+{len(unscored) - 4} more)" if len(unscored) > 4 else ""
        warn(f"{path}: no truth in {shown}{more}: those samples are not scored")


def _read_options(reference: str) -> dict[str, Any]:
    """What to read of the log: only the truth fields the scoring reads (at the trunk under
    the IMU, :func:`~estimation.evaluation.truth_fields_at_mount`), no MoCap when the
    truth will be the reference (a 1 h log holds 1.6 GB of truth, 0.2 GB of MoCap), and never
    the channels no score reads (magnetometer, temperature, the controller's commands)."""
    from estimation.evaluation import truth_fields_at_mount
    from estimation.logio import topics as T

    unread = {T.IMU_MAG, T.IMU_TEMPERATURE, T.CONTROL_BLOCK}

    def skip(topics: set[str]) -> set[str]:
        mocap = {T.MOCAP_MARKERS, T.MOCAP_POSE} if T.TRUTH_BLOCK in topics else set()
        return unread | (mocap if reference != "mocap" else set())

    return {"truth_fields": truth_fields_at_mount, "skip_topics": skip}


_NAMED_MOUNTINGS = ("auto", "nominal", "log")


def timing_document(log: Any, opts: Any, ev: Any) -> dict[str, Any] | None:
    """Against truth: the attitude scores at the IMU sample stamps (what a controller sees)
    and with the truth delayed by the fitted IMU lag, both labelled (None for MoCap, whose
    clock offset is always fitted). ``scored`` says which one ``estimates`` holds."""
    from dataclasses import replace

    from estimation.evaluation import evaluate_log

    if ev.reference.kind != "truth":
        return None
    other = evaluate_log(log, replace(opts, align=not opts.align))
    aligned, at_stamp = (ev, other) if opts.align else (other, ev)
    lag = aligned.reference.alignment
    return {
        "scored": "aligned" if opts.align else "at_stamp",
        "at_stamp": {k: e.attitude.scores for k, e in at_stamp.estimates.items()},
        "aligned": {
            "lag_s": None if lag is None else lag.offset_s,
            "lag_source": "fitted on this log (imu_lag: gyro vs truth rates)",
            "estimates": {k: e.attitude.scores for k, e in aligned.estimates.items()},
        },
    }


def _topic_mounting(text: str) -> tuple[tuple[float, float, float, float], str]:
    """``--mounting`` with ``--reference-topic``: identity (also auto) or ``W,X,Y,Z``."""
    import numpy as np

    if text in ("auto", "identity"):
        return (1.0, 0.0, 0.0, 0.0), "identity"
    if text == "nominal":
        from estimation.conventions import Q_BS_NOMINAL

        return tuple(float(v) for v in Q_BS_NOMINAL), "nominal"  # type: ignore[return-value]
    try:
        q = np.array([float(v) for v in text.split(",")])
    except ValueError:
        q = np.zeros(0)
    n = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
    if not (math.isfinite(n) and n > 0.0):
        raise InputError(
            f"{text!r} is not identity, nominal or a quaternion W,X,Y,Z",
            "--mounting",
            "e.g. --mounting identity or --mounting 0.7071,0,0,-0.7071",
        )
    return tuple(float(v) for v in q / n), "given"  # type: ignore[return-value]


def _run_topic(args: argparse.Namespace) -> int:
    """``--reference-topic``: a foreign bag scored against its own pose topic."""
    from estimation.evaluation.topic import (
        TopicOptions,
        evaluate_topic_reference,
        topic_evaluation_document,
    )
    from estimation.serialization import dumps_json

    q_bs, source = _topic_mounting(args.mounting)
    log, incomplete = read_input_log(args.log, args.allow_incomplete, "evaluate")
    opts = TopicOptions(args.reference_topic, q_bs, source, args.mask_topic, args.skip_s)
    ev = evaluate_topic_reference(log, opts)
    if args.json:
        doc = topic_evaluation_document(ev)
        doc["input"] = {"complete": incomplete is None, "incomplete": incomplete}
        print(dumps_json(doc, indent=2, unknown="raise"))
        return 0
    mask = f", scored where {ev.mask.topic} is true" if ev.mask is not None else ""
    print(f"{ev.log}: reference = {ev.reference.topic} ({ev.reference.datatype}){mask}")
    print(f"  {source} mounting q_bs, at the bag's stamps, first {args.skip_s:g} s not scored")
    print(f"{'estimate':<22}{'incl. RMSE':>11}{'roll RMSE':>10}{'pitch RMSE':>11}{'samples':>9}")
    for name, e in ev.estimates.items():
        s = e.scores
        print(
            f"{name:<22}{s.inclination_rmse_deg:>11.3f}{s.roll_rmse_deg:>10.3f}"
            f"{s.pitch_rmse_deg:>11.3f}{s.n_samples:>9d}"
        )
    return 0


def run(args: argparse.Namespace) -> int:
    from estimation.evaluation import EvaluationOptions, evaluate_log, evaluation_document
    from estimation.logio import read_log
    from estimation.serialization import dumps_json

    if args.mask_topic and not args.reference_topic:
        raise InputError("needs --reference-topic", "--mask-topic")
    if args.reference_topic:
        _check_args(args)
        return _run_topic(args)
    if args.mounting not in _NAMED_MOUNTINGS:
        raise InputError(
            f"{args.mounting!r} needs --reference-topic",
            "--mounting",
            f"use one of {', '.join(_NAMED_MOUNTINGS)}, or name a reference topic",
        )
    q_sm = _check_args(args)
    log, incomplete = read_input_log(
        args.log, args.allow_incomplete, "evaluate", **_read_options(args.reference)
    )
    if log.truth is None and log.mocap is None and args.reference != "truth":
        log = read_log(args.log, allow_damaged=True)  # the truth is lost: MoCap it is
    _check_log(log, args)
    opts = EvaluationOptions(
        gait_hz=args.gait_hz,
        skip_s=args.skip_s,
        align=not args.no_time_align,
        q_sm=q_sm,
        reference=args.reference,
        mounting=args.mounting,
    )
    ev = evaluate_log(log, opts)
    change, unscored = reference_change(log, ev, args.reference), unscored_truth(log, ev)
    _announce(args.log, change, unscored)
    if args.json:
        doc = evaluation_document(ev)
        doc["timing"] = timing_document(log, opts, ev)
        doc["input"] = {"complete": incomplete is None, "incomplete": incomplete}
        doc["reference_change"] = change
        doc["unscored_truth_s"] = unscored
        print(dumps_json(doc, indent=2, unknown="raise"))
    else:
        _print_table(ev)
    return 0
