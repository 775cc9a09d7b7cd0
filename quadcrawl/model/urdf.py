"""A URDF robot model generated from a :class:`~quadcrawl.design.design.Design`.

Links and joints (``X`` is a leg name of :data:`~quadcrawl.design.design.LEGS`):

* ``body``: the trunk box, its mass and principal inertia at ``body.com``; the root link,
  its frame is the body frame (REP-103, origin at the geometric centre);
* ``payload``: a box fixed to the body at ``payload.com`` (joint ``payload_fixed``);
* ``X_abduction`` (revolute about body +x at the hip) -> ``X_hip_link``;
* ``X_hip`` (revolute about +y) -> ``X_thigh``, a rod of length 2 L along x;
* ``X_knee`` (revolute about +y, at the thigh's end) -> ``X_shank``, a rod of 2 L;
* ``X_ankle`` (revolute about +y) -> ``X_foot_segment``, a rod of ``L_ft`` ending in the
  foot sphere (collision, radius ``leg_masses.foot_radius``, centred at the tip);
* ``X_foot_fixed`` (fixed) -> ``X_foot``: a massless frame at the foot tip (an explicit
  zero inertial: PyBullet gives a link without one a mass of 1 kg).

Each leg is built from its own geometry (``design.leg_of``) and joint limits. A leg that is
the drawn leg's mirror image (``[legs]``, :class:`~quadcrawl.kinematics.frames.Mirror`) keeps
the drawn leg's joint angles and limits and mirrors its chain instead: mirrored in y, its
abduction turns about body -x; mirrored front-to-back, its hip joint is turned by pi about
body z, so the sagittal links point backward (the rotations about +y are unchanged by a
mirror in y, and a mirror in x is that turn composed with one). The servo model and the
cylinder lengths of a joint state are therefore the same functions of a leg's geometry
for every mirror.

This is the serial equivalent of the paper's leg (see :mod:`quadcrawl.kinematics.joints`):
the ankle is a joint of its own whose angle is always ``-knee / 2`` (the pantograph's
constraint), declared as a ``<mimic>`` of the knee so that tools which read it see 12
independent joints; a simulator that ignores ``<mimic>`` must drive it (stiff motor or
gear constraint), Pinocchio (which ignores it by default) just gets ``q`` from the closed
form. The leg links carry the design's link masses as rods;
the thigh's centre of mass is placed so that the leg's centre of mass is that of the
mechanism, where links l and s both pivot at the hip (:func:`thigh_com_x`). Joint limits
are the images of the cylinder strokes
(:func:`~quadcrawl.kinematics.joints.joint_limits`, passed in because the design layer
comes before the kinematics); efforts and velocities are the bounds implied by the
cylinder forces and speeds. PyBullet computes inertias from the collision shapes unless
it loads with ``URDF_USE_INERTIA_FROM_FILE``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from quadcrawl.design.design import DRAWN_LEG, LEGS, Design
from quadcrawl.errors import DesignError
from quadcrawl.kinematics.frames import Mirror
from quadcrawl.kinematics.joints import JOINTS
from quadcrawl.kinematics.mirror import legs_kinematics
from quadcrawl.output import MARKER

#: One joint's (lower [rad], upper [rad], effort [N m], velocity [rad/s]).
Limit = tuple[float, float, float, float]

#: Radius [m] of the leg links, for their rod inertias and drawings.
LINK_RADIUS = 0.04
#: Length and radius [m] of the abduction (hip) link drawn along body x.
HIP_LINK_LENGTH = 0.2
HIP_LINK_RADIUS = 0.08
#: The pantograph's coupling, ankle = ANKLE_PER_KNEE * knee (a ``<mimic>`` in the URDF).
ANKLE_PER_KNEE = -0.5
#: Name of the root link.
BODY_LINK = "body"
#: Name of the payload link.
PAYLOAD_LINK = "payload"


def joint_name(leg: str, joint: str) -> str:
    """URDF name of one leg joint, e.g. ``joint_name("LF", "knee") == "LF_knee"``."""
    return f"{leg}_{joint}"


def foot_frame(leg: str) -> str:
    """Name of the foot-tip frame of ``leg``, e.g. ``"LF_foot"``."""
    return f"{leg}_foot"


def _v(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def _inertial(mass: float, xyz: tuple[float, float, float],
              inertia: tuple[float, float, float]) -> str:
    ixx, iyy, izz = inertia
    return (f'    <inertial>\n      <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass:.12g}"/>\n'
            f'      <inertia ixx="{ixx:.12g}" ixy="0" ixz="0" iyy="{iyy:.12g}" iyz="0" '
            f'izz="{izz:.12g}"/>\n    </inertial>\n')


def box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal moments [kg m^2] of a uniform box of ``size`` [m] about its centre."""
    a, b, c = size
    return (mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12,
            mass * (a * a + b * b) / 12)


def rod_inertia(mass: float, length: float, radius: float) -> tuple[float, float, float]:
    """Principal moments [kg m^2] of a solid cylinder along x about its centre."""
    axial = mass * radius**2 / 2
    transverse = mass * (3 * radius**2 + length**2) / 12
    return (axial, transverse, transverse)


def _shape(kind: str, geometry: str, xyz: tuple[float, float, float],
           rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    return (f'    <{kind}>\n      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n'
            f'      <geometry>{geometry}</geometry>\n    </{kind}>\n')


def _box_link(name: str, mass: float, com: tuple[float, float, float],
              inertia: tuple[float, float, float], size: tuple[float, float, float],
              centre: tuple[float, float, float], collide: bool) -> str:
    geometry = f'<box size="{_v(size)}"/>'
    body = _inertial(mass, com, inertia)
    body += _shape("visual", geometry, centre)
    if collide:
        body += _shape("collision", geometry, centre)
    return f'  <link name="{name}">\n{body}  </link>\n'


def _rod_link(name: str, mass: float, length: float, radius: float,
              com_x: float | None = None) -> str:
    along_x = (0.0, float(np.pi / 2), 0.0)
    geometry = f'<cylinder radius="{radius:.12g}" length="{length:.12g}"/>'
    com = length / 2 if com_x is None else com_x
    return (f'  <link name="{name}">\n'
            + _inertial(mass, (com, 0.0, 0.0), rod_inertia(mass, length, radius))
            + _shape("visual", geometry, (length / 2, 0.0, 0.0), along_x)
            + "  </link>\n")


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, float, float],
           axis: tuple[float, float, float] | None = None,
           limit: tuple[float, float, float, float] | None = None,
           mimic: tuple[str, float] | None = None,
           rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    turn = "0 0 0" if not any(rpy) else _v(rpy)
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{_v(xyz)}" rpy="{turn}"/>\n')
    if axis is not None:
        text += f'    <axis xyz="{_v(axis)}"/>\n'
    if limit is not None:
        lower, upper, effort, velocity = limit
        text += (f'    <limit lower="{lower:.12g}" upper="{upper:.12g}" '
                 f'effort="{effort:.12g}" velocity="{velocity:.12g}"/>\n')
    if mimic is not None:
        leader, multiplier = mimic
        text += f'    <mimic joint="{leader}" multiplier="{multiplier:.12g}" offset="0"/>\n'
    return text + "  </joint>\n"


def thigh_com_x(design: Design, leg: str = DRAWN_LEG) -> float:
    r"""Centre of mass [m] of the serial thigh along its x, so the leg's COM is the mechanism's.

    On the robot both link l (``thigh``) and link s (``shank``) pivot at the hip; they are
    uniform rods of length 2 L with centres at :math:`L e(\gamma_l)` and
    :math:`L e(\gamma_s)`. The serial shank hangs from the knee at :math:`2 L e(\gamma_l)`,
    so its centre is :math:`2 L e(\gamma_l) + L e(\gamma_s)`; moving the thigh's centre to
    :math:`L - 2 L\, m_s / m_l` removes the extra :math:`2 L m_s e(\gamma_l)`, and the
    first moment of the two links (hence the robot's centre of mass) is exact for every
    pose. Their rotational inertia is that of the two rods about their own centres.
    ``L`` is that of ``leg`` (``design.leg_of``).
    """
    m, length = design.leg_masses, design.leg_of(leg).L
    return length - 2 * length * m.shank / m.thigh


def _leg(design: Design, leg: str, limits: Sequence[Limit]) -> str:
    g, m = design.leg_of(leg), design.leg_masses
    mirror = Mirror.of(design, leg)
    links = {"abduction": f"{leg}_hip_link", "hip": f"{leg}_thigh", "knee": f"{leg}_shank",
             "ankle": f"{leg}_foot_segment"}
    origins = {"abduction": tuple(design.hips.of(leg)), "hip": (0.0, 0.0, 0.0),
               "knee": (2 * g.L, 0.0, 0.0), "ankle": (2 * g.L, 0.0, 0.0)}
    axes = {"abduction": (-1.0 if mirror.y else 1.0, 0.0, 0.0)}
    turns = {"hip": (0.0, 0.0, float(np.pi)) if mirror.x else (0.0, 0.0, 0.0)}
    parent = BODY_LINK
    text = f"  <!-- leg {leg} -->\n"
    if not mirror.identity:
        text += f"  <!-- {leg} is the drawn leg (RF) mirrored: {mirror.describe()} -->\n"
    for i, joint in enumerate(JOINTS):
        mimic = (joint_name(leg, "knee"), ANKLE_PER_KNEE) if joint == "ankle" else None
        text += _joint(joint_name(leg, joint), "revolute", parent, links[joint],
                       origins[joint], axes.get(joint, (0.0, 1.0, 0.0)), limits[i], mimic,
                       turns.get(joint, (0.0, 0.0, 0.0)))
        parent = links[joint]
    hip_geometry = (f'<cylinder radius="{HIP_LINK_RADIUS:.12g}" '
                    f'length="{HIP_LINK_LENGTH:.12g}"/>')
    text += (f'  <link name="{links["abduction"]}">\n'
             + _inertial(m.hip, (0.0, 0.0, 0.0),
                         rod_inertia(m.hip, HIP_LINK_LENGTH, HIP_LINK_RADIUS))
             + _shape("visual", hip_geometry, (0.0, 0.0, 0.0), (0.0, float(np.pi / 2), 0.0))
             + "  </link>\n")
    text += _rod_link(links["hip"], m.thigh, 2 * g.L, LINK_RADIUS, thigh_com_x(design, leg))
    text += _rod_link(links["knee"], m.shank, 2 * g.L, LINK_RADIUS)
    foot = _rod_link(links["ankle"], m.foot, g.L_ft, LINK_RADIUS)
    sphere = _shape("collision", f'<sphere radius="{m.foot_radius:.12g}"/>',
                    (g.L_ft, 0.0, 0.0))
    text += foot.replace("  </link>\n", sphere + "  </link>\n")
    text += _joint(f"{leg}_foot_fixed", "fixed", links["ankle"], foot_frame(leg),
                   (g.L_ft, 0.0, 0.0))
    text += (f'  <link name="{foot_frame(leg)}">\n'
             + _inertial(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) + "  </link>\n")
    return text


def leg_limits(design: Design) -> dict[str, list[Limit]]:
    """Each leg's joint limits (rows of ``urdf_text``), from its own geometry and strokes."""
    limits: dict[str, list[Limit]] = {}
    shared: dict[tuple[object, object], list[Limit]] = {}
    for leg, kinematics in legs_kinematics(design).items():
        key = (kinematics.geometry, kinematics.cylinders)
        if key not in shared:  # one sweep per distinct geometry and strokes
            shared[key] = kinematics.joint_limits().rows()
        limits[leg] = shared[key]
    return limits


def _comment(text: str) -> str:
    return escape(text).replace("--", "- -")


def _check_limits(limits: Sequence[Limit]) -> list[Limit]:
    rows = [tuple(float(v) for v in row) for row in limits]
    if len(rows) != len(JOINTS) or any(len(r) != 4 for r in rows):
        raise DesignError(f"joint limits: expected {len(JOINTS)} rows (lower, upper, effort, "
                          f"velocity) for {JOINTS}, got {limits!r}")
    for joint, (lower, upper, effort, velocity) in zip(JOINTS, rows, strict=True):
        if not (np.isfinite([lower, upper, effort, velocity]).all() and lower < upper
                and effort > 0 and velocity > 0):
            raise DesignError(f"joint limits of {joint}: expected finite lower < upper and "
                              f"positive effort and velocity, got "
                              f"{(lower, upper, effort, velocity)}")
    return rows  # type: ignore[return-value]


def urdf_text(design: Design, limits: Sequence[Limit] | Mapping[str, Sequence[Limit]],
              robot_name: str = "quadcrawl") -> str:
    """Build the URDF of ``design`` as text (the module docstring gives its structure).

    Args:
        design: The robot design.
        limits: Per joint of :data:`JOINTS`, (lower [rad], upper [rad], effort [N m],
            velocity [rad/s]), shared by the four legs, or such rows by leg name (every
            leg of :data:`LEGS`); usually
            ``quadcrawl.kinematics.joints.joint_limits(design.leg_of(leg),
            design.cylinders_of(leg)).rows()`` (see
            :func:`leg_limits`).
        robot_name: Value of the ``<robot name>`` attribute.

    Raises:
        DesignError: The limits are malformed.
    """
    if isinstance(limits, Mapping):
        missing = [leg for leg in LEGS if leg not in limits]
        if missing:
            raise DesignError(f"joint limits: expected rows for every leg of {LEGS}, "
                              f"missing {missing}")
        rows = {leg: _check_limits(limits[leg]) for leg in LEGS}
    else:
        shared = _check_limits(limits)
        rows = dict.fromkeys(LEGS, shared)
    b, p = design.body, design.payload
    text = ('<?xml version="1.0"?>\n'
            f"<!-- {MARKER}: URDF of {_comment(design.name)} ({_comment(design.source)}). "
            "Serial equivalent of the paper's leg; the X_ankle joints must follow "
            "-X_knee / 2. -->\n"
            f"<robot name={quoteattr(robot_name)}>\n")
    text += _box_link(BODY_LINK, b.mass, b.com, b.inertia, b.size, (0.0, 0.0, 0.0), True)
    text += _box_link(PAYLOAD_LINK, p.mass, (0.0, 0.0, 0.0), box_inertia(p.mass, p.size),
                      p.size, (0.0, 0.0, 0.0), False)
    text += _joint("payload_fixed", "fixed", BODY_LINK, PAYLOAD_LINK, p.com)
    for leg in LEGS:
        text += _leg(design, leg, rows[leg])
    return text + "</robot>\n"
