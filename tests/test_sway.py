"""Body sway: it meets the required margin (Pinocchio-checked) wherever it reports success."""

import dataclasses

import numpy as np
import pytest

from quadcrawl.design import LEGS, MCGHEE_FRANK_SEQUENCE, PAPER_SEQUENCE
from quadcrawl.errors import TrajectoryError
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.gait.plan import plan_motion
from quadcrawl.kinematics import body_to_leg, inverse_kinematics
from quadcrawl.stability.design_gait import CHECK_TOLERANCE, gait_margins, plan_sway
from quadcrawl.stability.margins import cycle_schedule
from quadcrawl.stability.sway import optimise_sway, spline_basis, spline_curve

RATE = 25.0


@pytest.fixture(scope="module")
def paper_sway(design):
    return plan_sway(design, CrawlGait.from_design(design, sequence=PAPER_SEQUENCE), rate=RATE)


def test_spline_is_periodic_and_c2():
    rng = np.random.default_rng(1)
    points = rng.normal(size=(9, 2))
    curve = spline_curve(points, 3.0)
    for order in range(3):
        assert np.abs(curve.joint_jumps(order)).max() < 1e-12
        d = curve.derivative(order) if order else curve
        assert np.allclose(d(curve.t0), d(curve.t1), atol=1e-12)
    t = np.linspace(0.0, 3.0, 37)
    assert np.allclose(spline_basis(t, 3.0, 9) @ points, curve(t), atol=1e-12)
    assert np.allclose(spline_basis(t, 3.0, 9, order=2) @ points, curve.derivative(2)(t),
                       atol=1e-9)


def test_sway_meets_the_required_margin_with_pinocchio(design, paper_sway):
    required = design.stability.required_margin
    assert paper_sway.margins.static.min() >= required - CHECK_TOLERANCE
    # an independent check on a finer grid than the optimiser's
    dense = gait_margins(design, paper_sway.gait, rate=8 * RATE)
    assert dense.static.min() >= required - CHECK_TOLERANCE
    # and the fixed body does not: the sway is what makes it stable
    fixed = gait_margins(design, CrawlGait.from_design(design, sequence=PAPER_SEQUENCE), RATE)
    assert fixed.static.min() < 0


def test_sway_is_smooth_periodic_and_the_gait_takes_it(design, paper_sway):
    curve = paper_sway.gait.body_offset
    assert curve is paper_sway.sway.curve
    for order in range(3):
        assert np.abs(curve.joint_jumps(order)).max() < 1e-9
    gait = paper_sway.gait
    fixed = dataclasses.replace(gait, body_offset=None)
    t = np.linspace(0.0, 2 * gait.period, 201)
    body, fixed_body = gait.body(t)[0], fixed.body(t)[0]
    assert np.allclose(body[:, :2] - fixed_body[:, :2], curve(np.mod(t, gait.period)),
                       atol=1e-12)
    assert np.abs(body[:, :2] - fixed_body[:, :2]).max() > 0.01
    for leg in LEGS:  # feet are fixed in the world: the sway moves the body only
        assert np.allclose(gait.foot(leg, t, "world")[0], fixed.foot(leg, t, "world")[0],
                           atol=1e-12)


def test_swayed_gait_stays_in_the_workspace(design, paper_sway):
    plan = plan_motion(paper_sway.gait, rate=100.0)
    for i, leg in enumerate(LEGS):
        leg_frame = body_to_leg(plan.foot_body.position[:, i], design.hips.of(leg))
        lengths = inverse_kinematics(design.leg, leg_frame, design.cylinders)  # raises outside
        assert lengths.shape == (plan.times.size, 3) and np.isfinite(lengths).all()
        for j, cylinder in enumerate(design.cylinders.as_tuple()):
            assert cylinder.min <= lengths[:, j].min() <= lengths[:, j].max() <= cylinder.max
        assert np.ptp(lengths[:, 0]) > 0.01  # the leg moves: the plan is not degenerate


def test_no_sway_when_the_gait_is_already_stable(design):
    gait = CrawlGait.from_design(design, sequence=MCGHEE_FRANK_SEQUENCE, duty_factor=0.95)
    fixed = gait_margins(design, gait, RATE)
    assert fixed.static.min() > 0.006
    result = plan_sway(design, gait, required_margin=0.005, rate=RATE)
    assert max(result.sway.amplitude) < 1e-6


def test_higher_requirement_needs_more_sway(design, paper_sway):
    gait = CrawlGait.from_design(design, sequence=PAPER_SEQUENCE)
    more = plan_sway(design, gait, required_margin=0.1, rate=RATE)
    assert more.margins.static.min() >= 0.1 - CHECK_TOLERANCE
    assert more.sway.objective > paper_sway.sway.objective


def test_too_large_a_margin_says_why(design):
    gait = CrawlGait.from_design(design, sequence=PAPER_SEQUENCE)
    with pytest.raises(TrajectoryError, match=r"inscribed radius of only 212 mm"):
        plan_sway(design, gait, required_margin=0.3, rate=RATE)


def test_workspace_limited_sway_says_why(design):
    gait = CrawlGait.from_design(design, sequence=PAPER_SEQUENCE)
    with pytest.raises(TrajectoryError, match="legs' workspace limits the offset"):
        plan_sway(design, gait, rate=RATE, bounds=(0.001, 0.001))


def test_too_stiff_a_sway_says_why(design):
    gait = CrawlGait.from_design(design, sequence=PAPER_SEQUENCE)
    with pytest.raises(TrajectoryError, match="cannot move between consecutive support"):
        plan_sway(design, gait, required_margin=0.1, rate=RATE, knots=6)


def test_bad_inputs(design):
    schedule = cycle_schedule(CrawlGait.from_design(design), RATE)
    with pytest.raises(TrajectoryError, match="required margin"):
        optimise_sway(design, schedule, (0.0, 0.0), required_margin=-0.1)
    with pytest.raises(TrajectoryError, match="knots"):
        optimise_sway(design, schedule, (0.0, 0.0), knots=3)
    with pytest.raises(TrajectoryError, match="offsets"):
        optimise_sway(design, schedule, np.zeros((3, 2)))


def test_zmp_sway_meets_the_zmp_margin(design):
    gait = CrawlGait.from_design(design, sequence=MCGHEE_FRANK_SEQUENCE)
    result = plan_sway(design, gait, rate=RATE, zmp=True)
    required = design.stability.required_margin
    assert result.margins.zmp_static.min() >= required - CHECK_TOLERANCE
    dense = gait_margins(design, result.gait, rate=40 * RATE)  # finer than the check
    assert dense.zmp_static.min() >= required - CHECK_TOLERANCE


def test_zmp_by_hand_and_com_acceleration_of_a_swaying_point_mass(design):
    from quadcrawl.constants import GRAVITY
    from quadcrawl.model.mass_model import robot_model
    from quadcrawl.stability.margins import com_acceleration, zmp_of

    zmp, lever = zmp_of(np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, -2.0, 0.0]]))
    assert np.allclose(zmp, [[-1 / GRAVITY, 2 / GRAVITY]]) and lever[0] == 1 / GRAVITY
    # nearly massless legs: the COM is fixed to the body, its acceleration is the sway's
    light = dataclasses.replace(design, leg_masses=dataclasses.replace(
        design.leg_masses, hip=1e-9, thigh=1e-9, shank=1e-9, foot=1e-9))
    curve = spline_curve(np.array([[0.0, 0.05], [0.02, -0.03], [-0.01, 0.04], [0.0, -0.06],
                                   [0.01, 0.0]]), design.gait.period)
    gait = CrawlGait.from_design(light, body_offset=curve)
    t = np.linspace(0.1, 3.9, 17)
    acceleration = com_acceleration(robot_model(light), gait, t)
    assert np.allclose(acceleration[:, :2], curve.derivative(2)(t), atol=1e-5)
    assert np.allclose(acceleration[:, 2], 0.0, atol=1e-5)


def test_the_sway_samples_are_counted_per_cycle():
    from quadcrawl.stability.design_gait import MAX_SWAY_SAMPLES, MIN_SWAY_SAMPLES, sway_rate

    assert sway_rate(100.0, 4.0) == 100.0  # the reference robot: 400 samples, as asked
    assert sway_rate(25.0, 0.65) == MIN_SWAY_SAMPLES / 0.65  # 16 samples raised to 64
    assert round(sway_rate(100.0, 0.01) * 0.01) == MIN_SWAY_SAMPLES
    # a 60 s period costs what 1000 samples cost, not 6000
    assert round(sway_rate(100.0, 60.0) * 60.0) == MAX_SWAY_SAMPLES
    assert round(sway_rate(1000.0, 4.0) * 4.0) == MAX_SWAY_SAMPLES


def test_a_sway_at_a_coarse_rate_still_passes_its_check(design):
    # 1 Hz on a 4 s cycle is 4 samples: raised to MIN_SWAY_SAMPLES, the sway keeps the
    # margin on the dense check (it used to fail the check, an error naming nothing).
    from quadcrawl.stability.design_gait import CHECK_DENSITY, MIN_SWAY_SAMPLES

    result = plan_sway(design, rate=1.0)
    samples = result.margins.times.size - len(result.margins.schedule.events)
    assert samples >= CHECK_DENSITY * MIN_SWAY_SAMPLES - 1
    assert result.margins.static.min() >= design.stability.required_margin - CHECK_TOLERANCE
