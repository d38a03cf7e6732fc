"""Legged-inertial EKF: IMU strapdown corrected by the standing feet, with the IMU's sample ages
estimated online.

Nominal state
    ``q_ws`` IMU sensor → world (scalar first; world z up, heading arbitrary — initialised so
    that the trunk's x axis points along world x), ``v_w`` and ``p_w`` velocity and position
    of the IMU site, ``b_g`` and ``b_a`` gyro and accelerometer biases (sensor frame), ``q_sb``
    the trunk → sensor mounting (the description's, corrected in tilt), and the sample ages
    ``d_g``, ``d_a`` of the gyro and accelerometer readings behind their stamps. Outputs are
    also given for the trunk frame origin (the trunk's centre of mass in the model):
    ``v_trunk = v_w − R_wb (ω_b × r_imu)``, ``q_wb = q_ws ⊗ q_sb``.

Sample timing (why the filter runs behind the stamps)
    A driver that polls the chip gets the chip's newest sample, which its own clock took
    somewhere in the last read period, then filtered (the chip's low-pass) and read out late
    (latency): on the seed RM-G146 at 50 Hz the samples are 2–27 ms old, with a random phase
    per run that no driver knows, and gyro and accelerometer differ. The leg data (commands,
    CPG phase, encoders) carry the controller's clock. Fusing a 20 ms old acceleration with
    the current leg kinematics biases both speed and tilt (the trot's pitch rate is ≈ 2 rad/s
    rms). So the state describes the accelerometer sample's instant ``τ_k = t_k − d̂_a``: the
    legs are interpolated at ``τ_k`` in a short history of leg samples, the gyro at the
    interval's midpoint ``(τ_{k−1} + τ_k)/2`` in a history of gyro samples stamped
    ``t_j − d̂_g`` (the midpoint rule; extrapolated by at most half a period, then held).
    Each row states the instant it describes (``age_s`` = ``d̂_a`` before its stamp).

    The ages are estimated as error states. A gyro sample ``ε_g`` older than assumed gives
    ``ω(m − ε_g) ≈ ω(m) − ε_g ω̇``, so the attitude error grows by ``R (ω_k − ω_{k−1}) ε_g``
    per step; an accelerometer sample ``ε_a`` older gives a velocity error growing by
    ``R (f_k − f_{k−1}) ε_a`` (half of it: the trapezoid). The legs and the flat ground then
    observe both through the trot's large accelerations and angular accelerations. A read that
    repeats the previous one exactly (the chip had no new sample: the read's jitter straddled
    the chip's tick) is stale: the gyro sample is not buffered, the accelerometer's is treated
    as missing. Prior ages: the known part (latency, the chip filters' group delays) plus half
    a period, σ of a uniform phase.

Error state ``δx = (δθ, δv, δb_g, δb_a, ε_g, ε_a, δμ)`` (16)
    ``q_ws = Exp(δθ) ⊗ q̂_ws`` (δθ world frame), ``R_sb = Exp(δμ) R̂_sb`` (δμ = (μ_x, μ_y, 0)
    in the sensor frame), the rest additive. The position is dead-reckoned: nothing observes
    it (legs and IMU say nothing about where the robot is), so it is not in the covariance.

Prediction (one step ``Δτ = τ_k − τ_{k−1}``)
    ``q̂ ← q̂ ⊗ Exp((ω_mid − b̂_g)Δτ)``; ``a_k = R̂ (f_k − b̂_a) + g_w``;
    ``v̂ ← v̂ + ½(a_{k−1} + a_k)Δτ``, ``p̂`` likewise. Error dynamics ``δθ̇ = −R δb_g``,
    ``δv̇ = −[R f]× δθ − R δb_a``, plus the two sample-age columns above; ``P ← F P Fᵀ + Q``
    with ``F = I + AΔτ`` applied to rows then columns, ``Q_θ = (σ_g² + (s_g|ω|)²)Δτ``,
    ``Q_v = σ_a²Δτ``, bias and age random walks.

Leg measurement (each leg with trust ``w ≥ w_min`` at this and the previous step)
    With ``u = R̂_ws R̂_sb (p_foot,b(q) − r_imu,b)`` the IMU → foot-centre vector in the world,
    a standing foot gives the IMU's mean velocity over the step
    ``v̄_kin = −(u_k − u_{k−1}) / Δτ`` (plus, with ``foot_rolling``, the rolling of the foot
    sphere: its centre moves ``r (Δφ_y, −Δφ_x, 0)`` when the foot turns by ``Δφ``), compared
    with ``v̂_k − ½ ā Δτ``. With one attitude error at both instants
    ``H = [[v̄_kin]×, I₃, 0, 0, 0, 0, −M_xy]``, ``M = ([u_k]× R_k − [u_{k−1}]× R_{k−1}) / Δτ``.
    Noise (world frame) ``R = (R_wb J diag(c_h, c_k) Jᵀ R_wbᵀ + diag(σ_s², σ_s², σ_s,z²)) / w``,
    ``J`` the 3×2 foot Jacobian (hip, knee with the pantograph), ``c_j = σ_q̇,j² + 2σ_q²/Δτ²``.
    A leg whose ``NIS = yᵀS⁻¹y`` (3 dof) exceeds ``gate_nis`` is rejected for that step: the
    consistency check against a fast scuffing or slipping foot.

Stance-drift test (``drift_gate`` > 0; before the leg updates)
    With commanded angles the per-sample gate cannot see a slide the size of the angle error
    (``cheetah_slip``: 0.10–0.13 m/s, NIS ≈ 1 against 0.4 for still feet). But the angle
    error moves a standing foot's computed position by a bounded amount that repeats every
    stride, while a slide adds up. So each standing leg's innovation is integrated over its
    stance in the trunk frame, ``D_k = Σ R_wbᵀ y Δτ`` (the foot's displacement against the
    inertially predicted trunk), and compared in the trunk's x and y with a baseline learnt
    per leg and stance sample over past strides (mean ``B_k``, variance ``V_k``, memory
    ``drift_memory_strides``): ``Σ (D_k − B_k)² / (V_k + σ_f²/w) ≤ drift_gate``. A leg that
    fails is not used on this sample (nor its flat-ground differences); when every tested
    leg fails, the inertial prediction is the suspect and the most consistent leg is kept.
    The first ``N_DRIFT`` (8) samples of a stance are tested. The statistic is an output
    (``drift_stat``).

Flat-ground measurement (``flat_ground_m`` > 0; each pair of usable legs)
    ``e_zᵀ(u_a − u_b) = 0`` with noise ``σ_f² / min(w_a, w_b)``:
    ``H_θ = (D_y, −D_x, 0)``, ``H_μ = H_θ R_ws`` (x, y columns), ``D = u_a − u_b``. It makes
    the tilt about the horizontal axis through two standing feet observable; diagonal pairs
    alternate in a trot, so roll and pitch both are. It needs the IMU's mounting: its tilt
    (two states) is estimated while ``mounting_min_legs`` feet stand and frozen during the
    gait (cross-covariances zeroed, its variance widening the noise; the updates then run on
    the first 14 states).

Robustness (as :mod:`estimation.ekf_attitude`)
    Non-finite gyro (a dropped read) or Δt ≤ 0: no step; the stamps' clock advances by a
    valid Δt and the next step spans the gap. Gyro at its range: clipped, extra process noise.
    Accelerometer non-finite, saturated or stale: the velocity is predicted with the previous
    world acceleration and ``σ_miss`` of extra noise. A step longer than ``dt_max_s``: no
    integration, tilt and velocity covariances reset, legs restart. Non-finite joint angles or
    trust: that leg is not used and restarts. No output (NaN) until the first valid
    accelerometer sample levels the filter (v = 0, p = 0).

One numba kernel (:mod:`estimation.legged.kernel`) does a sample; :meth:`LeggedEkf.update`
(streaming) and :meth:`LeggedEkf.run` (batch) both call it, so they are bit-identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..conventions import quat_conj
from ..ekf_attitude import as_dt, as_imu_arrays
from ..errors import InputError
from .description import RobotDescription, load_robot_description
from .kernel import G_LEN, G_QSB, G_RIMU, N_WORK, init_cov, run_kernel
from .kinematics import pack_legs
from .layout import N_ERR, N_LEGS, O_LEN, S_LEN, S_Q, S_QSB
from .params import LeggedEkfParams
from .results import LeggedEstimate, LeggedResults

__all__ = ["LeggedEkf", "LeggedEkfState"]


@dataclass(frozen=True)
class LeggedEkfState:
    """A snapshot of the filter (copies): the kernel's state vector and error covariance."""

    s: NDArray[np.float64]
    """(S_LEN,) nominal state, histories and bookkeeping (:mod:`estimation.legged.layout`)."""
    P: NDArray[np.float64]
    """(16, 16) error-state covariance."""


def _robot_vector(desc: RobotDescription) -> NDArray[np.float64]:
    geo = np.empty(G_LEN)
    geo[G_RIMU : G_RIMU + 3] = desc.imu_pos_b_m
    geo[G_QSB : G_QSB + 4] = quat_conj(desc.q_bs)
    return geo


def _as_rows(x: ArrayLike, name: str, n: int, cols: int, where: str) -> NDArray[np.float64]:
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64))
    if a.shape != (n, cols):
        raise InputError(
            f"{name} must have shape ({n}, {cols}), got {a.shape}",
            f"{where}: {name}",
            "pass one row per IMU sample",
        )
    return a


class LeggedEkf:
    """Legged-inertial EKF (module docstring): IMU + leg kinematics of the standing feet.

    Streaming: ``est = ekf.update(gyro, accel, dt, joints, trust)`` per IMU sample; batch:
    ``res = ekf.run(gyro, accel, dt, joints, trust)``. Both advance the same state with the
    same compiled kernel, so a batch run equals a loop of updates bit for bit. Joint angles
    and trusts are given at each sample's stamp; the filter interpolates them at the
    instant the IMU sample describes.

    Args:
        params: tuning (default :class:`LeggedEkfParams`, commanded angles).
        description: the robot (default the shipped Cheetah-cub description).
    """

    def __init__(
        self, params: LeggedEkfParams | None = None, description: RobotDescription | None = None
    ) -> None:
        self.params = params if params is not None else LeggedEkfParams()
        self.description = description if description is not None else load_robot_description()
        if len(self.description.legs) != N_LEGS:
            raise InputError(
                f"the filter needs {N_LEGS} legs, the description has {len(self.description.legs)}",
                self.description.source,
            )
        self._prm = self.params.as_array()
        self._geo = _robot_vector(self.description)
        self._legs = np.ascontiguousarray(pack_legs(self.description))
        self._s = np.zeros(S_LEN)
        self._P = np.zeros((N_ERR, N_ERR))
        self._g1 = np.zeros((1, 3))
        self._a1 = np.zeros((1, 3))
        self._dt1 = np.zeros(1)
        self._j1 = np.zeros((1, 2 * N_LEGS))
        self._w1 = np.zeros((1, N_LEGS))
        self._work = np.zeros(N_WORK)  # the kernel's work space (it allocates nothing)
        self._ok = np.zeros(N_LEGS, dtype=np.bool_)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state (levelled by the next valid accelerometer sample)."""
        self._s[:] = 0.0
        self._s[S_Q] = 1.0
        self._s[S_QSB : S_QSB + 4] = self._geo[G_QSB : G_QSB + 4]
        init_cov(self._P, self._prm, 0.0)

    @property
    def covariance(self) -> NDArray[np.float64]:
        """(16, 16) current error-state covariance (a copy)."""
        return self._P.copy()

    @property
    def state(self) -> LeggedEkfState:
        """A snapshot of the filter; assign one back to resume from it."""
        return LeggedEkfState(self._s.copy(), self._P.copy())

    @state.setter
    def state(self, value: LeggedEkfState) -> None:
        s = np.asarray(value.s, dtype=np.float64)
        P = np.asarray(value.P, dtype=np.float64)
        if s.shape != (S_LEN,) or P.shape != (N_ERR, N_ERR):
            raise InputError(
                f"state must be s ({S_LEN},) and P ({N_ERR}, {N_ERR}), got {s.shape}, {P.shape}",
                "LeggedEkf.state",
                "assign a LeggedEkf.state snapshot",
            )
        self._s[:] = s
        self._P[:, :] = P

    def update(
        self,
        gyro_rad_s: ArrayLike,
        accel_mps2: ArrayLike,
        dt_s: float,
        joints_rad: ArrayLike,
        trust: ArrayLike,
    ) -> LeggedEstimate:
        """Process one IMU sample.

        Args:
            gyro_rad_s: (3,) angular rate, sensor frame.
            accel_mps2: (3,) specific force, sensor frame.
            dt_s: time since the previous sample's stamp, s.
            joints_rad: (8,) hip and knee angles at this sample's stamp, servo order of the
                description (four hips, then four knees), rad; commanded or measured.
            trust: (4,) contact trust per leg at the stamp
                (:func:`estimation.legged.contact.contact_trust`).

        Returns:
            The estimate for the instant ``age_s`` before this sample's stamp.
        """
        self._g1[0] = gyro_rad_s
        self._a1[0] = accel_mps2
        self._dt1[0] = dt_s
        self._j1[0] = joints_rad
        self._w1[0] = trust
        out = np.empty((1, O_LEN))  # the estimate's arrays are views of its own row
        run_kernel(
            self._s, self._P, self._prm, self._geo, self._legs, self._g1, self._a1, self._dt1,
            self._j1, self._w1, out, self._work, self._ok,
        )  # fmt: skip
        return LeggedEstimate.from_row(out[0])

    def run(
        self,
        gyro_rad_s: ArrayLike,
        accel_mps2: ArrayLike,
        dt_s: float | ArrayLike,
        joints_rad: ArrayLike,
        trust: ArrayLike,
        *,
        t_s: ArrayLike | None = None,
    ) -> LeggedResults:
        """Process a batch of IMU samples, continuing from the current state.

        Args:
            gyro_rad_s: (N, 3) angular rates, sensor frame (rad/s).
            accel_mps2: (N, 3) specific forces, sensor frame (m/s²).
            dt_s: constant period or (N,) time since the previous sample's stamp (s).
            joints_rad: (N, 8) hip and knee angles at the stamps (servo order), rad.
            trust: (N, 4) contact trust per leg at the stamps.
            t_s: (N,) the stamps, s, for :attr:`LeggedResults.t_s`; default the sum of
                ``dt_s`` from 0 at the first row.

        Returns:
            :class:`LeggedResults`.
        """
        where = "LeggedEkf.run"
        gyro, acc = as_imu_arrays(gyro_rad_s, accel_mps2, where)
        n = gyro.shape[0]
        dt = as_dt(dt_s, n, where)
        joints = _as_rows(joints_rad, "joints_rad", n, 2 * N_LEGS, where)
        w = _as_rows(trust, "trust", n, N_LEGS, where)
        if t_s is None:
            step = np.where(np.isfinite(dt) & (dt > 0.0), dt, 0.0)
            step[:1] = 0.0
            stamps = np.cumsum(step)
        else:
            stamps = np.asarray(t_s, dtype=np.float64)
            if stamps.shape != (n,):
                raise InputError(
                    f"t_s must have shape ({n},), got {stamps.shape}", f"{where}: t_s",
                    "pass one stamp per IMU sample",
                )  # fmt: skip
        out = np.empty((n, O_LEN))
        run_kernel(
            self._s, self._P, self._prm, self._geo, self._legs, gyro, acc, dt, joints, w, out,
            self._work, self._ok,
        )  # fmt: skip
        return LeggedResults.from_rows(out, stamps)
