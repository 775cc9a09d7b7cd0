"""The event-driven crawl inside the FPFC step: holds, smooth braking, release, timeout."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from quadcrawl.control.crawl_events import (
    BRAKE_TIME,
    DEADLINE_STEP,
    SEARCH_STEPS,
    advance_gait,
    touchdown_deadlines,
    triangle_margin,
)
from quadcrawl.control.fpfc import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    STATE_NAMES,
    FpfcController,
    fpfc_function,
    pack_inputs,
)
from quadcrawl.design import LEGS, load_design
from quadcrawl.design.design import BRAKING_TIME
from quadcrawl.design.loader import load_design as load_file
from quadcrawl.errors import DesignError
from quadcrawl.mathbackend.backend import NUMPY
from quadcrawl.mathbackend.operations import FLAG_ON
from quadcrawl.stability.design_gait import design_gait

SI = {name: i for i, name in enumerate(STATE_NAMES)}
OI = {name: i for i, name in enumerate(OUTPUT_NAMES)}
DT = 0.001


@pytest.fixture(scope="module")
def design():
    return load_design()


@pytest.fixture(scope="module")
def controller(design):
    return FpfcController.from_design(design, gait=design_gait(design))


def test_triangle_margin_is_signed_and_degenerate_is_outside():
    corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    assert triangle_margin(NUMPY, (0.2, 0.2), corners) == pytest.approx(0.2)
    assert triangle_margin(NUMPY, (0.2, 0.2), corners[::-1]) == pytest.approx(0.2)
    assert triangle_margin(NUMPY, (-0.1, 0.5), corners) == pytest.approx(-0.1)
    assert triangle_margin(NUMPY, (0.0, 0.0), [(0, 0), (1, 0), (2, 0)]) < -100


def walk(controller, seconds, withheld=None, until=0.0, lengths_noise=0.0, since=0.0):
    """Tick the step (CasADi) with a perfect servo (measured lengths = last commands) and loaded
    stance feet; ``withheld``: a leg whose foot finds no ground from ``since`` to ``until``
    [s]."""
    x = controller.initial_state(0.0)
    function = fpfc_function(controller.model)  # the exported graph (faster per tick)
    commands = None
    rows = []
    for k in range(round(seconds / DT)):
        t = (k + 1) * DT
        swing = {leg: x[SI[f"{leg}_swing"]] for leg in LEGS}
        forces = [0.0 if swing[leg] > FLAG_ON or (leg == withheld and since <= t < until) else 600.0
                  for leg in LEGS]
        if commands is None:
            tau = 0.0
            feet = np.stack([controller.model.gait.foot(leg, tau, "leg")[0] for leg in LEGS])
            from quadcrawl.kinematics import inverse_kinematics

            commands = inverse_kinematics(controller.model.leg, feet)
        u = pack_inputs(t, 0.0, 0.0, forces, commands)
        new, out = function(x, u)
        x, out = np.asarray(new).ravel(), np.asarray(out).ravel()
        commands = out[:24].reshape(2, 4, 3)[0]
        rows.append((t, x.copy(), out.copy()))
    return rows


def test_touchdown_deadlines_stop_the_body_before_the_sway_crosses_the_diagonal(design):
    """Front legs: just after their touch-down (the sway crosses the diagonal 0.2 s later);
    hind legs: the next lift-off, which waits for them anyway. No sway, no margin: the
    touch-down itself (plus the steps that start the hole search)."""
    gait = design_gait(design)
    com = FpfcController.from_design(design, gait=gait).model.com
    deadlines = touchdown_deadlines(gait, com, design.fpfc.liftoff_margin)
    after = {leg: (deadlines[leg] - gait.touch_down(leg)) % gait.period for leg in LEGS}
    next_lift = {leg: min((gait.lift_off(o) - gait.touch_down(leg)) % gait.period
                          for o in LEGS) for leg in LEGS}
    for leg in ("LF", "RF"):
        assert after[leg] == pytest.approx(SEARCH_STEPS * DEADLINE_STEP)
        assert after[leg] < 0.5 * next_lift[leg]
    for leg in ("LB", "RB"):
        assert after[leg] == pytest.approx(next_lift[leg])
    # the static margin at a front deadline is still most of the plan's
    from quadcrawl.gait.crawl import foot_body

    t = deadlines["LF"]
    feet = [tuple(np.asarray(foot_body(NUMPY, gait, o, t)[0])[:2]) for o in LEGS if o != "LF"]
    assert triangle_margin(NUMPY, com[:2], feet) > 0.03
    # a lower required margin never moves a deadline earlier
    loose = touchdown_deadlines(gait, com, 0.0)
    assert all((loose[leg] - gait.touch_down(leg)) % gait.period >= after[leg] - 1e-9
               for leg in LEGS)


def test_without_a_four_leg_phase_a_deadline_is_the_next_lift_off(design):
    """Duty factor 0.75 (the crawl's limit): a touch-down is the next leg's lift-off."""
    from quadcrawl.gait.crawl import CrawlGait

    gait = CrawlGait.from_design(replace(design, gait=replace(design.gait, duty_factor=0.75)))
    deadlines = touchdown_deadlines(gait, (0.0, 0.0, 0.0), design.fpfc.liftoff_margin)
    for leg in LEGS:
        assert min(abs((deadlines[leg] - gait.lift_off(o) + 1e-9) % gait.period - 1e-9)
                   for o in LEGS) < 1e-9


def test_a_late_front_foot_holds_the_body_at_its_deadline_and_it_slows_smoothly(controller):
    gait = controller.model.gait
    first = sorted(LEGS, key=gait.lift_off)[0]  # LF swings first
    deadline = touchdown_deadlines(gait, controller.model.com,
                                   controller.model.liftoff_margin)[first]
    rows = walk(controller, 2.0, withheld=first, until=1.4)
    t = np.array([r[0] for r in rows])
    tau = np.array([r[1][SI["gait_t"]] for r in rows])
    rate = np.array([r[1][SI["gait_rate"]] for r in rows])
    stalled = np.array([r[2][OI["stalled"]] for r in rows])
    lifted = np.array([r[1][SI["RB_swing"]] for r in rows])
    commands = np.array([r[2][:12] for r in rows])
    assert np.all(tau[t < 1.4] < deadline)  # held while LF finds no ground
    assert tau[np.searchsorted(t, 1.35)] > deadline - BRAKE_TIME  # ... but close to it
    assert tau[np.searchsorted(t, 1.35)] > gait.touch_down(first)  # its swing has ended
    assert rate[np.searchsorted(t, 1.3)] < 0.05 and stalled[np.searchsorted(t, 1.3)] == 1.0
    assert tau[-1] > deadline  # LF lands at 1.4 s: the gait goes on
    assert np.all(lifted[t < 1.4] == 0.0)  # nor did RB lift off meanwhile
    assert np.abs(np.diff(rate)).max() <= DT / 0.3 + 1e-12  # the rate ramps, never steps
    # no step in the commands: every tick's change is the fed-forward rate times the tick
    rates = np.array([r[2][12:24] for r in rows])
    jump = np.abs(np.diff(commands, axis=0) - rates[1:] * DT).max()
    assert jump < 2e-5, jump


def test_the_design_braking_time_sets_the_steps_ramp_and_its_deadlines(design, controller):
    """``stability.braking_time_s`` is the step's ramp and its deadlines' stop (issue 21.4):
    a slower stop brakes at the slower rate and shifts the stop's ZMP less, so no
    deadline comes earlier."""
    gait = controller.model.gait
    slower = FpfcController.from_design(
        load_design(overrides={"stability.braking_time_s": 0.6}), gait=gait)
    assert slower.model.braking_time == 0.6 and controller.model.braking_time == 0.3
    com, margin = controller.model.com, controller.model.liftoff_margin
    fast = touchdown_deadlines(gait, com, margin)
    assert touchdown_deadlines(gait, com, margin, 0.3) == fast  # the default is the key's
    slow = touchdown_deadlines(gait, com, margin, 0.6)
    assert all((slow[leg] - gait.touch_down(leg)) % gait.period
               >= (fast[leg] - gait.touch_down(leg)) % gait.period - 1e-9 for leg in LEGS)
    rows = walk(slower, 1.6, withheld="LF", until=1.4)
    steps = np.abs(np.diff([r[1][SI["gait_rate"]] for r in rows]))
    assert steps.max() <= DT / 0.6 + 1e-12 and steps.max() > 0.9 * DT / 0.6
    t = np.array([r[0] for r in rows])
    tau = np.array([r[1][SI["gait_t"]] for r in rows])
    assert tau[t < 1.4].max() < slow["LF"]  # held by the slower stop's deadline


def test_a_lift_off_waits_for_the_three_feet_that_remain(controller):
    """RB may not lift off while LB (one of the three that remain) carries no load."""
    gait = controller.model.gait
    lift = gait.lift_off("RB")
    rows = walk(controller, 1.8, withheld="LB", since=0.8, until=1.5)
    t = np.array([r[0] for r in rows])
    tau = np.array([r[1][SI["gait_t"]] for r in rows])
    lifted = np.array([r[1][SI["RB_swing"]] for r in rows])
    assert np.all(tau[t < 1.5] < lift) and np.all(lifted[t < 1.5] == 0.0)
    assert tau[np.searchsorted(t, 1.45)] > lift - BRAKE_TIME
    assert lifted[-1] == 1.0  # LB loaded again: RB lifts off
    timeout = np.array([r[2][OI["stall_timeout"]] for r in rows])
    assert not timeout.any()


def test_a_long_hold_is_reported_and_the_lift_off_still_waits(controller, design):
    rows = walk(controller, 4.4, withheld="LF", until=99.0)
    t = np.array([r[0] for r in rows])
    timeout = np.array([r[2][OI["stall_timeout"]] for r in rows])
    lifted = np.array([r[1][SI["RB_swing"]] for r in rows])
    start = t[timeout > FLAG_ON][0]
    held_from = t[np.array([r[2][OI["stalled"]] for r in rows]) > FLAG_ON][0]
    assert start - held_from == pytest.approx(design.fpfc.stall_timeout, abs=0.01)
    assert np.all(timeout[t > start] == 1.0)
    assert lifted.max() == 0.0  # LF never found ground: RB never lifts


def test_on_flat_ground_the_event_gait_keeps_time(controller):
    rows = walk(controller, 4.0)
    tau = np.array([r[1][SI["gait_t"]] for r in rows])
    assert tau[-1] == pytest.approx(4.0, abs=0.25)  # at most brief holds at lift-offs


def test_clock_timing_reads_the_plan_at_the_clock(design):
    clock = replace(design, gait=replace(design.gait, timing="clock"))
    controller = FpfcController.from_design(clock, gait=design_gait(design))
    rows = walk(controller, 1.2, withheld="LF", until=99.0)
    for t, x, out in rows:
        assert x[SI["gait_t"]] == t and out[OI["gait_time"]] == t and out[OI["stalled"]] == 0
    assert rows[-1][1][SI["RB_swing"]] == 1.0  # lifts off on time, foot found or not
    # the CasADi function of the clock variant agrees with NumPy
    function = fpfc_function(controller.model)
    rng = np.random.default_rng(0)
    for t, x, out in rows[::97]:
        u = np.zeros(len(INPUT_NAMES))
        u[: 3] = (t + 0.001, rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1))
        u[3:7] = rng.choice([0.0, 600.0], 4)
        u[7:19] = out[:12] + rng.normal(0, 0.005, 12)
        u[19:] = 1.0
        new, outputs = function(x, u)
        expected = controller.step(x, u)
        np.testing.assert_allclose(np.asarray(new).ravel(), expected[0], atol=1e-12)
        np.testing.assert_allclose(np.asarray(outputs).ravel(), expected[1], atol=1e-12)


def test_timing_and_the_new_fpfc_keys_are_checked(tmp_path):
    for text, message in (('[gait]\ntiming = "wall"\n', r"gait.timing.*events"),
                          ("[fpfc]\nliftoff_margin = -0.01\n", r"fpfc.liftoff_margin"),
                          ("[fpfc]\nstall_timeout_s = 0\n", r"fpfc.stall_timeout_s")):
        path = tmp_path / "d.toml"
        path.write_text(text, encoding="utf-8")
        with pytest.raises(DesignError, match=message):
            load_file(str(path))


def brake_ramp(braking_time, dt=DT):
    """Rates and gait-time speeds [1] of :func:`advance_gait` braking at full speed toward a
    lift-off held for good (``event_timing``'s call: the lift-off's gait time with the flag
    "allowed" off)."""
    period, liftoff = 4.0, 2.0
    old = {"gait_t": liftoff - 2.0 * braking_time, "gait_rate": 1.0, "stall": 0.0}
    rates, speeds = [], []
    for _ in range(int(4.0 * braking_time / dt)):
        tau, rate, stall, _holding = advance_gait(NUMPY, [(liftoff, 0.0)], period, dt, old,
                                                  braking_time)
        assert tau < liftoff  # never passes the held lift-off
        speeds.append(float(tau - old["gait_t"]) / dt)
        old = {"gait_t": tau, "gait_rate": rate, "stall": stall}
        rates.append(float(rate))
    return np.asarray(rates), np.asarray(speeds)


@pytest.mark.parametrize("braking_time", [0.2, BRAKING_TIME, 1.2])
def test_a_held_liftoff_brakes_linearly_over_the_braking_time(braking_time):
    """The stop is the key's: the rate falls from 1 to 0 at 1 / braking_time per second and
    lasts braking_time (the old fixed 0.15 s braking distance cut a longer ramp short: at
    1.0 s the rate fell to 0 in about 25 ms, and a shorter one followed ``left / 0.15``)."""
    rates, speeds = brake_ramp(braking_time)
    braking = np.flatnonzero(rates < 1.0)
    stopped = rates < 1e-6  # then the rate creeps toward 0 with the gap left (halved a tick)
    first, last = braking[0], int(np.argmax(stopped))
    assert stopped[last:].all()
    assert (last - first + 1) * DT == pytest.approx(braking_time, abs=2 * DT)
    slope = np.diff(rates[first - 1:last + 1]) / DT
    assert slope == pytest.approx(-1.0 / braking_time, rel=1e-4)
    # the gait time moves at that rate (the old code's cap at half the gap left stopped it
    # while the rate was still high); only in the ramp's last tenth, where the tick's
    # discretisation leaves it half a tick of gait time short, does the cap take over
    moving = rates > 0.1
    assert np.abs(speeds - rates)[moving].max() < 3 * DT / braking_time
