r"""A valve-controlled cylinder: servo-valve spool, orifice flows, chamber pressures, rod force.

One four-way critically-centred servo valve feeds one double-acting cylinder. Pressures are
gauge pressures [Pa] (the tank is 0). The state of a cylinder is ``(x, p_A, p_B)``: the
spool position :math:`x \in [-1, 1]` (a fraction of full opening) and the pressures of the
piston chamber A and the rod (annulus) chamber B.

* **Spool**: first order with the valve's bandwidth :math:`\omega_v = 2\pi f_v`,
  :math:`\dot x = \omega_v (u - x)`, the command :math:`u` clipped to :math:`[-1, 1]`.
* **Orifice flow** through a metering edge at opening :math:`|x|` and pressure drop
  :math:`\Delta p`: :math:`Q = K_v |x| \sqrt{\Delta p}`, with
  :math:`K_v = Q_{rated} / \sqrt{\Delta p_{rated}}` (the rated flow of one fully open edge
  at the rated drop across it). The root is sign-safe and smooth,
  :math:`\mathrm{sr}(\Delta p) = \Delta p / (\Delta p^2 + \Delta p_0^2)^{1/4}`: the square
  root for :math:`|\Delta p| \gg \Delta p_0`, laminar (linear) near zero, never NaN.
  With :math:`x > 0` the valve connects supply to A and B to tank; with :math:`x < 0`
  supply to B and A to tank.
* **Chambers**: :math:`\dot p_A = \beta / V_A\,(Q_A - A_A v - Q_L)`,
  :math:`\dot p_B = \beta / V_B\,(Q_B + A_B v + Q_L)`, with the volumes at the current stroke
  :math:`V_A = V_h + A_A s`, :math:`V_B = V_h + A_B (S - s)` (:math:`s` the rod's position
  from fully retracted, :math:`S` the stroke, :math:`V_h` the hose and dead volume) and the
  cross-piston leakage :math:`Q_L = C_L (p_A - p_B)`. Pressures stay in
  :math:`[0, p_{relief}]` (anti-cavitation and port relief valves).
* **Rod force**: :math:`F = p_A A_A - p_B A_B - F_c\,v/\sqrt{v^2 + v_0^2} - b v` (seal
  friction, Coulomb smoothed, and viscous).

Every function is written over a :class:`~quadcrawl.mathbackend.backend.MathBackend`, so
that NumPy (the reference and the test rig) and CasADi (the generated C) evaluate the same
equations. :func:`chamber_flows` also returns each net flow's derivative with respect to
its own pressure, for the semi-implicit sub-step of :mod:`quadcrawl.hydraulics.circuit`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from quadcrawl.design.design import Cylinder, Hydraulics
from quadcrawl.errors import DesignError
from quadcrawl.mathbackend.backend import MathBackend
from quadcrawl.mathbackend.operations import bounded

#: Litres per minute to cubic metres per second.
M3_S_PER_L_MIN = 1.0 / 60_000.0
#: Hose and dead volume of one chamber [m^3]: 0.5 m of 8 mm hose (25 cm^3).
HOSE_VOLUME = 2.5e-5
#: Pressure drop below which an orifice turns laminar [Pa] (the root's smoothing).
LAMINAR_DROP = 1.0e5
#: Cross-piston leakage coefficient [m^3/(s Pa)]: 0.03 l/min at 10 MPa, a worn seal.
LEAKAGE = 5.0e-14
#: Seal friction: Coulomb force [N], its smoothing speed [m/s], viscous coefficient [N s/m].
COULOMB_FRICTION = 150.0
FRICTION_SPEED = 0.005
VISCOUS_FRICTION = 500.0


@dataclass(frozen=True)
class ValveCylinder:
    r"""Constants of one valve-controlled cylinder (SI units, gauge pressures).

    Attributes:
        piston_area: Area of chamber A, :math:`\pi d^2/4` [m^2].
        annulus_area: Area of chamber B, :math:`\pi (d^2 - d_r^2)/4` [m^2].
        stroke: Stroke :math:`S` [m].
        valve_gain: :math:`K_v = Q_{rated}/\sqrt{\Delta p_{rated}}` [m^3/(s Pa^0.5)].
        bandwidth: Spool bandwidth :math:`\omega_v` [rad/s].
        bulk_modulus: Effective bulk modulus of the oil :math:`\beta` [Pa].
        relief_pressure: Upper bound of the chamber pressures [Pa].
        hose_volume: Hose and dead volume of each chamber :math:`V_h` [m^3].
        leakage: Cross-piston leakage coefficient :math:`C_L` [m^3/(s Pa)].
        laminar_drop: Smoothing :math:`\Delta p_0` of the orifice root [Pa].
        coulomb: Coulomb seal friction :math:`F_c` [N].
        friction_speed: Its smoothing speed :math:`v_0` [m/s].
        viscous: Viscous friction :math:`b` [N s/m].
    """

    piston_area: float
    annulus_area: float
    stroke: float
    valve_gain: float
    bandwidth: float
    bulk_modulus: float
    relief_pressure: float
    hose_volume: float = HOSE_VOLUME
    leakage: float = LEAKAGE
    laminar_drop: float = LAMINAR_DROP
    coulomb: float = COULOMB_FRICTION
    friction_speed: float = FRICTION_SPEED
    viscous: float = VISCOUS_FRICTION

    def __post_init__(self) -> None:
        for name in ("piston_area", "annulus_area", "stroke", "valve_gain", "bandwidth",
                     "bulk_modulus", "relief_pressure", "hose_volume", "laminar_drop",
                     "friction_speed"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise DesignError(f"expected a positive finite value, got {value!r}",
                                  "<valve cylinder>", name)
        for name in ("leakage", "coulomb", "viscous"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise DesignError(f"expected a finite value >= 0, got {value!r}",
                                  "<valve cylinder>", name)

    @classmethod
    def of(cls, cylinder: Cylinder, hydraulics: Hydraulics) -> ValveCylinder:
        """The valve-controlled ``cylinder`` with the valve and oil of ``hydraulics``."""
        rated_flow = hydraulics.valve_rated_flow_l_min * M3_S_PER_L_MIN
        return cls(piston_area=cylinder.piston_area, annulus_area=cylinder.annulus_area,
                   stroke=cylinder.stroke,
                   valve_gain=rated_flow / math.sqrt(hydraulics.valve_rated_drop_pa),
                   bandwidth=2.0 * math.pi * hydraulics.valve_bandwidth_hz,
                   bulk_modulus=hydraulics.bulk_modulus,
                   relief_pressure=hydraulics.relief_pressure)

    def volumes(self, position: float) -> tuple[float, float]:
        """Chamber volumes ``(V_A, V_B)`` [m^3] at rod position ``position`` [m] (NumPy)."""
        s = min(max(position, 0.0), self.stroke)
        return (self.hose_volume + self.piston_area * s,
                self.hose_volume + self.annulus_area * (self.stroke - s))

    def no_load_speed(self) -> float:
        """Extension speed [m/s] at full opening with no load and a 0-drop return (bound)."""
        return self.valve_gain * math.sqrt(self.relief_pressure) / self.piston_area


def signed_root(m: MathBackend, drop: Any, smoothing: float) -> tuple[Any, Any]:
    r"""Smooth signed square root :math:`\Delta p / (\Delta p^2 + \Delta p_0^2)^{1/4}` and slope.

    Args:
        m: The math backend.
        drop: Pressure drop :math:`\Delta p` [Pa].
        smoothing: :math:`\Delta p_0` [Pa], > 0.

    Returns:
        ``(root, slope)`` [Pa^0.5] and [Pa^-0.5]; odd, finite everywhere, slope > 0.
    """
    radius = m.sqrt(drop * drop + smoothing * smoothing)
    quarter = m.sqrt(radius)
    root = drop / quarter
    slope = (0.5 * drop * drop + smoothing * smoothing) / (radius * radius * quarter)
    return root, slope


def spool_step(m: MathBackend, cylinder: ValveCylinder, spool: Any, command: Any,
               dt: float) -> Any:
    """Spool position after ``dt`` [s]: exact for the first-order lag (stable at any dt).

    Args:
        m: The math backend.
        cylinder: The constants.
        spool: Spool position [fraction of full opening].
        command: Commanded position (clipped to [-1, 1]).
        dt: Time step [s].
    """
    decay = 1.0 - math.exp(-cylinder.bandwidth * dt)
    return spool + decay * (bounded(m, command, -1.0, 1.0) - spool)


def port_flows(m: MathBackend, cylinder: ValveCylinder, spool: Any, supply: Any,
               p_a: Any, p_b: Any) -> dict[str, Any]:
    r"""Flows through the valve [m^3/s] and their pressure derivatives.

    Args:
        m: The math backend.
        cylinder: The constants.
        spool: Spool position (fraction, sign: + connects supply to A).
        supply: Supply pressure [Pa].
        p_a: Pressure of chamber A [Pa].
        p_b: Pressure of chamber B [Pa].

    Returns:
        ``q_a``, ``q_b``: flows into A and B; ``q_supply``: flow drawn from the supply;
        ``loss``: power throttled in the two metering edges [W]; ``dq_a``, ``dq_b``:
        :math:`\partial q_A/\partial p_A`, :math:`\partial q_B/\partial p_B` (<= 0);
        ``dq_supply``: :math:`\partial q_{supply}/\partial p_s` (>= 0).
    """
    # Branch-free (fewer instructions in the generated C): the flag ``forward`` is 0 or 1,
    # so ``forward * a + back * b`` selects exactly, and the signed gain K_v x carries the
    # direction of both flows.
    opening = cylinder.valve_gain * m.fabs(spool)
    gain = cylinder.valve_gain * spool
    forward = 1.0 * (spool > 0.0)
    back = 1.0 - forward
    drop_a = forward * (supply - p_a) + back * p_a
    drop_b = forward * p_b + back * (supply - p_b)
    root_a, slope_a = signed_root(m, drop_a, cylinder.laminar_drop)
    root_b, slope_b = signed_root(m, drop_b, cylinder.laminar_drop)
    return {
        "q_a": gain * root_a, "q_b": -gain * root_b,
        "q_supply": opening * (forward * root_a + back * root_b),
        "loss": opening * (root_a * drop_a + root_b * drop_b),
        "dq_a": -opening * slope_a, "dq_b": -opening * slope_b,
        "dq_supply": opening * (forward * slope_a + back * slope_b),
    }


def chamber_volumes(m: MathBackend, cylinder: ValveCylinder, position: Any) -> tuple[Any, Any]:
    """Chamber volumes ``(V_A, V_B)`` [m^3] at rod position ``position`` [m] from retracted."""
    s = bounded(m, position, 0.0, cylinder.stroke)
    return (cylinder.hose_volume + cylinder.piston_area * s,
            cylinder.hose_volume + cylinder.annulus_area * (cylinder.stroke - s))


def chamber_flows(m: MathBackend, cylinder: ValveCylinder, flows: dict[str, Any], p_a: Any,
                  p_b: Any, position: Any, speed: Any) -> tuple[Any, ...]:
    r"""Net flows compressing both chambers, their own-pressure derivatives, compliances.

    The pressure rates are :math:`\dot p = (\beta / V)\,q` with the net flow ``q`` (valve
    flow less the piston's displacement and the leakage); :func:`pressure_step` takes
    ``q``, :math:`\partial q/\partial p` and the compliance :math:`V/\beta` rather than
    the rate, so that a sub-step costs one division per chamber.

    Args:
        m: The math backend.
        cylinder: The constants.
        flows: :func:`port_flows` at these pressures.
        p_a: Pressure of chamber A [Pa].
        p_b: Pressure of chamber B [Pa].
        position: Rod position from fully retracted [m].
        speed: Rod speed [m/s] (positive: extending).

    Returns:
        ``(q_a, q_b, dq_a, dq_b, c_a, c_b)``: net flows [m^3/s], their derivatives
        :math:`\partial q/\partial p` [m^3/(s Pa)] (<= 0) and compliances [m^3/Pa] (> 0).
    """
    v_a, v_b = chamber_volumes(m, cylinder, position)
    leak = cylinder.leakage * (p_a - p_b)
    q_a = flows["q_a"] - cylinder.piston_area * speed - leak
    q_b = flows["q_b"] + cylinder.annulus_area * speed + leak
    compliance = 1.0 / cylinder.bulk_modulus
    return (q_a, q_b, flows["dq_a"] - cylinder.leakage, flows["dq_b"] - cylinder.leakage,
            v_a * compliance, v_b * compliance)


def pressure_step(m: MathBackend, cylinder: ValveCylinder, pressure: Any, flow: Any,
                  slope: Any, compliance: Any, dt: float) -> Any:
    """Linearly implicit Euler step of one pressure, bounded by tank and relief [Pa].

    ``p + dt f / (1 - dt df/dp)`` with the rate ``f = q / c`` (:func:`chamber_flows`),
    written ``p + dt q / (c - dt dq/dp)``: with ``dq/dp <= 0`` the denominator is at least
    the compliance ``c > 0``, so the step cannot overshoot however stiff the chamber (see
    docs/theory/hydraulics.md).
    """
    step = dt * flow / (compliance - dt * slope)
    return bounded(m, pressure + step, 0.0, cylinder.relief_pressure)


def hydraulic_force(cylinder: ValveCylinder, p_a: Any, p_b: Any) -> Any:
    """Force of the oil on the piston [N] (positive: extending)."""
    return p_a * cylinder.piston_area - p_b * cylinder.annulus_area


def friction_force(m: MathBackend, cylinder: ValveCylinder, speed: Any) -> Any:
    """Seal friction [N] opposing ``speed`` [m/s]: smoothed Coulomb plus viscous."""
    smooth = speed / m.sqrt(speed * speed + cylinder.friction_speed**2)
    return cylinder.coulomb * smooth + cylinder.viscous * speed


def rod_force(m: MathBackend, cylinder: ValveCylinder, p_a: Any, p_b: Any, speed: Any) -> Any:
    """Force the rod delivers [N] (positive: pushing), oil force minus seal friction."""
    return hydraulic_force(cylinder, p_a, p_b) - friction_force(m, cylinder, speed)


def compression_energy(cylinder: ValveCylinder, p_a: Any, p_b: Any, v_a: Any, v_b: Any) -> Any:
    r"""Energy stored in the compressed oil of both chambers [J], :math:`V p^2 / (2\beta)`."""
    return (v_a * p_a * p_a + v_b * p_b * p_b) / (2.0 * cylinder.bulk_modulus)


def natural_frequency(cylinder: ValveCylinder, position: float, mass: float) -> float:
    r"""Hydraulic natural frequency [rad/s], :math:`\sqrt{\beta (A_A^2/V_A + A_B^2/V_B) / m}`.

    Args:
        cylinder: The constants.
        position: Rod position from fully retracted [m].
        mass: Mass moved by the rod [kg].
    """
    v_a, v_b = cylinder.volumes(position)
    stiffness = cylinder.bulk_modulus * (cylinder.piston_area**2 / v_a
                                         + cylinder.annulus_area**2 / v_b)
    return math.sqrt(stiffness / mass)
