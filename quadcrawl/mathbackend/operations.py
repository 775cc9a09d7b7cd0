"""Backend-generic operations: flags, selections, clamps, dual numbers.

The controller and the servo model are functions over a
:class:`~quadcrawl.mathbackend.backend.MathBackend`, evaluated on NumPy arrays (the reference
implementation) and on CasADi SX symbols (the generated C). Branches therefore cannot be
Python ``if`` statements: they are ``m.where`` selections, and the logic works on *flags*,
floats that are 0 or 1, combined by arithmetic (``and`` is a product). A flag is tested with
``flag > FLAG_ON``.

:func:`dual_backend` turns any backend into one over :class:`Dual` numbers
``value + tangent * eps`` (``eps**2 = 0``): evaluating the leg equations on duals gives
the cylinder lengths and, exactly, their directional derivative (cylinder speeds for a
foot velocity) with the same code in NumPy and CasADi.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from quadcrawl.mathbackend.backend import MathBackend

#: A flag (0.0 or 1.0) is set where it exceeds this (halfway, robust to rounding).
FLAG_ON = 0.5


def flag(m: MathBackend, condition: Any) -> Any:
    """1.0 where ``condition`` holds, else 0.0."""
    return m.where(condition, 1.0, 0.0)


def both(a: Any, b: Any) -> Any:
    """Flag ``a and b``."""
    return a * b


def either(a: Any, b: Any) -> Any:
    """Flag ``a or b``."""
    return a + b - a * b


def negation(a: Any) -> Any:
    """Flag ``not a``."""
    return 1.0 - a


def select(m: MathBackend, a_flag: Any, if_set: Any, otherwise: Any) -> Any:
    """``if_set`` where the flag is set, else ``otherwise`` (both are evaluated)."""
    return m.where(a_flag > FLAG_ON, if_set, otherwise)


def absolute(m: MathBackend, x: Any) -> Any:
    """``|x|``."""
    return m.where(x < 0.0, -x, x)


def smaller(m: MathBackend, a: Any, b: Any) -> Any:
    """``min(a, b)``."""
    return m.where(a < b, a, b)


def larger(m: MathBackend, a: Any, b: Any) -> Any:
    """``max(a, b)``."""
    return m.where(a > b, a, b)


def clip(m: MathBackend, x: Any, low: Any, high: Any) -> Any:
    """``x`` limited to ``[low, high]``."""
    return m.where(x < low, low, m.where(x > high, high, x))


def bounded(m: MathBackend, x: Any, low: Any, high: Any) -> Any:
    """``x`` limited to ``[low, high]`` (``low <= high``) by ``fmax`` and ``fmin``.

    The value of :func:`clip` for every number, in two CasADi instructions instead of
    two selections (and a NaN becomes ``low``). :func:`clip` stays where generated code
    must not change (the controller's goldens).
    """
    return m.fmin(m.fmax(x, low), high)


@dataclass(frozen=True)
class Dual:
    """A dual number ``value + tangent * eps`` with ``eps**2 = 0`` (forward-mode AD).

    Attributes:
        value: The value (a backend expression).
        tangent: Its directional derivative (same unit per unit of the seed).
    """

    value: Any
    tangent: Any

    def __add__(self, other: Any) -> Dual:
        o = lift(other)
        return Dual(self.value + o.value, self.tangent + o.tangent)

    __radd__ = __add__

    def __sub__(self, other: Any) -> Dual:
        o = lift(other)
        return Dual(self.value - o.value, self.tangent - o.tangent)

    def __rsub__(self, other: Any) -> Dual:
        return lift(other) - self

    def __neg__(self) -> Dual:
        return Dual(-self.value, -self.tangent)

    def __mul__(self, other: Any) -> Dual:
        o = lift(other)
        return Dual(self.value * o.value, self.tangent * o.value + self.value * o.tangent)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Dual:
        o = lift(other)
        quotient = self.value / o.value
        return Dual(quotient, (self.tangent - quotient * o.tangent) / o.value)

    def __rtruediv__(self, other: Any) -> Dual:
        return lift(other) / self

    def __pow__(self, exponent: Any) -> Dual:
        if isinstance(exponent, Dual):
            raise TypeError("Dual ** Dual is not needed by the leg equations")
        if exponent == 2:
            return Dual(self.value * self.value, 2.0 * self.value * self.tangent)
        return Dual(self.value**exponent,
                    exponent * self.value ** (exponent - 1) * self.tangent)


def lift(x: Any) -> Dual:
    """``x`` as a dual number (a constant: zero tangent)."""
    return x if isinstance(x, Dual) else Dual(x, 0.0)


def dual_backend(base: MathBackend) -> MathBackend:
    """Return a backend over :class:`Dual` numbers whose parts are ``base`` expressions.

    Only the smooth functions of the leg equations are differentiated; ``where`` (and
    ``fmin``, ``fmax``, ``fabs``, written with it) selects value and tangent together.
    ``floor`` and ``fmod`` are not available on duals.
    """

    def sin(x: Any) -> Dual:
        d = lift(x)
        return Dual(base.sin(d.value), base.cos(d.value) * d.tangent)

    def cos(x: Any) -> Dual:
        d = lift(x)
        return Dual(base.cos(d.value), -base.sin(d.value) * d.tangent)

    def acos(x: Any) -> Dual:
        d = lift(x)
        return Dual(base.acos(d.value), -d.tangent / base.sqrt(1.0 - d.value * d.value))

    def atan2(y: Any, x: Any) -> Dual:
        a, b = lift(y), lift(x)
        radius2 = a.value * a.value + b.value * b.value
        return Dual(base.atan2(a.value, b.value),
                    (b.value * a.tangent - a.value * b.tangent) / radius2)

    def sqrt(x: Any) -> Dual:
        d = lift(x)
        root = base.sqrt(d.value)
        return Dual(root, d.tangent / (2.0 * root))

    def where(condition: Any, a: Any, b: Any) -> Dual:
        x, y = lift(a), lift(b)
        return Dual(base.where(condition, x.value, y.value),
                    base.where(condition, x.tangent, y.tangent))

    def unavailable(*_: Any) -> Any:
        raise TypeError("floor and fmod are not differentiable: not available on duals")

    def fmin(a: Any, b: Any) -> Dual:
        return where(lift(a).value < lift(b).value, a, b)

    def fmax(a: Any, b: Any) -> Dual:
        return where(lift(a).value > lift(b).value, a, b)

    def fabs(x: Any) -> Dual:
        return where(lift(x).value < 0.0, -lift(x), x)

    return replace(base, name=f"dual-{base.name}", sin=sin, cos=cos, acos=acos, atan2=atan2,
                   sqrt=sqrt, where=where, floor=unavailable, fmod=unavailable, fmin=fmin,
                   fmax=fmax, fabs=fabs)
