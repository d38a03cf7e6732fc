"""The legged filter's stance-drift test: a foot that slides at the size of the commanded-angle
error (which the per-sample χ² gate cannot see) is rejected, still feet are kept, and the test
runs the same in streaming and batch."""

from __future__ import annotations

import numpy as np

from estimation.conventions import GRAVITY_W, quat_rotate_inverse
from estimation.legged.description import load_robot_description
from estimation.legged.filter import LeggedEkf
from estimation.legged.kinematics import LegKinematics
from estimation.legged.params import LeggedEkfParams

_DESC = load_robot_description()
_STANCE = 6  # samples per stance at 50 Hz (a 2.5 Hz trot's trust window)
_SLIDE_MPS = 0.1  # the cheetah_slip patch's slide (issue 11: 0.10-0.13 m/s)
_SLIDING_STRIDES = range(30, 36)


def _trotting_in_place(n_strides: int = 50, slide_mps: float = _SLIDE_MPS):
    """A still trunk whose diagonal leg pairs stand in turn (trust 1 for ``_STANCE`` samples,
    0 between); in the strides ``_SLIDING_STRIDES`` the FL foot slides at ``slide_mps`` during
    its stances (its hip turns), a slide the commanded-angle tuning's noise covers."""
    n = n_strides * 2 * _STANCE
    rng = np.random.default_rng(5)
    f_s = quat_rotate_inverse(_DESC.q_bs, -GRAVITY_W)
    gyro = rng.normal(0.0, 2e-4, (n, 3))
    acc = f_s + rng.normal(0.0, 2e-2, (n, 3))
    dt = np.full(n, 0.02)
    joints = rng.normal(0.0, 2e-3, (n, 8))  # the commanded-angle error's random part
    trust = np.zeros((n, 4))
    first = np.arange(n) % (2 * _STANCE) < _STANCE
    trust[first, 0] = trust[first, 3] = 1.0  # FL + RR
    trust[~first, 1] = trust[~first, 2] = 1.0  # FR + RL
    # Near home the hip turns the foot along the trunk's x only (∂x/∂q_hip ≈ −0.15 m/rad).
    J = LegKinematics(_DESC).jacobians_b(np.zeros((1, 4)), np.zeros((1, 4)))[0, 0]
    lever = float(abs(J[0, 0]))
    sliding = np.zeros(n, dtype=bool)
    for stride in _SLIDING_STRIDES:
        k0 = stride * 2 * _STANCE
        steps = np.arange(_STANCE)
        joints[k0 : k0 + _STANCE, 0] += slide_mps * 0.02 * steps / lever
        sliding[k0 + 1 : k0 + _STANCE] = True  # the first stance sample has no velocity yet
    return gyro, acc, dt, joints, trust, sliding, first


def _params(**kw: float) -> LeggedEkfParams:
    """The shipped commanded-angle tuning (with its drift test) without the flat ground."""
    return LeggedEkfParams(flat_ground_m=0.0, flat_ground_standing_m=0.0, **kw)


def test_sliding_foot_is_rejected_still_feet_are_kept() -> None:
    gyro, acc, dt, joints, trust, sliding, first = _trotting_in_place()
    on = LeggedEkf(_params()).run(gyro, acc, dt, joints, trust)
    off = LeggedEkf(_params(drift_gate=0.0)).run(gyro, acc, dt, joints, trust)
    fl_rej = (on.legs_rejected & 1).astype(bool)
    # The per-sample χ² gate alone never rejects the slide (issue 11's finding) ...
    assert not np.any(off.legs_rejected[sliding] & 1)
    # ... the drift test rejects it once the slide has added up (≈ 6 mm at the shipped gate of
    # 9 and floor of 1.5 mm: the last two of the five sliding samples of each stance) ...
    late = np.zeros(len(dt), dtype=bool)
    for stride in _SLIDING_STRIDES:
        k0 = stride * 2 * _STANCE
        late[k0 + _STANCE - 2 : k0 + _STANCE] = True
    assert np.mean(fl_rej[late]) > 0.75
    assert np.mean(fl_rej[sliding]) > 0.25
    # ... and keeps the still feet: FL outside the slides, and the other legs.
    warm = np.arange(len(dt)) >= 10 * 2 * _STANCE
    still_fl = first & ~sliding & warm
    assert np.mean(fl_rej[still_fl]) < 0.05
    for leg in (1, 2, 3):
        assert np.mean(((on.legs_rejected >> leg) & 1)[warm]) < 0.05
    # Less of the slide leaks into the speed (measured: mean |v| 0.005 against 0.010 m/s).
    span = slice(_SLIDING_STRIDES[0] * 2 * _STANCE, (_SLIDING_STRIDES[-1] + 1) * 2 * _STANCE)
    leak_on = np.mean(np.abs(on.v_w_mps[span, 0]))
    leak_off = np.mean(np.abs(off.v_w_mps[span, 0]))
    assert leak_on < 0.7 * leak_off


def test_every_foot_failing_keeps_the_most_consistent_one() -> None:
    """When the prediction itself is off (here every standing foot disagrees with it), the
    test does not leave the filter on the IMU alone: one leg is always kept."""
    gyro, acc, dt, joints, trust, _, _ = _trotting_in_place(slide_mps=0.0)
    acc = acc.copy()
    acc[300:, 0] += 2.0  # a 2 m/s² accelerometer error the legs must hold back
    # Only the drift test rejects here (no χ² gate), so a standing sample without a fused leg
    # would be the drift test's doing.
    res = LeggedEkf(_params(gate_nis=0.0)).run(gyro, acc, dt, joints, trust)
    standing = trust.sum(axis=1) > 0
    tested = np.any(np.isfinite(res.drift_stat), axis=1)
    assert np.all(res.legs_used[standing & tested] != 0)
    assert np.max(np.abs(res.v_w_mps[300:, 0])) < 0.3


def test_drift_test_streaming_equals_batch_with_bad_samples() -> None:
    gyro, acc, dt, joints, trust, _, _ = _trotting_in_place(n_strides=40)
    gyro[50] = np.nan  # a dropped read
    joints[70, 0] = np.nan  # one leg unusable for a sample
    trust[90, 2] = np.nan
    dt[150] = 0.5  # a gap: the legs restart
    params = _params()
    batch = LeggedEkf(params).run(gyro, acc, dt, joints, trust)
    ekf = LeggedEkf(params)
    for k in range(len(dt)):
        est = ekf.update(gyro[k], acc[k], dt[k], joints[k], trust[k])
        np.testing.assert_array_equal(est.v_w_mps, batch.v_w_mps[k])
        np.testing.assert_array_equal(est.drift_stat, batch.drift_stat[k])
        assert est.legs_rejected == batch.legs_rejected[k]
    assert np.any(np.isfinite(batch.drift_stat[160:]))  # tested again after the gap
