"""The stoppable sway (issue 21.4): a braking stop begun anywhere keeps its ZMP inside.

The check here is independent of the optimiser: it takes the Pinocchio centre of mass of
the swayed gait on a grid denser than, and offset from, the optimiser's and the plan
check's, differentiates it itself, and measures the stop's zero-moment point
``c + (c_z / g) / T_b * c'`` against SciPy's convex hull of the feet on the ground. It
never reads the spline's ``s + lead s'`` the optimiser constrains, nor the MarginTrace.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from quadcrawl.constants import GRAVITY
from quadcrawl.design import LEGS, load_design
from quadcrawl.errors import NoSwayError, TrajectoryError
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.model.mass_model import robot_model
from quadcrawl.stability.design_gait import design_gait, gait_margins, plan_sway

#: Rate [Hz] of the independent check: 1.5 times the plan check's (4 x 100 Hz), offset
#: by half a step, so its samples fall between the ones the sway was checked on.
DENSE_RATE = 600.0
#: Step [s] of the check's own central differences (the margins module uses 1 ms).
STEP = 1e-4
#: What the continuous margin may lose between the plan check's samples [m] (the plan
#: keeps the margin at its 400 Hz samples to 1e-9 m; the curvature of a 2.5 ms step).
BETWEEN_SAMPLES = 2e-4


def _com(model, gait, times):
    body = gait.body(times)[0]
    feet = np.stack([gait.foot(leg, times, "body")[0] for leg in LEGS], axis=1)
    return model.center_of_mass(model.configuration_from_feet(body, feet, False))


def _samples(gait):
    """(time [s], legs not on the ground) over one period: the dense grid and the events.

    At a support event the moving foot does not carry (a lift-off has left, a touch-down
    has not landed): the three-foot support, the smallest the stop can have.
    """
    period = gait.period
    grid = (np.arange(round(DENSE_RATE * period)) + 0.5) / DENSE_RATE
    swinging = {leg: gait.phase_of(leg, grid)[0] for leg in LEGS}
    out = [(float(t), {leg for leg in LEGS if swinging[leg][k]}) for k, t in enumerate(grid)]
    for leg in LEGS:
        for event in (gait.lift_off(leg), gait.touch_down(leg)):
            out.append((float(event % period), {leg}))
    return out


def stop_margins_by_hand(design, gait):
    """The stop margin [m] at every sample of :func:`_samples`, from Pinocchio and SciPy."""
    model = robot_model(design)
    samples = _samples(gait)
    times = np.array([t for t, _ in samples])
    com = _com(model, gait, times)
    velocity = (_com(model, gait, times + STEP) - _com(model, gait, times - STEP)) / (2 * STEP)
    lead = com[:, 2] / GRAVITY / design.stability.braking_time
    point = com[:, :2] + lead[:, None] * velocity[:, :2]
    world = np.stack([gait.foot(leg, times, "world")[0][:, :2] for leg in LEGS], axis=1)
    margins = []
    for k, (_, lifted) in enumerate(samples):
        feet = world[k, [i for i, leg in enumerate(LEGS) if leg not in lifted]]
        hull = ConvexHull(feet)  # rows n . x + d <= 0 inside, n unit and outward
        margins.append(-float(np.max(hull.equations[:, :2] @ point[k] + hull.equations[:, 2])))
    return times, np.array(margins)


@pytest.fixture(scope="module")
def stoppable():
    return load_design(overrides={"stability.stoppable": True})


@pytest.fixture(scope="module")
def stoppable_gait(stoppable):
    return design_gait(stoppable)  # the design's own gait, through the sway cache


def test_the_stoppable_sway_keeps_the_stop_margin_over_the_whole_plan(stoppable,
                                                                     stoppable_gait):
    required = stoppable.stability.required_margin
    _, margins = stop_margins_by_hand(stoppable, stoppable_gait)
    assert margins.min() >= required - BETWEEN_SAMPLES
    # the gait is periodic, so one period is the whole plan: the sway has the period
    curve = stoppable_gait.body_offset
    assert curve.t1 - curve.t0 == pytest.approx(stoppable_gait.period)
    assert max(np.ptp(curve(np.linspace(curve.t0, curve.t1, 200)), axis=0)) > 0.05


def test_the_reported_stop_margin_is_the_one_measured_by_hand(stoppable, stoppable_gait):
    trace = gait_margins(stoppable, stoppable_gait)
    times, margins = stop_margins_by_hand(stoppable, stoppable_gait)
    assert trace.stop_static is not None
    # the trace samples the period from 0, the check from half a step: compare the events
    # (to the error of the trace's 1 ms central differences of the velocity)
    for t, expected in zip(times[-8:], margins[-8:], strict=True):
        k = [e.index for e in trace.schedule.events if abs(e.time % stoppable_gait.period
                                                          - t) < 1e-9]
        assert k and trace.stop_static[k[0]] == pytest.approx(expected, abs=1e-5)
    assert trace.summary()["min_stop_margin_m"] == pytest.approx(float(trace.stop_static.min()))


def test_the_plain_sway_fails_the_stop_check(design):
    """The check can fail: the plain sway keeps the static margin, not the stop's."""
    assert not design.stability.stoppable
    plain = design_gait(design)
    required = design.stability.required_margin
    assert gait_margins(design, plain).static.min() >= required - BETWEEN_SAMPLES
    _, margins = stop_margins_by_hand(design, plain)
    assert margins.min() < required - 0.02  # about -8 mm against the required 50 mm


def test_an_impossible_stop_is_named_as_the_cause():
    """A stop too hard for any sway (the shortest braking time the loader allows, 25 ms)
    says the stop is what fails and names its keys, not the plain sway's remedies (the
    plain sway exists: the duty factor, the knots and the margin are not the cause)."""
    design = load_design(overrides={"stability.stoppable": True,
                                    "stability.braking_time_s": 0.025})
    plan_sway(design, stoppable=False)  # the plain sway exists
    with pytest.raises(NoSwayError) as info:
        plan_sway(design)
    message = str(info.value)
    assert "zero-moment point of a stop in 0.025 s" in message
    assert "lengthen stability.braking_time_s" in message
    assert "stability.stoppable = false" in message
    assert "raise the duty factor" not in message


@pytest.mark.parametrize("overrides", [
    pytest.param({"payload.com": [0.08, -0.05, 0.3]}, id="off-centre"),  # forward, right
    # two more sway optimisations each: in the full suite, not the quick loop
    pytest.param({"payload.mass": 180.0}, id="heavier", marks=pytest.mark.slow),
    pytest.param({"stability.braking_time_s": 0.5, "payload.com": [-0.06, 0.04, 0.35]},
                 id="slower-stop", marks=pytest.mark.slow),
])
def test_other_designs_keep_the_stop_margin(overrides):
    design = load_design(overrides={**overrides, "stability.stoppable": True})
    result = plan_sway(design)
    required = design.stability.required_margin
    _, margins = stop_margins_by_hand(design, result.gait)
    assert margins.min() >= required - BETWEEN_SAMPLES
    plain = plan_sway(design, stoppable=False)
    _, plain_margins = stop_margins_by_hand(design, plain.gait)
    assert plain_margins.min() < margins.min()  # the constraint is what keeps it


@pytest.mark.slow(minutes=3)
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mass=st.floats(40.0, 200.0), x=st.floats(-0.1, 0.1), y=st.floats(-0.07, 0.07),
       braking=st.floats(0.2, 0.6), required=st.floats(0.02, 0.06))
def test_drawn_designs_keep_the_stop_margin_or_say_why(mass, x, y, braking, required):
    design = load_design(overrides={
        "payload.mass": mass, "payload.com": [x, y, 0.3], "stability.stoppable": True,
        "stability.braking_time_s": braking, "stability.required_margin": required})
    try:
        result = plan_sway(design, CrawlGait.from_design(design))
    except TrajectoryError as error:  # no stoppable sway: it says why, and is drawn again
        assert "margin" in str(error) or "workspace" in str(error)
        assume(False)
    _, margins = stop_margins_by_hand(design, result.gait)
    assert margins.min() >= required - BETWEEN_SAMPLES
