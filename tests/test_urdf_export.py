"""Issue 16.2: ``quadcrawl urdf`` writes a URDF an independent parser (yourdfpy) loads."""

from __future__ import annotations

import json

import numpy as np
import pytest

yourdfpy = pytest.importorskip("yourdfpy")

from quadcrawl.cli import main  # noqa: E402
from quadcrawl.design import LEGS, load_design  # noqa: E402
from quadcrawl.export.robot_description import write_urdf  # noqa: E402
from quadcrawl.gait.crawl import CrawlGait  # noqa: E402


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("urdf")
    assert main(["urdf", "--out", str(out)]) == 0
    robot = yourdfpy.URDF.load(str(out / "quadcrawl.urdf"))
    pose = json.loads((out / "standing_pose.json").read_text())
    return out, robot, pose


def test_twelve_independent_joints_and_mimic_ankles(written):
    _, robot, _ = written
    assert robot.num_actuated_joints == 12
    assert not any(name.endswith("_ankle") for name in robot.actuated_joint_names)
    for leg in LEGS:
        mimic = robot.joint_map[f"{leg}_ankle"].mimic
        assert mimic.joint == f"{leg}_knee" and mimic.multiplier == -0.5 and mimic.offset == 0


def test_masses_add_up_to_the_design(written):
    _, robot, _ = written
    total = sum(link.inertial.mass for link in robot.robot.links if link.inertial is not None)
    assert total == pytest.approx(load_design(None).total_mass, rel=1e-12)


def test_limits_are_the_stroke_images(written):
    from quadcrawl.kinematics.joints import joint_limits

    _, robot, pose = written
    design = load_design(None)
    limits = joint_limits(design.leg, design.cylinders)
    for leg in LEGS:
        for k, joint in enumerate(("abduction", "hip", "knee", "ankle")):
            limit = robot.joint_map[f"{leg}_{joint}"].limit
            assert (limit.lower, limit.upper) == pytest.approx((limits.lower[k], limits.upper[k]))
            assert pose["limits_rad"][f"{leg}_{joint}"] == pytest.approx([limit.lower,
                                                                          limit.upper])


def test_standing_pose_is_inside_the_limits_and_puts_the_feet_on_the_ground(written):
    _, robot, pose = written
    design = load_design(None)
    gait = CrawlGait.from_design(design)
    angles = pose["joints_rad"]
    for name, value in angles.items():
        limit = robot.joint_map[name].limit
        assert limit.lower < value < limit.upper, name
    zero_inside = all(robot.joint_map[n].limit.lower <= 0 <= robot.joint_map[n].limit.upper
                      for n in angles)
    assert not zero_inside  # why the pose file exists: q = 0 is not a pose the robot has
    robot.update_cfg(np.array([angles[name] for name in robot.actuated_joint_names]))
    for leg in LEGS:  # only the 12 are set: the tips land only if the ankles follow
        tip = robot.get_transform(f"{leg}_foot", "body")[:3, 3]
        np.testing.assert_allclose(tip, gait.stance_foot(leg), atol=1e-9)
        ground = pose["body_height_m"] + tip[2]
        assert ground == pytest.approx(design.leg_masses.foot_radius)  # the sphere touches


def test_python_api_writes_the_same_and_refuses_foreign_files(written, tmp_path):
    out, _, _ = written
    paths = write_urdf(load_design(None), tmp_path)
    assert [p.read_text() for p in paths] == [(out / p.name).read_text() for p in paths]
    (tmp_path / "standing_pose.json").write_text("mine\n")
    assert main(["urdf", "--out", str(tmp_path)]) == 2
    assert (tmp_path / "standing_pose.json").read_text() == "mine\n"


@pytest.mark.parametrize("name", ["", ".hidden", "a/b", "x" * 101, "a b"])
def test_a_robot_name_that_cannot_name_the_file_is_refused(tmp_path, capsys, name):
    out = tmp_path / "out"
    assert main(["urdf", "--out", str(out), "--name", name]) == 2  # "" wrote ".urdf"
    err = capsys.readouterr().err
    assert err.startswith("quadcrawl urdf: error: --name ") and "expected a robot name" in err
    assert not out.exists()
