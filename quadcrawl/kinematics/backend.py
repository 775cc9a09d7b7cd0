"""Math backends: the same equations evaluated with NumPy, SymPy or CasADi.

The paper's equations are written once, in :mod:`quadcrawl.kinematics.equations`, as
functions whose first argument is a :class:`MathBackend`. Passing :data:`NUMPY` evaluates
them on arrays (a batch of points at once), :data:`SYMPY` builds closed-form expressions
and :data:`CASADI` builds SX graphs for automatic derivatives and C code generation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi
import numpy as np
import sympy


@dataclass(frozen=True)
class MathBackend:
    """The elementary functions an equation may use."""

    name: str
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    acos: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]
    sqrt: Callable[[Any], Any]
    pi: Any


NUMPY = MathBackend("numpy", np.sin, np.cos, np.arccos, np.arctan2, np.sqrt, np.pi)
SYMPY = MathBackend("sympy", sympy.sin, sympy.cos, sympy.acos, sympy.atan2, sympy.sqrt,
                    sympy.pi)
CASADI = MathBackend("casadi", casadi.sin, casadi.cos, casadi.acos, casadi.atan2,
                     casadi.sqrt, np.pi)

BACKENDS: dict[str, MathBackend] = {b.name: b for b in (NUMPY, SYMPY, CASADI)}
