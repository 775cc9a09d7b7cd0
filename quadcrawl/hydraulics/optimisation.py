r"""Cylinder mounts, strokes and bores by IPOPT over the paper's leg equations.

The decision variables are design keys (:data:`MOUNT_KEYS`, :data:`STROKE_KEYS`,
:data:`BORE_KEYS`): the mount distances and angles of eqs 9-14, the strokes, and for
``peak_flow`` the bores (each rod scaled with its bore). The gait, the masses and the
link lengths stay, so the foot motion and the quasi-static foot loads
(:mod:`quadcrawl.stability.loads`) are data; what changes is how the mechanism turns
them into cylinder lengths, speeds (:math:`\dot{cy} = J v`) and rod forces
(:math:`f = J^{-T} F`). Both come from the equations of
:mod:`quadcrawl.kinematics.equations` evaluated with the CasADi backend, the geometry
as symbols, so IPOPT gets exact first and second derivatives (no finite differences,
no second copy of the kinematics).

Objectives (scaled by the starting design's value):

* ``peak_force``: the largest |rod force| over the stance samples (an epigraph
  variable, plus 1 % of the per-cylinder peaks so no cylinder is left worse for free);
* ``peak_flow``: the largest pump flow :math:`Q(t)` (smoothed :math:`\max(v, 0)`);
* ``energy``: the mean pump flow, proportional to the energy per metre at a constant
  supply pressure.

Constraints, at the plan's samples (:data:`OPTIMISATION_RATE`) and on the workspace
grid (:func:`workspace_points`: the gait's feet, a grid over their bounding box, and
:data:`FPFC_ALLOWANCE` of leg-length correction up and down):

* every workspace point inside the strokes with :data:`STROKE_MARGIN` to spare;
* the beta angles of eqs 9-11 within [:data:`BETA_MARGIN`, pi - :data:`BETA_MARGIN`];
* strokes realisable: ``min >= max - min + dead_length``, and inside the mount triangle;
* quasi-static rod forces within ``max_force / headroom`` (:data:`FORCE_HEADROOM`;
  ``max_force`` scales with the bore area), speeds within ``max_speed``;
* each variable within :data:`BOUNDS` of its starting value, and the link pins of the
  up and dn cylinders on their links (:data:`LINK_PIN_SHARE` of 2 L at most).

With ``pairs = "separate"`` every variable is there once for the front pair and once for
the hind pair (:data:`~quadcrawl.hydraulics.variables.PAIR_LEGS`); each pair is constrained
with its own geometry on its own feet, loads and speeds, and ``peak_force`` minimises the
largest peak of either pair plus 1 % of each pair's per-cylinder peaks. Left and right legs
of a pair share one geometry (mirror images through ``legs.mirror_left``); the hind pair is
written as the tables ``[legs.LB]`` and ``[legs.RB]`` (:func:`paired_design`).

Several starts (the design and seeded perturbations of it); the best converged one is
rechecked (:func:`recheck`) on a grid :data:`RECHECK_DENSITY` times denser, at every
support event, and by the loader, the trajectory feasibility, the margins and the
design's supply (:func:`~quadcrawl.hydraulics.recommend.check_supply`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np
from numpy.typing import NDArray

from quadcrawl.design.design import LEGS, Cylinder, Cylinders, Design, LegGeometry, LegOverride
from quadcrawl.errors import (
    DesignError,
    OptimisationError,
    WorkspaceError,
    raise_if_interrupted,
)
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.hydraulics.catalogue import CATALOGUES
from quadcrawl.hydraulics.flow import smooth_flow
from quadcrawl.hydraulics.sizing import NAMES, HydraulicSizing, size_hydraulics
from quadcrawl.hydraulics.variables import (
    BORE_KEYS,
    GROUPS,
    MOUNT_KEYS,
    OBJECTIVES,
    PAIR_LEGS,
    PAIRS,
    STROKE_KEYS,
    UNRELATED_KEYS,
)
from quadcrawl.kinematics.equations import INVERSE, evaluate
from quadcrawl.kinematics.frames import Mirror, vector_body_to_leg
from quadcrawl.kinematics.leg import inverse_solution
from quadcrawl.mathbackend.backend import CASADI

Array = NDArray[np.float64]

#: Bounds of a variable: lengths in [1 - b, 1 + b] times their start, angles +- b [deg].
BOUNDS = {"length": 0.5, "angle_deg": 30.0, "bore": 0.5}
#: The link pins of the up and dn cylinders lie on the links (length 2 L): at most this
#: share of 2 L from the hip.
LINK_PIN_SHARE = 0.9
#: Stroke left free at both ends of every workspace point [m].
STROKE_MARGIN = 0.005
#: Closest a beta angle may come to 0 or pi [rad] (the lever arm D sin(beta) / cy).
BETA_MARGIN = math.radians(25.0)
#: The optimiser keeps the beta angles this much further from 0 and pi than the recheck
#: [rad], so a point between its samples still passes the recheck's denser grid.
BETA_TIGHTENING = math.radians(2.0)
#: Likewise the quasi-static forces keep this share below their limit in the optimiser
#: (the force jumps where the support changes, between the optimiser's samples).
FORCE_TIGHTENING = 0.05
#: Leg-length correction the FPFC may add or remove on top of the gait [m].
FPFC_ALLOWANCE = 0.07
#: Smallest distance of a stroke end from a flat mount triangle [m].
TRIANGLE_MARGIN = 0.01
#: Sampling rate of the optimisation's constraints [Hz].
OPTIMISATION_RATE = 25.0
#: The recheck samples this many times as densely.
RECHECK_DENSITY = 8
#: Smoothing of |v| in the flow [m/s].
FLOW_SMOOTHING = 1e-3
#: Grid of the workspace box per axis (x, y, z).
WORKSPACE_GRID = (7, 5, 7)
#: Quasi-static rod forces may use at most 1 / this of ``max_force``: the rest is for
#: what the quasi-static model leaves out (touch-down transients, the swinging leg's
#: reduced force limit, internal forces of four stance feet, FPFC corrections). In the
#: simulation the reference robot's peak rod force on ``paper-humps`` is 3.3 times its
#: quasi-static peak.
FORCE_HEADROOM = 3.0
#: Force scale of the constraints [N].
FORCE_SCALE = 1e4

_GEOMETRY = tuple(f.name for f in dataclasses.fields(LegGeometry))
_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
          "ipopt.max_iter": 300, "ipopt.tol": 1e-8, "expand": True}


@dataclass(frozen=True)
class Variable:
    """One decision variable: a design key, its start and bounds (SI units, radians).

    Attributes:
        key: Dotted TOML key, e.g. ``"leg.D_h"`` or ``"cylinders.up.min"``.
        start: Its value in the starting design.
        lower: Lower bound.
        upper: Upper bound.
        pair: ``"front"`` or ``"hind"``: the key of that pair alone (``pairs =
            "separate"``); ``None``: of all four legs.
    """

    key: str
    start: float
    lower: float
    upper: float
    pair: str | None = None

    @property
    def label(self) -> str:
        """The key as reported: ``"hind.leg.D_h"`` for a pair's, else :attr:`key`."""
        return f"{self.pair}.{self.key}" if self.pair else self.key

    @property
    def is_angle(self) -> bool:
        """Whether the key is an angle (degrees in TOML)."""
        return self.key.endswith("_deg")

    @property
    def name(self) -> str:
        """The dataclass field: ``D_h``, ``lambda_l``, ``up.min``, ``up.bore``."""
        parts = self.key.split(".")
        return parts[1].removesuffix("_deg") if parts[0] == "leg" else ".".join(parts[1:])


@dataclass(frozen=True, eq=False)
class Optimisation:
    """The outcome of :func:`optimise_design`.

    Attributes:
        objective: The objective optimised.
        before: The starting design.
        after: The optimised design (loaded back from its TOML text, so fully validated).
        toml: The optimised design as a complete, commented TOML file.
        varied: The keys varied (:attr:`Variable.label`: ``front.<key>`` and
            ``hind.<key>`` with ``pairs = "separate"``).
        values: Their optimised values by label (TOML units: metres, degrees).
        before_sizing: Sizing of ``before`` on the recheck grid.
        after_sizing: Sizing of ``after`` on the recheck grid.
        checks: The recheck's findings by name (``True``: passed), e.g. ``"feasibility"``.
        starts: Per start: IPOPT's status and the objective reached (scaled).
        elapsed: Wall time [s].
        catalogue: The catalogue the bores and rods were snapped to (``"none"``: not).
        continuous: The continuous optimum before the snapping (its ``after`` design
            and sizing are then ``after_continuous``), ``None`` without a catalogue.
    """

    objective: str
    before: Design
    after: Design
    toml: str
    varied: tuple[str, ...]
    values: dict[str, float]
    before_sizing: HydraulicSizing
    after_sizing: HydraulicSizing
    checks: dict[str, Any]
    starts: tuple[dict[str, Any], ...]
    elapsed: float
    catalogue: str = "none"
    continuous: Continuous | None = None

    def summary(self) -> dict[str, Any]:
        """JSON: ``objective``, ``before``, ``after`` (figures of merit), ``varied``, ...

        With a catalogue, ``after`` is the catalogue design, ``continuous`` the continuous
        optimum's figures and ``cylinders`` the bores and rods of both [m] (the front
        pair's; ``hind_cylinders`` the hind pair's when they differ).
        """
        out = {"objective": self.objective, "catalogue": self.catalogue,
               "before": figures_of_merit(self.before_sizing),
               "after": figures_of_merit(self.after_sizing), "varied": list(self.varied),
               "values": self.values, "checks": self.checks, "starts": list(self.starts),
               "elapsed_s": self.elapsed}
        if self.continuous is not None:
            out["continuous"] = figures_of_merit(self.continuous.sizing)
            out["continuous_checks"] = self.continuous.checks
            sizes = {pair: _sizes(pair_geometry(self.continuous.design, pair)[1],
                                  pair_geometry(self.after, pair)[1]) for pair in PAIR_LEGS}
            out["cylinders"] = sizes["front"]
            if sizes["hind"] != sizes["front"]:
                out["hind_cylinders"] = sizes["hind"]
        return out


def _sizes(continuous: Cylinders, snapped: Cylinders) -> dict[str, dict[str, float]]:
    """Continuous and catalogue bores and rods of each cylinder [m]."""
    return {name: {"continuous_bore_m": getattr(continuous, name).bore,
                   "continuous_rod_m": getattr(continuous, name).rod,
                   "bore_m": getattr(snapped, name).bore, "rod_m": getattr(snapped, name).rod}
            for name in NAMES}


@dataclass(frozen=True)
class Continuous:
    """The continuous optimum that a catalogue design was snapped from.

    Attributes:
        design: The optimum with its continuous bores and rods.
        sizing: Its sizing on the recheck grid.
        checks: Its recheck's findings (as :attr:`Optimisation.checks`).
    """

    design: Design
    sizing: HydraulicSizing
    checks: dict[str, Any]


def figures_of_merit(sizing: HydraulicSizing) -> dict[str, float]:
    """The numbers a before/after table compares."""
    s = sizing.summary()
    out = {k: s[k] for k in ("peak_cylinder_force_n", "peak_flow_l_min", "mean_flow_l_min",
                             "peak_power_w", "mean_power_w", "energy_per_metre_j",
                             "cost_of_transport")}
    for name, c in s["cylinders"].items():
        out[f"{name}_peak_force_n"] = c["peak_force_n"]
        out[f"{name}_peak_speed_m_s"] = c["peak_speed_m_s"]
    return out


# --- the decision variables ------------------------------------------------------------


def default_keys(objective: str) -> tuple[str, ...]:
    """Every mount and stroke key, and the bores for ``peak_flow``."""
    return MOUNT_KEYS + STROKE_KEYS + (BORE_KEYS if objective == "peak_flow" else ())


def check_related(objective: str, keys: Sequence[str]) -> None:
    """Refuse keys ``objective`` does not depend on (:data:`UNRELATED_KEYS`).

    Nothing would hold such a variable at its start: the optimiser would return it
    anywhere inside its bounds and constraints, a design no better and maybe worse
    (larger bores: more flow and energy for the same peak force).

    Raises:
        OptimisationError: Naming the keys and the objective.
    """
    unrelated = [k for k in keys if k in UNRELATED_KEYS.get(objective, ())]
    if unrelated:
        others = ", ".join(o for o in OBJECTIVES if not set(unrelated) & set(
            UNRELATED_KEYS.get(o, ())))
        raise OptimisationError(
            f"objective {objective} does not depend on {', '.join(unrelated)} (the "
            f"quasi-static rod forces do not depend on the bores): they would drift; leave "
            f"them out or choose an objective that depends on them ({others})")


def resolve_keys(names: Sequence[str]) -> tuple[str, ...]:
    """Expand group names (``mounts``, ``strokes``, ``bores``) and check every key.

    Raises:
        OptimisationError: An unknown key, naming the keys that may vary.
    """
    known = MOUNT_KEYS + STROKE_KEYS + BORE_KEYS
    out: list[str] = []
    for name in names:
        for key in GROUPS.get(name, (name,)):
            if key not in known:
                raise OptimisationError(
                    f"cannot vary {name!r}: expected a group ({', '.join(GROUPS)}) or one of "
                    f"{', '.join(known)}")
            if key not in out:
                out.append(key)
    if not out:
        raise OptimisationError("nothing to vary: give at least one key or group")
    return tuple(out)


def _start_value(leg: LegGeometry, cylinders: Cylinders, key: str) -> float:
    section, *rest = key.split(".")
    if section == "leg":
        return float(getattr(leg, rest[0].removesuffix("_deg")))
    return float(getattr(getattr(cylinders, rest[0]), rest[1]))


def pair_geometry(design: Design, pair: str) -> tuple[LegGeometry, Cylinders]:
    """The geometry and cylinders of a pair (``"front"``, ``"hind"``): its right leg's."""
    leg = PAIR_LEGS[pair][-1]
    return design.leg_of(leg), design.cylinders_of(leg)


def check_pairs(design: Design, pairs: str = "shared") -> None:
    """Refuse a design the optimiser cannot vary by pairs.

    The left and right legs of each pair must be built alike (mirror images through
    ``legs.mirror_left``); with ``pairs = "shared"`` the front and hind pairs too.

    Raises:
        OptimisationError: ``pairs`` is not one of :data:`PAIRS`.
        DesignError: Located at the first per-leg table that breaks a pair (or, shared,
            makes the hind pair differ from the front pair).
    """
    if pairs not in PAIRS:
        raise OptimisationError(f"unknown pairs {pairs!r}: expected one of {', '.join(PAIRS)}")
    tables = dict(design.legs.overrides)
    for pair, (left, right) in PAIR_LEGS.items():
        if pair_geometry(design, pair) != (design.leg_of(left), design.cylinders_of(left)):
            leg = left if left in tables else right
            raise DesignError(
                f"optimize keeps the {pair} legs {left} and {right} mirror images of one "
                f"geometry: expected their per-leg tables to be equal, got {left} and {right} "
                "built differently", design.source, f"legs.{leg}")
    if pairs == "shared" and pair_geometry(design, "front") != pair_geometry(design, "hind"):
        leg = next(leg for leg in ("LB", "RB", "LF", "RF") if leg in tables)
        raise DesignError(
            "the front and hind pairs are built differently, and pairs = \"shared\" varies "
            "one geometry for all four legs: expected pairs = \"separate\" (or no per-leg "
            "table)", design.source, f"legs.{leg}")


def variables(design: Design, keys: Sequence[str],
              pairs: str = "shared") -> tuple[Variable, ...]:
    """The decision variables with their bounds (:data:`BOUNDS`).

    ``pairs = "separate"``: every key twice, the front pair's and the hind pair's, each
    starting from that pair's geometry.
    """
    out = []
    for pair in ("front", "hind") if pairs == "separate" else (None,):
        leg, cylinders = pair_geometry(design, pair or "front")
        for key in keys:
            start = _start_value(leg, cylinders, key)
            if key.endswith("_deg"):
                half = math.radians(BOUNDS["angle_deg"])
                out.append(Variable(key, start, start - half, start + half, pair))
            else:
                share = BOUNDS["bore" if key.endswith(".bore") else "length"]
                upper = start * (1 + share)
                if key in ("leg.D_up", "leg.D_dn"):
                    upper = min(upper, LINK_PIN_SHARE * 2 * leg.L)
                out.append(Variable(key, start, start * (1 - share), upper, pair))
    return tuple(out)


def _applied(leg: LegGeometry, cylinders: Cylinders,
             values: dict[str, float]) -> tuple[LegGeometry, Cylinders]:
    """``leg`` and ``cylinders`` with the values (field name -> SI) set; rods follow bores."""
    leg = dataclasses.replace(leg, **{k: v for k, v in values.items() if "." not in k})
    changed = {}
    for name, cylinder in zip(NAMES, cylinders.as_tuple(), strict=True):
        changes = {k.split(".")[1]: v for k, v in values.items() if k.startswith(name + ".")}
        if "bore" in changes:
            ratio = changes["bore"] / cylinder.bore
            changes["rod"] = cylinder.rod * ratio
            changes["max_force"] = cylinder.max_force * ratio**2
        changed[name] = dataclasses.replace(cylinder, **changes)
    return leg, dataclasses.replace(cylinders, **changed)


def apply_values(design: Design, values: dict[str, float]) -> Design:
    """``design`` with the variables (field name -> SI value) set; rods follow bores."""
    leg, cylinders = _applied(design.leg, design.cylinders, values)
    return dataclasses.replace(design, leg=leg, cylinders=cylinders)


def _changes(base: Any, other: Any) -> tuple[tuple[str, Any], ...]:
    return tuple((f.name, getattr(other, f.name)) for f in dataclasses.fields(base)
                 if getattr(other, f.name) != getattr(base, f.name))


def paired_design(design: Design, front: tuple[LegGeometry, Cylinders],
                  hind: tuple[LegGeometry, Cylinders]) -> Design:
    """``design`` with the front pair as ``[leg]`` and ``[cylinders]``, the hind pair apart.

    The hind pair's geometry, where it differs, goes to the tables ``[legs.LB]`` and
    ``[legs.RB]``. The legs' other per-leg tables are folded in (they are pair-consistent,
    :func:`check_pairs`).
    """
    leg, cylinders = hind
    override = LegOverride(
        _changes(front[0], leg),
        tuple((name, values) for name in NAMES
              if (values := _changes(getattr(front[1], name), getattr(cylinders, name)))))
    tables = tuple((name, override) for name in PAIR_LEGS["hind"]) if (
        override.leg or override.cylinders) else ()
    return dataclasses.replace(design, leg=front[0], cylinders=front[1],
                               legs=dataclasses.replace(design.legs, overrides=tables))


def apply_pair_values(design: Design, variables_: Sequence[Variable], x: Array) -> Design:
    """``design`` with the optimiser's point ``x`` set, each pair's variables on its pair."""
    geometry = {}
    for pair in ("front", "hind"):
        values = {v.name: float(value) for v, value in zip(variables_, x, strict=True)
                  if v.pair in (None, pair)}
        geometry[pair] = _applied(*pair_geometry(design, pair), values)
    return paired_design(design, geometry["front"], geometry["hind"])


def snap_pairs(design: Design) -> Design:
    """``design`` with every pair's bores and rods snapped to ISO 3320 sizes."""
    from quadcrawl.hydraulics.catalogue import catalogue_cylinder

    def snapped(pair: str) -> tuple[LegGeometry, Cylinders]:
        leg, cylinders = pair_geometry(design, pair)
        return leg, dataclasses.replace(cylinders, **{
            name: catalogue_cylinder(getattr(cylinders, name)) for name in NAMES})

    return paired_design(design, snapped("front"), snapped("hind"))


# --- the problem data ------------------------------------------------------------------


def mirror_signs(design: Design) -> Array:
    """Per leg of ``LEGS``, the diagonal of its mirror ``S`` (4, 3).

    The optimiser varies one geometry, the drawn leg's: a mirrored leg's foot, velocity
    and push enter its equations as ``S p``, ``S v``, ``S F``
    (:class:`~quadcrawl.kinematics.frames.Mirror`).
    """
    return np.array([Mirror.of(design, leg).signs for leg in LEGS])


def _drawn(sizing: HydraulicSizing, values: Array) -> Array:
    """Per-leg vectors (..., 4, 3) in the drawn leg's frame (each leg's mirror applied)."""
    return values * mirror_signs(sizing.design)


def _columns(legs: Sequence[str]) -> list[int]:
    return [LEGS.index(leg) for leg in legs]


def workspace_points(sizing: HydraulicSizing, allowance: float = FPFC_ALLOWANCE,
                     grid: tuple[int, int, int] = WORKSPACE_GRID,
                     legs: Sequence[str] = LEGS) -> Array:
    """Foot tips [m] (the drawn leg's frame) that must stay reachable, (N, 3).

    The plan's feet of ``legs`` (a mirrored leg's mirrored, :func:`mirror_signs`)
    and a grid over their bounding box, its z range widened by ``allowance`` both ways
    for the FPFC's leg-length corrections.
    """
    feet = _drawn(sizing, sizing.plan.foot_leg.position)[:, _columns(legs)].reshape(-1, 3)
    low, high = feet.min(axis=0), feet.max(axis=0)
    low[2] -= allowance
    high[2] += allowance
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(low, high, grid, strict=True)]
    box = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return np.vstack([feet, box])


def _foot_pushes(sizing: HydraulicSizing) -> Array:
    """Force the leg pushes the ground with [N], leg axes, (T, 4, 3)."""
    push = np.zeros((*sizing.reactions.shape, 3))
    push[..., 2] = -sizing.reactions
    return _drawn(sizing, vector_body_to_leg(push))


@dataclass(frozen=True, eq=False)
class _Data:
    stance_p: Array      # (3, S) stance foot tips [m]
    stance_f: Array      # (3, S) pushes [N]
    moving_p: Array      # (3, T*n) every foot tip of the n legs, time-major
    moving_v: Array      # (3, T*n) foot velocities [m/s]
    samples: int         # T
    workspace: Array     # (3, W)
    legs: tuple[str, ...] = LEGS


def problem_data(sizing: HydraulicSizing, allowance: float = FPFC_ALLOWANCE,
                 legs: Sequence[str] = LEGS) -> _Data:
    """Arrays of the optimisation for ``legs``, from a sizing of the starting design."""
    plan = sizing.plan
    columns = _columns(legs)
    contact = plan.contact[:, columns]
    pushes = _foot_pushes(sizing)[:, columns]
    feet, velocities = (_drawn(sizing, v)[:, columns] for v in (plan.foot_leg.position,
                                                                 plan.foot_leg.velocity))
    return _Data(stance_p=feet[contact].T,
                 stance_f=pushes[contact].T,
                 moving_p=feet.reshape(-1, 3).T,
                 moving_v=velocities.reshape(-1, 3).T,
                 samples=plan.times.size,
                 workspace=workspace_points(sizing, allowance, legs=legs).T,
                 legs=tuple(legs))


# --- the CasADi model ------------------------------------------------------------------


def point_function() -> casadi.Function:
    """``leg_point(p, v, F, geometry) -> (cy, cy_dot, f, beta)`` from eqs 1-14.

    ``geometry`` holds the :class:`LegGeometry` fields in their order; ``cy_dot = J v``
    and ``f = J^{-T} F`` with ``J = d cy / d p`` by CasADi's automatic differentiation.
    """
    p, v, push = (casadi.SX.sym(n, 3) for n in ("p", "v", "F"))
    geometry = casadi.SX.sym("geometry", len(_GEOMETRY))
    known = {name: geometry[i] for i, name in enumerate(_GEOMETRY)}
    known.update({"x_p": p[0], "y_p": p[1], "z_p": p[2]})
    values = evaluate(INVERSE, CASADI, known)
    cy = casadi.vertcat(values["cy_up"], values["cy_dn"], values["cy_sw"])
    jac = casadi.jacobian(cy, p)
    beta = casadi.vertcat(values["beta_up"], values["beta_dn"], values["beta_sw"])
    return casadi.Function("leg_point", [p, v, push, geometry],
                           [cy, jac @ v, casadi.solve(jac.T, push), beta],
                           ["p", "v", "F", "geometry"], ["cy", "cy_dot", "f", "beta"])


@dataclass
class _Problem:
    """The NLP in CasADi MX: variables, constraints by group, objective."""

    design: Design
    objective: str
    variables: tuple[Variable, ...]
    x: Any = None
    extra: int = 0
    groups: list[tuple[str, Any, float, float]] = field(default_factory=list)
    f: Any = None

    def value(self, name: str, default: float, pair: str | None = None) -> Any:
        """The variable ``name`` of ``pair`` (or of all legs), else ``default``."""
        for k, var in enumerate(self.variables):
            if var.name == name and var.pair in (None, pair):
                return self.x[k]
        return default

    def constrain(self, name: str, expression: Any, lower: float = 0.0,
                  upper: float = math.inf) -> None:
        self.groups.append((name, casadi.vec(expression), lower, upper))


def _cylinder_symbols(problem: _Problem, j: int, cylinders: Cylinders,
                      pair: str | None) -> dict[str, Any]:
    name = NAMES[j]
    c: Cylinder = cylinders.as_tuple()[j]
    bore = problem.value(f"{name}.bore", c.bore, pair)
    ratio = bore / c.bore
    return {"min": problem.value(f"{name}.min", c.min, pair),
            "max": problem.value(f"{name}.max", c.max, pair),
            "piston": c.piston_area * ratio**2, "annulus": c.annulus_area * ratio**2,
            "max_force": c.max_force * ratio**2, "cylinder": c}


def build_problem(design: Design, objective: str, variables_: tuple[Variable, ...],
                  data: _Data | dict[str, _Data], headroom: float = FORCE_HEADROOM
                  ) -> _Problem:
    """Assemble the NLP (see the module docstring).

    ``data``: one :class:`_Data` of all four legs (one geometry), or one per pair
    (``{"front": ..., "hind": ...}``), each pair constrained with its own geometry and
    variables; the objective spans them all.
    """
    problem = _Problem(design, objective, variables_)
    parts = data if isinstance(data, dict) else {None: data}
    extra = 3 * len(parts) + 1 if objective == "peak_force" else int(objective == "peak_flow")
    problem.extra = extra
    problem.x = casadi.MX.sym("x", len(variables_) + extra)
    forces, per_time = [], 0
    for pair, part in parts.items():
        force, flow = _pair_constraints(problem, part, pair, headroom)
        forces.append(force)
        per_time = per_time + flow
    samples = next(iter(parts.values())).samples
    n = len(variables_)
    if objective == "peak_force":
        # the largest peak, plus 1 % of each pair's per-cylinder peaks (their mean over
        # the pairs): no cylinder of either pair is left worse for free
        peaks = problem.x[n:n + 3 * len(parts)]
        top = problem.x[n + 3 * len(parts)]
        for k, force in enumerate(forces):
            for j in range(3):
                peak = peaks[3 * k + j]
                problem.constrain("epigraph", casadi.vertcat(peak - force[j, :] / FORCE_SCALE,
                                                             peak + force[j, :] / FORCE_SCALE))
        problem.constrain("epigraph", top - peaks)
        problem.f = top + 0.01 * casadi.sum1(peaks) / len(parts)
    elif objective == "peak_flow":
        top = problem.x[n]
        problem.constrain("epigraph", top - per_time * 6e4)
        problem.f = top
    else:
        problem.f = casadi.sum2(per_time) / samples * 6e4
    return problem


def _pair_constraints(problem: _Problem, data: _Data, pair: str | None,
                      headroom: float) -> tuple[Any, Any]:
    """Constrain the legs of ``data`` with their geometry (``pair``'s, or all legs').

    Returns their stance rod forces (3, S) [N] and pump flow per sample (1, T) [m^3/s].
    """
    design = problem.design
    own_leg, own_cylinders = pair_geometry(design, pair or "front")
    where = f"{pair} pair: " if pair else ""
    geometry = casadi.vertcat(*(problem.value(n, getattr(own_leg, n), pair) for n in _GEOMETRY))
    point = point_function()
    zeros = np.zeros_like(data.workspace)
    cy_w, _, _, beta_w = point.map(data.workspace.shape[1])(data.workspace, zeros, zeros,
                                                            geometry)
    _, _, force, _ = point.map(data.stance_p.shape[1])(
        data.stance_p, np.zeros_like(data.stance_p), data.stance_f, geometry)
    _, speed, _, _ = point.map(data.moving_p.shape[1])(data.moving_p, data.moving_v,
                                                       np.zeros_like(data.moving_p), geometry)
    leg = {n: problem.value(n, getattr(own_leg, n), pair) for n in _GEOMETRY}
    triangles = (("D_up", "D_h"), ("D_dn", "D_h"), ("D_dn_s", "D_up_s"))
    dead = design.hydraulics.dead_length
    flows = 0
    for j, name in enumerate(NAMES):
        c = _cylinder_symbols(problem, j, own_cylinders, pair)
        a, b = (leg[n] for n in triangles[j])
        problem.constrain(f"{where}cylinders.{name}: workspace >= min + margin",
                          cy_w[j, :] - c["min"] - STROKE_MARGIN)
        problem.constrain(f"{where}cylinders.{name}: workspace <= max - margin",
                          c["max"] - STROKE_MARGIN - cy_w[j, :])
        beta_margin = BETA_MARGIN + BETA_TIGHTENING
        problem.constrain(f"{where}beta_{name} >= {math.degrees(beta_margin):g} deg",
                          beta_w[j, :] - beta_margin)
        problem.constrain(f"{where}beta_{name} <= {180 - math.degrees(beta_margin):g} deg",
                          math.pi - beta_margin - beta_w[j, :])
        problem.constrain(f"{where}cylinders.{name}: min >= stroke + dead length",
                          2 * c["min"] - c["max"] - dead)
        problem.constrain(f"{where}cylinders.{name}: min above the flat mount triangle",
                          casadi.vertcat(c["min"] - (a - b), c["min"] - (b - a)) - TRIANGLE_MARGIN)
        problem.constrain(f"{where}cylinders.{name}: max below the flat mount triangle",
                          a + b - c["max"] - TRIANGLE_MARGIN)
        limit = c["max_force"] / headroom * (1 - FORCE_TIGHTENING)
        problem.constrain(
            f"{where}cylinders.{name}: |quasi-static force| <= max_force / {headroom:g}",
            casadi.vertcat(limit - force[j, :], limit + force[j, :]) / FORCE_SCALE)
        problem.constrain(f"{where}cylinders.{name}: |speed| <= max_speed",
                          casadi.vertcat(c["cylinder"].max_speed - speed[j, :],
                                         c["cylinder"].max_speed + speed[j, :]))
        flows = flows + smooth_flow(CASADI, speed[j, :], c["piston"], c["annulus"],
                                    FLOW_SMOOTHING)
    return force, casadi.sum1(casadi.reshape(flows, len(data.legs), data.samples))


# --- solving ---------------------------------------------------------------------------


def _violations(problem: _Problem, g: Array) -> list[tuple[str, float]]:
    out, offset = [], 0
    for name, expression, lower, upper in problem.groups:
        size = expression.numel()
        values = g[offset:offset + size]
        offset += size
        worst = float(max(np.max(lower - values, initial=0.0), np.max(values - upper, initial=0.0)))
        if worst > 1e-6 and name != "epigraph":
            out.append((name, worst))
    return sorted(out, key=lambda item: -item[1])


def _starts(problem: _Problem, count: int, seed: int) -> list[Array]:
    start = np.array([v.start for v in problem.variables])
    lower = np.array([v.lower for v in problem.variables])
    upper = np.array([v.upper for v in problem.variables])
    rng = np.random.default_rng(seed)
    out = [start]
    for _ in range(count - 1):
        step = rng.uniform(-0.1, 0.1, start.size) * (upper - lower)
        out.append(np.clip(start + step, lower, upper))
    return out


def solve(problem: _Problem, starts: int = 3, seed: int = 0,
          on_start: Callable[[int], None] | None = None) -> tuple[Array, list[dict]]:
    """Run IPOPT from several starts; return the best converged point and each start's log.

    ``on_start(k)`` is called before start ``k`` (0-based).

    Raises:
        OptimisationError: No start converged; the message names the constraint group
            violated most at the last iterate.
    """
    constraints = casadi.vertcat(*(e for _, e, _, _ in problem.groups))
    lbg = np.concatenate([np.full(e.numel(), lo) for _, e, lo, _ in problem.groups])
    ubg = np.concatenate([np.full(e.numel(), hi) for _, e, _, hi in problem.groups])
    n = len(problem.variables)
    lbx = np.concatenate([[v.lower for v in problem.variables], np.zeros(problem.extra)])
    ubx = np.concatenate([[v.upper for v in problem.variables], np.full(problem.extra, np.inf)])
    solver = casadi.nlpsol("hydraulics", "ipopt",
                           {"x": problem.x, "f": problem.f, "g": constraints}, _IPOPT)
    g_function = casadi.Function("g", [problem.x], [constraints])
    log, best, worst_reason = [], None, ""
    for k, start in enumerate(_starts(problem, starts, seed)):
        if on_start is not None:
            on_start(k)
        x0 = np.concatenate([start, np.zeros(problem.extra)])
        if problem.extra:
            x0 = _initial_epigraph(problem, x0, g_function)
        result = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        status = solver.stats()["return_status"]
        raise_if_interrupted(status)
        x = np.asarray(result["x"]).ravel()
        violations = _violations(problem, np.asarray(g_function(x)).ravel())
        ok = solver.stats()["success"] and not violations
        log.append({"start": k, "status": status, "objective": float(result["f"]),
                    "feasible": ok})
        if ok and (best is None or float(result["f"]) < best[1]):
            best = (x[:n], float(result["f"]))
        elif violations and not worst_reason:
            name, amount = violations[0]
            worst_reason = f"{name} (violated by {amount:.3g}; IPOPT: {status})"
    if best is None:
        raise OptimisationError(
            f"no feasible design from {starts} starts: {worst_reason or log[-1]['status']}")
    return best[0], log


def _initial_epigraph(problem: _Problem, x0: Array, g_function: casadi.Function) -> Array:
    """Epigraph variables just above the peaks at the start (a feasible epigraph)."""
    n = len(problem.variables)
    big = np.concatenate([x0[:n], np.full(problem.extra, 1e9)])
    g = np.asarray(g_function(big)).ravel()
    offset, slacks = 0, []
    for name, expression, _, _ in problem.groups:
        size = expression.numel()
        if name == "epigraph":
            slacks.append(g[offset:offset + size])
        offset += size
    x = x0.copy()
    if problem.objective == "peak_force":
        # per pair three groups (peak_j - f, peak_j + f), then (top - peaks):
        # slack = 1e9 - |f|
        peaks = [1e9 - s.min() for s in slacks[:-1]]
        x[n:n + len(peaks)] = np.array(peaks) * 1.001 + 1e-6
        x[n + len(peaks)] = max(peaks) * 1.002 + 2e-6
    else:
        x[n] = (1e9 - slacks[0].min()) * 1.001 + 1e-6
    return x


def toml_values(variables_: Sequence[Variable], x: Array) -> dict[str, float]:
    """The optimised values by :attr:`Variable.label`, in TOML units (metres, degrees)."""
    return {v.label: float(math.degrees(value) if v.is_angle else value)
            for v, value in zip(variables_, x, strict=True)}


def _notes(variables_: Sequence[Variable], objective: str) -> dict[str, str]:
    """Comments of the written keys: a pair's on ``[leg]`` (front) or ``[legs.LB]``."""
    out = {}
    for v in variables_:
        note = f"optimised for {objective} (was {_toml_start(v)})"
        if v.pair == "hind":
            section, rest = v.key.split(".", 1)
            for leg in PAIR_LEGS["hind"]:
                out[f"legs.{leg}.{rest}" if section == "leg" else f"legs.{leg}.{v.key}"] = note
        else:
            out[v.key] = note if v.pair is None else f"front pair {note}"
    return out


# --- the recheck -----------------------------------------------------------------------


def _event_points(design: Design, gait: CrawlGait, legs: Sequence[str] = LEGS) -> Array:
    """Foot tips of ``legs`` at every lift-off and touch-down [m] (the drawn leg's frame)."""
    times = np.array([t for leg in LEGS for t in (gait.lift_off(leg), gait.touch_down(leg))])
    times = np.concatenate([times - 1e-9, times + 1e-9]) % gait.period
    signs = mirror_signs(design)
    return np.concatenate([gait.foot(leg, times, "leg")[0] * signs[LEGS.index(leg)]
                           for leg in legs])


def _workspace_finding(design: Design, sizing: HydraulicSizing, allowance: float) -> Any:
    """Strokes and betas of each pair on its own feet's dense grid and events."""
    gait = sizing.plan.gait
    for pair, legs in PAIR_LEGS.items():
        points = np.vstack([workspace_points(sizing, allowance, (13, 9, 13), legs),
                            _event_points(design, gait, legs)])
        leg, cylinders = pair_geometry(design, pair)
        try:
            solution = inverse_solution(leg, points, cylinders)
        except WorkspaceError as error:
            return f"{pair} legs {', '.join(legs)}: {error}"
        betas = np.stack([solution[f"beta_{n}"] for n in NAMES])
        worst = float(np.minimum(betas, np.pi - betas).min())
        if worst < BETA_MARGIN - 1e-6:
            return (f"{pair} legs {', '.join(legs)}: a beta angle comes "
                    f"{math.degrees(worst):.1f} deg from a singularity")
    return True


def recheck(design: Design, sizing: HydraulicSizing, allowance: float = FPFC_ALLOWANCE,
            headroom: float = FORCE_HEADROOM) -> dict:
    """Check a design on a dense grid, at the support events and by the other layers.

    Returns:
        Findings by name: ``workspace`` (strokes and betas of each pair, its own
        geometry, on its own feet's dense grid and the events), ``forces`` and
        ``speeds`` (within each leg's limits), ``feasibility`` (the trajectory
        check of :mod:`quadcrawl.stability.feasibility` at 1 kHz),
        ``margins`` (the sway met the required static margin), ``supply`` (the
        design's pump and accumulator carry the gait:
        :func:`~quadcrawl.hydraulics.recommend.check_supply`, as ``quadcrawl
        hydraulics`` judges them; a result, not a failure of the optimisation: the
        verdict names the pump or accumulator the written design needs), each ``True``
        or a reason.
    """
    from quadcrawl.gait.plan import plan_gait
    from quadcrawl.stability.feasibility import check_plan

    gait = sizing.plan.gait
    out: dict[str, Any] = {"workspace": _workspace_finding(design, sizing, allowance)}
    s = sizing.summary()["cylinders"]
    out["forces"] = all(c["force_ratio"] * headroom <= 1 + 1e-4 for c in s.values()) or (
        f"a quasi-static rod force above max_force / {headroom:g}")
    out["speeds"] = all(c["speed_ratio"] <= 1 + 1e-6 for c in s.values()) or "speed over a limit"
    report = check_plan(design, plan_gait(design, gait, rate=1000.0))
    out["feasibility"] = True if report.feasible else report.text()
    from quadcrawl.stability.design_gait import gait_margins

    margin = float(gait_margins(design, gait).static.min())
    required = design.stability.required_margin if design.stability.sway else 0.0
    out["margins"] = True if margin >= required - 1e-6 else (
        f"static margin {margin:.4g} m below {required:.4g} m")
    from quadcrawl.hydraulics.recommend import advise_supply, check_supply

    supply = check_supply(sizing, advise_supply(sizing))
    out["supply"] = True if supply.ok else supply.verdict
    out["min_static_margin_m"] = margin
    return out


# --- the entry point -------------------------------------------------------------------


def optimise_design(design: Design, objective: str = "peak_force",
                    vary: Sequence[str] | None = None, *, starts: int = 3, seed: int = 0,
                    allowance: float = FPFC_ALLOWANCE, rate: float = OPTIMISATION_RATE,
                    headroom: float = FORCE_HEADROOM, catalogue: str = "iso3320",
                    pairs: str = "shared",
                    progress: Callable[[int, int, str], None] | None = None
                    ) -> Optimisation:
    """Optimise cylinder mounts, strokes (and bores) of ``design`` for ``objective``.

    Args:
        design: The starting design (its gait, masses and links stay).
        objective: One of :data:`OBJECTIVES`.
        vary: Keys or groups to vary (default :func:`default_keys`).
        starts: IPOPT starts (the design, then seeded perturbations).
        seed: Seed of the perturbations.
        allowance: FPFC leg-length allowance of the workspace [m].
        headroom: Quasi-static forces stay below ``max_force / headroom`` (>= 1).
        rate: Sampling rate of the constraints [Hz]; the recheck is
            :data:`RECHECK_DENSITY` times denser.
        catalogue: ``"iso3320"``: snap the bores and rods of the optimum to ISO 3320
            sizes (:mod:`quadcrawl.hydraulics.catalogue`) and recheck that design too;
            ``"none"``: keep the continuous optimum.
        pairs: ``"shared"``: one geometry for all four legs (a mirrored leg through its
            mirror); ``"separate"``: every key of ``vary`` once for the front pair and once
            for the hind pair, each pair constrained on its own feet, loads and speeds; the
            hind pair's values are written as the tables ``[legs.LB]`` and ``[legs.RB]``.
            Left and right legs of a pair share their geometry (mirror images through
            ``legs.mirror_left``).
        progress: Called as ``progress(done, total, step)`` before each step.

    Raises:
        OptimisationError: Unknown objective, key or catalogue, a key the objective does
            not depend on (:func:`check_related`), no feasible design (with
            the reason), or the optimised (or catalogue) design failed its recheck.
        DesignError: A per-leg table that builds the left and right legs of a pair
            differently, or (``pairs = "shared"``) the hind pair unlike the front pair
            (:func:`check_pairs`).
    """
    check_pairs(design, pairs)
    from quadcrawl.design.writer import design_toml
    from quadcrawl.stability.design_gait import design_gait

    started = time.perf_counter()
    if objective not in OBJECTIVES:
        raise OptimisationError(f"unknown objective {objective!r}: expected one of "
                                f"{', '.join(OBJECTIVES)}")
    if not (math.isfinite(headroom) and headroom >= 1.0):
        raise OptimisationError(f"force headroom must be a finite number >= 1, got {headroom!r}")
    if catalogue not in CATALOGUES:
        raise OptimisationError(f"unknown catalogue {catalogue!r}: expected one of "
                                f"{', '.join(CATALOGUES)}")
    keys = resolve_keys(vary) if vary else default_keys(objective)
    check_related(objective, keys)
    total = 4 + starts + (catalogue != "none")
    say = progress or (lambda _done, _total, _step: None)
    say(0, total, "the design's gait and sizing")
    gait = design_gait(design)
    coarse = size_hydraulics(design, gait, rate=rate)
    variables_ = variables(design, keys, pairs)
    data = ({pair: problem_data(coarse, allowance, legs) for pair, legs in PAIR_LEGS.items()}
            if pairs == "separate" else problem_data(coarse, allowance))
    problem = build_problem(design, objective, variables_, data, headroom)
    say(1, total, "the problem")
    x, log = solve(problem, starts, seed,
                   lambda k: say(2 + k, total, f"IPOPT start {k + 1} of {starts}"))
    say(2 + starts, total, "recheck")
    values = toml_values(variables_, x)
    candidate = apply_pair_values(design, variables_, x)
    notes = _notes(variables_, objective)
    command = f"quadcrawl optimize --objective {objective}" + (
        " --pairs separate" if pairs == "separate" else "")
    text = design_toml(candidate, command, notes)
    after = _load_text(text, design.source)
    dense = rate * RECHECK_DENSITY
    after_gait = dataclasses.replace(gait)  # same gait: masses, links and plan unchanged
    before_sizing = size_hydraulics(design, gait, rate=dense)
    after_sizing = size_hydraulics(after, after_gait, rate=dense)
    checks = _rechecked(after, after_sizing, allowance, headroom, "the optimised design")
    continuous = None
    if catalogue != "none":
        say(3 + starts, total, "catalogue sizes and their recheck")
        continuous = Continuous(after, after_sizing, checks)
        snapped = snap_pairs(after)
        hind = pair_geometry(after, "hind")[1]
        for name in NAMES:
            for what in ("bore", "rod"):
                notes[f"cylinders.{name}.{what}"] = (
                    "ISO 3320 size (continuous optimum "
                    f"{1e3 * getattr(getattr(after.cylinders, name), what):.2f} mm)")
                for leg in PAIR_LEGS["hind"]:
                    notes[f"legs.{leg}.cylinders.{name}.{what}"] = (
                        "ISO 3320 size (continuous optimum "
                        f"{1e3 * getattr(getattr(hind, name), what):.2f} mm)")
        text = design_toml(snapped, f"{command} --catalogue {catalogue}", notes)
        after = _load_text(text, design.source)
        after_sizing = size_hydraulics(after, after_gait, rate=dense)
        checks = _rechecked(after, after_sizing, allowance, headroom,
                            "the ISO 3320 design (bores and rods snapped to catalogue sizes)",
                            " (give --catalogue none for the continuous optimum)")
    say(total, total, "done")
    varied = tuple(v.label for v in variables_)
    return Optimisation(objective, design, after, text, varied, values, before_sizing,
                        after_sizing, checks, tuple(log), time.perf_counter() - started,
                        catalogue, continuous)


def _rechecked(design: Design, sizing: HydraulicSizing, allowance: float, headroom: float,
               what: str, hint: str = "") -> dict[str, Any]:
    """:func:`recheck`, raising on its first failed finding but ``supply`` (reported).

    Raises:
        OptimisationError: Naming ``what`` failed which check and why.
    """
    checks = recheck(design, sizing, allowance, headroom)
    failed = {k: v for k, v in checks.items() if v is not True
              and k not in ("min_static_margin_m", "supply")}
    if failed:
        name, reason = next(iter(failed.items()))
        raise OptimisationError(f"{what} failed the recheck ({name}): {reason}{hint}")
    return checks


def _toml_start(v: Variable) -> str:
    return f"{math.degrees(v.start):.6g}" if v.is_angle else f"{v.start:.6g}"


def _load_text(text: str, source: str) -> Design:
    """Load a design TOML text through the loader (every check) and the mechanism check."""
    import sys

    from quadcrawl.design.loader import design_from_dict, merge, reference_toml
    from quadcrawl.kinematics.workspace import check_design

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    data = reference_toml()
    where = f"<optimised from {source}>"
    merge(data, tomllib.loads(text), where)
    design = design_from_dict(data, where)
    check_design(design)
    return design
