"""The URDF of a design: Pinocchio and PyBullet load it, its kinematics are the paper's."""

import contextlib
import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadcrawl.design import LEGS
from quadcrawl.errors import DesignError, WorkspaceError
from quadcrawl.kinematics import forward_kinematics, leg_to_body
from quadcrawl.kinematics.joints import joint_limits, joints_from_foot, joints_from_lengths
from quadcrawl.kinematics.workspace import gait_box
from quadcrawl.model.mass_model import robot_model, robot_urdf
from quadcrawl.model.urdf import JOINTS, foot_frame, joint_name, urdf_text
from quadcrawl.output import MARKER


@pytest.fixture(scope="module")
def model(design):
    return robot_model(design)


def _fixed_base(design):
    fixed = pin.buildModelFromXML(robot_urdf(design))
    return fixed, fixed.createData()


def _q_fixed(fixed, leg, angles):
    q = pin.neutral(fixed)
    for joint, value in zip(JOINTS, angles, strict=True):
        q[fixed.joints[fixed.getJointId(joint_name(leg, joint))].idx_q] = value
    return q


def test_urdf_structure_and_marker(design):
    text = robot_urdf(design)
    assert MARKER in text[:300]
    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.findall("joint")}
    links = {k.get("name") for k in root.findall("link")}
    for leg in LEGS:
        for joint in JOINTS:
            assert joints[joint_name(leg, joint)].get("type") == "revolute"
        assert foot_frame(leg) in links
        assert joints[f"{leg}_foot_fixed"].get("type") == "fixed"
        origin = joints[joint_name(leg, "abduction")].find("origin").get("xyz")
        assert np.allclose([float(v) for v in origin.split()], design.hips.of(leg))
    sphere = root.find(".//link[@name='LF_foot_segment']/collision/geometry/sphere")
    assert float(sphere.get("radius")) == design.leg_masses.foot_radius
    payload = root.find(".//joint[@name='payload_fixed']/origin").get("xyz")
    assert np.allclose([float(v) for v in payload.split()], design.payload.com)


def test_pinocchio_total_mass_and_names(design, model):
    assert model.total_mass == pytest.approx(design.total_mass, rel=1e-12)
    assert len(set(model.joint_q.values())) == 16
    assert all(i >= 7 for i in model.joint_q.values())


def test_pinocchio_com_of_a_pose_by_hand(design, model):
    """The whole-robot COM against the mechanism's own mass layout (links l, s at the hip)."""
    feet_leg = np.array([[0.1, 0.05, 0.8], [-0.1, -0.05, 0.85], [0.05, 0.0, 0.7],
                         [0.0, 0.08, 0.9]])
    body = np.array([0.3, -0.2, 0.9])
    feet_body = np.array([leg_to_body(f, design.hips.of(leg)) for f, leg in zip(feet_leg, LEGS,
                                                                                  strict=True)])
    q = model.configuration_from_feet(body, feet_body)
    m, g = design.leg_masses, design.leg
    moment = design.body.mass * np.array(design.body.com)
    moment = moment + design.payload.mass * np.array(design.payload.com)
    for f, leg in zip(feet_leg, LEGS, strict=True):
        angles = joints_from_foot(g, f)
        theta_sw, gamma_l, knee = angles[0], angles[1], angles[2]
        gamma_s = gamma_l + knee
        theta = (gamma_l + gamma_s) / 2
        hip = np.array(design.hips.of(leg))

        def sagittal(length, angle, theta_sw=theta_sw, hip=hip):
            # a point `length` along the direction `angle` of the abducted sagittal plane
            x, z = length * math.cos(angle), length * math.sin(angle)   # paper leg frame
            return hip + np.array([x, z * math.sin(theta_sw), -z * math.cos(theta_sw)])

        ankle = 4 * g.L * math.cos((gamma_s - gamma_l) / 2)
        moment = moment + m.hip * hip + m.thigh * sagittal(g.L, gamma_l)
        moment = moment + m.shank * sagittal(g.L, gamma_s)
        moment = moment + m.foot * sagittal(ankle + g.L_ft / 2, theta)
    expected = body + moment / design.total_mass
    assert np.allclose(model.center_of_mass(q), expected, atol=1e-12)


lengths_in_stroke = st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))


@settings(max_examples=300)
@given(fractions=lengths_in_stroke, leg=st.sampled_from(LEGS))
def test_urdf_fk_matches_cylinder_kinematics(design, fractions, leg):
    """Pinocchio's LF_foot frame = leg_to_body(forward_kinematics) to 1e-9 m in the strokes."""
    lengths = np.array([c.min + f * (c.max - c.min)
                        for f, c in zip(fractions, design.cylinders.as_tuple(), strict=True)])
    try:
        expected = leg_to_body(forward_kinematics(design.leg, lengths, design.cylinders),
                               design.hips.of(leg))
    except WorkspaceError:
        return  # this corner of the stroke box is not a pose of the mechanism
    fixed, data = _fixed_base(design)
    q = _q_fixed(fixed, leg, joints_from_lengths(design.leg, lengths, design.cylinders))
    pin.framesForwardKinematics(fixed, data, q)
    tip = data.oMf[fixed.getFrameId(foot_frame(leg))].translation
    assert np.max(np.abs(tip - expected)) < 1e-9


feet_in_box = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0, 1))


@settings(max_examples=200)
@given(u=feet_in_box)
def test_urdf_reaches_random_foot_tips_through_the_ik(design, model, u):
    """IK joint angles put every URDF foot exactly on random reachable targets."""
    box = gait_box(design)
    low, high = box.min(axis=0), box.max(axis=0)
    target_leg = np.array([low[0] + (high[0] - low[0]) * (u[0] + 1) / 2,
                           0.12 * u[1], low[2] + (high[2] - low[2]) * u[2]])
    body = np.array([1.0, 0.5, 0.9])
    feet_body = np.array([leg_to_body(target_leg, design.hips.of(leg)) for leg in LEGS])
    q = model.configuration_from_feet(body, feet_body)
    assert np.max(np.abs(model.foot_positions(q) - (body + feet_body))) < 1e-9


def test_joint_limits_are_the_stroke_images(design):
    limits = joint_limits(design.leg, design.cylinders)
    up, dn, sw = design.cylinders.as_tuple()
    mid = np.array([(c.min + c.max) / 2 for c in (up, dn, sw)])
    rng = np.random.default_rng(4)
    samples = rng.uniform([up.min, dn.min, sw.min], [up.max, dn.max, sw.max], (2000, 3))
    ok = []
    for s in samples:
        with contextlib.suppress(WorkspaceError):
            ok.append(joints_from_lengths(design.leg, s, design.cylinders))
    angles = np.array(ok)
    assert len(angles) > 1000
    assert (angles >= np.array(limits.lower) - 1e-12).all()
    assert (angles <= np.array(limits.upper) + 1e-12).all()
    assert np.allclose(angles[:, 3], -angles[:, 2] / 2)
    # abduction and hip: the stroke ends are reached exactly
    ends = [joints_from_lengths(design.leg, [up.min, mid[1], sw.max]),
            joints_from_lengths(design.leg, [up.max, mid[1], sw.min])]
    assert ends[0][1] == pytest.approx(limits.lower[1], abs=1e-12)
    assert ends[1][1] == pytest.approx(limits.upper[1], abs=1e-12)
    assert ends[0][0] == pytest.approx(limits.lower[0], abs=1e-12)
    assert ends[1][0] == pytest.approx(limits.upper[0], abs=1e-12)
    assert all(v > 0 for v in limits.effort + limits.velocity)


def test_bad_limits_are_design_errors(design):
    with pytest.raises(DesignError, match="expected 4 rows"):
        urdf_text(design, [(0.0, 1.0, 1.0, 1.0)])
    rows = joint_limits(design.leg, design.cylinders).rows()
    rows[2] = (1.0, 0.5, 1.0, 1.0)
    with pytest.raises(DesignError, match="knee"):
        urdf_text(design, rows)


def _pybullet_load(text, tmp_path):
    import pybullet as p

    path = tmp_path / "robot.urdf"
    path.write_text(text)
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(path), useFixedBase=False, flags=p.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=client)
        joints = {}
        for i in range(p.getNumJoints(body, physicsClientId=client)):
            info = p.getJointInfo(body, i, physicsClientId=client)
            joints[info[1].decode()] = (i, info[12].decode(),
                                        p.getDynamicsInfo(body, i, physicsClientId=client)[0])
        base_mass = p.getDynamicsInfo(body, -1, physicsClientId=client)[0]
        return p, client, body, joints, base_mass
    except Exception:
        p.disconnect(client)
        raise


def test_pybullet_loads_it_and_agrees_by_name(design, model, tmp_path):
    p, client, body, joints, base_mass = _pybullet_load(robot_urdf(design), tmp_path)
    try:
        names = {joint_name(leg, j) for leg in LEGS for j in JOINTS}
        assert names <= set(joints)
        masses = {child: mass for _, child, mass in joints.values()}
        assert base_mass + sum(masses.values()) == pytest.approx(design.total_mass)
        assert masses["payload"] == design.payload.mass
        assert masses["LF_foot"] == 0.0
        # PyBullet's joint order differs from Pinocchio's: drive both by name
        bullet_order = sorted(names, key=lambda n: joints[n][0])
        pinocchio_order = sorted(names, key=model.joint_q.get)
        assert bullet_order != pinocchio_order
        target_leg = np.array([0.08, -0.05, 0.8])
        angles = joints_from_foot(design.leg, target_leg)
        for leg in LEGS:
            for joint, value in zip(JOINTS, angles, strict=True):
                p.resetJointState(body, joints[joint_name(leg, joint)][0], value,
                                  physicsClientId=client)
        for leg in LEGS:
            state = p.getLinkState(body, joints[f"{leg}_foot_fixed"][0],
                                   computeForwardKinematics=True, physicsClientId=client)
            expected = leg_to_body(target_leg, design.hips.of(leg))
            assert np.allclose(state[4], expected, atol=1e-6)  # PyBullet works in float32
    finally:
        p.disconnect(client)


def test_no_payload_loads_in_both(design, tmp_path):
    light = dataclasses.replace(design, payload=dataclasses.replace(design.payload, mass=0.0))
    text = robot_urdf(light)
    fixed = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    assert pin.computeTotalMass(fixed) == pytest.approx(light.total_mass)
    p, client, *_ = _pybullet_load(text, tmp_path)
    p.disconnect(client)
