"""robocell: plan and optimize multi-robot industrial cells.

The pipeline (see docs/architecture.md):
    Station -plan_tasks-> TaskPlan -balance-> Assignment -sequence-> Sequences
      -plan_motions-> MotionSet -find_zones-> ZoneMap -coordinate-> Schedule
      -synchronize-> SyncPlan -export / report / viewer;  verify() re-checks independently.

Units are SI everywhere: metres, seconds, radians.
"""
import logging

__version__ = "0.1.0"

logging.getLogger("robocell").addHandler(logging.NullHandler())

from robocell.errors import (  # noqa: E402
    BackendNotAvailable,
    NoPathError,
    RobocellError,
    StationError,
    UnreachableError,
)

__all__ = [
    "RobocellError",
    "StationError",
    "UnreachableError",
    "NoPathError",
    "BackendNotAvailable",
]
