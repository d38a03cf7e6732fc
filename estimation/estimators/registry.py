"""The built-in estimators, written out: one :class:`EstimatorSpec` per name.

Names are valid topic names (``/estimate/<name>``): lower case and underscores. The earlier
hyphen spellings (``ekf-smoother``, ``vqf-offline``) are accepted on input as
:data:`ALIASES`. Nothing registers itself on import: :data:`ESTIMATORS` is the whole
built-in list; plug-ins (entry-point group ``trotlab.estimators``, ``module:Class``) are
found by :mod:`trotlab.plugins` and joined to :data:`BUILTINS` explicitly
(:class:`~.catalog.EstimatorCatalog`).

Usage::

    est = create("ekf", EstimatorConfig(param_set="rm-g146", rate_hz=50.0, chip_settings=s))
    estimate = est.run(imu)  # an ImuSeries
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import MappingProxyType

from .base import Estimator, EstimatorConfig
from .catalog import EstimatorCatalog
from .ekf import make_ekf, make_smoother
from .gyro import make_gyro
from .legged import make_legged, make_legged_soft_mount
from .libraries import make_imufusion, make_vqf, make_vqf_offline
from .spec import EstimatorSpec

__all__ = [
    "ALIASES",
    "BUILTINS",
    "ESTIMATORS",
    "EstimatorSpec",
    "canonical_name",
    "create",
    "get_spec",
    "names",
    "resolve_names",
]


ESTIMATORS: tuple[EstimatorSpec, ...] = (
    EstimatorSpec("ekf", "our streaming attitude EKF", True, make_ekf, uses_param_set=True),
    EstimatorSpec(
        "ekf_smoother", "our EKF plus an RTS smoother (offline)", False, make_smoother, True
    ),
    EstimatorSpec("gyro", "gyro-only integration levelled from a still window", False, make_gyro),
    EstimatorSpec("vqf", "VQF online (Laidig & Seel 2023)", True, make_vqf, requires="vqf"),
    EstimatorSpec("vqf_offline", "VQF offline (acausal)", False, make_vqf_offline, requires="vqf"),
    EstimatorSpec("imufusion", "x-io Fusion AHRS", False, make_imufusion, requires="imufusion"),
    EstimatorSpec(
        "legged",
        "legged-inertial EKF: IMU + commanded leg kinematics (needs /control/block)",
        False,
        make_legged,
        needs_control=True,
    ),
    EstimatorSpec(
        "legged_soft_mount",
        "the legged EKF tuned for an IMU on a compliant (Velcro) mount (needs /control/block)",
        False,
        make_legged_soft_mount,
        needs_control=True,
    ),
)
"""Every built-in estimator, in the order help texts list them."""

ALIASES: Mapping[str, str] = MappingProxyType(
    {"ekf-smoother": "ekf_smoother", "vqf-offline": "vqf_offline"}
)
"""Earlier spellings accepted on input → the name."""

BUILTINS = EstimatorCatalog(ESTIMATORS, ALIASES)
"""The built-ins as a catalog; :mod:`trotlab.plugins` extends it with plug-ins
(:meth:`EstimatorCatalog.extended`)."""


def names() -> tuple[str, ...]:
    """The estimators' names, in registry order."""
    return BUILTINS.names()


def canonical_name(name: str) -> str:
    """``name`` or its alias resolved to a registry name.

    Raises:
        InputError: an unknown name.
    """
    return BUILTINS.canonical_name(name)


def get_spec(name: str) -> EstimatorSpec:
    """The spec of ``name`` (an alias is accepted).

    Raises:
        InputError: an unknown name.
    """
    return BUILTINS.get(name)


def create(name: str, config: EstimatorConfig | None = None) -> Estimator:
    """A new estimator ``name`` built from ``config`` (defaults if omitted)."""
    return get_spec(name).create(config)


def resolve_names(requested: str | Iterable[str]) -> tuple[str, ...]:
    """A comma-separated list (or an iterable) of names → registry names, in order.

    Raises:
        InputError: an unknown or repeated name (aliases count as their name), or none.
    """
    return BUILTINS.resolve(requested)
