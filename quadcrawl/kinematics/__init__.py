"""Leg kinematics of the paper (eqs 1-25): written once, evaluated by three backends."""

from quadcrawl.kinematics.frames import (
    body_to_leg,
    leg_to_body,
    vector_body_to_leg,
    vector_leg_to_body,
)
from quadcrawl.kinematics.leg import (
    cylinder_forces,
    cylinder_rates,
    cylinder_speeds,
    fk_jacobian,
    foot_force,
    forward_kinematics,
    forward_solution,
    ik_jacobian,
    inverse_kinematics,
    inverse_solution,
)
from quadcrawl.kinematics.workspace import check_design, workspace_summary

__all__ = [
    "body_to_leg",
    "check_design",
    "cylinder_forces",
    "cylinder_rates",
    "cylinder_speeds",
    "fk_jacobian",
    "foot_force",
    "forward_kinematics",
    "forward_solution",
    "ik_jacobian",
    "inverse_kinematics",
    "inverse_solution",
    "leg_to_body",
    "vector_body_to_leg",
    "vector_leg_to_body",
    "workspace_summary",
]
