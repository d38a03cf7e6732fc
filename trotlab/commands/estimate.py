"""``trotlab estimate LOG -o OUT.mcap [--filter F1,F2,...] [--params broad|rm-g146|report]``.

Reads the IMU channel of a log through :func:`estimation.logio.read_log`, runs one or more
attitude estimators of :mod:`estimation.estimators.registry` and writes a new log with every
channel the reader understood (IMU, raw, MoCap, truth, earlier estimates, run metadata) plus
``/estimate/<name>`` per estimator as ``nav_msgs/msg/Odometry`` (orientation ``q_ws`` of the IMU
frame; angular rate = gyro − estimated bias for our EKF and the gyro-only integration).

Filters: ``ekf`` (streaming EKF), ``ekf_smoother`` (EKF + RTS smoother), ``gyro`` (gyro-only
integration levelled from the first still accelerometer window, bias from a still start),
``vqf``, ``vqf_offline`` and ``imufusion``; ``ekf-smoother`` and ``vqf-offline`` are accepted
too. The name is the topic (``/estimate/ekf_smoother``). Plug-ins join the list by name when
installed (entry-point group ``trotlab.estimators``) or as ``module:Class``
(:mod:`trotlab.plugins`).

EKF parameters (``--params``, a set or a parameter file ``FILE.toml`` as ``trotlab tune``
writes, whose channels are suffixed with the file's stem): ``broad`` (default,
:class:`AttitudeEkfParams` defaults),
``rm-g146`` (:meth:`AttitudeEkfParams.rm_g146` from the chip settings the log records in its
``/imu/raw`` channel — read rate, gyro range and DLPF, accelerometer range — or the seed's
settings when it has none) and ``report`` (:meth:`AttitudeEkfParams.report`). With a set other
than ``broad`` the EKF channels are suffixed (``/estimate/ekf_rm_g146``), so both sets can sit
in one log for ``trotlab evaluate``.

Samples flagged invalid in the log are given to the EKF as NaN (skipped and flagged); samples
flagged saturated keep their gyro but not their accelerometer reading
(:func:`estimation.estimators.base.prepare_imu`).
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from estimation.chips.rm_g146 import settings_with_bandwidth
from estimation.errors import InputError
from estimation.estimators.base import PARAM_SETS, EstimatorConfig
from estimation.estimators.legged import require_control
from estimation.estimators.param_file import is_param_file, param_label
from estimation.logio import read_log, read_truth_blocks, write_log
from estimation.logio import topics as T
from estimation.logio.passthrough import copy_with_estimates, foreign_topics, frame_id_of
from estimation.outputs import claim_output

from ..plugins import Filters, help_names, resolve_filters
from ._checks import add_force_option, check_output_file
from ._incomplete import add_allow_incomplete_option, read_input_log, warn

_RAW_SOURCE = "log /imu/raw"


def parse_filters(text: str) -> Filters:
    """``"ekf,gyro,mahony"`` → the filters by name (aliases resolved, plug-ins loaded).

    Raises:
        InputError: an unknown, repeated or unloadable filter, or an empty list (named as
            ``--filter``).
    """
    return resolve_filters(text, "--filter")


def recorded_chip_settings(log: Any) -> dict[str, float]:
    """The chip settings a log's ``/imu/raw`` channel records, with the gyro low-pass as its
    bandwidth ``gyro_dlpf_hz`` (a hardware recording stores the register value DLPF_CFG)."""
    raw = getattr(log, "raw", None)
    return settings_with_bandwidth(raw.settings if raw is not None and raw.settings else {})


def estimator_config(log: Any, param_set: str) -> EstimatorConfig:
    """The registry config for ``log``: parameter set, sample rate, recorded chip settings,
    the controller's commands and the leg sensors if it has them."""
    period_s = float(np.median(np.diff(np.asarray(log.imu.t_s, dtype=np.float64))))
    return EstimatorConfig(
        param_set=param_set,
        rate_hz=1.0 / period_s,
        chip_settings=recorded_chip_settings(log),
        chip_source=_RAW_SOURCE,
        control=getattr(log, "control", None),
        legs=getattr(log, "legs", None),
    )


def check_inputs(log: Any, filters: Filters, path: Path) -> None:
    """Refuse, before any filter runs, a log that lacks what a requested filter needs."""
    if any(getattr(spec, "needs_control", False) for spec in filters.specs()):
        require_control(getattr(log, "control", None), str(path))


def _check_imu(log: Any, path: Path) -> None:
    if log.imu is None or len(log.imu) < 2:
        raise InputError(
            "no IMU channel with at least 2 samples",
            str(path),
            "record /imu/data_raw (sensor_msgs/msg/Imu) or pass a bag with an Imu topic",
        )


def run_estimators(
    log: Any, filters: Filters, param_set: str, source: str
) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Each estimator on the log's IMU channel: ``(channels, infos)`` by topic name."""
    config = estimator_config(log, param_set)
    suffix = "" if param_set == "broad" else "_" + param_label(param_set)
    channels: dict[str, dict[str, Any]] = {}
    infos: dict[str, dict[str, Any]] = {}
    for spec in filters.specs():
        est = spec.create(config).run(log.imu)
        topic = spec.name + (suffix if spec.uses_param_set else "")
        channels[topic] = {
            "t_s": est.t_s,
            "q": est.q_ws,
            "omega_rad_s": est.omega_s_rad_s,
            "p_w_m": est.p_w_m,
            "v_w_mps": est.v_w_mps,
        }
        infos[topic] = {"filter": spec.name, **est.info.to_dict(), "source": source}
    return channels, infos


def parse_params(text: str) -> str:
    """``--params``: a parameter set name or a parameter file (``*.toml``, e.g. from
    ``trotlab tune``); a file must exist.

    Raises:
        InputError: neither a known set nor an existing ``*.toml`` file (named as ``--params``).
    """
    if text in PARAM_SETS:
        return text
    if is_param_file(text):
        if not Path(text).is_file():
            raise InputError(
                "parameter file not found", f"--params {text}", "give an existing .toml file"
            )
        return text
    raise InputError(
        f"unknown parameter set {text!r}", "--params", f"use {', '.join(PARAM_SETS)} or a .toml"
    )


def _handler(args: argparse.Namespace) -> int:
    src = Path(args.log)
    filters = parse_filters(args.filter)
    param_set = parse_params(args.params)
    out = check_output_file(args.output, suffixes=(".mcap",), force=args.force, inputs=(src,))
    # The truth is copied to the output block by block, not read here (a 1 h log holds
    # 1.6 GB of it); an incomplete or damaged input is read whole (what can be recovered).
    log, incomplete = read_input_log(
        src, args.allow_incomplete, "estimate", imu_topic=args.imu_topic, truth_fields=()
    )
    truth_blocks = None
    if incomplete is None and log.truth is not None:
        joints = log.truth.joint_names

        def truth_blocks() -> Iterator[Any]:
            return read_truth_blocks(src, joints)

        log.truth = None
    elif log.truth is not None:
        # (already announced as incomplete)
        log = read_log(src, imu_topic=args.imu_topic, allow_damaged=True)
    _check_imu(log, src)
    check_inputs(log, filters, src)
    if param_set == "rm-g146" and not recorded_chip_settings(log):
        warn(
            f"{src}: --params rm-g146 but the log records no chip settings (/imu/raw); "
            "the EKF uses the RM-G146 seed settings"
        )
    new, infos = run_estimators(log, filters, param_set, str(src))
    if foreign_topics(log.channels):
        return _copy_foreign(src, out, log, new, infos, incomplete, args)
    estimates = {
        k: {
            "t_s": e.t_s,
            "q": e.q,
            "p_w_m": e.p_w_m,
            "v_w_mps": e.v_w_mps,
            "omega_rad_s": e.omega_rad_s,
            "child_frame": e.child_frame,
        }
        for k, e in log.estimates.items()
        if k not in new
    }
    estimates.update(new)
    metadata = dict(log.run)
    metadata["estimates"] = {**dict(metadata.get("estimates", {})), **infos}
    claim_output(out, overwrite=args.force)
    write_log(
        out,
        imu=log.imu,
        raw=log.raw,
        mocap=log.mocap,
        truth=log.truth,
        truth_blocks=truth_blocks,
        control=log.control,
        legs=log.legs,
        estimates=estimates,
        metadata=metadata,
        input_incomplete=incomplete,
    )
    topics = ", ".join(f"/estimate/{n}" for n in new)
    marked = " (marked incomplete: its input is)" if incomplete else ""
    print(f"wrote {out}: {topics} ({len(log.imu)} samples){marked}")
    return 0


def _imu_topic(log: Any, wanted: str | None) -> str:
    """The topic the reader took as the IMU (``--imu-topic``, else ``/imu/data_raw``, else
    the first ``sensor_msgs/msg/Imu`` channel)."""
    if wanted:
        return wanted
    if T.IMU in log.channels:
        return T.IMU
    return next(t for t, c in log.channels.items() if c.datatype == "sensor_msgs/msg/Imu")


def _copy_foreign(
    src: Path,
    out: Path,
    log: Any,
    new: dict[str, dict[str, Any]],
    infos: dict[str, dict[str, Any]],
    incomplete: str | None,
    args: argparse.Namespace,
) -> int:
    """A bag with other programs' channels: copied message for message, estimates added in
    the IMU's frame (:func:`estimation.logio.passthrough.copy_with_estimates`)."""
    topic = _imu_topic(log, args.imu_topic)
    frame = frame_id_of(src, topic) or T.FRAME_IMU
    metadata = dict(log.run)
    metadata["estimates"] = {**dict(metadata.get("estimates", {})), **infos}
    metadata["input"] = {"imu_topic": topic, "imu_frame": frame, "copied_from": str(src)}
    estimates = {k: {**v, "child_frame": frame} for k, v in new.items()}
    claim_output(out, overwrite=args.force)
    copy_with_estimates(src, out, estimates, metadata, input_incomplete=incomplete)
    topics = ", ".join(f"/estimate/{n}" for n in new)
    print(f"wrote {out}: every channel of {src.name} plus {topics} (IMU {topic}, frame {frame})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``trotlab estimate``."""
    p = subparsers.add_parser("estimate", help="run an attitude estimator on a log")
    p.add_argument("log", help="input MCAP log")
    p.add_argument("-o", "--output", required=True, help="output MCAP log")
    p.add_argument(
        "--filter",
        default="ekf",
        metavar="F1,F2,...",
        help=f"estimator(s), comma-separated: {help_names()} (default ekf)",
    )
    p.add_argument(
        "--params",
        default="broad",
        metavar="SET|FILE.toml",
        help=f"EKF parameter set: {', '.join(PARAM_SETS)} (default broad; rm-g146 from the "
        "log's chip settings) or a parameter file such as trotlab tune writes",
    )
    p.add_argument(
        "--imu-topic",
        default=None,
        metavar="TOPIC",
        help="sensor_msgs/msg/Imu topic to estimate from (default /imu/data_raw, else the "
        "first Imu topic); a bag with other programs' topics is copied whole",
    )
    add_allow_incomplete_option(p)
    add_force_option(p)
    p.set_defaults(func=_handler)
