r"""The hydraulic circuit: valve-controlled cylinders on one supply, one control tick at a time.

The state is flat: the spool positions of the :math:`n` cylinders, their chamber A
pressures, their chamber B pressures, then the supply pressure (:math:`3n + 1` entries,
:data:`STATE_PARTS`). :func:`circuit_step` advances it by one control tick in
``substeps`` equal sub-steps. In each sub-step

1. every spool moves exactly along its first-order lag (:func:`~.valve.spool_step`);
2. the valve flows are evaluated at the sub-step's pressures, the rod at
   ``position + speed * t`` (the rod's speed is held over the tick: the mechanics, PyBullet
   or the rig, integrate the rod);
3. every chamber pressure and the supply pressure take a linearly implicit Euler step,
   :math:`p^+ = p + h f / (1 - h\,\partial f/\partial p)`, each with its own diagonal
   derivative, and are bounded by tank and relief.

The chamber's own-pressure derivative is its stiffest eigenvalue (the pressure time
constant :math:`\beta/V \cdot (K_c + C_L)`, up to about 7e4 1/s on the reference robot),
and the diagonal implicit step is unconditionally stable for it; see
docs/theory/hydraulics.md for the sub-step and the hydraulic spring against the mass.

The outputs are the rod forces at the end of the tick and the tick's mean flows and
powers: what the loop and the energy balance need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import DesignError
from quadcrawl.hydraulics.supply import Supply, supply_step
from quadcrawl.hydraulics.valve import (
    ValveCylinder,
    chamber_flows,
    hydraulic_force,
    port_flows,
    pressure_step,
    rod_force,
    spool_step,
)
from quadcrawl.mathbackend.backend import MathBackend

#: The parts of the flat state, in order (each ``n`` long but the supply's 1).
STATE_PARTS: tuple[str, ...] = ("spool", "p_a", "p_b", "p_s")
#: Sub-steps per control tick of the loop (1 kHz: 500 us each; 8 gave the same flat run to
#: 4 digits, at 4 times the cost).
SUBSTEPS = 2
#: The tick-mean outputs of :func:`circuit_step` besides the state and the forces.
MEANS: tuple[str, ...] = ("pump_flow", "relief_flow", "drawn_flow", "pump_saturated",
                          "pump_power", "relief_power", "throttle_power", "leak_power",
                          "piston_power")


@dataclass(frozen=True)
class Circuit:
    """Valve-controlled cylinders on one supply.

    Attributes:
        cylinders: The cylinders, in the order of every per-cylinder vector.
        supply: The shared supply.
    """

    cylinders: tuple[ValveCylinder, ...]
    supply: Supply

    def __post_init__(self) -> None:
        if not self.cylinders:
            raise DesignError("expected at least one cylinder, got none", "<circuit>",
                              "cylinders")

    @classmethod
    def from_design(cls, design: Design) -> Circuit:
        """The twelve cylinders of ``design`` (legs of ``LEGS``, each up, dn, sw) and its supply.

        Each leg's own cylinders (``design.cylinders_of``).
        """
        return cls(tuple(ValveCylinder.of(c, design.hydraulics) for leg in LEGS
                         for c in design.cylinders_of(leg).as_tuple()),
                   Supply.of(design.hydraulics))

    @property
    def size(self) -> int:
        """Number of cylinders :math:`n`."""
        return len(self.cylinders)

    @property
    def state_size(self) -> int:
        """Length of the flat state, :math:`3n + 1`."""
        return 3 * self.size + 1

    def initial_state(self, forces: Any = None) -> list[float]:
        """A state at rest: spools centred, supply at its setting, chambers holding ``forces``.

        Args:
            forces: Rod forces [N] to hold, one per cylinder (default 0). Each cylinder
                holds its force with chamber B at a quarter of the supply setting (or
                chamber A there, for a pulling force), inside tank and relief.
        """
        n = self.size
        wanted = [0.0] * n if forces is None else [float(f) for f in forces]
        p_a, p_b = [], []
        base = 0.25 * self.supply.setting
        for c, f in zip(self.cylinders, wanted, strict=True):
            a = (f + base * c.annulus_area) / c.piston_area
            b = base
            if a < base:
                a, b = base, (base * c.piston_area - f) / c.annulus_area
            p_a.append(min(max(a, 0.0), c.relief_pressure))
            p_b.append(min(max(b, 0.0), c.relief_pressure))
        return [0.0] * n + p_a + p_b + [self.supply.setting]

    def split(self, state: Any) -> dict[str, Any]:
        """The parts of a flat state by :data:`STATE_PARTS` name (lists, ``p_s`` a scalar)."""
        n = self.size
        return {"spool": list(state[0:n]), "p_a": list(state[n:2 * n]),
                "p_b": list(state[2 * n:3 * n]), "p_s": state[3 * n]}


def circuit_step(m: MathBackend, circuit: Circuit, state: Any, commands: Any, positions: Any,
                 speeds: Any, tick: float, substeps: int = SUBSTEPS) -> dict[str, Any]:
    """Advance the circuit by one control tick.

    Args:
        m: The math backend.
        circuit: The cylinders and the supply.
        state: The flat state (:data:`STATE_PARTS`).
        commands: Spool commands, one per cylinder [fraction of full opening].
        positions: Rod positions from fully retracted at the tick's start [m].
        speeds: Rod speeds over the tick [m/s] (positive: extending).
        tick: The control tick [s].
        substeps: Equal sub-steps per tick.

    Returns:
        ``state`` (the new flat state, a list), ``forces`` (rod forces at the tick's end [N],
        friction included), ``hydraulic_forces`` (oil forces [N]) and the tick means of
        :data:`MEANS`: flows [m^3/s], the pump's saturated share of the sub-steps, and
        powers [W] (pump delivery, relief, throttling in the valves, leakage, and the oil's
        power on the pistons).
    """
    if not (isinstance(substeps, int) and substeps >= 1):
        raise DesignError(f"expected a whole number >= 1, got {substeps!r}", "<circuit>",
                          "substeps")
    if not (math.isfinite(tick) and tick > 0.0):
        raise DesignError(f"expected a positive finite time, got {tick!r}", "<circuit>", "tick")
    parts = circuit.split(state)
    spool, p_a, p_b, p_s = parts["spool"], parts["p_a"], parts["p_b"], parts["p_s"]
    h = tick / substeps
    sums = dict.fromkeys(MEANS, 0.0)
    for k in range(substeps):
        t = (k + 0.5) * h
        spool = [spool_step(m, c, x, u, h) for c, x, u in
                 zip(circuit.cylinders, spool, commands, strict=True)]
        drawn, drawn_slope = 0.0, 0.0
        new_a, new_b = [], []
        for i, c in enumerate(circuit.cylinders):
            flows = port_flows(m, c, spool[i], p_s, p_a[i], p_b[i])
            position = positions[i] + speeds[i] * t
            q_a, q_b, dq_a, dq_b, c_a, c_b = chamber_flows(m, c, flows, p_a[i], p_b[i],
                                                           position, speeds[i])
            drawn = drawn + flows["q_supply"]
            drawn_slope = drawn_slope + flows["dq_supply"]
            sums["throttle_power"] = sums["throttle_power"] + flows["loss"]
            sums["leak_power"] = sums["leak_power"] + c.leakage * (p_a[i] - p_b[i]) ** 2
            sums["piston_power"] = (sums["piston_power"]
                                    + hydraulic_force(c, p_a[i], p_b[i]) * speeds[i])
            new_a.append(pressure_step(m, c, p_a[i], q_a, dq_a, c_a, h))
            new_b.append(pressure_step(m, c, p_b[i], q_b, dq_b, c_b, h))
        new_s, pump, relief = supply_step(m, circuit.supply, p_s, drawn, drawn_slope, h)
        saturated = 1.0 * (pump >= circuit.supply.pump_flow * (1.0 - 1e-9))
        sums["pump_flow"] = sums["pump_flow"] + pump
        sums["relief_flow"] = sums["relief_flow"] + relief
        sums["drawn_flow"] = sums["drawn_flow"] + drawn
        sums["pump_saturated"] = sums["pump_saturated"] + saturated
        sums["pump_power"] = sums["pump_power"] + pump * p_s
        sums["relief_power"] = sums["relief_power"] + relief * p_s
        p_a, p_b, p_s = new_a, new_b, new_s
    forces = [rod_force(m, c, a, b, v) for c, a, b, v in
              zip(circuit.cylinders, p_a, p_b, speeds, strict=True)]
    oil = [hydraulic_force(c, a, b) for c, a, b in zip(circuit.cylinders, p_a, p_b, strict=True)]
    means = {name: value / substeps for name, value in sums.items()}
    return {"state": [*spool, *p_a, *p_b, p_s], "forces": forces, "hydraulic_forces": oil,
            **means}
