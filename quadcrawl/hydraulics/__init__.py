"""Hydraulic sizing and design optimisation: rod forces, oil flow, pump power, mounts.

:func:`size_hydraulics` evaluates the quasi-static cylinder loads and the oil flow along
the design's gait; :func:`optimise_design` places the cylinder mounts, strokes and bores
by IPOPT over the same leg equations (CasADi, exact derivatives).
"""

from quadcrawl.hydraulics.optimisation import (
    OBJECTIVES,
    Optimisation,
    optimise_design,
)
from quadcrawl.hydraulics.sizing import HydraulicSizing, size_hydraulics

__all__ = [
    "OBJECTIVES",
    "HydraulicSizing",
    "Optimisation",
    "optimise_design",
    "size_hydraulics",
]
