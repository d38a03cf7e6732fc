"""Tuning of the legged-inertial EKF (:class:`LeggedEkfParams`) and the kernel's indices of it.

Symbols as in :mod:`estimation.legged.filter`. The defaults are for commanded joint angles (no
encoders) and the simulated RM-G146 read at 50 Hz on a rigid mount;
:meth:`LeggedEkfParams.encoders` is the set for measured joint angles,
:meth:`LeggedEkfParams.soft_mount` the one for an IMU on a compliant (Velcro) mount. All were
chosen on the training seeds of simulated 30 s ``cheetah_run``s (``scratch/legged_tune.py``,
``scratch/legged_variant_params.py``), never on the held-out seeds the issue's numbers are
reported on.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["PARAM_INDEX", "SOFT_MOUNT_ACCEL", "LeggedEkfParams", "lowpass_group_delay_s"]

SOFT_MOUNT_ACCEL: dict[str, float] = {
    "accel_bias_rw_mps2_sqrt_s": 0.3,
    "accel_noise_mps2_sqrt_hz": 0.1,
}
"""The accelerometer noise of an IMU on a compliant mount (:meth:`LeggedEkfParams.soft_mount`;
with encoders it is applied to :meth:`LeggedEkfParams.encoders`)."""


def lowpass_group_delay_s(cutoff_hz: float) -> float:
    """Low-frequency group delay of a 2nd-order Butterworth low-pass, ``√2 / (2π f_c)`` (s).

    The chips' own filters are modelled so (:mod:`sim.imu_chain`); what the delay priors of
    :class:`LeggedEkfParams` add to the driver's latency.
    """
    return math.sqrt(2.0) / (2.0 * math.pi * float(cutoff_hz))


@dataclass(frozen=True)
class LeggedEkfParams:
    """Tuning of :class:`~estimation.legged.filter.LeggedEkf`; SI units.

    The leg-noise defaults (angle-rate noise of hips and knees, foot slip) were chosen on the
    training seeds 0–3 (30 s ``cheetah_run``, seed_2012 IMU at 50 Hz, commanded angles with the
    deflection profile, scored at each row's own instant) for a consistent velocity covariance:
    halving the earlier values (2.0, 0.2 rad/s; 0.28, 0.2 m/s) brought the velocity NEES into
    its 95 % band on 80 % of the samples (was 57 %, mean NEES 0.94, was 0.38) and the distance
    error to 1.8 % (3.4 %), at 0.050 m/s forward RMSE (0.042) and 1.27° pitch (0.93°)
    (``scratch/legged_table.py``). The flat-ground, mounting, accelerometer-bias and joint-noise
    values were then set from the facts given with each (training seeds,
    ``scratch/legged_tune.py``):
    forward RMSE 0.050 → 0.039 m/s, body roll/pitch 0.70°/1.11° → 0.44°/0.63°, NEES in band
    79 % → 81 %, distance 1.9 % → 2.8 %.
    """

    gyro_noise_rad_s_sqrt_hz: float = 7e-4
    """σ_g: gyro white noise, rad/s/√Hz: the MPU-3050's density folded by the 256 Hz DLPF
    read at 50 Hz (≈ 0.04 °/s/√Hz, as ``AttitudeEkfParams.rm_g146(50)``)."""
    gyro_scale_sigma: float = 0.04
    """s_g: relative gyro scale/misalignment error (RM-G146 datasheet bounds)."""
    gyro_bias_rw_rad_s_sqrt_s: float = 1e-4
    """Gyro bias random walk, rad/s/√s."""
    gyro_bias_init_rad_s: float = 0.02
    """Initial gyro bias σ (≈ 1 °/s, the simulated chip's turn-on spread); the cap is 5×."""
    accel_noise_mps2_sqrt_hz: float = 0.02
    """σ_a: accelerometer white noise driving the velocity, including the trot's impacts
    aliased at 50 Hz, m/s²/√Hz. Set by the velocity NEES (its 95 % band on ≥ 80 % of the
    training samples; 0.05 left the filter conservative, mean NEES 0.75 of 3)."""
    accel_bias_rw_mps2_sqrt_s: float = 1e-3
    """Accelerometer bias random walk, m/s²/√s."""
    accel_bias_init_mps2: float = 0.1
    """Initial accelerometer bias σ on the sensor's x and y axes, m/s²: the turn-on offset
    (0.02 m/s²) plus the cross-axis error on gravity, 0.01 rad × g (the LSM303DLHC's ±2 %
    cross-axis bound, ``sim.imu_chips``). A forward bias b and a pitch error b/g look alike
    to the filter, so this prior bounds the pitch error."""
    accel_bias_init_z_mps2: float = 0.15
    """Initial accelerometer bias σ on the sensor's z axis (turn-on offset plus a 1 % scale
    error on gravity), m/s²."""
    tilt_init_rad: float = 0.3
    """Initial tilt σ after levelling from one accelerometer sample (rad)."""
    yaw_init_rad: float = 0.01
    """Initial heading σ (rad); the heading is arbitrary, this only keeps P well scaled."""
    vel_init_mps: float = 0.3
    """Initial velocity σ (m/s), also after a gap."""
    mounting_init_rad: float = 0.03
    """σ of the IMU mounting's tilt error about the sensor's x and y axes (rad) — the
    extrinsic the description gives only nominally. It also takes the accelerometer's own
    axis misalignment (σ 0.01 rad per term): on the simulated rigid mount the board sits
    0.9° / 0.6° off the nominal about x / y, so 0.015 rad held the estimate to a third of it
    in the 0.5 s the robot stands."""
    mounting_min_legs: float = 3.0
    """The mounting is estimated only on samples with at least this many standing legs;
    otherwise it is frozen, so the gait's systematic kinematic errors do not pull it.
    5 = never estimated."""
    joint_noise_rad: float = 0.02
    """σ_q: white error of each joint angle per sample (rad); for commanded angles the
    share of the deflection the profile misses (measured in the trust windows of the
    training seeds: 0.042 rad rms after the profile, part of it slow)."""
    hip_rate_noise_rad_s: float = 1.0
    """σ_q̇ of the hips: angle-rate error (rad/s); for commanded angles the hip servo's
    deflection rate under load."""
    knee_rate_noise_rad_s: float = 0.1
    """σ_q̇ of the knees (rad/s): the knee spring's deflection rate under load."""
    foot_slip_mps: float = 0.1
    """σ_s: horizontal velocity of a standing foot (creep, scuffing left inside the
    window), m/s."""
    foot_slip_z_mps: float = 0.1
    """σ_s,z: vertical velocity of a standing foot (the soft contact sinking and rising with
    the load), m/s."""
    foot_rolling: float = 0.0
    """Share (0–1) of the foot sphere's rolling taken into the kinematic velocity: a sphere
    of radius r that rolls by the world rotation Δφ moves its centre by r·(Δφ_y, −Δφ_x, 0);
    0 treats the centre as the standing point."""
    flat_ground_m: float = 0.01
    """σ of the height difference of two standing feet on flat ground (m); 0 = no such
    measurement (uneven ground). For commanded angles: the joint error in the trust windows
    (0.042 rad rms) on ≈ 0.08 m segments is ≈ 4 mm per foot, ≈ 6 mm for a difference of two;
    the gait's slow part of it averages over a stride, hence 10 mm, not the 30 mm before."""
    flat_ground_standing_m: float = 0.002
    """σ of the flat-ground measurement while at least ``mounting_min_legs`` feet stand, m;
    0 = ``flat_ground_m``. Standing at home the commanded angles are the real ones up to the
    static sag under the robot's weight, the same on all four legs (the simulated front and
    rear foot centres differ by 0.6 mm), so the feet define the level to ≈ 2 mm: what the
    mounting's tilt is estimated from."""
    trust_min: float = 0.05
    """Legs with a smaller trust are not used."""
    gate_nis: float = 16.27
    """χ² gate on the per-leg 3-dof NIS (16.27 = 99.9 %); 0 disables the consistency check."""
    drift_gate: float = 9.0
    """χ² gate (2 dof, the trunk's x and y) of the stance-drift test
    (:mod:`estimation.legged.filter`): a leg whose displacement over its stance so far, less
    the baseline of past strides at that stance sample, exceeds it is not used on this
    sample; 0 disables the test. Chosen on the training seeds 0–3 (``cheetah_slip`` and 30 s
    ``cheetah_run``s, ``scratch/legged_slip.py``, ``scratch/legged_tune.py``): 9 rejects
    14–24 % of the sliding feet's samples on the slip patch (the χ² gate alone: 0 %) and
    3–4 % of the still feet's; on the runs forward RMSE 0.039 → 0.037 m/s, distance error
    2.8 → 1.8 %, body pitch 0.63 → 0.66°, velocity NEES in band 81 → 80 %. A gate of 6
    rejected more of the slide but raised the pitch to 0.69–0.71°."""
    drift_floor_m: float = 0.0015
    """σ floor of the stance-drift test (m), added to the baseline's learnt variance (divided
    by the trust, as the leg noise). With 1 / 2 mm the still feet's statistic had a median of
    0.9 / 0.6 and a 90th percentile of 5.7 / 3.4–4.1, the sliding feet's median 2.9–6.7 /
    2.0–4.9 (2 dof, test never rejecting; training seeds 0–1 of ``cheetah_slip``,
    ``scratch/legged_drift_probe.py``); 1.5 mm was chosen with the gate."""
    drift_memory_strides: float = 20.0
    """Memory of the stance-drift baseline, strides (its running mean weighs the last ones
    by 1/this); 0 = no baseline (the displacement itself is tested against the floor)."""
    drift_whole_stance: float = 0.0
    """1 = a sample the stance-drift test rejects still adds to the stance's displacement
    (the foot is judged on its whole stance: a slide keeps it rejected); 0 = only accepted
    samples add (a foot that moved at touchdown is used once it stands)."""
    gyro_fixed_delay_s: float = 0.001 + lowpass_group_delay_s(256.0)
    """Known part of the gyro samples' age (s): the driver's latency (1 ms) plus the DLPF's
    group delay (256 Hz). The unknown part — where the chip's own clock put the sample within
    the read period — is estimated (ε_g)."""
    accel_fixed_delay_s: float = 0.001 + lowpass_group_delay_s(37.0)
    """Known part of the accelerometer samples' age (s): latency plus the group delay of its
    low-pass (37 Hz at 50 Hz output rate; 292 Hz at 400 Hz)."""
    delay_fixed_sigma_s: float = 0.002
    """σ of the known part of each delay (s) (the latency is the driver's, not measured)."""
    delay_phase_sigma: float = 0.29
    """σ of the unknown sample phase in read periods (a uniform phase: 1/√12). The prior
    delay is the known part plus half a period; 0 here and in ``delay_fixed_sigma_s`` = fixed
    delays, not estimated."""
    delay_rw_s_sqrt_s: float = 1e-5
    """Random walk of both delays (s/√s): a chip clock drifting against the driver's."""
    delay_max_periods: float = 2.5
    """Delays are kept within [0, this × read period] (the interpolation buffer holds three
    periods)."""
    gyro_range_rad_s: float = 34.9
    """Gyro full scale (2000 °/s), rad/s."""
    acc_range_mps2: float = 19.6
    """Accelerometer full scale (±2 g, the seed configuration), m/s²."""
    acc_missing_sigma_mps2: float = 5.0
    """Acceleration σ assumed when the accelerometer sample is missing, saturated or stale,
    m/s²."""
    dt_max_s: float = 0.1
    """Largest step integrated (s); above it the sample is a gap."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v < 0.0:
                raise InputError(
                    f"parameter must be a finite number ≥ 0, got {v!r}",
                    f"LeggedEkfParams.{f.name}",
                    "pass a non-negative float",
                )
        for name in ("dt_max_s", "tilt_init_rad", "vel_init_mps", "gyro_bias_init_rad_s"):
            if getattr(self, name) <= 0.0:
                raise InputError("must be > 0", f"LeggedEkfParams.{name}", "pass a positive float")
        if self.foot_rolling > 1.0:
            raise InputError("must be in [0, 1]", "LeggedEkfParams.foot_rolling", "a share")
        if not 0.5 <= self.delay_max_periods <= 2.9:
            raise InputError(
                "must be in [0.5, 2.9] read periods",
                "LeggedEkfParams.delay_max_periods",
                "the interpolation buffer holds three periods",
            )

    @classmethod
    def encoders(cls, noise_rad: float = math.radians(0.5), **overrides: float) -> LeggedEkfParams:
        """Measured joint angles (encoders) with white noise ``noise_rad`` per sample.

        Chosen on the training seeds with simulated encoders (0.5° noise) and touch sensors:
        the joint angles no longer miss the deflection, so the angle-rate terms are small and
        the standing feet and the flat ground are trusted more.
        """
        base: dict[str, float] = {
            "joint_noise_rad": noise_rad,
            "hip_rate_noise_rad_s": 0.4,
            "knee_rate_noise_rad_s": 0.0125,
            "accel_noise_mps2_sqrt_hz": 0.07,
            "gyro_noise_rad_s_sqrt_hz": 0.01,
            "foot_slip_mps": 0.14,
            "foot_slip_z_mps": 0.1,
            "flat_ground_m": 0.003,
        }
        base.update(overrides)
        return cls(**base)

    @classmethod
    def soft_mount(cls, **overrides: float) -> LeggedEkfParams:
        """Commanded angles, with the IMU board on a compliant mount (the simulated Velcro pad).

        On the pad the board rings (in-plane at 16 Hz, in compression at 60 Hz, above the
        50 Hz reads' Nyquist frequency), and the 50 Hz samples alias it: the trapezoid of the
        samples misses each step's true velocity change by 1.4–1.7 m/s² RMS, against
        0.43–0.56 m/s² on the rigid mount (world x and z, Velcro training seeds 1–3 against
        the board's true velocity). The error is not white: most of the velocity error it
        leaves is below 4 Hz (the up error of the defaults: 0.07–0.08 m/s RMS below 1 Hz of
        0.10–0.11 in all), so it acts as an accelerometer bias that wanders within seconds.
        Hence a bias random walk 300 times the defaults' and 5× their white noise; the flat
        ground is trusted more (5 mm), as the legs now carry more of the tilt. Chosen on the
        Velcro training seeds 0–3 (30 s ``cheetah_run``, seed_2012 IMU at 50 Hz,
        ``scratch/legged_variant_params.py``): forward RMSE 0.082 → 0.073 m/s, up 0.108 →
        0.068 m/s, body pitch 1.34° → 1.06°, velocity NEES in its band 60 % → 91 %. On the
        rigid mount the defaults are better (velocity NEES 80 % against 70–76 % with bias
        random walks of 0.03–0.3).
        """
        base: dict[str, float] = {**SOFT_MOUNT_ACCEL, "flat_ground_m": 0.005}
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes: float) -> LeggedEkfParams:
        """Copy with fields changed."""
        return replace(self, **changes)

    def as_array(self) -> NDArray[np.float64]:
        """Parameters as the kernel's float vector, in field order."""
        return np.array([float(getattr(self, f.name)) for f in fields(self)], dtype=np.float64)

    def to_dict(self) -> dict[str, float]:
        """Plain dict (for JSON metadata)."""
        return {k: float(v) for k, v in asdict(self).items()}


# Indices of the parameters in ``LeggedEkfParams.as_array()`` (field order).
PARAM_INDEX = {f.name: i for i, f in enumerate(fields(LeggedEkfParams))}
