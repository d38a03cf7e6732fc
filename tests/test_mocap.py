"""Tests of the simulated MoCap (sim.mocap): pose accuracy, gaps, Euler trap, BVH."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from estimation.conventions import (
    euler_to_quat,
    quat_angle_rad,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_rotate,
    quat_to_euler,
    quat_to_mat,
)
from estimation.errors import InputError
from estimation.readers.bvh import bvh_to_mocap, read_bvh
from sim.mocap import (
    MocapParams,
    _fill_gaps,
    euler_export,
    euler_zyx_from_export,
    kabsch,
    kabsch_quat,
    q_wm_to_sensor,
    simulate_mocap,
    write_bvh,
)
from sim.mocap_pose import _adjugate
from sim.scenarios import orient_run

# The trunk markers of models/cheetah_cub (body frame, m).
MARKERS_B = np.array(
    [
        [0.095, 0.045, 0.026],
        [0.1, -0.04, 0.026],
        [-0.1, 0.045, 0.026],
        [-0.07, -0.045, 0.026],
        [0.1025, 0.015, 0.035],
    ]
)


@pytest.fixture(scope="module")
def orient() -> tuple:
    run = orient_run(np.random.default_rng(0), duration_s=40.0)
    res = simulate_mocap(run.truth, MARKERS_B, MocapParams(), np.random.default_rng(1))
    return run, res


def _budget_rad(markers_b: np.ndarray, sigma_m: float) -> float:
    """Predicted RMS rotation error of a least-squares rigid fit: σ² tr(J⁻¹)."""
    c = markers_b - markers_b.mean(axis=0)
    j = sum(np.dot(ck, ck) * np.eye(3) - np.outer(ck, ck) for ck in c)
    return float(sigma_m * np.sqrt(np.trace(np.linalg.inv(j))))


def test_orientation_within_marker_noise_budget(orient: tuple) -> None:
    run, (mocap, st) = orient
    ok = mocap.valid
    assert ok.mean() > 0.99
    err = quat_angle_rad(quat_mul(mocap.q_wm[ok], quat_conj(st.q_wm_true[ok])))
    rms = float(np.sqrt(np.mean(err**2)))
    budget = _budget_rad(MARKERS_B, 0.001)  # ≈ 0.8° for these five markers and 1 mm
    # 10 000 frames, mostly all markers visible: RMS within 20 % of the prediction.
    assert rms == pytest.approx(budget, rel=0.2)
    pos = np.linalg.norm(mocap.p_wm_m[ok] - st.p_wm_true_m[ok], axis=1)
    assert np.sqrt(np.mean(pos**2)) == pytest.approx(0.001 * np.sqrt(3 / 5), rel=0.2)
    # The noise-free rigid body is the IMU frame turned by the fixed unknown q_sm.
    t = st.t_true_s[::50]
    idx = np.searchsorted(run.truth.t_s, t)
    np.testing.assert_allclose(run.truth.t_s[idx], t, atol=1e-9)
    q_ws = q_wm_to_sensor(st.q_wm_true[::50], st.q_sm)
    assert np.max(quat_angle_rad(quat_mul(q_ws, quat_conj(run.truth.q_ws[idx])))) < 1e-9
    assert quat_angle_rad(st.q_sm) > np.radians(45)  # far from identity: a real unknown


def test_rate_offset_and_gaps(orient: tuple) -> None:
    _, (mocap, st) = orient
    assert 1.0 / np.median(np.diff(mocap.t_s)) == pytest.approx(250.0)
    np.testing.assert_allclose(mocap.t_s, st.t_true_s - st.start_offset_s)
    assert abs(st.start_offset_s) <= 0.5 and st.start_offset_s != 0.0
    assert st.occluded.any()
    hidden = np.isnan(mocap.markers_w_m[..., 0])
    np.testing.assert_array_equal(hidden, st.occluded)
    lost = (~st.occluded).sum(axis=1) < 3
    np.testing.assert_array_equal(~mocap.valid, lost)


def test_kabsch_exact_without_noise() -> None:
    rng = np.random.default_rng(4)
    q = quat_from_rotvec(rng.normal(0, 1.5, (50, 3)))
    p = rng.normal(0, 1, (50, 3))
    ref = MARKERS_B - MARKERS_B.mean(axis=0)
    meas = p[:, None] + quat_rotate(q[:, None], ref[None])
    vis = np.ones((50, 5), dtype=bool)
    vis[::7, :3] = False  # only 2 left: no pose
    r, pp = kabsch(ref, meas, vis)
    ok = vis.sum(axis=1) >= 3
    np.testing.assert_allclose(r[ok], quat_to_mat(q[ok]), atol=1e-12)
    np.testing.assert_allclose(pp[ok], p[ok], atol=1e-12)
    assert np.all(np.isnan(r[~ok])) and np.all(np.isnan(pp[~ok]))
    np.testing.assert_allclose(np.linalg.det(r[ok]), 1.0)


def test_euler_trap_xyz_export_vs_zyx_analysis() -> None:
    q = euler_to_quat(np.radians([[40.0, 25.0, -30.0]]), "zyx")  # yaw, pitch, roll
    from estimation.types import MocapSeries

    m = MocapSeries(t_s=np.zeros(1), p_wm_m=np.zeros((1, 3)), q_wm=q)
    exported = euler_export(m)  # what the MoCap writes: xyz sequence
    assert not np.allclose(exported[0], [-30.0, 25.0, 40.0], atol=1.0)  # naive reading is wrong
    np.testing.assert_allclose(euler_zyx_from_export(exported)[0], [40.0, 25.0, -30.0])


@pytest.mark.parametrize(("order", "unit"), [("xyz", "cm"), ("zxy", "mm")])
def test_bvh_round_trip(orient: tuple, tmp_path: Path, order: str, unit: str) -> None:
    _, (mocap, _) = orient
    path = write_bvh(tmp_path / "run.bvh", mocap, order=order, length_unit=unit)
    bvh = read_bvh(path)
    assert bvh.n_frames == len(mocap)
    assert bvh.frame_time_s == pytest.approx(1 / 250.0)
    assert bvh.rotation_order() == order
    back = bvh_to_mocap(bvh, length_unit=unit, up_axis="y")
    p, q = _fill_gaps(mocap)
    # Six decimals in the file: angles to 1e-6°, positions to 1e-6 of the unit.
    assert np.max(quat_angle_rad(quat_mul(back.q_wm, quat_conj(q)))) < 1e-6
    np.testing.assert_allclose(back.p_wm_m, p, atol=1e-6 * {"cm": 0.01, "mm": 0.001}[unit])
    # Same angles as exported, per the channel order.
    q_file = quat_mul(euler_to_quat(np.radians([-90.0, 0.0, 0.0]), "xyz"), q)
    np.testing.assert_allclose(bvh.euler_deg(), np.degrees(quat_to_euler(q_file, order)), atol=2e-6)


def test_bad_mocap_input() -> None:
    with pytest.raises(InputError, match="mocap.marker_noise_std_m"):
        MocapParams(marker_noise_std_m=-0.001)
    with pytest.raises(InputError, match="mocap.min_markers"):
        MocapParams(min_markers=2)
    run = orient_run(np.random.default_rng(0), duration_s=1.0)
    with pytest.raises(InputError, match="marker offsets"):
        simulate_mocap(run.truth, MARKERS_B[:2], MocapParams(), np.random.default_rng(0))


def _svd_kabsch(ref: np.ndarray, meas: np.ndarray) -> np.ndarray:
    """Reference: Kabsch's SVD with the reflection fix, one frame at a time."""
    out = []
    for x in meas:
        h = (ref - ref.mean(axis=0)).T @ (x - x.mean(axis=0))
        u, _, vt = np.linalg.svd(h)
        d = np.sign(np.linalg.det(vt.T @ u.T))
        out.append(vt.T @ np.diag([1.0, 1.0, d]) @ u.T)
    return np.array(out)


@pytest.mark.parametrize("noise_m", [0.0, 0.001, 0.03])
def test_quaternion_kabsch_equals_the_svd_solution(noise_m: float) -> None:
    """Horn + Newton on the characteristic polynomial = SVD Kabsch, noisy or not."""
    rng = np.random.default_rng(12)
    n = 200
    q = quat_from_rotvec(rng.normal(0, 1.5, (n, 3)))
    ref = MARKERS_B - MARKERS_B.mean(axis=0)
    meas = rng.normal(0, 1, (n, 1, 3)) + quat_rotate(q[:, None], ref[None])
    meas = meas + noise_m * rng.standard_normal(meas.shape)
    q_fit, p_fit = kabsch_quat(ref, meas, np.ones((n, len(ref)), dtype=bool))
    assert np.all(q_fit[:, 0] >= 0.0)
    np.testing.assert_allclose(np.linalg.norm(q_fit, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(quat_to_mat(q_fit), _svd_kabsch(ref, meas), atol=1e-11)
    np.testing.assert_allclose(p_fit, meas.mean(axis=1), atol=1e-12)  # ref is centred


def test_quaternion_kabsch_degenerate_markers_fall_back() -> None:
    """Collinear markers (rotation about their line undefined): the line still maps right."""
    rng = np.random.default_rng(13)
    n = 50
    q = quat_from_rotvec(rng.normal(0, 1.0, (n, 3)))
    ref = np.outer(np.arange(4.0) - 1.5, [0.03, 0.01, 0.0])
    meas = quat_rotate(q[:, None], ref[None])
    q_fit, _ = kabsch_quat(ref, meas, np.ones((n, 4), dtype=bool))
    assert np.all(np.isfinite(q_fit))
    np.testing.assert_allclose(quat_rotate(q_fit, ref[3]), quat_rotate(q, ref[3]), atol=1e-9)


def test_adjugate_matches_det_times_inverse() -> None:
    for a in np.random.default_rng(14).normal(size=(20, 4, 4)):
        np.testing.assert_allclose(
            _adjugate(a), np.linalg.inv(a) * np.linalg.det(a), rtol=1e-9, atol=1e-10
        )


def _mocap_arrays(res) -> dict[str, np.ndarray]:
    mocap, st = res
    return {
        "t_s": mocap.t_s, "p_wm_m": mocap.p_wm_m, "q_wm": mocap.q_wm,
        "markers_w_m": mocap.markers_w_m, "q_wm_true": st.q_wm_true,
        "p_wm_true_m": st.p_wm_true_m, "occluded": st.occluded, "t_true_s": st.t_true_s,
    }  # fmt: skip


def test_mocap_in_frame_blocks_gives_the_whole_run_numbers(orient: tuple, monkeypatch) -> None:
    """Bounded memory (#14): frames simulated a block at a time (uneven blocks, gaps across
    block edges) give the whole-run arrays bit for bit and leave the generator where the
    whole-run draws leave it."""
    import sim.mocap as mocap_mod

    run, _ = orient
    params = MocapParams(occlusion_rate_hz=2.0, occlusion_mean_s=0.3)  # many gaps, long ones
    rngs = [np.random.default_rng(9), np.random.default_rng(9)]
    whole = simulate_mocap(run.truth, MARKERS_B, params, rngs[0])
    assert len(whole.mocap) < mocap_mod._FRAME_BLOCK  # one block: the whole-run arrays
    monkeypatch.setattr(mocap_mod, "_FRAME_BLOCK", 777)
    blocks = simulate_mocap(run.truth, MARKERS_B, params, rngs[1])
    for name, value in _mocap_arrays(whole).items():
        np.testing.assert_array_equal(_mocap_arrays(blocks)[name], value, err_msg=name)
    assert rngs[0].bit_generator.state == rngs[1].bit_generator.state
    assert whole.state.occluded.any(axis=1).mean() > 0.2


def test_mocap_draws_are_those_of_whole_run_arrays(orient: tuple) -> None:
    """The noise, the gap starts and the gap lengths are the draws of whole (N, K, 3) and
    (N, K) arrays in that order, after the two draws of the hidden set-up: the occlusion
    mask and the generator's final state follow from them."""
    run, _ = orient
    params = MocapParams(occlusion_rate_hz=1.0, occlusion_mean_s=0.2)
    rng = np.random.default_rng(4)
    mocap, st = simulate_mocap(run.truth, MARKERS_B, params, rng)
    ref = np.random.default_rng(4)
    ref.standard_normal(3)
    ref.uniform(-1.0, 1.0)
    n, k = st.occluded.shape
    ref.standard_normal((n, k, 3))
    starts = ref.random((n, k)) < params.occlusion_rate_hz / params.rate_hz
    lengths = np.maximum(1, np.rint(ref.exponential(params.occlusion_mean_s * 250.0, (n, k))))
    occ = np.zeros((n, k), dtype=bool)
    for i, j in zip(*np.nonzero(starts), strict=True):
        occ[i : i + int(lengths[i, j]), j] = True
    np.testing.assert_array_equal(st.occluded, occ)
    np.testing.assert_array_equal(np.isnan(mocap.markers_w_m[..., 0]), occ)
    assert rng.bit_generator.state == ref.bit_generator.state
