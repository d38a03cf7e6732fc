"""Every scenario of the project, listed here and nowhere else, and the functions that run them.

:data:`SCENARIOS` is the default registry; :func:`run_scenario` validates the user's input
(raising :class:`~estimation.errors.InputError`) and runs one. A caller with scenarios of its own
passes ``registry=SCENARIOS.with_specs(ScenarioSpec(...))``; the default never changes.
"""

from __future__ import annotations

from pathlib import Path

from ..cpg import GaitPreset
from ..variant_spec import ModelVariant
from .base import (
    ScenarioRegistry,
    ScenarioResult,
    ScenarioSpec,
    StreamedResult,
    make_request,
    resolve_preset,
)
from .handheld import run_calib_run, run_orient_run, run_six_position, run_static_bias
from .slip import run_slip
from .trot import frequency_presets, run_trot, stream_trot

__all__ = [
    "SCENARIOS",
    "get_scenario",
    "run_scenario",
    "scenario_names",
    "stream_scenario",
    "sweep_frequency",
]

SCENARIOS = ScenarioRegistry(
    (
        ScenarioSpec(
            "cheetah_run",
            run_trot,
            "straight trot from standing, CPG at 2.5 Hz (2012 report, cheetah_run trials)",
            default_duration_s=6.0,
            # The report's robot: IMU board on Velcro, hard feet, hobby-servo hip gears
            # (models/cheetah_cub/README.md, "Sensor realism"); 'rigid' is the ablation.
            default_variant="velcro",
            variants=True,
            stream=stream_trot,
        ),
        ScenarioSpec(
            "cheetah_slip",
            run_slip,
            "cheetah_run across a 0.4 m low-friction sheet (μ 0.1) from x = 1.5 m (slip test)",
            default_duration_s=10.0,
            default_variant="velcro",
            variants=True,
        ),
        ScenarioSpec(
            "calib_run",
            run_calib_run,
            "slow hand rotations in all directions, 80 s (ellipsoid calibration)",
            default_duration_s=80.0,
        ),
        ScenarioSpec(
            "six_position",
            run_six_position,
            "each axis up and down, 3 yaws each, 10 s holds (method A/B)",
            default_duration_s=231.0,
        ),
        ScenarioSpec(
            "static_bias",
            run_static_bias,
            "11 still recordings of 20 s, one minute apart (gyro bias)",
            default_duration_s=620.0,
        ),
        ScenarioSpec(
            "orient_run",
            run_orient_run,
            "hand rotations with pitch < 80° and MoCap on, 80 s",
            default_duration_s=80.0,
        ),
    )
)


def scenario_names(registry: ScenarioRegistry = SCENARIOS) -> tuple[str, ...]:
    """Names of all scenarios, sorted."""
    return registry.names()


def get_scenario(name: str, registry: ScenarioRegistry = SCENARIOS) -> ScenarioSpec:
    """The scenario ``name``; :class:`InputError` listing the known ones if absent."""
    return registry.get(name)


def run_scenario(
    name: str,
    *,
    seed: int = 0,
    duration_s: float | None = None,
    config: str | Path | GaitPreset | None = None,
    variant: str | ModelVariant | None = None,
    registry: ScenarioRegistry = SCENARIOS,
) -> ScenarioResult:
    """Validate input and run one scenario.

    Args:
        name: scenario name.
        seed: non-negative integer seed.
        duration_s: simulated time, s (default: the scenario's).
        config: preset TOML path, a :class:`GaitPreset`, or None for the scenario's default.
        variant: model variant (preset name or :class:`~sim.variant_spec.ModelVariant`), or
            None for the scenario's default (``cheetah_run``: ``velcro``).
        registry: where ``name`` is looked up.

    Returns:
        The scenario result.

    Raises:
        InputError: unknown scenario, bad seed (``where="seed"``) or duration
            (``where="duration_s"``), unreadable or invalid config, unknown or unsupported
            variant (``where="variant"``).
    """
    spec = registry.get(name)
    return spec.run(make_request(spec, seed, duration_s, config, variant))


def stream_scenario(
    name: str,
    *,
    seed: int = 0,
    duration_s: float | None = None,
    config: str | Path | GaitPreset | None = None,
    variant: str | ModelVariant | None = None,
    registry: ScenarioRegistry = SCENARIOS,
) -> StreamedResult | None:
    """:func:`run_scenario` with the truth spooled to disk (bounded memory, same numbers);
    None when the scenario has no streaming form (the input is checked first either way).

    Raises:
        InputError: as :func:`run_scenario`.
    """
    spec = registry.get(name)
    request = make_request(spec, seed, duration_s, config, variant)
    return spec.stream(request) if spec.stream is not None else None


def sweep_frequency(
    name: str,
    frequencies_hz: list[float],
    *,
    seed: int = 0,
    duration_s: float | None = None,
    config: str | Path | GaitPreset | None = None,
    variant: str | ModelVariant | None = None,
    registry: ScenarioRegistry = SCENARIOS,
) -> list[ScenarioResult]:
    """Run one scenario at several gait frequencies, other parameters from the preset.

    Args:
        name: scenario name.
        frequencies_hz: CPG frequencies to run, Hz.
        seed: seed of every run.
        duration_s: simulated time per run, s (default: the scenario's).
        config: base preset (path or object); default the scenario's preset.
        variant: model variant of every run (None: the scenario's default).
        registry: where ``name`` is looked up.

    Returns:
        One result per frequency, in order.
    """
    base = resolve_preset(registry.get(name), config)
    return [
        run_scenario(
            name, seed=seed, duration_s=duration_s, config=p, variant=variant, registry=registry
        )
        for p in frequency_presets(base, frequencies_hz)
    ]
