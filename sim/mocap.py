"""Simulated OptiTrack MoCap (the 2012 report's reference system, §6.1).

What the report describes and this module reproduces:

* 250 Hz frames of the trunk's infrared markers with ~1 mm precision (Gaussian noise,
  ``marker_noise_std_m``) and occasional occlusion gaps (per marker, Poisson starts with
  exponential lengths);
* the rigid-body pose solved from the visible markers by Kabsch/SVD (≥ 3 markers, else the
  frame is lost = NaN);
* an unknown fixed rotation ``q_sm`` between the IMU sensor frame and the MoCap rigid body
  (the report finds it from orient_run recordings, §4.2) and an unknown start-time offset
  between the two recordings (MoCap clock = simulation time − ``start_offset_s``; the report
  aligned them by hand);
* Euler angles as the MoCap software exports them, in the xyz sequence, while the analysis
  needs zyx (yaw, pitch, roll) — :func:`euler_export` and :func:`euler_zyx_from_export`;
* ``.bvh`` export as Arena wrote it (:func:`write_bvh`): one root joint, six channels,
  degrees, Y-up world, read back by :mod:`estimation.readers.bvh`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimation.conventions import (
    euler_to_quat,
    quat_conj,
    quat_from_axis_angle,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
    quat_to_euler,
    quat_to_mat,
)
from estimation.errors import InputError
from estimation.types import MocapSeries, TruthSeries

from .mocap_pose import kabsch, kabsch_quat

__all__ = [
    "MocapParams",
    "MocapResult",
    "MocapState",
    "euler_export",
    "euler_zyx_from_export",
    "kabsch",
    "kabsch_quat",
    "q_wm_to_sensor",
    "simulate_mocap",
    "write_bvh",
]

FloatArray = NDArray[np.float64]
# Rotation taking the z-up world into a Y-up file world (−90° about x): file y = world z.
_Q_YUP_FROM_ZUP = quat_from_axis_angle([1.0, 0.0, 0.0], -np.pi / 2.0)
_LENGTH = {"m": 1.0, "cm": 0.01, "mm": 0.001}
_FRAME_BLOCK = 25_000  # MoCap frames simulated at a time (100 s at 250 Hz)


@dataclass(frozen=True)
class MocapParams:
    """MoCap simulation parameters.

    Attributes:
        rate_hz: frame rate, Hz (report: 250).
        marker_noise_std_m: σ of each marker coordinate, m (report: precision ≈ 1 mm).
        occlusion_rate_hz: gap starts per marker per second.
        occlusion_mean_s: mean gap length, s.
        min_markers: visible markers needed to solve a pose.
        q_sm: fixed MoCap-body → IMU-sensor rotation (w, x, y, z; ``v_s = q_sm ⊗ v_m ⊗ q_sm*``,
            see :mod:`estimation.conventions`); None = drawn from the rng
            with σ ``rotation_std_rad`` per axis around a 90° yaw (Arena's rigid body axes
            need not match the IMU's).
        rotation_std_rad: σ of the drawn rotation, rad.
        start_offset_s: MoCap clock offset, s (MoCap t = sim t − offset); None = drawn
            uniformly in ±``max_start_offset_s``.
        max_start_offset_s: bound of the drawn offset, s.
    """

    rate_hz: float = 250.0
    marker_noise_std_m: float = 0.001
    occlusion_rate_hz: float = 0.1
    occlusion_mean_s: float = 0.05
    min_markers: int = 3
    q_sm: tuple[float, float, float, float] | None = None
    rotation_std_rad: float = 0.05
    start_offset_s: float | None = None
    max_start_offset_s: float = 0.5

    def __post_init__(self) -> None:
        if not (1.0 <= self.rate_hz <= 2000.0):
            raise InputError(f"rate {self.rate_hz!r} Hz outside 1 … 2000 Hz", "mocap.rate_hz")
        for name in (
            "marker_noise_std_m",
            "occlusion_rate_hz",
            "occlusion_mean_s",
            "rotation_std_rad",
            "max_start_offset_s",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise InputError(f"must be a finite number ≥ 0, got {v!r}", f"mocap.{name}")
        if self.min_markers < 3:
            raise InputError("a rigid-body pose needs ≥ 3 markers", "mocap.min_markers")
        if self.q_sm is not None and len(self.q_sm) != 4:
            raise InputError("expected a quaternion (w, x, y, z)", "mocap.q_sm")


@dataclass(frozen=True)
class MocapState:
    """Hidden truths of one MoCap recording.

    Attributes:
        q_sm: (4,) MoCap body → IMU sensor rotation (``q_ws = q_wm ⊗ q_sm*``).
        q_bm: (4,) MoCap body → trunk body rotation (``q_wm = q_wb ⊗ q_bm``).
        start_offset_s: MoCap clock = sim time − this, s.
        t_true_s: (N,) frame times on the simulation clock, s.
        q_wm_true: (N, 4) noise-free rigid-body orientation.
        p_wm_true_m: (N, 3) noise-free rigid-body position (marker centroid), m.
        occluded: (N, K) marker hidden in that frame.
        markers_m_m: (K, 3) marker positions in the MoCap body frame (rigid-body definition).
    """

    q_sm: FloatArray
    q_bm: FloatArray
    start_offset_s: float
    t_true_s: FloatArray
    q_wm_true: FloatArray
    p_wm_true_m: FloatArray
    occluded: NDArray[np.bool_]
    markers_m_m: FloatArray


class MocapResult(NamedTuple):
    """What :func:`simulate_mocap` returns."""

    mocap: MocapSeries
    state: MocapState


def _interp_pose(
    t_src: FloatArray, p: Any, q: Any, t_dst: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Linear position and geodesic (slerp) orientation interpolation (``p``, ``q``: arrays,
    or spooled fields indexed by rows; both neighbours of every time read in one go)."""
    idx = np.clip(np.searchsorted(t_src, t_dst, side="right") - 1, 0, len(t_src) - 2)
    u = ((t_dst - t_src[idx]) / (t_src[idx + 1] - t_src[idx]))[:, None]
    u = np.clip(u, 0.0, 1.0)
    m = len(idx)
    both = np.concatenate([idx, idx + 1])
    pp, qq = p[both], q[both]
    p_out = pp[:m] + u * (pp[m:] - pp[:m])
    return p_out, quat_slerp(qq[:m], qq[m:], u)


def _occlusion_gaps(
    rng: np.random.Generator, n: int, k: int, rate_hz: float, params: MocapParams
) -> NDArray[np.intp]:
    """(G, 3) occlusion gaps ``(first frame, marker, frames)``: a start per marker and frame
    with probability ``occlusion_rate_hz / rate_hz``, exponential lengths (≥ 1 frame). The
    draws are those of whole (n, k) arrays, made :data:`_FRAME_BLOCK` frames at a time."""
    p_start = params.occlusion_rate_hz / rate_hz
    starts: list[NDArray[np.intp]] = []
    for f0 in range(0, n, _FRAME_BLOCK):
        hit = np.flatnonzero(rng.random((min(n - f0, _FRAME_BLOCK), k)) < p_start)
        starts.append(hit + f0 * k)
    flat = np.concatenate(starts) if starts else np.zeros(0, dtype=np.intp)
    lengths: list[NDArray[np.intp]] = []
    for f0 in range(0, n, _FRAME_BLOCK):
        f1 = min(n, f0 + _FRAME_BLOCK)
        draw = rng.exponential(params.occlusion_mean_s * rate_hz, (f1 - f0, k)).reshape(-1)
        here = flat[(flat >= f0 * k) & (flat < f1 * k)] - f0 * k
        lengths.append(np.maximum(1, np.rint(draw[here])).astype(int))
    frames = np.concatenate(lengths) if lengths else np.zeros(0, dtype=np.intp)
    return np.stack([flat // k, flat % k, frames], axis=1).astype(np.intp)


def _occluded(gaps: NDArray[np.intp], f0: int, f1: int, k: int) -> NDArray[np.bool_]:
    """(f1 − f0, k) which markers the gaps hide in frames ``f0 … f1 − 1``."""
    occ = np.zeros((f1 - f0, k), dtype=bool)
    ends = gaps[:, 0] + gaps[:, 2]
    for i, j, e in zip(gaps[:, 0], gaps[:, 1], ends, strict=True):
        if i < f1 and e > f0:
            occ[max(i, f0) - f0 : min(e, f1) - f0, j] = True
    return occ


def _hidden_setup(
    params: MocapParams, z_rotation: FloatArray, u_offset: float
) -> tuple[FloatArray, float]:
    """The recording's unknowns: ``q_sm`` (drawn around a 90° yaw unless given) and the
    start-time offset (drawn in ±``max_start_offset_s`` unless given), from the draws."""
    if params.q_sm is None:
        q_sm = quat_normalize(
            quat_mul(
                quat_from_axis_angle([0.0, 0.0, 1.0], np.pi / 2.0),
                quat_from_rotvec(params.rotation_std_rad * z_rotation),
            )
        )
    else:
        q_sm = quat_normalize(np.asarray(params.q_sm, dtype=np.float64))
    if params.start_offset_s is None:
        return q_sm, params.max_start_offset_s * u_offset
    return q_sm, float(params.start_offset_s)


def _skip_normals(rng: np.random.Generator, count: int) -> None:
    """Advance ``rng`` past ``count`` standard normal draws, a block at a time."""
    step = _FRAME_BLOCK * 16
    for i0 in range(0, count, step):
        rng.standard_normal(min(step, count - i0))


def simulate_mocap(
    truth: TruthSeries,
    marker_offsets_b_m: ArrayLike,
    params: MocapParams,
    rng: np.random.Generator,
) -> MocapResult:
    """Simulate the MoCap recording of the trunk during ``truth``.

    Args:
        truth: ground truth (trunk pose ``p_wb_m``, ``q_wb`` and the IMU's ``q_ws``; the
            last three may also be fields spooled on disk, read by rows:
            :class:`sim.truth_spool.SpooledField`).
        marker_offsets_b_m: (K, 3) marker positions on the trunk (body frame), m, K ≥ 3.
        params: MoCap parameters.
        rng: the only source of randomness.

    Returns:
        ``(mocap, state)``: frames on the MoCap clock (orientation of the MoCap rigid body,
        position of its marker centroid; NaN where lost) and the hidden truths.

    The frames are made :data:`_FRAME_BLOCK` at a time (temporaries of one block, whatever
    the duration). The draws are those of whole-run arrays, in this order: the marker noise
    of every frame, the occlusion starts, the gap lengths; the occlusions are drawn first
    (after skipping the noise) and the noise from a copy of the generator's state.
    """
    markers_b = np.asarray(marker_offsets_b_m, dtype=np.float64)
    if markers_b.ndim != 2 or markers_b.shape[1] != 3 or len(markers_b) < 3:
        raise InputError(
            f"need (K ≥ 3, 3) marker offsets, got {markers_b.shape}", "marker_offsets_b_m"
        )
    q_sm, offset = _hidden_setup(params, rng.standard_normal(3), rng.uniform(-1.0, 1.0))
    q_bs = quat_normalize(quat_mul(quat_conj(truth.q_wb[0]), truth.q_ws[0]))
    q_bm = quat_normalize(quat_mul(q_bs, q_sm))
    centroid_b = markers_b.mean(axis=0)
    ref_m = quat_rotate(quat_conj(q_bm), markers_b - centroid_b)
    t = truth.t_s
    n = int(np.floor((t[-1] - t[0]) * params.rate_hz + 1e-9)) + 1
    k = len(markers_b)
    t_true = t[0] + np.arange(n) / params.rate_hz
    noise_rng = copy.deepcopy(rng)
    _skip_normals(rng, n * k * 3)
    gaps = _occlusion_gaps(rng, n, k, params.rate_hz, params)
    p_wm, q_wm = np.empty((n, 3)), np.empty((n, 4))
    markers = np.empty((n, k, 3))
    p_true, q_true = np.empty((n, 3)), np.empty((n, 4))
    occ = np.empty((n, k), dtype=bool)
    for f0 in range(0, n, _FRAME_BLOCK):
        f1 = min(n, f0 + _FRAME_BLOCK)
        p_wb, q_wb = _interp_pose(t, truth.p_wb_m, truth.q_wb, t_true[f0:f1])
        r_wb = quat_to_mat(q_wb)  # (B, 3, 3): one matrix per frame serves every marker
        x_w = p_wb[:, None, :] + np.matmul(markers_b, r_wb.transpose(0, 2, 1))
        x_w = x_w + params.marker_noise_std_m * noise_rng.standard_normal(x_w.shape)
        occ[f0:f1] = _occluded(gaps, f0, f1, k)
        visible = ~occ[f0:f1]
        q_b, p_b = kabsch_quat(ref_m, x_w, visible)
        lost = ~np.isfinite(p_b[:, 0]) | (visible.sum(axis=1) < params.min_markers)
        q_b[lost] = np.nan
        p_b[lost] = np.nan
        q_wm[f0:f1], p_wm[f0:f1] = q_b, p_b
        markers[f0:f1] = np.where(visible[..., None], x_w, np.nan)
        q_true[f0:f1] = quat_normalize(quat_mul(q_wb, q_bm))
        p_true[f0:f1] = p_wb + r_wb @ centroid_b
    mocap = MocapSeries(t_s=t_true - offset, p_wm_m=p_wm, q_wm=q_wm, markers_w_m=markers).validate(
        "simulate_mocap"
    )
    state = MocapState(
        q_sm=q_sm,
        q_bm=q_bm,
        start_offset_s=offset,
        t_true_s=t_true,
        q_wm_true=q_true,
        p_wm_true_m=p_true,
        occluded=occ,
        markers_m_m=ref_m,
    )
    return MocapResult(mocap, state)


def _fill_gaps(mocap: MocapSeries) -> tuple[FloatArray, FloatArray]:
    """Positions and sign-continuous quaternions with lost frames interpolated (Arena's
    manual cleaning); raises if no frame is valid."""
    ok = mocap.valid
    if not np.any(ok):
        raise InputError("no valid MoCap frame", where="mocap")
    t = mocap.t_s
    p = np.stack([np.interp(t, t[ok], mocap.p_wm_m[ok, i]) for i in range(3)], axis=1)
    q = mocap.q_wm[ok].copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0.0:
            q[i] = -q[i]
    qi = np.stack([np.interp(t, t[ok], q[:, i]) for i in range(4)], axis=1)
    qi /= np.linalg.norm(qi, axis=1, keepdims=True)
    return p, qi


def euler_export(mocap: MocapSeries, order: str = "xyz") -> FloatArray:
    """(N, 3) Euler angles in degrees as the MoCap software exports them (xyz sequence).

    These are *not* roll/pitch/yaw in the zyx sense the analysis needs — the report's trap;
    convert with :func:`euler_zyx_from_export`. Lost frames are NaN.
    """
    out = np.full((len(mocap), 3), np.nan)
    ok = mocap.valid
    if np.any(ok):
        out[ok] = np.degrees(quat_to_euler(mocap.q_wm[ok], order))
    return out


def euler_zyx_from_export(angles_deg: ArrayLike, order: str = "xyz") -> FloatArray:
    """(yaw, pitch, roll) in degrees (zyx) from angles exported in ``order``."""
    q = euler_to_quat(np.radians(np.asarray(angles_deg, dtype=np.float64)), order)
    return np.degrees(quat_to_euler(q, "zyx"))


def write_bvh(
    path: str | Path,
    mocap: MocapSeries,
    *,
    name: str = "cheetah_trunk",
    order: str = "xyz",
    length_unit: str = "cm",
    up_axis: str = "y",
) -> Path:
    """Write the rigid-body pose as a standard BVH file (as Arena exported it).

    One ``ROOT`` with ``CHANNELS 6`` (positions then rotations in ``order``), an ``End
    Site``, a Y-up file world (``up_axis="y"``; z-up world rotated −90° about x) and
    positions in ``length_unit``. Lost frames are interpolated (Arena's cleaning step).
    Frame times start at 0; the MoCap clock's first time is lost, as in the real export.

    Raises:
        InputError: bad option or unwritable path.
    """
    order = order.lower()
    if sorted(order) != ["x", "y", "z"]:
        raise InputError(f"rotation order must be a permutation of xyz, got '{order}'")
    if length_unit not in _LENGTH:
        raise InputError(f"unknown length unit '{length_unit}'", fix="m, cm or mm")
    if up_axis not in ("y", "z"):
        raise InputError(f"up axis must be 'y' or 'z', got '{up_axis}'")
    p, q = _fill_gaps(mocap)
    if up_axis == "y":
        p = quat_rotate(_Q_YUP_FROM_ZUP, p)
        q = quat_mul(_Q_YUP_FROM_ZUP, q)
    p = p / _LENGTH[length_unit]
    ang = np.degrees(quat_to_euler(q, order))
    frame_time = float(np.median(np.diff(mocap.t_s))) if len(mocap) > 1 else 0.004
    rot_names = " ".join(f"{a.upper()}rotation" for a in order)
    head = (
        "HIERARCHY\n"
        f"ROOT {name}\n"
        "{\n"
        "\tOFFSET 0.000000 0.000000 0.000000\n"
        f"\tCHANNELS 6 Xposition Yposition Zposition {rot_names}\n"
        "\tEnd Site\n"
        "\t{\n"
        "\t\tOFFSET 0.000000 10.000000 0.000000\n"
        "\t}\n"
        "}\n"
        "MOTION\n"
        f"Frames: {len(mocap)}\n"
        f"Frame Time: {frame_time:.8f}\n"
    )
    rows = np.concatenate([p, ang], axis=1)
    body = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in rows)
    path = Path(path)
    try:
        path.write_text(head + body + "\n", encoding="ascii")
    except OSError as exc:
        raise InputError(f"cannot write BVH ({exc.strerror})", where=str(path)) from None
    return path


def q_wm_to_sensor(q_wm: ArrayLike, q_sm: ArrayLike) -> FloatArray:
    """Sensor orientation ``q_ws = q_wm ⊗ q_sm*`` from a MoCap pose and the fixed rotation."""
    return quat_mul(np.asarray(q_wm, dtype=np.float64), quat_conj(q_sm))
