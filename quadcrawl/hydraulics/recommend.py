r"""The pump and accumulator a gait needs, and whether a supply can hold the static load.

From the quasi-static sizing (:func:`~quadcrawl.hydraulics.sizing.size_hydraulics`):

* **pump**: the mean flow of the gait with :data:`PUMP_MARGIN`, rounded up to a whole
  litre per minute (a pump below the mean flow empties any accumulator);
* **accumulator**: the largest oil deficit :math:`\int (Q - Q_{pump})^+ dt` over a stretch
  of the periodic flow where the gait draws more than the pump gives, held between the
  supply pressure :math:`p_{max}` and the lowest pressure allowed,
  :math:`p_{min} = (1 - \text{droop})\,p_{max}`, with the precharge
  :math:`p_0 = 0.9\,p_{min}`: a bladder of gas volume :math:`V_0` delivers
  :math:`V_0 [(p_0/p_{min})^{1/n} - (p_0/p_{max})^{1/n}]` between them (polytropic gas);
* **static load**: each cylinder's largest quasi-static force over the gait needs
  :math:`f / A_A` pushing or :math:`|f| / A_B` pulling (the other chamber at tank); a supply
  below the largest of these cannot hold the robot.

:func:`check_supply` judges the design's own pump and accumulator by the same numbers: the
pump must give at least the gait's mean flow (0: no pump, and the accumulator alone lasts
its usable oil over the mean flow), and the accumulator, at the design's precharge, must
hold the largest deficit beyond that pump within the droop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadcrawl.design.design import LEGS
from quadcrawl.hydraulics.flow import L_MIN_PER_M3_S
from quadcrawl.hydraulics.sizing import HydraulicSizing
from quadcrawl.hydraulics.supply import POLYTROPIC_EXPONENT
from quadcrawl.hydraulics.variables import NAMES

#: Pump flow over the gait's mean flow.
PUMP_MARGIN = 1.25
#: Supply pressure drop the accumulator may allow, a share of the supply pressure.
DROOP = 0.15
#: Precharge over the lowest working pressure (accumulator makers' rule for storage).
PRECHARGE_RATIO = 0.9


@dataclass(frozen=True)
class SupplyAdvice:
    """A recommended supply and the static pressure the gait needs.

    Attributes:
        pump_flow_l_min: Recommended pump flow [l/min].
        accumulator_volume_l: Recommended accumulator gas volume [l].
        accumulator_precharge_pa: Its precharge [Pa].
        deficit_l: The largest oil deficit the accumulator covers [l].
        static_pressure_pa: Pressure the most loaded cylinder needs to hold its load [Pa].
        static_cylinder: That cylinder, ``<leg> <cylinder>`` (e.g. ``"LF dn"``).
    """

    pump_flow_l_min: float
    accumulator_volume_l: float
    accumulator_precharge_pa: float
    deficit_l: float
    static_pressure_pa: float
    static_cylinder: str


def largest_deficit(flow: np.ndarray, pump: float, dt: float) -> float:
    """Largest oil volume [m^3] drawn beyond ``pump`` [m^3/s] in one stretch of a periodic flow."""
    excess = np.asarray(flow, dtype=float) - pump
    doubled = np.concatenate((excess, excess))  # a stretch may wrap around the period
    best = running = 0.0
    for value in doubled:
        running = max(0.0, running + value * dt)
        best = max(best, running)
    return best


def static_pressure(sizing: HydraulicSizing) -> tuple[float, str]:
    """The largest pressure [Pa] a cylinder needs to hold its quasi-static load, and which."""
    best, which = 0.0, ""
    for j, cylinder in enumerate(sizing.design.cylinders.as_tuple()):
        force = sizing.forces[..., j]
        pressure = np.where(force > 0.0, force / cylinder.piston_area,
                            -force / cylinder.annulus_area)
        leg = int(np.unravel_index(np.argmax(pressure), pressure.shape)[1])
        if float(pressure.max()) > best:
            best, which = float(pressure.max()), f"{LEGS[leg]} {NAMES[j]}"
    return best, which


def advise_supply(sizing: HydraulicSizing) -> SupplyAdvice:
    """The pump and accumulator the sized gait needs (see the module docstring)."""
    mean = float(sizing.flow.mean())
    pump = math.ceil(mean * PUMP_MARGIN * L_MIN_PER_M3_S) / L_MIN_PER_M3_S
    times = sizing.times
    dt = float(times[1] - times[0]) if times.size > 1 else 0.0
    deficit = largest_deficit(sizing.flow, pump, dt)
    high = sizing.design.hydraulics.supply_pressure
    low = (1.0 - DROOP) * high
    precharge = PRECHARGE_RATIO * low
    n = POLYTROPIC_EXPONENT
    usable = (precharge / low) ** (1.0 / n) - (precharge / high) ** (1.0 / n)
    volume = deficit / usable
    pressure, cylinder = static_pressure(sizing)
    return SupplyAdvice(pump_flow_l_min=pump * L_MIN_PER_M3_S,
                        accumulator_volume_l=math.ceil(volume * 1e4) / 10.0,
                        accumulator_precharge_pa=precharge, deficit_l=float(deficit) * 1e3,
                        static_pressure_pa=pressure, static_cylinder=cylinder)


def accumulator_words(advice: SupplyAdvice) -> str:
    """The recommended accumulator in words: its volume and precharge, or that none is needed."""
    if advice.accumulator_volume_l <= 0.0:
        return "no accumulator (the pump covers the gait's largest deficit)"
    return (f"an accumulator of {advice.accumulator_volume_l:g} l precharged to "
            f"{advice.accumulator_precharge_pa / 1e6:.3g} MPa")


@dataclass(frozen=True)
class SupplyCheck:
    """The design's own pump and accumulator judged against the gait's need.

    Attributes:
        ok: Whether the supply carries the gait (see :func:`check_supply`).
        verdict: One sentence: what holds or fails, naming the key and the value needed.
        usable_oil_l: Oil the design's accumulator gives between the supply pressure and
            the allowed droop [l].
        deficit_l: Largest oil deficit of the gait beyond the design's pump [l].
        needed_pump_flow_l_min: Pump flow the gait needs at least: its mean flow [l/min].
        needed_accumulator_l: Accumulator gas volume the design's pump needs at the
            design's precharge [l] (``None``: no pump, or a pump below the mean flow).
    """

    ok: bool
    verdict: str
    usable_oil_l: float
    deficit_l: float
    needed_pump_flow_l_min: float
    needed_accumulator_l: float | None


def usable_share(precharge: float, high: float, low: float,
                 exponent: float = POLYTROPIC_EXPONENT) -> float:
    """Oil a bladder gives per unit gas volume between ``high`` and ``low`` [Pa] (>= 0)."""
    if precharge >= high:
        return 0.0
    lower = max(low, precharge)
    return (precharge / lower) ** (1.0 / exponent) - (precharge / high) ** (1.0 / exponent)


def check_supply(sizing: HydraulicSizing, advice: SupplyAdvice) -> SupplyCheck:
    """Judge the design's pump and accumulator against the gait's mean and peak flow.

    * the supply pressure must hold the static load (``hydraulics.supply_pressure``);
    * a pump (``hydraulics.pump_flow_l_min``, 0: none) must give at least the gait's mean
      flow, or any accumulator runs dry; with no pump the accumulator alone is judged by
      how long its oil lasts;
    * the accumulator (``hydraulics.accumulator_volume_l``, 0: none, at
      ``hydraulics.accumulator_precharge_pa``) must hold the largest deficit of the flow
      beyond the pump between the supply pressure and the :data:`DROOP` below it.
    """
    h = sizing.design.hydraulics
    to_l_min = L_MIN_PER_M3_S
    mean, peak = float(sizing.flow.mean()) * to_l_min, float(sizing.flow.max()) * to_l_min
    high = h.supply_pressure
    share = usable_share(h.accumulator_precharge_pa, high, (1.0 - DROOP) * high)
    usable = h.accumulator_volume_l * share
    pump = h.pump_flow_l_min
    times = sizing.times
    dt = float(times[1] - times[0]) if times.size > 1 else 0.0
    deficit = 1e3 * largest_deficit(sizing.flow, pump / to_l_min, dt)
    recommended = f"{advice.pump_flow_l_min:g} l/min and {accumulator_words(advice)} recommended"
    storage = (f"the accumulator ({h.accumulator_volume_l:g} l precharged to "
               f"{h.accumulator_precharge_pa / 1e6:.3g} MPa) gives {usable:.3f} l between "
               f"{high / 1e6:.3g} and {(1.0 - DROOP) * high / 1e6:.3g} MPa"
               if h.accumulator_volume_l > 0.0 else
               "no accumulator (hydraulics.accumulator_volume_l = 0) gives 0 l")

    def result(ok: bool, text: str, needed: float | None = None) -> SupplyCheck:
        return SupplyCheck(ok, text, usable, deficit, mean, needed)

    if advice.static_pressure_pa > high:
        return result(False, f"hydraulics.supply_pressure = {high / 1e6:.3g} MPa cannot hold "
                             f"the static load: {advice.static_cylinder} needs "
                             f"{advice.static_pressure_pa / 1e6:.3g} MPa")
    if pump <= 0.0 and h.accumulator_volume_l <= 0.0:
        return result(False, "no supply: hydraulics.pump_flow_l_min = 0 and "
                             "hydraulics.accumulator_volume_l = 0 (none); the gait draws "
                             f"{mean:.1f} l/min on average: set hydraulics.pump_flow_l_min to "
                             f"at least {mean:.1f} l/min ({recommended})")
    if pump <= 0.0:
        lasts = 60.0 * usable / mean if mean > 0.0 else math.inf
        return result(False, f"no pump (hydraulics.pump_flow_l_min = 0): {storage}, "
                             f"{lasts:.2f} s of the gait at its mean flow {mean:.1f} l/min "
                             f"({lasts / sizing.design.gait.period:.2f} periods); set "
                             f"hydraulics.pump_flow_l_min to at least {mean:.1f} l/min "
                             f"({recommended})")
    if pump < mean:
        return result(False, f"hydraulics.pump_flow_l_min = {pump:g} l/min is below the "
                             f"gait's mean flow {mean:.1f} l/min: any accumulator runs dry; "
                             f"set it to at least {mean:.1f} l/min ({recommended})")
    # a design without accumulator may carry any precharge: then size at the recommended one
    basis = share if share > 0.0 else usable_share(advice.accumulator_precharge_pa, high,
                                                   (1.0 - DROOP) * high)
    needed = math.ceil(1e4 * deficit / basis) / 1e4
    if deficit <= usable:
        return result(True, f"pump {pump:g} l/min at or above the gait's mean flow "
                            f"{mean:.1f} l/min (peak {peak:.1f}); {storage}, at least the "
                            f"largest deficit beyond the pump, {deficit:.3f} l", needed)
    return result(False, f"{storage}, less than the gait's largest deficit beyond the pump's "
                         f"{pump:g} l/min, {deficit:.3f} l: set "
                         "hydraulics.accumulator_volume_l to at least "
                         f"{math.ceil(100 * needed) / 100:.2f} l, or "
                         f"hydraulics.pump_flow_l_min to the peak flow {peak:.1f} l/min",
                  needed)
