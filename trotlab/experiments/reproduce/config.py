"""What a reproduction runs: :class:`ReproduceConfig` and the order of its random streams."""

from __future__ import annotations

from dataclasses import dataclass

from estimation.ekf_attitude import AttitudeEkfParams
from estimation.errors import InputError
from sim.imu_params import preset as imu_params_preset
from sim.scenarios import get_scenario
from sim.variant_spec import variant_preset

__all__ = ["STREAMS", "ReproduceConfig"]

# One numpy SeedSequence child per step, spawned from the root seed in this fixed order, so
# the same seed gives the same report (adding a step at the end keeps the earlier numbers).
STREAMS = (
    "device",
    "calib_run",
    "six_position",
    "static_bias",
    "orient_run",
    "cheetah",
    "ablations",
)


@dataclass(frozen=True)
class ReproduceConfig:
    """What to run.

    Attributes:
        seed: root seed (every generator is spawned from it).
        quick: fewer and shorter runs (the test-suite setting).
        n_cheetah_runs: number of cheetah_runs (report: 6).
        cheetah_duration_s: length of each cheetah_run, s (report: 6 s).
        calib_duration_s: calib_run length, s (report: 80 s).
        orient_duration_s: orient_run length, s (report: 80 s).
        static_recordings: number of still recordings for the gyro bias (report: 11).
        static_duration_s: length of each still recording, s (report: ~20 s).
        imu_preset: ``sim.imu_params`` preset name.
        ekf: attitude EKF tuning used for every run; None = the chip preset of the simulated
            IMU (:func:`~trotlab.experiments.reproduce.device.ekf_for_device`).
        q_small / q_large: gyro noise densities of the Figure 6.4 comparison, rad/s/√Hz.
        ablations: also run the ablation table.
        n_ablation_runs: cheetah_runs per ablation row.
        long_run_s: duration of the long-run ablation row, s (report's wish: 30–40 s).
        variant: model variant of the trotting robot (``sim.variant_spec.VARIANTS`` name);
            None = ``cheetah_run``'s default, the report's robot with its Velcro-mounted IMU.
    """

    seed: int = 0
    quick: bool = False
    n_cheetah_runs: int = 6
    cheetah_duration_s: float = 6.0
    calib_duration_s: float = 80.0
    orient_duration_s: float = 80.0
    static_recordings: int = 11
    static_duration_s: float = 20.0
    imu_preset: str = "seed_2012"
    ekf: AttitudeEkfParams | None = None
    q_small: float = 0.0005
    q_large: float = 0.05
    ablations: bool = False
    n_ablation_runs: int = 3
    long_run_s: float = 35.0
    variant: str | None = None

    @classmethod
    def make(
        cls,
        seed: int = 0,
        quick: bool = False,
        ablations: bool = False,
        variant: str | None = None,
        imu_preset: str = "seed_2012",
    ) -> ReproduceConfig:
        """The full configuration, or the quick one (3 runs, shorter hand-held runs).

        Raises:
            InputError: a bad seed, or an unknown model variant (``where="variant"``).
        """
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise InputError(
                f"seed must be a non-negative integer, got {seed!r}", "ReproduceConfig.seed"
            )
        if variant is not None:
            variant_preset(variant)
        imu_params_preset(imu_preset)  # an unknown name is an InputError naming the presets
        if quick:
            return cls(
                seed=seed,
                quick=True,
                n_cheetah_runs=3,
                static_recordings=6,
                ablations=ablations,
                n_ablation_runs=3,
                long_run_s=30.0,
                variant=variant,
                imu_preset=imu_preset,
            )
        return cls(
            seed=seed,
            ablations=ablations,
            n_ablation_runs=6,
            variant=variant,
            imu_preset=imu_preset,
        )

    @property
    def variant_name(self) -> str:
        """The trotting robot's model variant (the default resolved)."""
        return self.variant or get_scenario("cheetah_run").default_variant
