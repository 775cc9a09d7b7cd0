r"""The shared supply: a pressure-compensated pump, an accumulator and a relief valve.

One supply pressure :math:`p_s` (gauge [Pa]) feeds the twelve servo valves. Its rate is the
net flow over the supply's capacitance,

.. math::

    \dot p_s = \frac{Q_{pump}(p_s) - Q_{relief}(p_s) - \sum_i Q_{s,i}}
                    {V_l/\beta + C_{acc}(p_s)},

* **pump**, pressure compensated: its full flow :math:`Q_{max}` up to the compensator's
  cut-in :math:`p_c - \Delta p_c`, falling linearly to zero at the setting
  :math:`p_c` (``hydraulics.supply_pressure``); saturated when it delivers :math:`Q_{max}`;
* **relief valve**: :math:`Q_{relief} = G_r \max(p_s - p_r, 0)`, opening at
  ``hydraulics.relief_pressure``;
* **accumulator**, a gas bladder of volume :math:`V_0` precharged to :math:`p_0`, polytropic
  (:math:`p V_g^n` constant): above the precharge its gas volume is
  :math:`V_g = V_0 (p_0/p_s)^{1/n}` and its capacitance :math:`C_{acc} = V_g / (n p_s)`;
  below it holds no oil (:math:`C_{acc} = 0`);
* :math:`V_l` the oil in the supply line, compressed with the bulk modulus :math:`\beta`.

A pump flow of 0 means no pump, an accumulator volume of 0 no accumulator. Written over a
:class:`~quadcrawl.mathbackend.backend.MathBackend` like :mod:`quadcrawl.hydraulics.valve`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from quadcrawl.design.design import Hydraulics
from quadcrawl.errors import DesignError
from quadcrawl.hydraulics.valve import M3_S_PER_L_MIN
from quadcrawl.mathbackend.backend import MathBackend
from quadcrawl.mathbackend.operations import bounded

#: Oil in the supply line between pump, accumulator and valves [m^3] (1 l).
LINE_VOLUME = 1.0e-3
#: Pressure band of the pump's compensator [Pa]: full flow 0.5 MPa below the setting.
COMPENSATOR_BAND = 0.5e6
#: Polytropic exponent of the accumulator's nitrogen: 1.4 adiabatic (fast cycles), 1 isothermal.
POLYTROPIC_EXPONENT = 1.4
#: Pressure override of the relief valve at the pump's rated flow [Pa].
RELIEF_OVERRIDE = 1.0e6
#: Smallest relief gradient [m^3/(s Pa)] (a relief valve rated 10 l/min at 1 MPa override).
MIN_RELIEF_GRADIENT = 10.0 * M3_S_PER_L_MIN / RELIEF_OVERRIDE


@dataclass(frozen=True)
class Supply:
    r"""Constants of the supply (SI units, gauge pressures).

    Attributes:
        pump_flow: Largest pump flow :math:`Q_{max}` [m^3/s] (0: no pump).
        setting: Compensator setting :math:`p_c` [Pa].
        band: Compensator band :math:`\Delta p_c` [Pa].
        accumulator_volume: Gas volume at or below precharge :math:`V_0` [m^3] (0: none).
        precharge: Gas precharge :math:`p_0` [Pa].
        exponent: Polytropic exponent :math:`n`.
        relief_pressure: Relief cracking pressure :math:`p_r` [Pa].
        relief_gradient: :math:`G_r` [m^3/(s Pa)].
        bulk_modulus: Oil bulk modulus :math:`\beta` [Pa].
        line_volume: Oil in the supply line :math:`V_l` [m^3].
    """

    pump_flow: float
    setting: float
    accumulator_volume: float
    precharge: float
    relief_pressure: float
    bulk_modulus: float
    band: float = COMPENSATOR_BAND
    exponent: float = POLYTROPIC_EXPONENT
    relief_gradient: float = MIN_RELIEF_GRADIENT
    line_volume: float = LINE_VOLUME

    def __post_init__(self) -> None:
        for name in ("setting", "precharge", "relief_pressure", "bulk_modulus", "band",
                     "exponent", "relief_gradient", "line_volume"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise DesignError(f"expected a positive finite value, got {value!r}",
                                  "<supply>", name)
        for name in ("pump_flow", "accumulator_volume"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise DesignError(f"expected a finite value >= 0, got {value!r}",
                                  "<supply>", name)

    @classmethod
    def of(cls, hydraulics: Hydraulics) -> Supply:
        """The supply of ``hydraulics``; the relief passes the pump's flow at 1 MPa override."""
        flow = hydraulics.pump_flow_l_min * M3_S_PER_L_MIN
        return cls(pump_flow=flow, setting=hydraulics.supply_pressure,
                   accumulator_volume=hydraulics.accumulator_volume_l * 1e-3,
                   precharge=hydraulics.accumulator_precharge_pa,
                   relief_pressure=hydraulics.relief_pressure,
                   bulk_modulus=hydraulics.bulk_modulus,
                   relief_gradient=max(flow / RELIEF_OVERRIDE, MIN_RELIEF_GRADIENT))

    def gas_volume(self, pressure: float) -> float:
        """Gas volume of the accumulator [m^3] at ``pressure`` [Pa] (NumPy)."""
        if pressure <= self.precharge:
            return self.accumulator_volume
        return self.accumulator_volume * (self.precharge / pressure) ** (1.0 / self.exponent)


def pump_flow(m: MathBackend, supply: Supply, pressure: Any) -> tuple[Any, Any]:
    """Pump flow [m^3/s] at supply ``pressure`` [Pa] and its slope [m^3/(s Pa)] (<= 0)."""
    share = (supply.setting - pressure) / supply.band
    inside = 1.0 * (share > 0.0) * (share < 1.0)  # a flag, 0 or 1: selects by a product
    return (supply.pump_flow * bounded(m, share, 0.0, 1.0),
            inside * (-supply.pump_flow / supply.band))


def relief_flow(m: MathBackend, supply: Supply, pressure: Any) -> tuple[Any, Any]:
    """Relief flow to tank [m^3/s] at ``pressure`` [Pa] and its slope [m^3/(s Pa)] (>= 0)."""
    over = 1.0 * (pressure > supply.relief_pressure)
    return (supply.relief_gradient * m.fmax(pressure - supply.relief_pressure, 0.0),
            over * supply.relief_gradient)


def capacitance(m: MathBackend, supply: Supply, pressure: Any) -> Any:
    """Oil the supply stores per pascal [m^3/Pa]: line compressibility plus accumulator."""
    line = supply.line_volume / supply.bulk_modulus
    if supply.accumulator_volume <= 0.0:
        return line + 0.0 * pressure
    charged = 1.0 * (pressure > supply.precharge)
    safe = m.fmax(pressure, supply.precharge)
    gas = supply.accumulator_volume * (supply.precharge / safe) ** (1.0 / supply.exponent)
    return line + charged * (gas / (supply.exponent * safe))


def supply_step(m: MathBackend, supply: Supply, pressure: Any, drawn: Any, drawn_slope: Any,
                dt: float) -> tuple[Any, Any, Any]:
    """One linearly implicit step of the supply pressure.

    Args:
        m: The math backend.
        supply: The constants.
        pressure: Supply pressure [Pa].
        drawn: Flow the valves draw [m^3/s].
        drawn_slope: Its derivative with respect to the supply pressure [m^3/(s Pa)].
        dt: Time step [s].

    Returns:
        ``(pressure, pump, relief)``: the new pressure [Pa], bounded by tank and relief
        override, and the pump and relief flows of the step [m^3/s].
    """
    pump, pump_slope = pump_flow(m, supply, pressure)
    relief, relief_slope = relief_flow(m, supply, pressure)
    store = capacitance(m, supply, pressure)
    rate = (pump - relief - drawn) / store
    slope = (pump_slope - relief_slope - drawn_slope) / store
    top = supply.relief_pressure + RELIEF_OVERRIDE * 10.0
    return bounded(m, pressure + dt * rate / (1.0 - dt * slope), 0.0, top), pump, relief


def stored_energy(supply: Supply, pressure: float) -> float:
    r"""Energy stored in the supply [J] (NumPy): line oil :math:`V_l p^2 / 2\beta` plus gas.

    The gas's polytropic compression work from the precharge,
    :math:`(p V_g - p_0 V_0) / (n - 1)` (:math:`p_0 V_0 \ln(V_0/V_g)` for :math:`n = 1`).
    """
    line = supply.line_volume * pressure * pressure / (2.0 * supply.bulk_modulus)
    if supply.accumulator_volume <= 0.0 or pressure <= supply.precharge:
        return line
    gas = supply.gas_volume(pressure)
    v0, p0, n = supply.accumulator_volume, supply.precharge, supply.exponent
    if abs(n - 1.0) < 1e-12:
        return line + p0 * v0 * math.log(v0 / gas)
    return line + (pressure * gas - p0 * v0) / (n - 1.0)
