"""quadcrawl: statically stable crawl gaits for hydraulic quadruped robots.

The package follows the data flow design -> kinematics -> trajectory -> control -> export
-> validation; no subpackage imports from one later in that chain.
"""

from quadcrawl.errors import (
    DesignError,
    ExportError,
    FeasibilityError,
    LocatedError,
    QuadcrawlError,
    SimulationError,
    StudyError,
    TrajectoryError,
    WorkspaceError,
)

__version__ = "0.1.0"

__all__ = [
    "DesignError",
    "ExportError",
    "FeasibilityError",
    "LocatedError",
    "QuadcrawlError",
    "SimulationError",
    "StudyError",
    "TrajectoryError",
    "WorkspaceError",
    "__version__",
]
