"""Physical constants used across quadcrawl, each defined once (SI units)."""

from __future__ import annotations

#: Gravitational acceleration [m/s^2]: the simulation's gravity, the cart-table ZMP, the
#: quasi-static loads and the unit of the acceleration limits given in g.
GRAVITY = 9.81
