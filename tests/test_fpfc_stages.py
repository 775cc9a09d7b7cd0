"""Issue 20.3: the FPFC step as the paper's law and one switched stage per extension.

Each extension is tested at the pure step (NumPy): in a tick where it acts, it changes
what it should when it runs and leaves the paper's value when it does not. The default
(every extension) is the step of before the stages: the golden NumPy module of
``tests/golden/export`` (generated before the restructuring) gives the same outputs.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from quadcrawl.control.crawl_events import RAMP_TIME
from quadcrawl.control.fpfc import (
    EXTENSION_STAGES,
    INPUT_NAMES,
    OUTPUT_NAMES,
    STATE_NAMES,
    FpfcController,
    FpfcInputs,
    FpfcModel,
    FpfcOutputs,
    FpfcState,
    Reflexes,
    _deadlines,
    fpfc_function,
    pack_inputs,
    share_loads,
)
from quadcrawl.design import load_design
from quadcrawl.design.design import (
    FPFC_DEFAULT_EXTENSIONS,
    FPFC_EXTENSIONS,
    FPFC_UNHASHED_EXTENSIONS,
    LEGS,
)
from quadcrawl.errors import DesignError
from quadcrawl.export import codegen
from quadcrawl.export.library import load_python_module
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics.equations import CYLINDERS
from quadcrawl.kinematics.leg import fk_jacobian, forward_kinematics, inverse_kinematics
from quadcrawl.mathbackend.backend import NUMPY

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "export"
SI = {name: i for i, name in enumerate(STATE_NAMES)}
OI = {name: i for i, name in enumerate(OUTPUT_NAMES)}
DT = 1e-3


@pytest.fixture(scope="module")
def plain(design) -> CrawlGait:
    """The reference's gait without its sway (the golden module's plan)."""
    return CrawlGait.from_design(design)


@pytest.fixture(scope="module")
def full(design, plain) -> FpfcModel:
    return FpfcModel.from_design(design, gait=plain)


def run(model: FpfcModel, x, u):
    return FpfcController(model).step(x, u)


def only(model: FpfcModel, *names: str) -> FpfcModel:
    return replace(model, extensions=names)


def without(model: FpfcModel, name: str) -> FpfcModel:
    return replace(model, extensions=tuple(e for e in model.extensions if e != name))


def on_plan(gait: CrawlGait, design, t: float, forces=(600.0,) * 4, contact=True,
            roll=0.0) -> np.ndarray:
    """Inputs of a robot exactly on ``gait``'s plan at ``t``."""
    lengths = inverse_kinematics(design.leg, np.stack([gait.foot(leg, t, "leg")[0]
                                                       for leg in LEGS]))
    return pack_inputs(t, roll, 0.0, forces, lengths, contact, True)


def start(model: FpfcModel, t: float, **entries) -> np.ndarray:
    x = FpfcController(model).initial_state(t - DT)
    for name, value in entries.items():
        x[SI[name]] = value
    return x


def swing_time(gait: CrawlGait, leg: str, progress: float) -> float:
    return gait.lift_off(leg) + progress * gait.swing_duration


# --- The key ---------------------------------------------------------------------------


def test_the_key_defaults_to_the_default_set_and_takes_any_subset():
    assert load_design().fpfc.extensions == FPFC_DEFAULT_EXTENSIONS
    assert set(FPFC_EXTENSIONS) - set(FPFC_DEFAULT_EXTENSIONS) == {"load_sharing", "slip_reflex"}
    assert "edge_reflex" in FPFC_DEFAULT_EXTENSIONS  # errata S11
    assert load_design(overrides={"fpfc.extensions": []}).fpfc.extensions == ()
    some = load_design(overrides={"fpfc.extensions": ["soft_swing", "events"]})
    assert some.fpfc.extensions == ("events", "soft_swing")  # the order of the stages
    model = FpfcModel.from_design(some, gait=CrawlGait.from_design(some))
    assert model.extensions == ("events", "soft_swing")


@pytest.mark.parametrize("value", [["levelling", "hover"], "events", [1], ["events", "events"]])
def test_a_bad_extension_list_is_a_located_error(value):
    with pytest.raises(DesignError, match=r"fpfc\.extensions") as error:
        load_design(overrides={"fpfc.extensions": value})
    if value == ["levelling", "hover"]:
        assert '"hover"' in str(error.value)
        assert all(name in str(error.value) for name in FPFC_EXTENSIONS)


def test_a_model_refuses_an_unknown_extension(full):
    with pytest.raises(DesignError, match=r"fpfc\.extensions.*levelling.*'hover'"):
        replace(full, extensions=("hover",))


def test_a_model_runs_at_most_one_twist_law(design):
    with pytest.raises(DesignError, match=r"fpfc\.extensions: expected at most one of"):
        load_design(overrides={"fpfc.extensions": ["diagonal_balance", "load_sharing"]})
    both_laws = replace(design, fpfc=replace(
        design.fpfc, extensions=("diagonal_balance", "load_sharing")))  # past the loader
    with pytest.raises(DesignError, match=r"fpfc\.extensions.*at most one of.*got both"):
        FpfcModel.from_design(both_laws, gait=CrawlGait.from_design(both_laws))


def test_the_default_key_keeps_the_design_hash_of_the_goldens(design):
    header = (GOLDEN / "quadcrawl.h").read_text(encoding="utf-8")
    golden = re.search(r"Design hash: (sha256:[0-9a-f]+)", header).group(1)
    assert codegen.design_digest(design) == golden
    paper = replace(design, fpfc=replace(design.fpfc, extensions=()))
    assert codegen.design_digest(paper) != golden
    # the default set before edge_reflex joined it keeps the hash of before the key
    # (the goldens' until errata S11), the new default has its own
    before = replace(design, fpfc=replace(design.fpfc, extensions=FPFC_UNHASHED_EXTENSIONS))
    assert codegen.design_digest(before) == "sha256:2079c269e52211af" != golden


# --- The default is the step of before; the paper alone differs --------------------------


def test_the_default_step_is_the_golden_one_and_the_paper_alone_differs(design, full, plain):
    module = load_python_module(GOLDEN / "quadcrawl_generated.py")
    rng = np.random.default_rng(3)
    times = rng.uniform(0.0, 2 * plain.period, 300)
    x = FpfcController(full).initial_state(times - DT)
    x[:, SI["gait_t"]] = times - DT
    u = np.stack([on_plan(plain, design, t, forces=rng.choice([0.0, 600.0], 4),
                          roll=rng.normal(0.0, 0.03)) for t in times])
    new, out = run(full, x, u)
    for k in range(len(times)):
        golden_new, golden_out = module.fpfc_step(x[k], u[k])
        np.testing.assert_allclose(new[k], golden_new, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[k], golden_out, rtol=0, atol=1e-12)
    paper_new, paper_out = run(only(full), x, u)
    assert np.isfinite(paper_new).all() and np.isfinite(paper_out).all()
    assert np.abs(paper_out - out).max() > 1e-3


def test_every_extension_has_one_documented_stage():
    assert tuple(EXTENSION_STAGES) == FPFC_EXTENSIONS
    for name, stage in EXTENSION_STAGES.items():
        assert stage.__doc__ and f"``{name}``" in stage.__doc__, name


def test_the_named_slices_keep_the_flat_layout():
    entries = list(range(len(STATE_NAMES)))
    state = FpfcState.of(entries)
    assert state.entries() == entries
    assert state.legs["LB"].hole == SI["LB_hole"] and state.body_height == SI["body_height"]
    by = {leg: [f"{leg}_{cy}" for cy in CYLINDERS] for leg in LEGS}
    out = FpfcOutputs({leg: [n + "_cmd" for n in by[leg]] for leg in LEGS},
                      {leg: [n + "_rate" for n in by[leg]] for leg in LEGS}, "attitude_active",
                      {leg: f"{leg}_dl" for leg in LEGS},
                      {leg: f"{leg}_force_scale" for leg in LEGS}, "gait_time", "stalled",
                      "stall_timeout", "fault")
    assert tuple(out.entries()) == OUTPUT_NAMES


# --- One switch per extension ------------------------------------------------------------


def test_levelling(design, full, plain):
    t = 0.8
    x = start(full, t, level_roll=0.01)
    u = on_plan(plain, design, t, roll=np.radians(1.0))  # below the 2 deg thresholds
    on_new, on_out = run(only(full, "levelling"), x, u)
    off_new, off_out = run(only(full), x, u)
    rate = full.attitude.level_rate
    assert on_new[SI["level_roll"]] == pytest.approx(0.01 + rate * DT * np.radians(1.0))
    assert abs(on_out[OI["LF_dl"]]) > 1e-3
    assert off_new[SI["level_roll"]] == 0.0 and off_out[OI["LF_dl"]] == 0.0
    assert run(without(full, "levelling"), x, u)[0][SI["level_roll"]] == 0.0


def test_events(design, full, plain):
    t = plain.lift_off("LB") - 0.05  # a lift-off 50 ms ahead, not allowed (no force)
    x = start(full, t)
    u = on_plan(plain, design, t, forces=(0.0,) * 4)
    on_out = run(only(full, "events"), x, u)[1]
    off_out = run(only(full), x, u)[1]
    assert on_out[OI["stalled"]] == 1.0 and on_out[OI["gait_time"]] < t
    assert off_out[OI["stalled"]] == 0.0 and off_out[OI["gait_time"]] == t
    assert run(without(full, "events"), x, u)[1][OI["gait_time"]] == t


def test_deadlines(design, full, plain):
    events = only(full, "events")
    lifts = [plain.lift_off(leg) for leg in LEGS]

    def clear(tau):  # the gait time left to the nearest lift-off [s]
        return min((lift - tau) % plain.period for lift in lifts)

    leg, deadline = max(_deadlines(events).items(), key=lambda item: clear(item[1] - 0.05))
    tau = deadline - 0.05
    assert clear(tau) > 0.2  # no lift-off brakes the gait here
    x = start(full, tau + DT, gait_t=tau, **{f"{leg}_touched": 0.0})
    forces = [0.0 if other == leg else 600.0 for other in LEGS]
    u = on_plan(plain, design, tau + DT, forces=forces)
    on_out = run(only(full, "events", "deadlines"), x, u)[1]
    off_out = run(events, x, u)[1]
    assert on_out[OI["stalled"]] == 1.0 and off_out[OI["stalled"]] == 0.0
    assert run(without(full, "deadlines"), x, u)[1][OI["stalled"]] == 0.0


def test_body_height(design, full, plain):
    t = 0.8
    x = start(full, t, **{f"{leg}_ground": 0.05 for leg in LEGS})
    u = on_plan(plain, design, t)
    on_new, on_out = run(only(full, "body_height"), x, u)
    off_new, off_out = run(only(full), x, u)
    assert on_new[SI["body_height"]] == pytest.approx(0.05 * DT / full.settings.height_time)
    assert off_new[SI["body_height"]] == 0.0
    assert np.abs(on_out[:12] - off_out[:12]).max() > 1e-6  # every target moves
    assert run(without(full, "body_height"), x, u)[0][SI["body_height"]] == 0.0


def test_expected_ground(design, full, plain):
    leg = "LF"
    t = swing_time(plain, leg, 0.9)
    x = start(full, t, **{f"{o}_ground": 0.05 for o in LEGS if o != leg})
    u = on_plan(plain, design, t, forces=(0.0, 600.0, 600.0, 600.0))  # LF not yet down
    on_out = run(only(full, "expected_ground"), x, u)[1]
    off_out = run(only(full), x, u)[1]
    lf = [OI[f"{leg}_{cy}_cmd"] for cy in CYLINDERS]
    stance = [OI[f"RB_{cy}_cmd"] for cy in CYLINDERS]
    assert np.abs(on_out[lf] - off_out[lf]).max() > 1e-3  # the swing aims higher
    np.testing.assert_array_equal(on_out[stance], off_out[stance])
    assert np.abs(run(without(full, "expected_ground"), x, u)[1][lf]
                  - run(full, x, u)[1][lf]).max() > 1e-3


def test_diagonal_balance(design, full, plain):
    t = 0.8 + plain.period / 2
    assert not any(plain.phase_of(leg, t)[0] for leg in LEGS)  # four feet down
    x = start(full, t)
    u = on_plan(plain, design, t, forces=(1500.0, 100.0, 100.0, 1500.0))  # LF, RB loaded
    on_new = run(only(full, "diagonal_balance"), x, u)[0]
    off_new = run(only(full), x, u)[0]
    assert on_new[SI["LF_ground"]] > 0.0 > on_new[SI["RF_ground"]]
    assert off_new[SI["LF_ground"]] == 0.0 == off_new[SI["RF_ground"]]
    assert run(without(full, "diagonal_balance"), x, u)[0][SI["LF_ground"]] == 0.0


def test_lost_ground(design, full, plain):
    t = 0.8 + plain.period / 2
    x = start(full, t, LF_unloaded=0.2)  # past the seek delay
    u = on_plan(plain, design, t, forces=(0.0, 600.0, 600.0, 1200.0))  # no diagonal twist
    on_new, on_out = run(only(full, "lost_ground"), x, u)
    off_new, off_out = run(only(full), x, u)
    assert on_new[SI["LF_unloaded"]] == pytest.approx(0.2 + DT)
    assert on_new[SI["LF_ground"]] == pytest.approx(-full.settings.seek_speed * DT)
    assert off_new[SI["LF_unloaded"]] == 0.0 and off_new[SI["LF_ground"]] == 0.0
    rates = [OI[f"LF_{cy}_rate"] for cy in CYLINDERS]
    assert np.abs(on_out[rates] - off_out[rates]).max() > 1e-4  # it extends
    assert run(without(full, "lost_ground"), x, u)[0][SI["LF_ground"]] == 0.0


def test_snag_climb(design, full, plain):
    leg = "LF"
    t = swing_time(plain, leg, 0.3)  # rising: after snag_progress, before latch_progress
    x = start(full, t, **{f"{leg}_touched": 0.0, f"{leg}_swing": 1.0})
    u = on_plan(plain, design, t)  # a force on the swinging foot
    on_new, on_out = run(only(full, "snag_climb"), x, u)
    off_new, off_out = run(only(full), x, u)
    assert on_new[SI["LF_climb"]] == pytest.approx(full.settings.climb_speed * DT)
    assert on_new[SI["LF_hold"]] > 0.0
    assert off_new[SI["LF_climb"]] == 0.0 == off_new[SI["LF_hold"]]
    lf = [OI[f"{leg}_{cy}_rate"] for cy in CYLINDERS]
    assert np.abs(on_out[lf] - off_out[lf]).max() > 1e-3  # it lifts faster, stops advancing
    assert run(without(full, "snag_climb"), x, u)[0][SI["LF_climb"]] == 0.0


def _lengths(design, gait: CrawlGait, t: float, shift: dict[str, tuple[float, ...]]
             ) -> np.ndarray:
    """Measured lengths of the plan's feet at ``t``, some moved by ``shift`` (leg frame [m])."""
    feet = np.stack([np.add(gait.foot(leg, t, "leg")[0], shift.get(leg, (0.0, 0.0, 0.0)))
                     for leg in LEGS])
    return inverse_kinematics(design.leg, feet)


def _foot_velocity(design, out: np.ndarray, leg: str) -> np.ndarray:
    """The commanded foot velocity of ``leg``, leg frame (x forward, z down) [m/s]."""
    commands = out[[OI[f"{leg}_{cy}_cmd"] for cy in CYLINDERS]]
    rates = out[[OI[f"{leg}_{cy}_rate"] for cy in CYLINDERS]]
    return fk_jacobian(design.leg, commands) @ rates


def test_edge_reflex_stops_the_foot_and_lifts_it_over_the_face(design, full, plain):
    leg = "LF"
    t = swing_time(plain, leg, 0.7)  # late: from latch_progress on, still swinging
    x = start(full, t, **{f"{leg}_touched": 0.0, f"{leg}_swing": 1.0})
    trailing = pack_inputs(t, 0.0, 0.0, (400.0, 600.0, 600.0, 600.0),
                           _lengths(design, plain, t, {leg: (-0.05, 0.0, 0.0)}), True, True)
    on_new, on_out = run(only(full, "edge_reflex"), x, trailing)
    off_new, off_out = run(only(full), x, trailing)
    # off: the paper latches the ground and holds the height while the plan drives on
    assert off_new[SI["LF_touched"]] == 1.0 and off_new[SI["LF_climb"]] == 0.0
    off_v = _foot_velocity(design, off_out, leg)
    assert off_v[0] > 0.1 and abs(off_v[2]) < 1e-6
    # on: a face, no latch; the foot stands still over the ground and rises
    assert on_new[SI["LF_touched"]] == 0.0
    assert on_new[SI["LF_climb"]] > 0.0 and on_new[SI["LF_hold"]] > 0.0
    on_v = _foot_velocity(design, on_out, leg)
    assert on_v[0] < -0.5 * plain.body_speed  # the body moves on, the foot stays
    assert on_v[2] == pytest.approx(-full.settings.climb_speed, rel=1e-6)  # up: z points down
    assert off_plan_v(design, full, plain, t, leg)[2] > 0.1  # the plan itself descends
    # the target: the measured foot raised by climb_speed x dt
    on_cmd = forward_kinematics(design.leg, on_out[[OI[f"LF_{cy}_cmd"] for cy in CYLINDERS]])
    measured = np.add(plain.foot(leg, t, "leg")[0], (-0.05, 0.0, 0.0))
    assert on_cmd[2] == pytest.approx(measured[2] - full.settings.climb_speed * DT, abs=1e-9)
    # a force on a foot that follows its command is a top face: the paper's latch
    on_plan_new = run(only(full, "edge_reflex"), x, on_plan(plain, design, t))[0]
    assert on_plan_new[SI["LF_touched"]] == 1.0 and on_plan_new[SI["LF_climb"]] == 0.0
    # it needs no snag_climb, and the edge_lag decides
    lax = replace(full, reflexes=replace(full.reflexes, edge_lag=0.08))
    assert run(only(lax, "edge_reflex"), x, trailing)[0][SI["LF_touched"]] == 1.0
    assert run(without(full, "edge_reflex"), x, trailing)[0][SI["LF_touched"]] == 1.0


def off_plan_v(design, full, plain, t: float, leg: str) -> np.ndarray:
    """The commanded foot velocity of ``leg`` in its free swing (no contact) at ``t``."""
    x = start(full, t, **{f"{leg}_touched": 0.0, f"{leg}_swing": 1.0})
    u = on_plan(plain, design, t, forces=[0.0 if o == leg else 600.0 for o in LEGS])
    return _foot_velocity(design, run(only(full), x, u)[1], leg)


def _slipping(design, full, plain, leg: str = "LF", progress: float = 0.4):
    """A state with ``leg`` mid-swing and RB unloaded for 0.2 s (past slip_delay)."""
    t = swing_time(plain, leg, progress)
    x = start(full, t, **{f"{leg}_touched": 0.0, f"{leg}_swing": 1.0, "RB_unloaded": 0.2})
    return t, x


def test_slip_reflex_sets_the_swing_down_and_holds_the_gait(design, full, plain):
    t, x = _slipping(design, full, plain)
    lost = on_plan(plain, design, t, forces=(0.0, 600.0, 600.0, 0.0))  # RB carries nothing
    model = only(full, "events", "slip_reflex")
    on_new, on_out = run(model, x, lost)
    off_new, off_out = run(only(full, "events"), x, lost)
    assert off_out[OI["stalled"]] == 0.0 and off_new[SI["gait_t"]] == pytest.approx(t)
    assert off_new[SI["LF_hole"]] == 0.0
    # on: the gait brakes at once (over the event timing's ramp), the swinging LF sets down
    rate = 1.0 - DT / RAMP_TIME
    assert on_out[OI["stalled"]] == 1.0 and on_new[SI["gait_rate"]] == pytest.approx(rate)
    assert on_new[SI["gait_t"]] == pytest.approx(x[SI["gait_t"]] + rate * DT)
    assert on_new[SI["LF_hole"]] == pytest.approx(full.reflexes.setdown_speed * DT)
    setdown = _foot_velocity(design, on_out, "LF") - rate * _foot_velocity(design, off_out, "LF")
    # (the two commands lie 0.5 mm apart: their Jacobians differ by that)
    assert setdown == pytest.approx([0.0, 0.0, full.reflexes.setdown_speed], abs=1e-4)
    # a stance foot that carries load and keeps its track raises no alarm
    good = run(model, x, on_plan(plain, design, t, forces=(0.0, 600.0, 600.0, 600.0)))
    assert good[1][OI["stalled"]] == 0.0 and good[0][SI["LF_hole"]] == 0.0
    # an unloaded foot within slip_delay is not lost yet
    fresh = x.copy()
    fresh[SI["RB_unloaded"]] = 0.0
    assert run(model, fresh, lost)[1][OI["stalled"]] == 0.0
    assert run(without(full, "slip_reflex"), x, lost)[0][SI["LF_hole"]] == 0.0


def test_slip_hold_brakes_over_the_designs_braking_time(design, full, plain):
    """The slip reflex's hold ramps the rate over ``stability.braking_time_s``, the event
    timing's ramp, not the default 0.3 s."""
    t, x = _slipping(design, full, plain)
    lost = on_plan(plain, design, t, forces=(0.0, 600.0, 600.0, 0.0))
    slower = FpfcModel.from_design(load_design(overrides={"stability.braking_time_s": 0.5}),
                                   gait=plain)
    assert slower.braking_time == 0.5
    rates = {}
    for name, model in (("default", full), ("slower", slower)):
        new, out = run(only(model, "events", "slip_reflex"), x, lost)
        assert out[OI["stalled"]] == 1.0
        rates[name] = new[SI["gait_rate"]]
    assert rates["default"] == pytest.approx(1.0 - DT / RAMP_TIME)
    assert rates["slower"] == pytest.approx(1.0 - DT / 0.5)
    assert rates["slower"] > rates["default"]


def test_slip_reflex_sees_a_sliding_stance_foot(design, full, plain):
    t, x = _slipping(design, full, plain)
    x[SI["RB_unloaded"]] = 0.0
    model = only(full, "events", "slip_reflex")
    for shift, alarm in (((0.03, 0.0, 0.0), 1.0), ((0.0, 0.025, 0.0), 1.0),
                         ((0.012, 0.012, 0.0), 0.0)):  # 1.7 cm < slip_limit
        u = pack_inputs(t, 0.0, 0.0, (0.0, 600.0, 600.0, 600.0),
                        _lengths(design, plain, t, {"RB": shift}), True, True)
        new, out = run(model, x, u)
        assert out[OI["stalled"]] == alarm, shift
        assert (new[SI["LF_hole"]] > 0.0) == bool(alarm), shift


def test_slip_reflex_holds_until_three_feet_carry_load_and_then_lifts_back(design, full, plain):
    t, x = _slipping(design, full, plain, progress=0.1)  # still early when the ramp has held
    model = only(full, "events", "slip_reflex")
    lost = on_plan(plain, design, t, forces=(0.0, 600.0, 600.0, 0.0))
    ticks = int(RAMP_TIME / DT) + 20
    for _ in range(ticks):  # still lost: the foot sets down, the gait brakes to a hold
        x = run(model, x, lost)[0]
        lost[0] += DT
    held = x[SI["gait_t"]]
    assert x[SI["gait_rate"]] == 0.0 and held < t + RAMP_TIME / 2  # the ramp's distance
    x = run(model, x, lost)[0]
    lost[0] += DT
    assert x[SI["gait_t"]] == held and x[SI["stall"]] >= (ticks + 1) * DT - 1e-9
    depth = x[SI["LF_hole"]]
    bound = full.settings.hole_depth + plain.step_height
    assert depth == pytest.approx(min((ticks + 1) * full.reflexes.setdown_speed * DT, bound))
    touching = lost.copy()  # LF finds the ground: it props the body, the depth stays
    touching[3] = 400.0
    x = run(model, x, touching)[0]
    assert x[SI["LF_hole"]] == depth and x[SI["LF_touched"]] == 0.0
    back = touching.copy()  # RB carries load again: the gait ramps up, LF lifts back
    back[0] += DT
    back[6] = 600.0
    depth = x[SI["LF_hole"]]
    new = run(model, x, back)[0]
    assert new[SI["gait_rate"]] == pytest.approx(DT / RAMP_TIME)  # the event timing's ramp
    assert new[SI["gait_t"]] > x[SI["gait_t"]]
    assert new[SI["LF_hole"]] == pytest.approx(depth - full.reflexes.setdown_speed * DT)


def test_the_reflex_keys_are_design_keys_with_located_errors(design):
    reflexes = FpfcModel.from_design(design, gait=CrawlGait.from_design(design)).reflexes
    assert (reflexes.edge_lag, reflexes.slip_limit, reflexes.slip_delay,
            reflexes.setdown_speed) == (0.01, 0.02, 0.1, 0.5)
    changed = load_design(overrides={"fpfc.slip_limit": 0.03})
    assert codegen.design_digest(changed) != codegen.design_digest(design)
    for key, value in (("edge_lag", 0.0), ("edge_lag", -0.01), ("slip_limit", 1.0),
                       ("slip_delay_s", -0.1), ("setdown_speed", 0.0),
                       ("setdown_speed", "fast")):
        with pytest.raises(DesignError, match=rf"fpfc\.{key}"):
            load_design(overrides={f"fpfc.{key}": value})
    with pytest.raises(DesignError, match=r"fpfc\.slip_limit"):
        Reflexes(slip_limit=float("nan"))


def _feet_xy(gait: CrawlGait, t: float) -> np.ndarray:
    return np.stack([gait.foot(leg, t, "body")[0][:2] for leg in LEGS])


def _with_load_sharing(model: FpfcModel) -> FpfcModel:
    """``model`` with ``load_sharing`` in place of ``diagonal_balance``."""
    names = [e for e in model.extensions if e != "diagonal_balance"]
    return replace(model, extensions=(*names, "load_sharing"))


#: Four feet down at t = 1.7 s of the plain gait, not a parallelogram (the hind feet a
#: step apart), and a twist: LF and RB carry the load.
TWISTED = (1500.0, 100.0, 100.0, 1500.0)


def test_load_sharing(design, full, plain):
    t = 1.7
    assert not any(plain.phase_of(leg, t)[0] for leg in LEGS)  # four feet down
    x = start(full, t)
    u = on_plan(plain, design, t, forces=TWISTED)
    on_new = run(only(full, "load_sharing"), x, u)[0]
    off_new = run(only(full), x, u)[0]
    grounds = np.array([on_new[SI[f"{leg}_ground"]] for leg in LEGS])
    assert grounds[0] > 0.0 > grounds[1]  # the overloaded LF shortens, RF lengthens
    assert grounds[3] > 0.0 > grounds[2]
    assert [off_new[SI[f"{leg}_ground"]] for leg in LEGS] == [0.0] * 4
    default_new = run(full, x, u)[0]
    assert "load_sharing" not in full.extensions  # selectable, not in the default set
    shared_new = run(_with_load_sharing(full), x, u)[0]
    assert shared_new[SI["LF_ground"]] != default_new[SI["LF_ground"]]
    # the corrections move neither the mean height nor the two tilts (the null space) ...
    basis = np.column_stack([np.ones(4), _feet_xy(plain, t)])
    np.testing.assert_allclose(basis.T @ grounds, 0.0, atol=1e-9 * np.abs(grounds).max())
    # ... which the diagonal balance's +-1 does not keep on these feet (not a rectangle)
    diagonal = run(only(full, "diagonal_balance"), x, u)[0]
    twist = np.array([diagonal[SI[f"{leg}_ground"]] for leg in LEGS])
    assert np.abs(basis.T @ twist)[1:].max() > 1e-3 * np.abs(twist).max()


def test_load_sharing_is_bounded_and_the_diagonal_pattern_on_a_rectangle(full):
    model = only(full, "load_sharing")
    state = FpfcState.of(list(FpfcController(model).initial_state(1.7)))
    assert all(state.legs[leg].touched == 1.0 for leg in LEGS)  # four feet down at 1.7 s
    rectangle = {"LF": (0.6, 0.3), "RF": (0.6, -0.3), "LB": (-0.6, 0.3), "RB": (-0.6, -0.3)}
    s = full.settings
    for forces, bounded in (((1500.0, 100.0, 500.0, 600.0), False),
                            ((3000.0, 100.0, 100.0, 3000.0), True)):
        inputs = FpfcInputs.of(dict(zip(INPUT_NAMES, on_inputs(forces), strict=True)))
        rates = share_loads(NUMPY, model, state, inputs, rectangle, 1.0)
        difference = forces[0] + forces[3] - forces[1] - forces[2]  # the twist excess x 4
        expected = min(s.load_gain * difference / 4, s.load_speed)
        assert [rates[leg] for leg in LEGS] == pytest.approx(
            [expected, -expected, -expected, expected], rel=1e-9)
        assert bool(abs(rates["LF"]) == pytest.approx(s.load_speed)) is bounded
    off = share_loads(NUMPY, model, state, inputs, rectangle, 0.0)  # use_contact off
    assert list(off.values()) == [0.0] * 4


def on_inputs(forces) -> list[float]:
    """An input vector of a standing robot with ``forces`` [N] (only the forces are read)."""
    return list(pack_inputs(1.7, 0.0, 0.0, forces, np.ones((4, 3)), True, True))


def test_load_sharing_leaves_a_three_foot_support_alone(design, full, plain):
    leg = "LF"
    t = swing_time(plain, leg, 0.5)
    x = start(full, t)
    u = on_plan(plain, design, t, forces=(0.0, 100.0, 1500.0, 1500.0))
    new = run(only(full, "load_sharing"), x, u)[0]
    assert [new[SI[f"{other}_ground"]] for other in LEGS] == [0.0] * 4  # determinate


def test_load_sharing_exports_as_the_numpy_step(design, full, plain):
    model = _with_load_sharing(full)
    t = 1.7
    x, u = start(model, t), on_plan(plain, design, t, forces=TWISTED)
    new, out = run(model, x, u)
    c_new, c_out = (np.asarray(v).ravel() for v in fpfc_function(model)(x, u))
    np.testing.assert_allclose(c_new, new, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c_out, out, rtol=0, atol=1e-12)
    assert fpfc_function(model).n_nodes() > fpfc_function(full).n_nodes()


def test_soft_swing(design, full, plain):
    t = swing_time(plain, "LF", 0.5)
    x, u = start(full, t), on_plan(plain, design, t)
    scales = [OI[f"{leg}_force_scale"] for leg in LEGS]
    on_out = run(only(full, "soft_swing"), x, u)[1]
    off_out = run(only(full), x, u)[1]
    assert list(on_out[scales]) == pytest.approx([full.swing_force, 1.0, 1.0, 1.0], abs=1e-15)
    assert list(off_out[scales]) == [1.0] * 4
    assert list(run(without(full, "soft_swing"), x, u)[1][scales]) == [1.0] * 4


def test_the_paper_alone_exports_and_has_no_trace_of_the_extensions(full):
    from quadcrawl.control.fpfc import fpfc_function

    assert fpfc_function(only(full)).n_nodes() < fpfc_function(full).n_nodes()
    assert len(INPUT_NAMES) == fpfc_function(only(full)).size1_in(1)


# --- The theory page matches the code ------------------------------------------------------


def _section(text: str, name: str) -> str:
    return text.split(f"<!-- {name}:", 1)[1].split(f"<!-- end of the {name} -->", 1)[0]


def _pattern(name: str) -> str:
    for leg in LEGS:
        name = re.sub(rf"^{leg}_", "<leg>_", name)
    for cy in CYLINDERS:
        name = name.replace(f"<leg>_{cy}", "<leg>_<cy>")
    return name


def test_the_theory_page_lists_every_extension_and_entry():
    page = (ROOT / "docs" / "theory" / "fpfc.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(\w+)` \| `(\w+)` \|", _section(page, "extensions"), re.M)
    assert rows == [(name, stage.__name__) for name, stage in EXTENSION_STAGES.items()]
    listed = set(re.findall(r"`([\w<>]+)`", _section(page, "vectors")))
    names = {_pattern(n) for n in (*STATE_NAMES, *INPUT_NAMES, *OUTPUT_NAMES)}
    assert names <= listed, names - listed
    assert listed - names <= {"<leg>", "<cy>", "LF", "RF", "LB", "RB", "cy_up", "cy_dn",
                              "cy_sw"} | set(), listed - names
