"""Hydraulic sizing and design optimisation: rod forces, oil flow, pump power, mounts.

:func:`size_hydraulics` evaluates the quasi-static cylinder loads and the oil flow along
the design's gait; :func:`optimise_design` places the cylinder mounts, strokes and bores
by IPOPT over the same leg equations (CasADi, exact derivatives). They load lazily, so
that the command line can read :mod:`quadcrawl.hydraulics.variables` without CasADi.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the module that defines it.
_HOMES = {"OBJECTIVES": "variables", "Optimisation": "optimisation",
          "optimise_design": "optimisation", "HydraulicSizing": "sizing",
          "size_hydraulics": "sizing"}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(importlib.import_module(f"quadcrawl.hydraulics.{_HOMES[name]}"), name)
    raise AttributeError(f"module 'quadcrawl.hydraulics' has no attribute {name!r}")
