r"""Body sway: a smooth periodic body offset that keeps the static margin, found with CasADi.

The body's nominal world position is :math:`p(t) = (v t, 0, h)` (see
:mod:`quadcrawl.gait.crawl`); the sway adds a periodic horizontal offset
:math:`s(t)`. Stance feet are fixed in the world, so in world coordinates the support
polygons do not depend on the sway, and the projected centre of mass is

.. math::  c(t_k) = p(t_k) + s(t_k) + o_k,

with :math:`o_k` the centre of mass relative to the body origin at sample :math:`k` (the
body-fixed offset plus the moving legs' contribution, computed with Pinocchio by
:mod:`quadcrawl.stability.design_gait` and passed in as data). The margin constraint at each
sample is then linear: for every edge :math:`i` of the support polygon (inward unit normal
:math:`n_i`, a vertex :math:`a_i`), :math:`n_i \cdot (c(t_k) - a_i) \ge m_{req}`.

:math:`s` is a uniform periodic cubic B-spline with ``knots`` control points per axis: it
is :math:`C^2` by construction and linear in the control points, so the problem is a
quadratic programme, solved with CasADi's ``Opti`` and IPOPT:

.. math::  \min \frac{1}{T}\int_0^T |s|^2 + w \left(\frac{T}{2\pi}\right)^4 |\ddot s|^2\,dt

subject to the margin constraints and a box on the control points (the B-spline's convex
hull keeps the offset inside it) that keeps every foot inside its leg's workspace; the
result is checked with the inverse kinematics afterwards. The curve is handed out as a
:class:`~quadcrawl.gait.bezier.PiecewiseBezier` (one cubic piece per knot span),
the body offset the gait takes (``CrawlGait.body_offset``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import NoSwayError, TrajectoryError, WorkspaceError, raise_if_interrupted
from quadcrawl.gait.bezier import BezierCurve, PiecewiseBezier
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics.frames import body_to_leg
from quadcrawl.kinematics.mirror import LegKinematics
from quadcrawl.stability.support import (
    SupportSchedule,
    edge_distances,
    half_planes,
    inscribed_radius,
)

Array = NDArray[np.float64]

#: Default number of B-spline control points per axis over one period.
DEFAULT_KNOTS = 32
#: Default weight of the acceleration term (dimensionless, see the module docstring).
DEFAULT_ACCELERATION_WEIGHT = 0.1
#: Extra margin [m] the optimiser keeps so the solver's tolerances cannot eat the required one.
DEFAULT_TIGHTENING = 1e-4
#: Largest offset [m] searched for the workspace box.
_SEARCH_LIMIT = 0.5


def _basis_values(u: Array) -> Array:
    """Uniform cubic B-spline blending functions at local times ``u`` in [0, 1], (n, 4)."""
    u2, u3 = u * u, u * u * u
    return np.stack([(1 - u) ** 3, 3 * u3 - 6 * u2 + 4, -3 * u3 + 3 * u2 + 3 * u + 1, u3],
                    axis=-1) / 6


def _basis_first(u: Array) -> Array:
    """First derivatives of the blending functions w.r.t. ``u``, (n, 4)."""
    return np.stack([-3 * (1 - u) ** 2, 9 * u * u - 12 * u, -9 * u * u + 6 * u + 3,
                     3 * u * u], axis=-1) / 6


def _basis_second(u: Array) -> Array:
    """Second derivatives of the blending functions w.r.t. ``u``, (n, 4)."""
    return np.stack([1 - u, 3 * u - 2, -3 * u + 1, u], axis=-1)


def spline_basis(times: ArrayLike, period: float, knots: int, order: int = 0) -> Array:
    """Matrix ``B`` (K, knots) with ``s(t_k) = B @ c`` for the periodic cubic B-spline.

    Span ``j`` (``t / h`` in ``[j, j + 1)``, ``h = period / knots``) blends the control
    points ``j - 1 .. j + 2`` (modulo ``knots``).

    Args:
        times: Times [s].
        period: Period [s].
        knots: Number of control points (>= 4).
        order: 0 for the value, 1 for the first time derivative [1/s], 2 for the second
            [1/s^2].
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    h = period / knots
    x = np.mod(t, period) / h
    span = np.minimum(np.floor(x).astype(int), knots - 1)
    u = x - span
    if order == 0:
        weights = _basis_values(u)
    elif order == 1:
        weights = _basis_first(u) / h
    elif order == 2:
        weights = _basis_second(u) / h**2
    else:
        raise TrajectoryError(f"spline_basis: order must be 0, 1 or 2, got {order!r}")
    matrix = np.zeros((t.size, knots))
    for m in range(4):
        np.add.at(matrix, (np.arange(t.size), (span - 1 + m) % knots), weights[:, m])
    return matrix


def spline_curve(control_points: ArrayLike, period: float, t0: float = 0.0) -> PiecewiseBezier:
    """Convert the periodic cubic B-spline of ``control_points`` (knots, d) to Bezier pieces."""
    c = np.asarray(control_points, dtype=float)
    n = c.shape[0]
    h = period / n
    pieces = []
    for j in range(n):
        p0, p1, p2, p3 = (c[(j - 1 + m) % n] for m in range(4))
        bezier = np.stack([(p0 + 4 * p1 + p2) / 6, (2 * p1 + p2) / 3, (p1 + 2 * p2) / 3,
                           (p1 + 4 * p2 + p3) / 6])
        pieces.append(BezierCurve(bezier, t0 + j * h, t0 + (j + 1) * h))
    return PiecewiseBezier(tuple(pieces))


@dataclass(frozen=True, eq=False)
class Sway:
    """A body-sway trajectory and what the optimiser predicted for it.

    Attributes:
        curve: The body offset (x, y) [m] over one period, periodic and :math:`C^2`.
        control_points: B-spline control points (knots, 2) [m], read-only.
        gait: The input gait with ``body_offset = curve``.
        required_margin: The margin asked for [m].
        predicted_margin: The optimiser's static margin at each schedule sample [m]
            (with the centre-of-mass offsets it was given).
        bounds: Box (x, y) [m] on the offset from the legs' workspace.
        objective: Optimal value of the objective [m^2].
        predicted_stop_margin: With a stop constraint, the optimiser's stop margin at each
            schedule sample [m] (the stop's zero-moment point, see :func:`optimise_sway`);
            else ``None``.
    """

    curve: PiecewiseBezier
    control_points: Array
    gait: CrawlGait
    required_margin: float
    predicted_margin: Array
    bounds: tuple[float, float]
    objective: float
    predicted_stop_margin: Array | None = None

    @property
    def amplitude(self) -> tuple[float, float]:
        """Largest absolute offset along x and y over the cycle [m]."""
        t = np.linspace(self.curve.t0, self.curve.t1, 801)
        values = np.abs(np.asarray(self.curve(t)))
        return float(values[:, 0].max()), float(values[:, 1].max())


def _stance_feet_body(schedule: SupportSchedule) -> Array:
    """Body-frame feet of the nominal (unswayed) body, (K, 4, 3)."""
    gait = replace(schedule.gait, body_offset=None)
    return np.stack([gait.foot(leg, schedule.times, "body")[0] for leg in LEGS], axis=1)


def _reachable(design: Design, feet_body: Array, shift: Array) -> bool:
    try:
        for i, leg in enumerate(LEGS):
            LegKinematics.of(design, leg).ik(body_to_leg(feet_body[:, i] - shift,
                                                         design.hips.of(leg)))
    except WorkspaceError:
        return False
    return True


def _largest(design: Design, feet: Array, axis: int) -> float:
    """Largest symmetric offset [m] along ``axis`` keeping every foot reachable."""
    def ok(b: float) -> bool:
        unit = np.zeros(3)
        unit[axis] = b
        return _reachable(design, feet, unit) and _reachable(design, feet, -unit)

    if not ok(0.0):
        raise TrajectoryError("the gait without sway already leaves the legs' workspace; "
                              "check it with the gait plan first")
    lo, hi = 0.0, _SEARCH_LIMIT
    if ok(hi):
        return hi
    while hi - lo > 1e-3:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def workspace_bounds(design: Design, schedule: SupportSchedule,
                     longitudinal: bool = True) -> tuple[float, float]:
    """Box (x, y) [m] of body offsets for which every foot of ``schedule`` stays reachable.

    Each half-width is found by bisection (1 mm) along its axis, then the box is shrunk
    until its corners are reachable too (strokes included).

    Raises:
        TrajectoryError: The gait is not reachable even without sway.
    """
    feet = _stance_feet_body(schedule)
    bx = _largest(design, feet, 0) if longitudinal else 0.0
    by = _largest(design, feet, 1)
    for _ in range(20):
        corners = [np.array([sx * bx, sy * by, 0.0]) for sx in (-1, 1) for sy in (-1, 1)]
        if all(_reachable(design, feet, c) for c in corners):
            break
        bx, by = 0.9 * bx, 0.9 * by
    return bx, by


def distinct_lengths(a: float, b: float) -> tuple[str, str]:
    """Two lengths [m] as text in mm, with the decimals that tell them apart (at most 4).

    ``(0.2, 0.19996)`` gives ``("200.00 mm", "199.96 mm")``, where three significant
    digits would show 0.2 m twice.
    """
    decimals = next((d for d in range(4) if f"{1e3 * a:.{d}f}" != f"{1e3 * b:.{d}f}"), 4)
    return f"{1e3 * a:.{decimals}f} mm", f"{1e3 * b:.{decimals}f} mm"


def _edges_at(schedule: SupportSchedule, k: int) -> tuple[Array, Array]:
    """Inward normals (m, 2) and offsets (m,) with ``n . c - d >= margin`` inside."""
    polygon = schedule.polygon(k)
    if polygon.shape[0] < 3:
        raise TrajectoryError(f"at t = {schedule.times[k]:.4f} s fewer than three feet support "
                              "the robot: no body position is statically stable")
    return half_planes(polygon)


def _three_foot_check(schedule: SupportSchedule, required: float, tightening: float) -> None:
    """Raise if a three-foot support cannot hold the required margin anywhere."""
    worst = None
    for event in schedule.events:
        radius = inscribed_radius(schedule.polygon(event.index))
        if worst is None or radius < worst[0]:
            worst = (radius, event)
    if worst is not None and worst[0] < required + tightening:
        radius, event = worst
        need, have = distinct_lengths(required, radius)
        raise NoSwayError(
            f"no body sway can keep a static margin of {need}: the support triangle "
            f"while {event.leg} swings has an inscribed radius of only {have}, the "
            "largest margin any centre of mass position can have on it (lower "
            "stability.required_margin or widen the stance, e.g. gait.foot_y)")


def _instant_check(schedule: SupportSchedule, base: Array, bounds: tuple[float, float],
                   required: float, tightening: float) -> None:
    """Raise if, at some sample, no offset inside the workspace box reaches the margin."""
    from scipy.optimize import linprog

    bx, by = bounds
    for k in range(schedule.times.size):
        normal, offset = _edges_at(schedule, k)
        # maximise r: normal . (base + s) - offset >= r, |s| <= bounds
        a_ub = np.hstack([-normal, np.ones((normal.shape[0], 1))])
        b_ub = normal @ base[k] - offset
        result = linprog([0.0, 0.0, -1.0], A_ub=a_ub, b_ub=b_ub,
                         bounds=[(-bx, bx), (-by, by), (None, None)])
        if result.success and result.x[2] < required + tightening:
            legs = ", ".join(LEGS[i] for i in schedule.stance_indices(k))
            need, have = distinct_lengths(required, float(result.x[2]))
            raise NoSwayError(
                f"no body sway can keep a static margin of {need}: at t = "
                f"{schedule.times[k]:.4f} s (feet {legs} on the ground) the legs' workspace "
                f"limits the offset to +-{bx:.3g} m along x and +-{by:.3g} m along y, which "
                f"allows a margin of at most {have}")


def _quadrature(period: float, knots: int) -> tuple[Array, Array]:
    t = np.linspace(0.0, period, 32 * knots, endpoint=False)
    return spline_basis(t, period, knots), spline_basis(t, period, knots, order=2)


@dataclass(frozen=True)
class _Constraints:
    """All margin constraints ``a_x cx + a_y cy >= rhs``, one row per (sample, edge)."""

    sample: NDArray[np.intp]
    a_x: Array
    a_y: Array
    rhs: Array


def _constraints(schedule: SupportSchedule, base: Array, required: float, knots: int,
                 levers: Array | None, leads: Array | None = None) -> _Constraints:
    basis = spline_basis(schedule.times, schedule.gait.period, knots)
    if levers is not None:  # the cart-table ZMP: s - lever * s''
        basis = basis - levers[:, None] * spline_basis(schedule.times, schedule.gait.period,
                                                       knots, order=2)
    if leads is not None:  # the stop's ZMP: s + lead * s'
        basis = basis + leads[:, None] * spline_basis(schedule.times, schedule.gait.period,
                                                      knots, order=1)
    samples, a_x, a_y, rhs = [], [], [], []
    for k in range(schedule.times.size):
        normal, offset = _edges_at(schedule, k)
        samples += [k] * normal.shape[0]
        a_x.append(normal[:, :1] * basis[k])
        a_y.append(normal[:, 1:] * basis[k])
        rhs.append(required + offset - normal @ base[k])
    return _Constraints(np.array(samples), np.vstack(a_x), np.vstack(a_y), np.concatenate(rhs))


def _qp(gram: Array, rows: _Constraints, keep: NDArray[np.bool_], knots: int,
        longitudinal: bool, bounds: tuple[float, float]) -> tuple[Array, float] | str:
    """Solve the QP on the rows ``keep``; return (control points, objective) or IPOPT's status."""
    opti = casadi.Opti()
    cy = opti.variable(knots)
    cx = opti.variable(knots) if longitudinal else casadi.DM.zeros(knots)
    objective = casadi.bilin(gram, cy, cy)
    if longitudinal:
        objective = objective + casadi.bilin(gram, cx, cx)
        opti.subject_to(opti.bounded(-bounds[0], cx, bounds[0]))
    opti.subject_to(opti.bounded(-bounds[1], cy, bounds[1]))
    opti.minimize(objective)
    opti.subject_to(casadi.mtimes(rows.a_x[keep], cx) + casadi.mtimes(rows.a_y[keep], cy)
                    >= rows.rhs[keep])
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "sb": "yes", "tol": 1e-9, "constr_viol_tol": 1e-9,
                 "hessian_constant": "yes", "jac_c_constant": "yes", "jac_d_constant": "yes"})
    try:
        solution = opti.solve()
    except RuntimeError as error:
        status = str(opti.stats().get("return_status", error))
        raise_if_interrupted(status)
        return status
    raise_if_interrupted()
    x = np.asarray(solution.value(cx)).reshape(-1) if longitudinal else np.zeros(knots)
    points = np.stack([x, np.asarray(solution.value(cy)).reshape(-1)], axis=1)
    return points, float(solution.value(objective))


def _solve(schedule: SupportSchedule, base: Array, required: float, knots: int,
           longitudinal: bool, bounds: tuple[float, float], weight: float,
           levers: Array | None, stop: tuple[Array, Array] | None = None
           ) -> tuple[Array, float] | str:
    """Solve the QP by constraint generation; return (points, objective) or IPOPT's status.

    The QP is convex, so solving it on a subset of the rows (the events and every fourth
    sample), adding the rows the solution violates and solving again ends at the
    optimum of the full problem, with far smaller KKT systems for IPOPT.
    """
    period = schedule.gait.period
    value, second = _quadrature(period, knots)
    scale = weight * (period / (2 * np.pi)) ** 4
    gram = (value.T @ value + scale * second.T @ second) / value.shape[0]
    rows = _constraints(schedule, base, required, knots, levers)
    if stop is not None:  # the stop's rows, numbered after the static ones
        more = _constraints(schedule, stop[0], required, knots, None, stop[1])
        rows = _Constraints(np.concatenate([rows.sample, more.sample + schedule.times.size]),
                            np.vstack([rows.a_x, more.a_x]), np.vstack([rows.a_y, more.a_y]),
                            np.concatenate([rows.rhs, more.rhs]))
    seeds = {e.index for e in schedule.events} | set(range(0, schedule.times.size, 4))
    seeds |= {k + schedule.times.size for k in seeds} if stop is not None else set()
    keep = np.isin(rows.sample, sorted(seeds))
    for _ in range(50):
        result = _qp(gram, rows, keep, knots, longitudinal, bounds)
        if isinstance(result, str):
            return result
        points = result[0]
        slack = rows.a_x @ points[:, 0] + rows.a_y @ points[:, 1] - rows.rhs
        violated = slack < -1e-10
        if not violated[~keep].any():
            return result
        keep |= np.isin(rows.sample, np.unique(rows.sample[violated]))
    return "constraint generation did not converge"


def _predicted(schedule: SupportSchedule, com_xy: Array) -> Array:
    return np.array([float(edge_distances(schedule.polygon(k), com_xy[k]).min())
                     for k in range(schedule.times.size)])


def _com_offsets(values: ArrayLike, count: int) -> Array:
    offsets = np.asarray(values, dtype=float)
    if offsets.ndim == 1:
        offsets = np.broadcast_to(offsets[:2], (count, 2))
    if offsets.shape[0] != count or offsets.shape[1] < 2 or not np.isfinite(offsets).all():
        raise TrajectoryError(f"centre-of-mass offsets must be finite, shape (2,) or ({count}, "
                              f"2) [m], got shape {np.shape(values)}")
    return np.array(offsets[:, :2])


def _stop_check(design: Design, schedule: SupportSchedule, base: Array, required: float,
                tightening: float, knots: int, longitudinal: bool,
                bounds: tuple[float, float], weight: float, levers: Array | None,
                status: str) -> None:
    """Raise NoSwayError naming the stop when the plain sway (without it) exists."""
    if isinstance(_solve(schedule, base, required + tightening, knots, longitudinal, bounds,
                         weight, levers), str):
        return  # the plain sway fails too: its own diagnosis
    raise NoSwayError(
        f"no smooth periodic body sway ({knots} control points per axis"
        f"{'' if longitudinal else ', lateral only'}) keeps the zero-moment point of a stop "
        f"in {design.stability.braking_time:g} s (stability.braking_time_s) "
        f"{required:.4g} m inside the feet that stay (IPOPT: {status}), although the plain "
        "sway keeps the static margin: the stop is what cannot be kept; lengthen "
        "stability.braking_time_s (a gentler stop) or set stability.stoppable = false")


def optimise_sway(design: Design, schedule: SupportSchedule, com_offsets: ArrayLike,
                  required_margin: float | None = None, *, knots: int = DEFAULT_KNOTS,
                  longitudinal: bool = True,
                  acceleration_weight: float = DEFAULT_ACCELERATION_WEIGHT,
                  tightening: float = DEFAULT_TIGHTENING,
                  bounds: tuple[float, float] | None = None,
                  zmp_levers: ArrayLike | None = None,
                  stop: tuple[ArrayLike, ArrayLike] | None = None) -> Sway:
    r"""Find the smallest smooth periodic body sway that keeps the static margin.

    Args:
        design: The robot (leg workspace, strokes).
        schedule: Support schedule of the gait over one period (its samples are the
            constraint instants; world feet do not depend on the sway).
        com_offsets: Centre of mass relative to the body origin, world axes (x, y) [m]:
            one (2,) or one per sample (K, 2).
        required_margin: Static margin to keep [m]; ``None``: the design's
            ``stability.required_margin``.
        knots: B-spline control points per axis (>= 4).
        longitudinal: Also sway along x (otherwise lateral only).
        acceleration_weight: Weight :math:`w` of the acceleration term.
        tightening: Extra margin [m] imposed on top of the required one.
        bounds: Box (x, y) [m] on the offset; ``None``: :func:`workspace_bounds`.
        zmp_levers: Per sample :math:`\lambda_k = c_z / (g + \ddot c_z)` [s^2]: constrain
            the cart-table ZMP :math:`c - \lambda \ddot c` instead of the centre of mass;
            ``com_offsets`` are then the ZMP offsets of everything but the sway.
        stop: ``(offsets, leads)``: also keep the margin for the zero-moment point of a
            braking stop, :math:`c + \kappa \dot c` with the lead
            :math:`\kappa_k = (c_z / g) / T_b` [s] (a stop from the speed
            :math:`\dot c` to rest in the braking time :math:`T_b` decelerates by
            :math:`\dot c / T_b`, and the cart-table ZMP leads the centre of mass by the
            lever times that), on the support polygon of the sample (the feet that stay:
            a held gait lifts no foot). ``offsets`` (K, 2) [m] are that point's offset
            from the body origin without the sway's own :math:`s + \kappa \dot s`,
            ``leads`` (K,) [s].

    Raises:
        TrajectoryError: No such sway exists; the message says why (a support triangle
            too small, the workspace, or the transitions between triangles).
    """
    required = design.stability.required_margin if required_margin is None else required_margin
    if not np.isfinite(required) or required < 0:
        raise TrajectoryError(f"required margin must be a finite value >= 0 m, got {required!r}")
    if int(knots) != knots or knots < 4:
        raise TrajectoryError(f"knots must be an integer >= 4, got {knots!r}")
    gait = replace(schedule.gait, body_offset=None)
    offsets = _com_offsets(com_offsets, schedule.times.size)
    levers = None
    if zmp_levers is not None:
        levers = np.asarray(zmp_levers, dtype=float).reshape(-1)
        if levers.shape != (schedule.times.size,) or not np.isfinite(levers).all():
            raise TrajectoryError(f"zmp_levers must be {schedule.times.size} finite values "
                                  f"[s^2], got shape {np.shape(zmp_levers)}")
    nominal = gait.body(schedule.times)[0][:, :2]
    base = nominal + offsets
    stopping = None
    if stop is not None:
        leads = np.asarray(stop[1], dtype=float).reshape(-1)
        if leads.shape != (schedule.times.size,) or not np.isfinite(leads).all():
            raise TrajectoryError(f"the stop's leads must be {schedule.times.size} finite "
                                  f"values [s], got shape {np.shape(stop[1])}")
        stopping = (nominal + _com_offsets(stop[0], schedule.times.size), leads)
    _three_foot_check(schedule, required, tightening)
    box = workspace_bounds(design, schedule, longitudinal) if bounds is None else bounds
    for _ in range(4):
        result = _solve(schedule, base, required + tightening, int(knots), longitudinal, box,
                        acceleration_weight, levers, stopping)
        if isinstance(result, str):
            if stopping is not None:
                _stop_check(design, schedule, base, required, tightening, int(knots),
                            longitudinal, box, acceleration_weight, levers, result)
            _instant_check(schedule, base, box, required, tightening)
            raise NoSwayError(
                f"no smooth periodic body sway ({knots} control points per axis"
                f"{'' if longitudinal else ', lateral only'}) keeps a static margin of "
                f"{required:.4g} m (IPOPT: {result}), although every instant on its own "
                "allows it: the centre of mass cannot move between consecutive support "
                "triangles within the four-foot phases; raise the duty factor, allow "
                "longitudinal sway, add knots or lower stability.required_margin")
        points, objective = result
        curve = spline_curve(points, gait.period)
        swayed = replace(gait, body_offset=curve)
        feet = np.stack([swayed.foot(leg, schedule.times, "body")[0] for leg in LEGS], axis=1)
        if _reachable(design, feet, np.zeros(3)):
            break
        box = (0.8 * box[0], 0.8 * box[1])
    else:
        raise TrajectoryError("the body sway leaves the legs' workspace even after shrinking "
                              f"its bounds to +-{box[0]:.3g} m, +-{box[1]:.3g} m")
    phase = np.mod(schedule.times, gait.period)
    shift = np.asarray(curve(phase))
    if levers is not None:
        shift = shift - levers[:, None] * np.asarray(curve.derivative(2)(phase))
    predicted = _predicted(schedule, base + shift)
    stop_margin = None
    if stopping is not None:
        lead_shift = np.asarray(curve(phase)) + stopping[1][:, None] * np.asarray(
            curve.derivative(1)(phase))
        stop_margin = _predicted(schedule, stopping[0] + lead_shift)
        stop_margin.flags.writeable = False
    points.flags.writeable = False
    predicted.flags.writeable = False
    return Sway(curve, points, swayed, float(required), predicted, (float(box[0]),
                float(box[1])), objective, stop_margin)

