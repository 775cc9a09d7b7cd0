"""Math backends: the same equations evaluated with NumPy, SymPy or CasADi.

The paper's equations are written once, in :mod:`quadcrawl.kinematics.equations`, as
functions whose first argument is a :class:`MathBackend`. Passing :data:`NUMPY` evaluates
them on arrays (a batch of points at once), :data:`SYMPY` builds closed-form expressions
and :data:`CASADI` builds SX graphs for automatic derivatives and C code generation.

:data:`SYMPY` and :data:`CASADI` are built on first use (``from ... import CASADI`` loads
CasADi then), so that a NumPy-only command such as ``quadcrawl ik`` does not pay for either.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class MathBackend:
    """The elementary functions an equation may use.

    Besides the smooth functions of the leg equations, piecewise definitions (gait phases,
    piecewise polynomials) use:

    Attributes:
        where: ``where(cond, a, b)``: ``a`` where ``cond`` holds, else ``b`` (elementwise
            for arrays; both branches are evaluated). ``cond`` is a comparison of
            backend expressions (``x < y``).
        floor: Largest integer not above ``x``.
        fmod: ``fmod(a, b) = a - b trunc(a / b)``, the C function: the result has the
            sign of ``a`` (unlike Python's ``%``).
        fmin: ``min(a, b)``, elementwise; one instruction in CasADi (C's ``fmin``), where a
            ``where`` selection costs several.
        fmax: ``max(a, b)``, likewise.
        fabs: ``|x|``, likewise.
    """

    name: str
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    acos: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]
    sqrt: Callable[[Any], Any]
    pi: Any
    where: Callable[[Any, Any, Any], Any]
    floor: Callable[[Any], Any]
    fmod: Callable[[Any, Any], Any]
    fmin: Callable[[Any, Any], Any]
    fmax: Callable[[Any, Any], Any]
    fabs: Callable[[Any], Any]


def _sympy_backend() -> MathBackend:
    import sympy

    def where(cond: Any, a: Any, b: Any) -> Any:
        return sympy.Piecewise((a, cond), (b, True))

    def fmod(a: Any, b: Any) -> Any:
        q = a / b
        return a - b * sympy.sign(q) * sympy.floor(sympy.Abs(q))

    return MathBackend("sympy", sympy.sin, sympy.cos, sympy.acos, sympy.atan2, sympy.sqrt,
                       sympy.pi, where=where, floor=sympy.floor, fmod=fmod, fmin=sympy.Min,
                       fmax=sympy.Max, fabs=sympy.Abs)


def _casadi_backend() -> MathBackend:
    import casadi

    def where(cond: Any, a: Any, b: Any) -> Any:
        return casadi.if_else(cond, a, b)

    return MathBackend("casadi", casadi.sin, casadi.cos, casadi.acos, casadi.atan2,
                       casadi.sqrt, np.pi, where=where, floor=casadi.floor, fmod=casadi.fmod,
                       fmin=casadi.fmin, fmax=casadi.fmax, fabs=casadi.fabs)


NUMPY = MathBackend("numpy", np.sin, np.cos, np.arccos, np.arctan2, np.sqrt, np.pi,
                    where=np.where, floor=np.floor, fmod=np.fmod, fmin=np.fmin, fmax=np.fmax,
                    fabs=np.fabs)

#: The SymPy backend (closed-form expressions); built by the module's ``__getattr__``.
SYMPY: MathBackend
#: The CasADi backend (SX graphs, derivatives, C); built by the module's ``__getattr__``.
CASADI: MathBackend
#: The backends built on first use: name -> factory.
_LAZY: dict[str, Callable[[], MathBackend]] = {"SYMPY": _sympy_backend,
                                               "CASADI": _casadi_backend}


def __getattr__(name: str) -> MathBackend:
    """:data:`SYMPY` and :data:`CASADI`, built (and their engine imported) on first use."""
    if name in _LAZY:
        # setdefault: two threads that build it at once still share one backend
        return globals().setdefault(name, _LAZY[name]())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
