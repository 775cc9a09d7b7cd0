r"""The Force-Posture Feedback Compensation controller (paper section 4) as one pure step.

:func:`fpfc_step` maps ``(state, inputs)`` to ``(new_state, outputs)`` for one control
tick and all four legs. It is written once over a
:class:`~quadcrawl.mathbackend.backend.MathBackend`: with NumPy it is the reference
implementation (:class:`FpfcController`, batched over any leading axes), with CasADi it
is the SX graph exported to C (:func:`fpfc_function`). Every vector is flat and of fixed
size (:data:`STATE_NAMES`, :data:`INPUT_NAMES`, :data:`OUTPUT_NAMES`), so the C step
takes the state in and gives it out, without allocation; on the Python side the slices
are named (:class:`FpfcState`, :class:`FpfcInputs`, :class:`FpfcOutputs`).

The step is written as named stages. **The paper** (section 4) comes first:

* :func:`paper_attitude`, the attitude law of eqs 37-44 (:mod:`quadcrawl.control.attitude`,
  mode ``design.fpfc.mode``), with the switch ``use_attitude``;
* :func:`paper_contact`, per leg, the obstacle and hole subcases with the switch
  ``use_contact``: a force late in the swing latches the ground where the foot touched
  (the measured foot of eqs 15-25, corrected by the measured tilt); no force when the
  swing has ended extends the foot at ``hole_speed`` until it touches, at most
  ``hole_depth``; lift-off clears the latch. The swing aims ``touchdown_depth`` below
  the ground and leaves the ground it stood on through the swing profile of eq 31;
* :func:`paper_height`, per leg, the foot height these give; the nominal plan
  (:func:`~quadcrawl.gait.crawl.foot_body`) and the leg IK (eqs 1-14, :func:`_cylinders`).

Then **one function per extension** beyond the paper, each switched by its name in
``design.fpfc.extensions`` (:data:`~quadcrawl.design.design.FPFC_EXTENSIONS`, default
:data:`~quadcrawl.design.design.FPFC_DEFAULT_EXTENSIONS`, all but ``load_sharing`` and
``slip_reflex``;
``extensions = []`` runs the paper alone). The switch acts when the expression is built,
so a step without an extension has no trace of it (in the generated C neither):

======================  ==============================================================
``levelling``           :func:`levelling`: an integral of roll and pitch through the law
``events``              :func:`event_timing`: lift-offs wait for support (gait time state)
``deadlines``           :func:`deadline_events`: the body waits for a late landing
``body_height``         :func:`follow_body_height`: the body follows the feet's ground
``expected_ground``     :func:`expected_ground_of`: a swing aims at the other feet's ground
``diagonal_balance``    :func:`balance_diagonals`: four feet down, the twist is removed
``load_sharing``        :func:`share_loads`: four feet down, each foot's load to its share
``lost_ground``         :func:`lost_ground`: an unloaded stance foot seeks the ground
``snag_climb``          :func:`snag_climb`: a swing foot held by a face climbs over it
``edge_reflex``         :func:`edge_reflex`: a late-swing force on a trailing foot is a face's
``slip_reflex``         :func:`slip_reflex`: a stance foot slides or is lost: set down, hold
``soft_swing``          :func:`soft_swing`: a swinging leg uses part of its force
======================  ==============================================================

Two guards are no extension and always run (:mod:`quadcrawl.control.guard`): a bad input
holds the state (``fault``), and the attitude changes are bounded by the strokes. Targets
beyond the leg's reach are pulled back and commands clamped to the strokes, so no NaN
leaves the step; a clamped cylinder gets rate 0.

The rates are the feed-forward of the plan and of the contact logic; the attitude
changes are steps (the law is proportional to the measured angles) and add no rate.

Heights: ``ground`` values are the ground under a foot relative to the nominal ground,
positive up [m], in the level (yaw-only) frame of the body centre.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.control.attitude import derived_lengths
from quadcrawl.control.crawl_events import (
    EVENT_STATE,
    advance_gait,
    landed,
    level_xy,
    liftoff_permissions,
    stalled_too_long,
    touchdown_deadlines,
)
from quadcrawl.control.guard import bounded_changes, leg_travel, sanitised
from quadcrawl.control.parameters import ALPHA_MIN, FLAG_ON, FpfcModel, FpfcSettings, Reflexes
from quadcrawl.control.terrain_following import body_height, diagonal_balance, expected_ground
from quadcrawl.design.design import FPFC_EXTENSIONS, LEGS, Design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.gait.crawl import CrawlGait, body_sway, foot_body, phase
from quadcrawl.gait.swing import swing_x
from quadcrawl.kinematics.equations import CYLINDERS, FOOT, FORWARD, INVERSE, evaluate
from quadcrawl.kinematics.frames import axes_body_to_leg
from quadcrawl.mathbackend.backend import CASADI, NUMPY, MathBackend
from quadcrawl.mathbackend.operations import (
    Dual,
    both,
    clip,
    dual_backend,
    either,
    flag,
    larger,
    negation,
    select,
    smaller,
)

__all__ = [
    "ALPHA_MIN",
    "DESCRIPTIONS",
    "EXTENSION_STAGES",
    "FLAG_ON",
    "INPUT_NAMES",
    "LEG_STATE",
    "LEVEL_STATE",
    "OUTPUT_NAMES",
    "STATE_NAMES",
    "FpfcController",
    "FpfcInputs",
    "FpfcModel",
    "FpfcOutputs",
    "FpfcSettings",
    "FpfcState",
    "LegState",
    "Reflexes",
    "Terrain",
    "describe",
    "force_scales",
    "fpfc_function",
    "fpfc_step",
    "initial_state",
    "initial_state_function",
    "pack_inputs",
    "unpack_outputs",
]

Array = NDArray[np.float64]


class LegState(NamedTuple):
    """One leg's state entries (units in :data:`DESCRIPTIONS`)."""

    touched: Any
    ground: Any
    liftoff_ground: Any
    hole: Any
    unloaded: Any
    climb: Any
    hold: Any
    swing: Any


#: Per-leg state entries: touched (flag), ground [m], liftoff_ground [m], hole [m],
#: unloaded [s], climb [m], hold [m], swing (flag of the previous tick).
LEG_STATE: tuple[str, ...] = LegState._fields
#: Body state entries after the legs: the levelling integrals of roll and pitch [rad].
LEVEL_STATE: tuple[str, ...] = ("level_roll", "level_pitch")
#: The state vector: the previous tick's time, :data:`LEG_STATE` per leg, then
#: :data:`LEVEL_STATE`, the event timing's
#: :data:`~quadcrawl.control.crawl_events.EVENT_STATE` and the body height offset.
STATE_NAMES: tuple[str, ...] = (
    "t_prev", *(f"{leg}_{name}" for leg in LEGS for name in LEG_STATE), *LEVEL_STATE,
    *EVENT_STATE, "body_height")
#: The input vector: time, roll, pitch, the four foot forces, the twelve measured cylinder
#: lengths (leg by leg, up/dn/sw) and the two switches.
INPUT_NAMES: tuple[str, ...] = (
    "t", "roll", "pitch", *(f"{leg}_force" for leg in LEGS),
    *(f"{leg}_{cy}" for leg in LEGS for cy in CYLINDERS), "use_contact", "use_attitude")
#: The output vector: the twelve commands and their rates, the attitude flag, the four
#: length changes, the four legs' force scales, the gait time, the stall flags and the
#: input fault flag.
OUTPUT_NAMES: tuple[str, ...] = (
    *(f"{leg}_{cy}_cmd" for leg in LEGS for cy in CYLINDERS),
    *(f"{leg}_{cy}_rate" for leg in LEGS for cy in CYLINDERS),
    "attitude_active", *(f"{leg}_dl" for leg in LEGS),
    *(f"{leg}_force_scale" for leg in LEGS), "gait_time", "stalled", "stall_timeout", "fault")

#: Unit and meaning of every entry, by the name's suffix (or whole name).
DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "t_prev": ("s", "time of the previous tick"),
    "touched": ("flag", "1 once the foot has touched down since its lift-off"),
    "ground": ("m", "latched ground under the foot, above the nominal ground (level frame)"),
    "liftoff_ground": ("m", "ground the foot left at its last lift-off"),
    "hole": ("m", "extra extension while searching for the ground after the swing"),
    "unloaded": ("s", "time a touched-down stance foot has carried no load"),
    "climb": ("m", "extra lift of a swing foot that met an obstacle while rising"),
    "hold": ("m", "forward motion a snagged swing foot has held back (before its fade-out)"),
    "swing": ("flag", "1 if the leg was swinging at the previous tick"),
    "level_roll": ("rad", "levelling integral of the measured roll"),
    "level_pitch": ("rad", "levelling integral of the measured pitch"),
    "gait_t": ("s", "gait time: where in its plan the gait is (the clock time with "
               "gait.timing = clock)"),
    "gait_rate": ("1", "rate of the gait time (1: as planned, 0: held)"),
    "stall": ("s", "how long the gait phase has been held back"),
    "body_height": ("m", "body height offset following the feet's mean ground (low-pass)"),
    "gait_time": ("s", "gait time the plan is read at this tick"),
    "stalled": ("flag", "1 while a lift-off is not yet allowed and the gait slows or holds"),
    "stall_timeout": ("flag", "1 while the hold is longer than design.fpfc.stall_timeout_s"),
    "t": ("s", "time since the start of the gait"),
    "roll": ("rad", "measured body roll, REP-103 (positive: left side up)"),
    "pitch": ("rad", "measured body pitch, REP-103 (positive: nose down)"),
    "force": ("N", "measured foot normal force"),
    "cy_up": ("m", "measured length of the up cylinder"),
    "cy_dn": ("m", "measured length of the down cylinder"),
    "cy_sw": ("m", "measured length of the swing (abduction) cylinder"),
    "use_contact": ("flag", "1: obstacle and hole handling on"),
    "use_attitude": ("flag", "1: attitude law (eqs 37-44) on"),
    "cmd": ("m", "cylinder length command"),
    "rate": ("m/s", "cylinder speed feed-forward"),
    "attitude_active": ("flag", "1 while the attitude law acts"),
    "dl": ("m", "leg-length change of the attitude law (positive: longer)"),
    "force_scale": ("fraction", "share of the cylinders' force limits the leg may use "
                    "(design.hydraulics.swing_force_fraction in swing, 1 in stance)"),
    "fault": ("flag", "1: an input was non-finite or out of range; the state was held and "
              "the rates are 0"),
}

#: Smallest value of ``1 - blend`` (the share of the swing profile still to come) that the
#: held-back motion of a snagged foot is divided by, so the hold stays finite when a snag
#: comes at the very end of the profile [fraction].
HOLD_FADE_FLOOR = 0.05
#: Added to the squared size of the twist :math:`n \cdot n` [m^4] (``load_sharing``), so
#: the load law stays finite on feet in a line (the reference's feet give about 0.3 m^4).
TWIST_FLOOR = 1.0e-12
#: The unit swing of eq 31 (start 0, length 1, duration 1 [normalised]) whose profile
#: blends the contact offsets in and out over a swing.
_UNIT_SWING = (0.0, 1.0, 1.0)


def describe(name: str) -> tuple[str, str]:
    """Return the unit and meaning of a state, input or output entry."""
    if name in DESCRIPTIONS:
        return DESCRIPTIONS[name]
    for suffix in sorted(DESCRIPTIONS, key=len, reverse=True):
        if name.endswith("_" + suffix):
            return DESCRIPTIONS[suffix]
    raise KeyError(name)



# --- Named slices of the flat vectors -------------------------------------------------


@dataclass(frozen=True)
class FpfcState:
    """The state vector by name (entries of :data:`STATE_NAMES`; units in :data:`DESCRIPTIONS`).

    Attributes:
        t_prev: Time of the previous tick [s].
        legs: Per leg, its :class:`LegState`.
        level: The levelling integrals of roll and pitch [rad] (:data:`LEVEL_STATE`).
        gait_t: Gait time [s].
        gait_rate: Rate of the gait time.
        stall: How long the gait phase has been held [s].
        body_height: Body height offset [m].
    """

    t_prev: Any
    legs: dict[str, LegState]
    level: tuple[Any, Any]
    gait_t: Any
    gait_rate: Any
    stall: Any
    body_height: Any

    @classmethod
    def of(cls, entries: Sequence[Any]) -> FpfcState:
        """Name the entries of a flat state vector (in the order of :data:`STATE_NAMES`)."""
        by = dict(zip(STATE_NAMES, entries, strict=True))
        return cls(by["t_prev"],
                   {leg: LegState(*(by[f"{leg}_{name}"] for name in LEG_STATE)) for leg in LEGS},
                   (by["level_roll"], by["level_pitch"]), by["gait_t"], by["gait_rate"],
                   by["stall"], by["body_height"])

    def entries(self) -> list[Any]:
        """The flat state vector, in the order of :data:`STATE_NAMES`."""
        by = {"t_prev": self.t_prev, "level_roll": self.level[0], "level_pitch": self.level[1],
              "gait_t": self.gait_t, "gait_rate": self.gait_rate, "stall": self.stall,
              "body_height": self.body_height}
        for leg, entries in self.legs.items():
            by.update({f"{leg}_{name}": value for name, value in entries._asdict().items()})
        return [by[name] for name in STATE_NAMES]


@dataclass(frozen=True)
class FpfcInputs:
    """The input vector by name (entries of :data:`INPUT_NAMES`).

    Attributes:
        t: Time [s].
        roll: Body roll [rad] (REP-103).
        pitch: Body pitch [rad] (REP-103).
        force: Per leg, the measured foot normal force [N].
        lengths: Per leg, the measured cylinder lengths (up, dn, sw) [m].
        use_contact: Switch (flag): obstacle and hole handling.
        use_attitude: Switch (flag): attitude law.
    """

    t: Any
    roll: Any
    pitch: Any
    force: dict[str, Any]
    lengths: dict[str, tuple[Any, Any, Any]]
    use_contact: Any
    use_attitude: Any

    @classmethod
    def of(cls, by: dict[str, Any]) -> FpfcInputs:
        """Name the entries of an input vector given by :data:`INPUT_NAMES` name."""
        return cls(by["t"], by["roll"], by["pitch"], {leg: by[f"{leg}_force"] for leg in LEGS},
                   {leg: tuple(by[f"{leg}_{cy}"] for cy in CYLINDERS)  # type: ignore[misc]
                    for leg in LEGS}, by["use_contact"], by["use_attitude"])


@dataclass(frozen=True)
class FpfcOutputs:
    """The output vector by name (entries of :data:`OUTPUT_NAMES`).

    Attributes:
        commands: Per leg, the cylinder length commands (up, dn, sw) [m].
        rates: Per leg, their rates [m/s].
        attitude_active: Flag: the attitude law acts.
        dl: Per leg, the attitude law's length change [m].
        force_scale: Per leg, the share of the cylinders' force limits it may use.
        gait_time: Gait time the plan was read at [s].
        stalled: Flag: a lift-off is not yet allowed and the gait slows or holds.
        stall_timeout: Flag: the hold is longer than ``design.fpfc.stall_timeout_s``.
        fault: Flag: an input was bad; the state was held.
    """

    commands: dict[str, list[Any]]
    rates: dict[str, list[Any]]
    attitude_active: Any
    dl: dict[str, Any]
    force_scale: dict[str, Any]
    gait_time: Any
    stalled: Any
    stall_timeout: Any
    fault: Any

    def entries(self) -> list[Any]:
        """The flat output vector, in the order of :data:`OUTPUT_NAMES`."""
        by = {"attitude_active": self.attitude_active, "gait_time": self.gait_time,
              "stalled": self.stalled, "stall_timeout": self.stall_timeout, "fault": self.fault}
        for leg in LEGS:
            for k, cy in enumerate(CYLINDERS):
                by[f"{leg}_{cy}_cmd"] = self.commands[leg][k]
                by[f"{leg}_{cy}_rate"] = self.rates[leg][k]
            by[f"{leg}_dl"] = self.dl[leg]
            by[f"{leg}_force_scale"] = self.force_scale[leg]
        return [by[name] for name in OUTPUT_NAMES]


class Terrain(NamedTuple):
    """The step's estimate of the terrain under one leg; ``None``: that extension is off.

    Its fields:

    * ``body``: body height offset [m] (``body_height``; every target moves down by it);
    * ``body_rate``: its rate [m/s];
    * ``expected``: ground expected under the leg's foothold [m] (``expected_ground``; the
      swing aims at it and the hole search goes below it; off: the nominal ground);
    * ``balance``: ground rate of the diagonal balance [m/s] (``diagonal_balance``);
    * ``share``: ground rate of the load sharing [m/s] (``load_sharing``).
    """

    body: Any = None
    body_rate: Any = None
    expected: Any = None
    balance: Any = None
    share: Any = None


class GaitClock(NamedTuple):
    """Where the plan is read this tick.

    Attributes:
        time: The gait time [s].
        rate: Its rate (1: as planned, 0: held).
        stall: How long the phase has been held [s].
        holding: Flag: a lift-off not yet allowed holds the phase back.
    """

    time: Any
    rate: Any
    stall: Any
    holding: Any


class Contact(NamedTuple):
    """One leg's contact state after this tick (:func:`paper_contact` and its extensions).

    ``seeking``, ``snag`` and ``edge`` (``edge_reflex``) are flags of this tick;
    ``drop`` [m] and ``drop_rate``
    [m/s] are the set-down of :func:`slip_reflex` (``None``: off); the others are the new
    :class:`LegState` entries (the swing flag apart).
    """

    touched: Any
    seeking: Any
    unloaded: Any
    climb: Any
    hold: Any
    snag: Any
    ground: Any
    liftoff_ground: Any
    hole: Any
    drop: Any = None
    drop_rate: Any = None
    edge: Any = None


class Reflex(NamedTuple):
    """What :func:`edge_reflex` and :func:`slip_reflex` read in one leg's contact logic.

    Attributes:
        foot: The measured foot, body frame [m] (:func:`_measured_foot`, once per tick).
        planned_x: The plan's foot x at this tick, body frame [m].
        down: Flag: the leg sets down (``slip_reflex``; ``None``: off).
    """

    foot: tuple[Any, Any, Any]
    planned_x: Any
    down: Any


# --- The step, over a math backend ----------------------------------------------------


def _plus(value: Any, term: Any) -> Any:
    """``value + term``, or ``value`` when the term's extension is off (``None``)."""
    return value if term is None else value + term


def _minus(value: Any, term: Any) -> Any:
    """``value - term``, or ``value`` when the term's extension is off (``None``)."""
    return value if term is None else value - term


def _blend(progress: Any) -> tuple[Any, Any]:
    """Evaluate the swing profile of eq 31 on [0, 1] (0 to 1 at rest at both ends) and its slope."""
    c = [float(v) for v in swing_x(*_UNIT_SWING).power_coefficients()]
    value: Any = c[-1]
    for k in range(len(c) - 2, -1, -1):
        value = value * progress + c[k]
    d = [k * c[k] for k in range(1, len(c))]
    slope: Any = d[-1]
    for k in range(len(d) - 2, -1, -1):
        slope = slope * progress + d[k]
    return value, slope


def _level_height(point: Sequence[Any], trig: tuple[Any, Any, Any, Any]) -> Any:
    """Height of a body-frame point in the level frame: row 3 of ``R_y(pitch) R_x(roll)``."""
    sr, cr, sp, cp = trig
    return -sp * point[0] + cp * sr * point[1] + cp * cr * point[2]


def _measured_foot(m: MathBackend, model: FpfcModel, leg: str,
                   lengths: Sequence[Any]) -> tuple[Any, Any, Any]:
    """Measured foot tip in the body frame [m] (the leg's eqs 15-25 on its clamped lengths)."""
    strokes = model.cylinders_of(leg).as_tuple()
    clamped = {name: clip(m, value, c.min, c.max)
               for name, value, c in zip(CYLINDERS, lengths, strokes, strict=True)}
    values = evaluate(FORWARD, m, {**model.leg_of(leg).as_dict(), **clamped})
    body = axes_body_to_leg(model.mirror_of(leg).axes([values[n] for n in FOOT]))
    hip = model.gait.hip(leg)
    return (body[0] + hip[0], body[1] + hip[1], body[2] + hip[2])


def _measured_feet(m: MathBackend, model: FpfcModel, inputs: FpfcInputs,
                   trig: tuple[Any, Any, Any, Any]) -> dict[str, tuple[Any, Any]]:
    """The four measured feet, levelled by the measured tilt: (x, y) [m] per leg."""
    return {leg: level_xy(_measured_foot(m, model, leg, inputs.lengths[leg]), trig)
            for leg in LEGS}


def _cylinders(m: MathBackend, model: FpfcModel, leg: str, position: Sequence[Any],
               velocity: Sequence[Any]) -> tuple[list[Any], list[Any]]:
    """Length commands [m] and rates [m/s] for a body-frame foot target and velocity.

    The leg IK (eqs 1-14) on dual numbers: the commands and their rates (the IK Jacobian
    times the foot velocity) in one pass, of the leg's own geometry at its mirrored point
    (:class:`~quadcrawl.kinematics.frames.Mirror`). A target beyond the leg's reach
    (:meth:`FpfcModel.reach_of`) is pulled back, commands are clamped to the leg's strokes,
    a clamped cylinder gets rate 0.
    """
    hip, mirror, reach = model.gait.hip(leg), model.mirror_of(leg), model.reach_of(leg)
    p = mirror.axes(axes_body_to_leg([c - h for c, h in zip(position, hip, strict=True)]))
    v = mirror.axes(axes_body_to_leg(velocity))
    radius = m.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    far = flag(m, radius > reach)
    scale = select(m, far, reach / radius, 1.0)
    dm = dual_backend(m)
    known = {name: Dual(p[k] * scale, select(m, far, 0.0 * v[k], v[k]))
             for k, name in enumerate(FOOT)}
    values = evaluate(INVERSE, dm, {**model.leg_of(leg).as_dict(), **known})
    commands, rates = [], []
    for name, c in zip(CYLINDERS, model.cylinders_of(leg).as_tuple(), strict=True):
        length = values[name]
        outside = either(flag(m, length.value < c.min), flag(m, length.value > c.max))
        commands.append(clip(m, length.value, c.min, c.max))
        rates.append(select(m, outside, 0.0 * length.tangent, length.tangent))
    return commands, rates


# --- The paper: the attitude law and the contact subcases ------------------------------


def paper_attitude(m: MathBackend, model: FpfcModel, roll: Any, pitch: Any,
                   use_attitude: Any) -> tuple[Any, tuple[Any, ...]]:
    r"""The attitude law of eqs 37-44 (:meth:`~quadcrawl.control.attitude.AttitudeLaw.evaluate`).

    With ``design.fpfc.mode = "derived"``
    :math:`\Delta l_i = -\delta_1 \sigma^y_i \phi + \delta_2 \sigma^x_i \theta` while
    :math:`|\theta| \ge \theta_1` or :math:`|\phi| \ge \theta_2`; ``"paper"``: eqs 37-44
    as printed. Returns the flag "the law acts" (and ``use_attitude``) and the four
    length changes [m] (not yet bounded, nor switched by ``use_attitude``).
    """
    active, changes = model.attitude.evaluate(m, roll, pitch)
    return both(active, use_attitude), changes


def paper_contact(m: MathBackend, model: FpfcModel, leg: str, dt: Any, old: LegState,
                  inputs: FpfcInputs, trig: tuple[Any, Any, Any, Any], swing: Any,
                  progress: Any, ground_z: Any, advance: Any, blend: Any,
                  terrain: Terrain, reflex: Reflex | None = None) -> Contact:
    """Run the contact state machine of one leg: lift-off, touchdown latch, hole search.

    The paper's obstacle and hole subcases: lift-off (the swing flag rising) clears
    ``touched`` and keeps the ground it left; a force above ``contact_force`` from swing
    progress ``latch_progress`` on (or after the swing) latches the measured ground
    (:func:`_measured_foot` levelled by the measured tilt, above the nominal ground
    ``ground_z``); with no touch after the swing the hole search extends by
    ``hole_speed * dt`` up to ``hole_depth``. The extensions :func:`lost_ground`,
    :func:`snag_climb`, ``body_height``, ``diagonal_balance`` and ``load_sharing``
    (through ``terrain``) add their terms when they run; grounds are latched above the
    start's nominal ground, so the body height offset is added to the measurement.
    ``reflex``: what :func:`edge_reflex` and :func:`slip_reflex` read (``None``: neither
    runs).
    """
    s = model.settings
    lift = both(swing, negation(flag(m, old.swing > FLAG_ON)))
    touched = select(m, lift, 0.0, flag(m, old.touched > FLAG_ON))
    liftoff_ground = select(m, lift, old.ground, old.liftoff_ground)
    contact = flag(m, inputs.force[leg] > model.contact_force)
    foot = (_measured_foot(m, model, leg, inputs.lengths[leg]) if reflex is None
            else reflex.foot)
    measured_ground = _level_height(foot, trig) - ground_z
    late = either(negation(swing), flag(m, progress >= s.latch_progress))
    down = None if reflex is None else reflex.down
    face = contact if down is None else both(contact, negation(down))  # a set-down's is none
    edge = (edge_reflex(m, model, old, swing, late, face, foot, reflex.planned_x, blend)
            if reflex is not None and model.runs("edge_reflex") else None)
    latch = both(both(negation(touched), contact), late)
    if edge is not None:  # a face's force latches no ground, and releases a latch in swing
        latch = both(latch, negation(edge))
    touched = either(touched, latch)
    if edge is not None:
        touched = both(touched, negation(edge))
    searching = both(negation(swing), negation(touched))
    snag, climb, hold = (snag_climb(m, model, dt, old, swing, progress, late, face, lift,
                                    advance, blend, edge)
                         if model.runs("snag_climb") or edge is not None
                         else (None, 0.0 * dt, 0.0 * dt))
    unloaded, seeking = (lost_ground(m, model, dt, old, swing, touched, contact)
                         if model.runs("lost_ground") or down is not None
                         else (0.0 * dt, None))
    if not model.runs("lost_ground"):  # the slip reflex keeps the timer, it does not seek
        seeking = None
    drop, drop_rate = ((None, None) if down is None
                       else set_down(m, model, dt, old.hole, lift, swing, down, contact))
    ground = select(m, latch, _plus(measured_ground, terrain.body), old.ground)
    moved = _minus(ground, None if seeking is None else s.seek_speed * dt * seeking)
    moved = _plus(moved, None if terrain.balance is None else terrain.balance * dt)
    moved = _plus(moved, None if terrain.share is None else terrain.share * dt)
    if moved is not ground:  # the ground moves: never below the hole search's floor
        floor = smaller(m, ground, (0.0 if terrain.expected is None else terrain.expected)
                        - s.hole_depth)
        moved = larger(m, moved, floor)
    return Contact(
        touched=touched, seeking=seeking, unloaded=unloaded, climb=climb, hold=hold, snag=snag,
        ground=moved, liftoff_ground=liftoff_ground,
        hole=select(m, searching, smaller(m, old.hole + s.hole_speed * dt, s.hole_depth),
                    0.0 if drop is None else drop), drop=drop, drop_rate=drop_rate, edge=edge)


def paper_height(m: MathBackend, model: FpfcModel, swing: Any, profile: tuple[Any, Any],
                 nominal: tuple[Any, Any], ground: tuple[Any, Any], new: Contact,
                 terrain: Terrain) -> tuple[Any, Any]:
    """Return the commanded body-frame foot height [m] and its rate [m/s] (contact logic).

    Swing before the touch: the planned height, leaving the ground it lifted off from
    and reaching ``touchdown_depth`` below the expected ground through the profile of eq
    31; after the touch: the latched ground; stance: the latched ground; hole search:
    ``hole`` below the swing's aim. Terms of the extensions ``snag_climb``
    (``climb``), ``slip_reflex`` (the set-down ``drop``), ``lost_ground`` (the seek
    speed), ``body_height`` (every target moves down by the offset), ``diagonal_balance``
    and ``load_sharing`` are added when they run.

    Args:
        m: The math backend.
        model: The controller's constants.
        swing: Flag: the leg swings.
        profile: The swing profile of eq 31 at this tick and its rate [1/s]
            (:func:`_blend`, the slope divided by the swing duration).
        nominal: Planned foot height and its rate.
        ground: Nominal ground height in the body frame and its rate.
        new: The leg's new contact state.
        terrain: The terrain estimate under the leg.
    """
    s = model.settings
    (pz, vz), (ground_z, ground_vz) = nominal, ground
    blend, slope = profile
    climb = None if new.snag is None else new.climb

    def lifted() -> Any:  # the ground left at lift-off, and the climb (a new node each time)
        return _plus(new.liftoff_ground, climb)

    target, body, body_rate = terrain.expected, terrain.body, terrain.body_rate
    aim = -s.touchdown_depth if target is None else target - s.touchdown_depth
    climbing = None if new.snag is None else s.climb_speed * new.snag * (1.0 - blend)

    free = (_minus(_minus(pz + lifted() * (1.0 - blend) + aim * blend, new.drop), body),
            _minus(_minus(_plus(vz - (_minus(lifted(), target) + s.touchdown_depth) * slope,
                                climbing), new.drop_rate), body_rate))
    held = (_minus(ground_z + new.ground, body),
            _plus(_plus(_minus(ground_vz, body_rate), terrain.balance), terrain.share))
    seek = None if new.seeking is None else s.seek_speed * new.seeking
    stance = (_minus(pz + new.ground, body),
              _plus(_plus(_minus(_minus(vz, seek), body_rate), terrain.balance),
                    terrain.share))
    search = (_minus(_plus(pz, target) - s.touchdown_depth - new.hole, body),
              _minus(vz - select(m, flag(m, new.hole < s.hole_depth), s.hole_speed, 0.0),
                     body_rate))
    if new.edge is not None:  # edge_climb: the foot rises from where it is at climb_speed
        free = (free[0], select(m, new.edge, s.climb_speed + 0.0 * free[1], free[1]))
    touched = new.touched
    z, rate = (select(m, swing, select(m, touched, h, f), select(m, touched, st, se))
               for h, f, st, se in zip(held, free, stance, search, strict=True))
    return z, rate


# --- The extensions beyond the paper, one function each --------------------------------


def levelling(m: MathBackend, model: FpfcModel, dt: Any, level: tuple[Any, Any],
              tilt: tuple[Any, Any], use_attitude: Any) -> list[Any]:
    r"""Extension ``levelling``: the levelling integrals of roll and pitch [rad].

    :math:`I \leftarrow \mathrm{clip}(I + k\,\Delta t\,\alpha, -I_{max}, I_{max})` for
    :math:`\alpha` = roll, pitch, with :math:`k` = ``design.fpfc.level_rate`` and
    :math:`I_{max}` = ``level_limit`` (zero with ``use_attitude`` off); the integrals go
    through the derived law's signs and gains and add to the law's changes, so the tilt
    the thresholded law leaves below its thresholds is removed within about ``1 / k``.
    """
    s = model.settings
    return [select(m, use_attitude,
                   clip(m, old + model.attitude.level_rate * dt * angle, -s.level_limit,
                        s.level_limit), 0.0 * angle)
            for old, angle in zip(level, tilt, strict=True)]


def event_timing(m: MathBackend, model: FpfcModel, t: Any, dt: Any, state: FpfcState,
                 inputs: FpfcInputs, trig: tuple[Any, Any, Any, Any],
                 feet: dict[str, tuple[Any, Any]] | None = None) -> GaitClock:
    r"""Extension ``events`` (with ``gait.timing = "events"``): the gait time as a state.

    :math:`\tau \leftarrow \tau + r\,\Delta t` with a rate :math:`r` that brakes before a
    lift-off that is not yet allowed (the previous swing leg has landed, the three other
    feet carry load and the measured COM is ``liftoff_margin`` inside their triangle;
    :mod:`quadcrawl.control.crawl_events`). Off, or with ``gait.timing = "clock"``: the
    plan is read at the input time, :math:`\tau = t`, :math:`r = 1`. ``feet``: the
    measured feet, level-frame (x, y) [m], when another stage has them already (else
    measured here).
    """
    if model.timing == "clock" or not model.runs("events"):
        return GaitClock(t, 1.0 + 0.0 * t, 0.0 * t, 0.0 * t)
    if feet is None:
        feet = _measured_feet(m, model, inputs, trig)
    old = {"gait_t": state.gait_t, "gait_rate": state.gait_rate, "stall": state.stall}
    touched = {leg: state.legs[leg].touched for leg in LEGS}
    allowed = liftoff_permissions(
        m, sorted(LEGS, key=model.gait.lift_off), feet, level_xy(model.com, trig), touched,
        inputs.force, model.contact_force, model.liftoff_margin)
    events = [(model.gait.lift_off(leg), allowed[leg]) for leg in LEGS]
    if model.runs("deadlines"):
        events += deadline_events(m, model, touched, inputs.force)
    return GaitClock(*advance_gait(m, events, model.gait.period, dt, old, model.braking_time))


def deadline_events(m: MathBackend, model: FpfcModel, touched: dict[str, Any],
                    forces: dict[str, Any]) -> list[tuple[float, Any]]:
    """Extension ``deadlines`` (with ``events``): the gait time waits for a late landing.

    Per leg, the gait time may not pass its touch-down deadline
    (:func:`~quadcrawl.control.crawl_events.touchdown_deadlines`: the latest time at which
    the braking body's COM is still ``liftoff_margin`` inside the other three feet) until
    the leg has touched down and carries load.
    """
    return [(deadline, landed(m, touched[leg], forces[leg], model.contact_force))
            for leg, deadline in _deadlines(model).items()]


@lru_cache(maxsize=16)
def _deadlines(model: FpfcModel) -> dict[str, float]:
    """The touch-down deadlines of ``model``'s plan [s] (:func:`touchdown_deadlines`)."""
    return touchdown_deadlines(model.gait, model.com, model.liftoff_margin, model.braking_time)


def follow_body_height(m: MathBackend, model: FpfcModel, old: Any, grounds: dict[str, Any],
                       dt: Any, use_contact: Any) -> tuple[Any, Any]:
    r"""Extension ``body_height``: the body height offset [m] and its rate [m/s].

    :math:`h \leftarrow h + (\bar g - h)\min(\Delta t / T_h, 1)`, the mean latched ground
    :math:`\bar g` of the four feet through a low-pass of ``height_time`` :math:`T_h`
    (:func:`~quadcrawl.control.terrain_following.body_height`); every foot target moves
    down by :math:`h`, so ramps and stairs do not use up the strokes.
    """
    return body_height(m, old, list(grounds.values()), dt, model.settings.height_time,
                       use_contact)


def expected_ground_of(m: MathBackend, model: FpfcModel, leg: str,
                       grounds: dict[str, Any]) -> Any:
    """Extension ``expected_ground``: the ground [m] expected under ``leg``'s foothold.

    The plane through the other three legs' latched grounds (at their mid-stance points)
    at the leg's touch-down point, clipped to their range
    (:func:`~quadcrawl.control.terrain_following.expected_ground`); the swing aims at it
    and the hole search goes below it. Off: the nominal ground (0).
    """
    gait = model.gait
    others = [(gait.stance_foot(o)[0], gait.stance_foot(o)[1], grounds[o])
              for o in LEGS if o != leg]
    x, y, _ = gait.stance_foot(leg)
    return expected_ground(m, others, (x + gait.step_length / 2, y))


def balance_diagonals(m: MathBackend, model: FpfcModel, state: FpfcState, inputs: FpfcInputs,
                      use_contact: Any) -> dict[str, Any]:
    r"""Extension ``diagonal_balance``: a ground rate [m/s] per leg that removes the twist.

    With four feet touched down (and ``use_contact``) the grounds of the loaded diagonal
    rise and the other's fall at
    :math:`\dot g = \mathrm{clip}(k_b (F_{LF} + F_{RB} - F_{RF} - F_{LB}) / 2, \pm v_b)`
    (``balance_gain`` :math:`k_b`, ``balance_speed`` :math:`v_b`;
    :func:`~quadcrawl.control.terrain_following.diagonal_balance`).
    """
    four = use_contact  # four feet on the ground (a swing foot that landed early counts)
    for leg in LEGS:
        four = both(four, flag(m, state.legs[leg].touched > FLAG_ON))
    return diagonal_balance(m, inputs.force, (("LF", "RB"), ("RF", "LB")),
                            model.settings.balance_gain, model.settings.balance_speed, four)


def share_loads(m: MathBackend, model: FpfcModel, state: FpfcState, inputs: FpfcInputs,
                feet: dict[str, tuple[Any, Any]], use_contact: Any) -> dict[str, Any]:
    r"""Extension ``load_sharing``: ground rates [m/s] that bring each foot to its share.

    The static share :math:`f` of the measured total load is determinate on three feet
    (the leg lengths cannot change it without moving the body) and on four the
    minimum-norm solution of :math:`\sum f_i = W`, :math:`\sum f_i x_i = W c_x`,
    :math:`\sum f_i y_i = W c_y`. A correction :math:`\delta` of the grounds may not move
    the body's height or tilt, so it lies in the null space of :math:`B^T`,
    :math:`B = [1, x_i, y_i]` over the measured feet ``feet`` (level frame [m]): on three
    feet that space is empty, on four it is the twist
    :math:`n_i = (-1)^i \det B_{\neg i}` (twice the signed area of the triangle of the
    other three feet). The minimum-norm share lies in the column space of :math:`B`, so
    :math:`n \cdot f = 0` and the excess's null-space part is
    :math:`n\,(n \cdot F) / (n \cdot n)`:
    :math:`\dot g_i = k_l\,n_i\,(n \cdot F) / (n \cdot n)` (``load_gain``), scaled as a
    whole so that the largest is at most ``load_speed`` (a common scale keeps it in the
    null space). An overloaded foot's
    ground rises (its leg shortens). Acts with four feet touched down (and
    ``use_contact``). ``diagonal_balance`` uses the pattern :math:`\pm 1` of a rectangle
    instead, which tilts the body when the crawl's feet are not one.
    """
    s = model.settings
    four = use_contact
    for leg in LEGS:
        four = both(four, flag(m, state.legs[leg].touched > FLAG_ON))
    normal = []
    for i, leg in enumerate(LEGS):
        (ax, ay), (bx, by), (cx, cy) = (feet[o] for o in LEGS if o != leg)
        area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
        normal.append(area if i % 2 == 0 else -area)
    dot = normal[0] * inputs.force[LEGS[0]]
    size = normal[0] * normal[0]
    for n, leg in zip(normal[1:], LEGS[1:], strict=True):
        dot = dot + n * inputs.force[leg]
        size = size + n * n
    excess = s.load_gain * dot / (size + TWIST_FLOOR)
    peak: Any = None
    for n in normal:
        size_of = larger(m, n * excess, -n * excess)
        peak = size_of if peak is None else larger(m, peak, size_of)
    scale = s.load_speed / larger(m, peak, s.load_speed)
    return {leg: select(m, four, n * excess * scale, 0.0 * n)
            for leg, n in zip(LEGS, normal, strict=True)}


def lost_ground(m: MathBackend, model: FpfcModel, dt: Any, old: LegState, swing: Any,
                touched: Any, contact: Any) -> tuple[Any, Any]:
    r"""Extension ``lost_ground``: a touched-down stance foot without load seeks the ground.

    The time :math:`u` the foot has carried no load grows by :math:`\Delta t` (else 0);
    past ``seek_delay`` the foot seeks: its ground falls at ``seek_speed``
    (:math:`g \leftarrow g - v_s \Delta t`, not below the expected ground less
    ``hole_depth``) and it extends at that speed until it carries load again. Returns
    the new :math:`u` [s] and the seeking flag.
    """
    s = model.settings
    unloaded = both(both(negation(swing), touched), negation(contact))
    unloaded_time = select(m, unloaded, old.unloaded + dt, 0.0 * dt)
    return unloaded_time, both(unloaded, flag(m, unloaded_time > s.seek_delay))


def snag_climb(m: MathBackend, model: FpfcModel, dt: Any, old: LegState, swing: Any,
               progress: Any, late: Any, contact: Any, lift: Any, advance: Any,
               blend: Any, edge: Any = None) -> tuple[Any, Any, Any]:
    r"""Extension ``snag_climb``: a swing foot that meets a face while rising climbs over it.

    A force in the rising part of the swing (progress from ``snag_progress`` to
    ``latch_progress``) is a snag. While it lasts the foot lifts faster,
    :math:`c \leftarrow c + v_c \Delta t` (``climb_speed``), and stops advancing over the
    ground: the held-back motion :math:`h \leftarrow h + \dot x\,\Delta t / \max(1 - b,
    0.05)` (:data:`HOLD_FADE_FLOOR`) is given back as the profile :math:`b` of eq 31
    goes on, so the foot still lands on its planned foothold. An edge (``edge``, the flag
    of :func:`edge_reflex`) climbs and holds alike; with ``snag_climb`` off only the edge
    does (its climb is then set by :func:`edge_climb`). Returns the snag flag, the new
    climb [m] and hold [m] (zero outside the swing).
    """
    s = model.settings
    rising = both(both(swing, flag(m, progress >= s.snag_progress)), negation(late))
    snag = both(rising, contact) if model.runs("snag_climb") else None
    snag = edge if snag is None else snag if edge is None else either(snag, edge)
    climb = select(m, lift, 0.0 * dt, old.climb) + s.climb_speed * dt * snag
    hold = select(m, swing, select(m, lift, 0.0 * dt, old.hold)
                  + snag * dt * advance / larger(m, 1.0 - blend, HOLD_FADE_FLOOR), 0.0 * dt)
    return snag, select(m, swing, climb, 0.0 * climb), hold


def edge_reflex(m: MathBackend, model: FpfcModel, old: LegState, swing: Any, late: Any,
                contact: Any, foot: Sequence[Any], planned_x: Any, blend: Any) -> Any:
    r"""Extension ``edge_reflex``: an early contact that holds the foot back is a face's.

    The step reads each foot's normal force alone (one number per foot in the C
    inputs), so it tells a face by what the force does to the foot: a position servo
    deflects along the force. In the late swing (from ``latch_progress`` on, while the
    leg still swings) a contact while the measured foot (FK, body frame) trails its
    forward command,

    .. math:: x_{cmd} - x_{meas} > \Delta_e, \qquad x_{cmd} = x_{plan} - h\,(1 - b),

    (``design.fpfc.edge_lag`` :math:`\Delta_e`; :math:`h` the held-back motion,
    :math:`b` the profile of eq 31) comes from a mostly horizontal force: the foot met a
    box's front face or a rim before its planned touch-down. The flag latches no ground
    and releases a latch taken in this swing; :func:`snag_climb`'s hold and climb then
    stop the foot's forward travel and lift it over the edge (at ``climb_speed``),
    instead of holding its height while the plan pushes it into the face (2-3 kN,
    issue 21). The hold is given back as the swing goes on, so the foot still lands on
    its foothold. Returns the flag.
    """
    command = planned_x - old.hold * (1.0 - blend)
    trails = flag(m, command - foot[0] > model.reflexes.edge_lag)
    return both(both(both(swing, late), contact), trails)


def edge_climb(m: MathBackend, model: FpfcModel, dt: Any, new: Contact, foot_z: Any,
               free_z: Any, blend: Any) -> Any:
    r"""The climb [m] of a foot at an edge (``edge_reflex``): it rises from where it is.

    In the late swing the profile of eq 31 fades the climb :math:`c` out,
    :math:`z = z_0 + c\,(1 - b)`, and the plan descends toward the touch-down, so a climb
    that grows at ``climb_speed`` :math:`v_c` would barely hold the foot's height. At an
    edge the climb is set so that the target is the measured foot :math:`z_m` (body
    frame) raised by :math:`v_c \Delta t`:
    :math:`c = c_{old} + \max(z_m + v_c \Delta t - z, 0) / \max(1 - b, 0.05)`, with :math:`z`
    the free swing's target with the old climb (``free_z``). After the edge the climb
    stays and fades out with the swing, which then lowers the foot onto the face's top.
    """
    rise = (foot_z + model.settings.climb_speed * dt - free_z) / larger(
        m, 1.0 - blend, HOLD_FADE_FLOOR)
    return select(m, new.edge, new.climb + larger(m, rise, 0.0), new.climb)


def slip_reflex(m: MathBackend, model: FpfcModel, dt: Any, state: FpfcState,
                inputs: FpfcInputs, feet: dict[str, tuple[Any, Any, Any]]
                ) -> tuple[dict[str, Any], Any]:
    r"""Extension ``slip_reflex``: a stance foot slides or is lost; the swing sets down.

    A stance foot :math:`j` (not swinging at the previous tick, touched down) is *lost*
    when it has carried no load (force at most ``fpfc.contact_force``) for longer than
    ``fpfc.slip_delay_s`` :math:`t_s`, :math:`u_j + \Delta t > t_s` (the ``unloaded``
    timer), and *slides* when its measured foot :math:`p_j` (FK, body frame, ``feet``)
    is off its track by more than ``fpfc.slip_limit`` :math:`d_s`,

    .. math:: (p_{j,x} - q_{j,x}(\tau))^2 + (p_{j,y} - q_{j,y}(\tau))^2 > d_s^2,

    with :math:`q_j(\tau)` the plan's foot at the gait time of the measurement (the
    previous tick's): a foot latches on its track, which the plan carries back at the
    body's speed, so the track is where it latched (the leg lengths see a foot that
    moves against its leg, not a robot that slides on all four feet). The alarm

    .. math:: A = \bigvee_j (\mathrm{lost}_j \vee \mathrm{slides}_j)
              \wedge \bigvee_i \mathrm{swing}_i

    holds the gait (:func:`slip_hold`: the rate brakes at once, over the event timing's
    ramp, and ramps up again after) until the three stance feet carry load and keep their
    tracks, and sets each swinging leg down (:func:`set_down`) onto the
    ground under it, so that the robot stands on three feet again instead of two. With
    ``gait.timing = "clock"`` or without ``events`` there is no gait time to hold; the
    set-down still acts. Returns per leg the flag "set down" (:math:`A` and the leg
    swings) and :math:`A`.
    """
    r = model.reflexes
    swinging: Any = None
    alarm: Any = None
    for leg in LEGS:
        old = state.legs[leg]
        swing = flag(m, old.swing > FLAG_ON)
        swinging = swing if swinging is None else either(swinging, swing)
        stance = both(negation(swing), flag(m, old.touched > FLAG_ON))
        lost = both(flag(m, inputs.force[leg] <= model.contact_force),
                    flag(m, old.unloaded + dt > r.slip_delay))
        (qx, qy, _), _, _ = foot_body(m, model.gait, leg, state.gait_t)
        dx, dy = feet[leg][0] - qx, feet[leg][1] - qy
        slides = flag(m, dx * dx + dy * dy > r.slip_limit * r.slip_limit)
        bad = both(stance, either(lost, slides))
        alarm = bad if alarm is None else either(alarm, bad)
    alarm = both(alarm, swinging)
    return {leg: both(alarm, flag(m, state.legs[leg].swing > FLAG_ON)) for leg in LEGS}, alarm


def slip_hold(m: MathBackend, model: FpfcModel, dt: Any, state: FpfcState, clock: GaitClock,
              alarm: Any) -> GaitClock:
    r"""The gait hold of ``slip_reflex``: while the alarm lasts the rate brakes to 0.

    :math:`r \leftarrow \min(r_e, \max(r - \Delta t / T_r, 0))` and
    :math:`\tau \leftarrow \tau + \min(r\,\Delta t, \tau_e - \tau)`, with :math:`r_e`,
    :math:`\tau_e` the event timing's and :math:`T_r` its ramp, the design's braking time
    (``model.braking_time``, ``stability.braking_time_s``): the braking starts at once but
    takes the ramp, since a stop within the servo's 25 ms would shift the zero-moment
    point by about 0.3 m (COM height 0.9 m times 3.3 m/s^2 over gravity), the ramp's
    by 2.5 cm. The stall grows and the hold is flagged.
    """
    braked = smaller(m, clock.rate,
                     larger(m, state.gait_rate - dt / model.braking_time, 0.0))
    time = state.gait_t + smaller(m, braked * dt, clock.time - state.gait_t)
    return GaitClock(select(m, alarm, time, clock.time), select(m, alarm, braked, clock.rate),
                     select(m, alarm, state.stall + dt, clock.stall),
                     either(clock.holding, alarm))


def set_down(m: MathBackend, model: FpfcModel, dt: Any, old_depth: Any, lift: Any,
             swing: Any, down: Any, contact: Any) -> tuple[Any, Any]:
    r"""The set-down of a swinging leg (``slip_reflex``): its depth [m] and rate [m/s].

    While the leg is to set down (``down``) and has no contact, the depth below its swing
    profile grows at ``fpfc.setdown_speed`` :math:`v_d`; with contact it stays (the foot
    props the body); once the alarm is over it shrinks at :math:`v_d` back into the
    profile. :math:`d \leftarrow \mathrm{clip}(d + v_d \Delta t\,(g - r), 0, d_h + h_s)`
    (:math:`g`, :math:`r`: the flags "grows", "shrinks"; at most the hole search's
    ``hole_depth`` :math:`d_h` below the step height :math:`h_s`). Held in the ``hole``
    entry, which is 0 in swing otherwise; at the swing's end the hole search goes on from
    it (the profile then is at the swing's aim, so the foot does not jump). 0 at a
    lift-off and outside the swing.
    """
    v = model.reflexes.setdown_speed
    depth = select(m, lift, 0.0 * dt, old_depth)
    grows = both(down, negation(contact))
    shrinks = both(negation(down), flag(m, depth > 0.0))
    change = grows - shrinks
    new = clip(m, depth + v * dt * change, 0.0,
               model.settings.hole_depth + model.gait.step_height)
    return select(m, swing, new, 0.0 * dt), select(m, swing, v * change, 0.0 * dt)


def soft_swing(model: FpfcModel, swing: Any) -> Any:
    r"""Extension ``soft_swing``: the force scale of a leg, :math:`1 - (1 - f_s)\,s`.

    A swinging leg (:math:`s = 1`) may use only ``design.hydraulics.swing_force_fraction``
    :math:`f_s` of its cylinders' force limits (for the valve that reduces the supply
    pressure in swing), so an early touchdown on an obstacle cannot throw the body.
    Off: 1.
    """
    return 1.0 - (1.0 - model.swing_force) * swing


#: Every extension's stage function, by its name in ``design.fpfc.extensions``.
EXTENSION_STAGES: dict[str, Callable[..., Any]] = {
    "levelling": levelling, "events": event_timing, "deadlines": deadline_events,
    "body_height": follow_body_height, "expected_ground": expected_ground_of,
    "diagonal_balance": balance_diagonals, "load_sharing": share_loads,
    "lost_ground": lost_ground, "snag_climb": snag_climb, "edge_reflex": edge_reflex,
    "slip_reflex": slip_reflex, "soft_swing": soft_swing}
assert tuple(EXTENSION_STAGES) == FPFC_EXTENSIONS, "one stage per extension name"


# --- The tick -------------------------------------------------------------------------


def _leg_step(m: MathBackend, model: FpfcModel, leg: str, clock: GaitClock, dt: Any,
              state: FpfcState, inputs: FpfcInputs, trig: tuple[Any, Any, Any, Any],
              use_contact: Any, change: Any, terrain: Terrain,
              reflex: tuple[Any, Any] | None = None
              ) -> tuple[LegState, list[Any], list[Any]]:
    """One leg's tick: its new state, length commands and rates.

    The plan is read at the gait time ``clock.time`` [s] and its velocities scaled by
    ``clock.rate``; ``change`` is the leg's attitude change [m]; ``reflex``: the measured
    foot (body frame [m]) and the set-down flag (``None`` when ``slip_reflex`` is off),
    when a reflex runs.
    """
    gait = model.gait
    t, speed = clock.time, clock.rate
    old = state.legs[leg]
    swing_flag, progress = phase(m, gait, leg, t)
    swing = flag(m, swing_flag > FLAG_ON)
    (px, py, pz), (vx, vy, vz), _ = foot_body(m, gait, leg, t)
    (_, _, sway_z), (_, _, sway_vz), _ = body_sway(m, gait, t)
    vx, vy, vz, sway_vz = vx * speed, vy * speed, vz * speed, sway_vz * speed
    ground = (gait.stance_foot(leg)[2] - sway_z, 0.0 * vz - sway_vz)  # body frame [m, m/s]
    advance = vx + gait.body_speed * speed  # the foot's speed over the ground [m/s]
    blend, slope = _blend(progress)
    profile = (blend, slope * speed / gait.swing_duration)
    new = paper_contact(m, model, leg, dt, old, inputs, trig, swing, progress, ground[0],
                        advance, blend, terrain,
                        None if reflex is None else Reflex(reflex[0], px, reflex[1]))
    z, z_rate = paper_height(m, model, swing, profile, (pz, vz), ground, new, terrain)
    if new.edge is not None:  # edge_climb: the climb that lifts the foot from where it is
        free_z = paper_height(m, model, 1.0 + 0.0 * dt, profile, (pz, vz), ground,
                              new._replace(touched=0.0 * dt, edge=None), terrain)[0]
        new = new._replace(climb=edge_climb(m, model, dt, new, reflex[0][2], free_z, blend))
        z, z_rate = paper_height(m, model, swing, profile, (pz, vz), ground, new, terrain)
    x, x_rate = px, vx
    if new.snag is not None:  # snag_climb: the held-back motion and its fade-out
        x = select(m, use_contact, px - new.hold * (1.0 - blend), px)
        x_rate = select(m, use_contact, vx - new.snag * advance + new.hold * profile[1], vx)
    z = select(m, use_contact, z, pz) - change
    z_rate = select(m, use_contact, z_rate, vz)
    commands, rates = _cylinders(m, model, leg, (x, py, z), (x_rate, vy, z_rate))
    nominal = {"touched": negation(swing), "ground": 0.0, "liftoff_ground": 0.0, "hole": 0.0,
               "unloaded": 0.0, "climb": 0.0, "hold": 0.0}
    contact = new._asdict()
    entries = [select(m, use_contact, contact[n], nominal[n] + 0.0 * t) for n in LEG_STATE[:-1]]
    return LegState(*entries, swing), commands, rates


def fpfc_step(m: MathBackend, model: FpfcModel, state: Sequence[Any],
              inputs: Sequence[Any]) -> tuple[list[Any], list[Any]]:
    """One control tick of the FPFC for all four legs.

    The order: the input guard; the paper's attitude law (:func:`paper_attitude`) and the
    ``levelling`` integral, bounded by the strokes; the gait time (``events``,
    ``deadlines``); the terrain estimate (``body_height``, ``expected_ground``,
    ``diagonal_balance``, ``load_sharing``); the ``slip_reflex`` alarm, which holds the gait
    time; per leg the paper's contact (with ``lost_ground``, ``snag_climb``,
    ``edge_reflex`` and the set-down) and the IK; the force scales (``soft_swing``); a
    fault holds the state.

    Args:
        m: The math backend (NumPy: arrays or floats per entry; CasADi: SX scalars).
        model: The controller's constants (``model.extensions``: which extensions run).
        state: The entries of :data:`STATE_NAMES`.
        inputs: The entries of :data:`INPUT_NAMES` (units in :data:`DESCRIPTIONS`).

    Returns:
        ``(new_state, outputs)``: the entries of :data:`STATE_NAMES` and
        :data:`OUTPUT_NAMES`.
    """
    if len(state) != len(STATE_NAMES) or len(inputs) != len(INPUT_NAMES):
        raise QuadcrawlError(f"FPFC step: expected {len(STATE_NAMES)} state and "
                             f"{len(INPUT_NAMES)} input entries, got {len(state)} and "
                             f"{len(inputs)}")
    s = FpfcState.of(state)
    safe, fault = sanitised(m, model, dict(zip(INPUT_NAMES, inputs, strict=True)), s.t_prev)
    u = FpfcInputs.of(safe)
    t, roll, pitch = u.t, u.roll, u.pitch
    dt = clip(m, t - s.t_prev, 0.0, model.settings.max_dt)
    trig = (m.sin(roll), m.cos(roll), m.sin(pitch), m.cos(pitch))
    use_contact = flag(m, u.use_contact > FLAG_ON)
    use_attitude = flag(m, u.use_attitude > FLAG_ON)
    active, changes = paper_attitude(m, model, roll, pitch, use_attitude)
    if model.runs("levelling"):
        level = levelling(m, model, dt, s.level, (roll, pitch), use_attitude)
        extra = derived_lengths(*level, model.attitude.delta1, model.attitude.delta2)
    else:
        level, extra = [0.0 * roll, 0.0 * pitch], (None,) * len(LEGS)
    changes = bounded_changes(m, leg_travel(model), [
        select(m, use_attitude, _plus(c, c_level), 0.0 * c)
        for c, c_level in zip(changes, extra, strict=True)])
    # measured once when the load law or a reflex needs them too (the events measure their
    # own else, so a step without these is the one of before, node for node)
    reflexes = model.runs("edge_reflex") or model.runs("slip_reflex")
    body_feet = ({leg: _measured_foot(m, model, leg, u.lengths[leg]) for leg in LEGS}
                 if reflexes else None)
    feet = (_measured_feet(m, model, u, trig) if body_feet is None
            else {leg: level_xy(body_feet[leg], trig) for leg in LEGS}) if (
        model.runs("load_sharing") or reflexes) else None
    clock = event_timing(m, model, t, dt, s, u, trig, feet)
    down: dict[str, Any] = dict.fromkeys(LEGS)
    if model.runs("slip_reflex") and body_feet is not None:
        down, alarm = slip_reflex(m, model, dt, s, u, body_feet)
        if model.timing == "events" and model.runs("events"):
            clock = slip_hold(m, model, dt, s, clock, alarm)
    grounds = {leg: s.legs[leg].ground for leg in LEGS}
    height, height_rate = (follow_body_height(m, model, s.body_height, grounds, dt, use_contact)
                           if model.runs("body_height") else (None, None))
    balance = (balance_diagonals(m, model, s, u, use_contact)
               if model.runs("diagonal_balance") else dict.fromkeys(LEGS))
    share = (share_loads(m, model, s, u, feet, use_contact)
             if feet is not None and model.runs("load_sharing") else dict.fromkeys(LEGS))
    legs, commands, rates, scales = {}, {}, {}, {}
    for leg, change in zip(LEGS, changes, strict=True):
        terrain = Terrain(height, height_rate,
                          expected_ground_of(m, model, leg, grounds)
                          if model.runs("expected_ground") else None, balance[leg],
                          share[leg])
        legs[leg], commands[leg], rates[leg] = _leg_step(
            m, model, leg, clock, dt, s, u, trig, use_contact, change, terrain,
            None if body_feet is None else (body_feet[leg], down[leg]))
        scales[leg] = (soft_swing(model, legs[leg].swing) if model.runs("soft_swing")
                       else 1.0 + 0.0 * t)
    new = FpfcState(t, legs, (level[0], level[1]), clock.time, clock.rate, clock.stall,
                    0.0 * dt if height is None else height)
    held = [select(m, fault, old, value) for old, value in zip(state, new.entries(), strict=True)]
    rates = {leg: [select(m, fault, 0.0 * r, r) for r in rates[leg]] for leg in LEGS}
    outputs = FpfcOutputs(commands, rates, active, dict(zip(LEGS, changes, strict=True)), scales,
                          clock.time, clock.holding,
                          stalled_too_long(m, clock.stall, model.stall_timeout), fault)
    return held, outputs.entries()


def initial_state(m: MathBackend, model: FpfcModel, t: Any) -> list[Any]:
    """Return the state at time ``t`` [s] with the robot standing on nominal ground.

    Legs in stance have touched down; a leg in swing at ``t`` has not.
    """
    legs = {}
    for leg in LEGS:
        swing = flag(m, phase(m, model.gait, leg, t)[0] > FLAG_ON)
        legs[leg] = LegState(negation(swing), *(0.0 * t for _ in LEG_STATE[1:-1]), swing)
    return FpfcState(t, legs, (0.0 * t, 0.0 * t), t, 1.0 + 0.0 * t, 0.0 * t, 0.0 * t).entries()


# --- Evaluation: NumPy reference and CasADi function ---------------------------------


def _columns(values: ArrayLike, size: int, what: str, finite: bool = True) -> Array:
    array = np.asarray(values, dtype=float)
    if array.shape[-1:] != (size,):
        raise QuadcrawlError(f"FPFC {what}: expected shape (..., {size}), got {array.shape}")
    if finite and not np.all(np.isfinite(array)):
        raise QuadcrawlError(f"FPFC {what}: every entry must be finite (no NaN or inf)")
    return array


def _stack(entries: Sequence[Any], shape: tuple[int, ...]) -> Array:
    return np.stack([np.broadcast_to(np.asarray(e, dtype=float), shape) for e in entries],
                    axis=-1)


@dataclass(frozen=True)
class FpfcController:
    """The FPFC step in NumPy: the reference implementation of the generated code.

    Attributes:
        model: The controller's constants.
    """

    model: FpfcModel

    @classmethod
    def from_design(cls, design: Design, settings: FpfcSettings | None = None,
                    gait: CrawlGait | None = None) -> FpfcController:
        """Build the controller of ``design`` (default: the gait the design walks).

        See :meth:`FpfcModel.from_design`.
        """
        return cls(FpfcModel.from_design(design, settings, gait))

    def initial_state(self, t: ArrayLike = 0.0) -> Array:
        """Return the initial state at time(s) ``t`` [s], shape ``shape(t) + (N_STATE,)``."""
        times = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(times)):
            raise QuadcrawlError("FPFC initial state: the time must be finite")
        return _stack(initial_state(NUMPY, self.model, times), times.shape)

    def step(self, state: ArrayLike, inputs: ArrayLike) -> tuple[Array, Array]:
        """One tick for a state and inputs of shapes ``(..., N)`` (broadcast together).

        A non-finite or out-of-range input is a fault of the step, not an error: the
        state is held and the ``fault`` output raised (:mod:`quadcrawl.control.guard`).

        Returns:
            ``(new_state, outputs)`` of shapes ``(..., len(STATE_NAMES))`` and
            ``(..., len(OUTPUT_NAMES))``.

        Raises:
            QuadcrawlError: A vector has the wrong size, or the state a non-finite entry.
        """
        x = _columns(state, len(STATE_NAMES), "state")
        u = _columns(inputs, len(INPUT_NAMES), "inputs", finite=False)
        shape = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        with np.errstate(all="ignore"):
            new, out = fpfc_step(NUMPY, self.model, [x[..., k] for k in range(x.shape[-1])],
                                 [u[..., k] for k in range(u.shape[-1])])
        return _stack(new, shape), _stack(out, shape)


def pack_inputs(t: float, roll: float, pitch: float, forces: ArrayLike, lengths: ArrayLike,
                use_contact: bool = True, use_attitude: bool = True) -> Array:
    """Build the input vector from named values.

    Args:
        t: Time [s].
        roll: Body roll [rad] (REP-103).
        pitch: Body pitch [rad] (REP-103).
        forces: Four foot normal forces [N] in the order of ``LEGS``.
        lengths: Measured cylinder lengths [m], shape (4, 3) (legs, up/dn/sw).
        use_contact: Obstacle and hole handling on.
        use_attitude: Attitude law on.
    """
    f = np.asarray(forces, dtype=float).reshape(len(LEGS))
    cy = np.asarray(lengths, dtype=float).reshape(len(LEGS) * len(CYLINDERS))
    return np.concatenate([[t, roll, pitch], f, cy, [float(use_contact), float(use_attitude)]])


def unpack_outputs(outputs: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """Commands [m] (4, 3), rates [m/s] (4, 3), attitude flag and length changes [m] (4,)."""
    out = np.asarray(outputs, dtype=float)
    n = len(LEGS) * len(CYLINDERS)
    shape = out.shape[:-1]
    per_leg = (*shape, len(LEGS), len(CYLINDERS))
    return (out[..., :n].reshape(per_leg), out[..., n:2 * n].reshape(per_leg),
            out[..., 2 * n], out[..., 2 * n + 1:2 * n + 1 + len(LEGS)])


def force_scales(outputs: ArrayLike) -> Array:
    """The four legs' force scales (share of the cylinders' force limits), shape (..., 4)."""
    first = OUTPUT_NAMES.index(f"{LEGS[0]}_force_scale")
    return np.asarray(outputs, dtype=float)[..., first:first + len(LEGS)]


@lru_cache(maxsize=16)
def fpfc_function(model: FpfcModel) -> casadi.Function:
    """``fpfc_step(state, inputs) -> (new_state, outputs)`` as a CasADi SX function."""
    x = casadi.SX.sym("state", len(STATE_NAMES))
    u = casadi.SX.sym("inputs", len(INPUT_NAMES))
    new, out = fpfc_step(CASADI, model, [x[k] for k in range(x.shape[0])],
                         [u[k] for k in range(u.shape[0])])
    return casadi.Function("fpfc_step", [x, u],
                           [casadi.densify(casadi.vertcat(*new)),
                            casadi.densify(casadi.vertcat(*out))],
                           ["state", "inputs"], ["new_state", "outputs"])


@lru_cache(maxsize=16)
def initial_state_function(model: FpfcModel) -> casadi.Function:
    """``fpfc_initial_state(t) -> state`` as a CasADi SX function."""
    t = casadi.SX.sym("t")
    state = initial_state(CASADI, model, t)
    return casadi.Function("fpfc_initial_state", [t],
                           [casadi.densify(casadi.vertcat(*state))], ["t"], ["state"])
