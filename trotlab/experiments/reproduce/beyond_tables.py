"""The "beyond the report" table: the report's chain beside the legged filters (issue 11)."""

from __future__ import annotations

from collections.abc import Sequence

from ..document import Table, fmt_pm
from .beyond import BeyondResult
from .results import MeanStd

__all__ = ["beyond_table"]

_COLUMNS = (
    ("roll_rmse_deg", "roll RMSE (°)", 2),
    ("pitch_rmse_deg", "pitch RMSE (°)", 2),
    ("forward_speed_rmse_mps", "forward speed RMSE (m/s)", 3),
    ("up_speed_rmse_mps", "up speed RMSE (m/s)", 3),
    ("end_error_mps", "|forward error| at the end (m/s)", 3),
    ("distance_error_pct", "distance error (%)", 1),
)


def beyond_table(results: Sequence[BeyondResult]) -> Table:
    """Mean ± std over the cheetah_runs of each estimator's scores against truth."""
    names = [r.estimator for r in results[0].rows]
    rows = []
    for name in names:
        per_run = [res.row(name) for res in results]
        cells = [fmt_pm(MeanStd.of(getattr(r, key) for r in per_run), d) for key, _, d in _COLUMNS]
        rows.append((name, *cells))
    return Table(
        key="beyond",
        title="Beyond the report: roll, pitch and speed with the legged-inertial filter",
        columns=("estimator", *(label for _, label, _ in _COLUMNS)),
        rows=tuple(rows),
        note=(
            "Against the simulator's truth from the gait start, mean ± std over the cheetah_runs. "
            "Legged filters: IMU + servo commands + CPG phase (no encoders), each row at its own "
            "instant, trunk speeds in the heading frame; the report's chain as in section 6."
        ),
    )
