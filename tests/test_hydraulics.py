"""Hydraulic sizing: design keys, quasi-static loads, oil flow, the ``hydraulics`` command."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from quadcrawl.cli import main
from quadcrawl.constants import GRAVITY
from quadcrawl.design import LEGS, load_design
from quadcrawl.errors import DesignError
from quadcrawl.gait.plan import plan_gait
from quadcrawl.hydraulics.flow import L_MIN_PER_M3_S
from quadcrawl.hydraulics.sizing import NAMES, size_hydraulics
from quadcrawl.kinematics.leg import foot_force
from quadcrawl.output import is_generated
from quadcrawl.stability.design_gait import design_gait
from quadcrawl.stability.loads import support_forces

RATE = 200.0


@pytest.fixture(scope="module")
def sizing(design):
    return size_hydraulics(design, rate=RATE)


# --- design keys ----------------------------------------------------------------------


def test_max_force_defaults_to_piston_area_times_supply_pressure(design):
    p = design.hydraulics.supply_pressure
    for c in design.cylinders.as_tuple():  # the reference's rated forces, below the stall
        assert c.max_force <= math.pi * c.bore**2 / 4 * p
        assert c.annulus_area == pytest.approx(math.pi * (c.bore**2 - c.rod**2) / 4)
    given = load_design(overrides={"cylinders.up.max_force": 20000.0})
    assert given.cylinders.up.max_force == 20000.0
    assert given.cylinders.dn.max_force == design.cylinders.dn.max_force
    bigger = load_design(overrides={"cylinders.up.bore": 0.05})  # a new cylinder: stall force
    assert bigger.cylinders.up.max_force == pytest.approx(math.pi * 0.05**2 / 4 * p, rel=1e-12)
    assert bigger.cylinders.dn.max_force == design.cylinders.dn.max_force
    higher = load_design(overrides={"hydraulics.supply_pressure": 25e6})
    sw = higher.cylinders.sw
    assert sw.max_force == pytest.approx(math.pi * sw.bore**2 / 4 * 25e6, rel=1e-12)


def test_max_force_cannot_exceed_the_stall_force(design):
    with pytest.raises(DesignError, match="exceeds what the piston can push") as error:
        load_design(overrides={"cylinders.sw.max_force": 20000.0})
    assert error.value.key == "cylinders.sw.max_force"


@pytest.mark.parametrize("overrides,key,words", [
    ({"cylinders.up.rod": 0.04}, "cylinders.up.rod", "expected rod < bore"),
    ({"cylinders.sw.bore": -0.03}, "cylinders.sw.bore", "positive"),
    ({"cylinders.dn.bore": float("nan")}, "cylinders.dn.bore", "finite"),
    ({"cylinders.dn.rod": "big"}, "cylinders.dn.rod", "expected a number"),
    ({"hydraulics.supply_pressure": 0.0}, "hydraulics.supply_pressure", "positive"),
    ({"hydraulics.supply_pressure": float("inf")}, "hydraulics.supply_pressure", "finite"),
    ({"hydraulics.dead_length": 0.2}, "cylinders.up.min", "dead length"),
    ({"cylinders.up.max": 0.47}, "cylinders.up.min", "cannot hold the stroke"),
    ({"cylinders.up.bored": 0.04}, "cylinders.up.bored", "unknown key"),
])
def test_bad_hydraulic_keys_are_located(overrides, key, words):
    with pytest.raises(DesignError) as error:
        load_design(overrides=overrides)
    assert error.value.key == key and words in str(error.value)


def test_a_bad_key_in_a_file_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[cylinders]\nup = { rod = 0.05 }\n")
    assert main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{path}: cylinders.up.rod: expected rod < bore" in err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


# --- loads ----------------------------------------------------------------------------


def test_support_forces_balance_and_three_feet_are_determinate():
    rng = np.random.default_rng(3)
    feet = np.array([[0.6, 0.3], [0.6, -0.3], [-0.6, 0.3], [-0.6, -0.3]])
    for _ in range(20):
        stance = np.ones(4, bool)
        stance[rng.integers(0, 5) % 4] = rng.random() < 0.5
        com = rng.uniform(-0.1, 0.1, 2)
        f = support_forces(feet[None], stance[None], com[None], 1000.0)[0]
        assert f[~stance] == pytest.approx(0.0)
        assert f.sum() == pytest.approx(1000.0)
        np.testing.assert_allclose(f @ (feet - com), 0.0, atol=1e-9)
        if stance.sum() == 3:  # the only solution of three equations in three unknowns
            legs = np.flatnonzero(stance)
            a = np.vstack([np.ones(3), (feet[legs] - com).T])
            np.testing.assert_allclose(f[legs], np.linalg.solve(a, [1000.0, 0, 0]))
    square = support_forces(feet[None], np.ones((1, 4), bool), np.zeros((1, 2)), 1000.0)
    np.testing.assert_allclose(square, 250.0)  # minimum norm: equal shares


def test_rod_forces_hold_the_reaction_by_virtual_work(design, sizing):
    assert sizing.reactions.sum(axis=1) == pytest.approx(design.total_mass * GRAVITY)
    plan = sizing.plan
    for i in range(len(LEGS)):
        stance = plan.contact[:, i]
        push = foot_force(design.leg, plan.foot_leg.position[stance, i],
                          sizing.forces[stance, i])
        # leg frame z points down: the leg pushes the ground with +reaction along z
        np.testing.assert_allclose(push[:, 2], sizing.reactions[stance, i], rtol=1e-9)
        np.testing.assert_allclose(push[:, :2], 0.0, atol=1e-6)
        assert np.all(sizing.forces[~stance, i] == 0.0)


def test_quasi_static_forces_match_the_simulated_mean_stance_forces(design, sizing):
    """Flat ground, the plan alone, the second gait period (the first settles).

    The up and dn cylinders of the four legs agree on average within 10 %. The swing
    cylinders do not: in PyBullet the four stance feet push against each other sideways
    (friction closes the loop), which a vertical-reaction model leaves out; their
    quasi-static force is a tenth of the simulated one (documented on the theory page).
    """
    from quadcrawl.simulation.loop import simulate

    result = simulate(design, "flat", "none", 2 * design.gait.period)
    t = result.series["t"]
    gait = design_gait(design)
    for j, name in enumerate(NAMES[:2]):
        simulated, planned = [], []
        for i, leg in enumerate(LEGS):
            swing, _ = gait.phase_of(leg, t)
            chosen = ~swing & (t >= design.gait.period)
            simulated.append(result.series[f"{leg}_cy_{name}_force"][chosen].mean())
            planned.append(sizing.forces[sizing.plan.contact[:, i], i, j].mean())
        assert np.mean(planned) == pytest.approx(np.mean(simulated), rel=0.10), name


# --- flow -----------------------------------------------------------------------------


def _csv_flow(text: str, design) -> np.ndarray:
    lines = text.splitlines()
    names = lines[1].split(",")
    data = np.loadtxt(io.StringIO("\n".join(lines[2:])), delimiter=",", ndmin=2)
    flow = np.zeros(data.shape[0])
    for leg in LEGS:
        for name, c in zip(NAMES, design.cylinders.as_tuple(), strict=True):
            v = data[:, names.index(f"{leg}_cy_{name}_speed")]
            piston, annulus = math.pi * c.bore**2 / 4, math.pi * (c.bore**2 - c.rod**2) / 4
            flow += np.where(v > 0, piston * v, -annulus * v)
    return flow * L_MIN_PER_M3_S


def test_flow_equals_the_flow_of_the_cylinder_plan_csv(design, sizing):
    """The cylinders.csv of the same (swayed) plan and the bores give the same flow."""
    plan = plan_gait(design, design_gait(design), rate=RATE)
    flow = _csv_flow(plan.cylinders_csv(), design)
    np.testing.assert_allclose(sizing.flow * L_MIN_PER_M3_S, flow, rtol=0.01,
                               atol=0.01 * flow.max())
    summary = sizing.summary()
    assert summary["peak_flow_l_min"] == pytest.approx(flow.max(), rel=0.01)
    assert summary["mean_flow_l_min"] == pytest.approx(flow.mean(), rel=0.01)


def test_flow_equals_the_trajectory_commands_csv(tmp_path, capsys):
    """Without body sway ``trajectory`` plans the same gait: its CSV against the JSON."""
    path = tmp_path / "nosway.toml"
    path.write_text("[stability]\nsway = false\n")
    assert main(["trajectory", "--design", str(path), "--out", str(tmp_path / "t"),
                 "--rate", str(RATE), "--no-figures"]) == 0
    capsys.readouterr()
    assert main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "h"),
                 "--rate", str(RATE), "--no-figures", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    flow = _csv_flow((tmp_path / "t" / "cylinders.csv").read_text(), load_design(path))
    assert summary["peak_flow_l_min"] == pytest.approx(flow.max(), rel=0.01)
    assert summary["mean_flow_l_min"] == pytest.approx(flow.mean(), rel=0.01)


def test_power_energy_and_cost_of_transport_follow_the_flow(design, sizing):
    s = sizing.summary()
    p = design.hydraulics.supply_pressure
    assert s["peak_power_w"] == pytest.approx(p * s["peak_flow_l_min"] / L_MIN_PER_M3_S)
    assert s["mean_power_w"] == pytest.approx(p * s["mean_flow_l_min"] / L_MIN_PER_M3_S)
    energy = s["mean_power_w"] * design.gait.period / design.gait.step_length
    assert s["energy_per_metre_j"] == pytest.approx(energy)
    assert s["cost_of_transport"] == pytest.approx(energy / (design.total_mass * GRAVITY))
    larger = size_hydraulics(load_design(overrides={"cylinders.up.bore": 0.05,
                                                    "cylinders.up.rod": 0.025}), rate=RATE)
    assert larger.summary()["mean_flow_l_min"] > s["mean_flow_l_min"]


# --- the command ----------------------------------------------------------------------

KEYS = ("peak_flow_l_min", "mean_flow_l_min", "peak_power_w", "mean_power_w",
        "energy_per_metre_j", "cost_of_transport", "peak_cylinder_force_n")


def test_command_writes_report_json_and_figures(tmp_path, capsys):
    assert main(["hydraulics", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in KEYS:
        assert math.isfinite(summary[key]) and summary[key] > 0, key
    for name in NAMES:
        c = summary["cylinders"][name]
        assert {"peak_force_n", "peak_speed_m_s", "bore_m", "rod_m"} <= set(c)
        assert 0 < c["force_ratio"] < 1 and 0 < c["speed_ratio"] < 1
    for name in ("hydraulics.md", "hydraulics.json", "hydraulics.csv", "flow.png",
                 "force_stroke.png"):
        assert is_generated(tmp_path / name), name
    assert json.loads((tmp_path / "hydraulics.json").read_text())["peak_flow_l_min"] == \
        summary["peak_flow_l_min"]


def test_command_refuses_to_overwrite_a_foreign_file(tmp_path, capsys):
    foreign = tmp_path / "flow.png"
    foreign.write_bytes(b"mine")
    assert main(["hydraulics", "--out", str(tmp_path)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert foreign.read_bytes() == b"mine" and not (tmp_path / "hydraulics.md").exists()


def test_report_has_a_hydraulics_section(design):
    from quadcrawl.reports.pipeline import Status, run_report

    report = run_report(design, stages=("hydraulics",))
    (stage,) = report.stages
    assert stage.name == "hydraulics" and stage.status is Status.PASSED, stage.verdict
    assert stage.summary["peak_flow_l_min"] > 0
    assert any(s.title == "Hydraulics" for s in report.sections())
    assert {"figures/hydraulics_flow.png", "figures/hydraulics_force_stroke.png"} <= set(
        report.files())
    over = load_design(overrides={"cylinders.up.max_force": 1000.0})
    (failed,) = run_report(over, stages=("hydraulics",)).stages
    assert failed.status is Status.FAILED and "up" in failed.verdict


def test_the_command_exits_1_and_says_so_when_a_cylinder_is_over_its_limits(tmp_path, capsys):
    from quadcrawl import cli

    heavy = tmp_path / "heavy.toml"
    heavy.write_text("[payload]\nmass = 5000.0\n")
    code = cli.main(["hydraulics", "--design", str(heavy), "--out", str(tmp_path / "h"),
                     "--no-figures", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and not summary["within_limits"] and "up" in summary["over_limits"]
    assert summary["files"] == ["hydraulics.md", "hydraulics.json", "hydraulics.csv"]
    assert cli.main(["hydraulics", "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    assert "WITHIN LIMITS" in capsys.readouterr().out


def test_the_verdict_says_it_is_quasi_static_and_how_to_check_the_dynamics(tmp_path, capsys):
    from quadcrawl import cli

    assert cli.main(["hydraulics", "--out", str(tmp_path), "--no-figures"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("WITHIN LIMITS (quasi-static only)")
    assert "not checked" in last and "--dynamic" in last
    assert cli.main(["hydraulics", "--out", str(tmp_path), "--no-figures", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["verdict"] == "WITHIN LIMITS (quasi-static only)"
    assert data["dynamic_checked"] is False and "--dynamic" in data["dynamic_note"]


@pytest.mark.slow
def test_dynamic_adds_the_p99_and_peak_of_a_short_run(tmp_path, capsys):
    from quadcrawl import cli

    code = cli.main(["hydraulics", "--out", str(tmp_path), "--no-figures", "--json",
                     "--dynamic", "--duration", "0.5"])
    data = json.loads(capsys.readouterr().out)
    assert data["dynamic_checked"] is True and set(data["dynamic"]) == {"up", "dn", "sw"}
    for c in data["dynamic"].values():
        assert 0 < c["p99_n"] <= c["peak_n"] and c["max_force_n"] > 0
        assert c["over"] == (c["peak_n"] >= 0.99 * c["max_force_n"])
    assert data["verdict"].endswith("(quasi-static and dynamic)")
    assert code == (1 if data["over_limits"] else 0)


def test_dynamic_judges_each_leg_against_its_own_max_force(design):
    from quadcrawl.cli.hydraulics import judge_dynamic

    d = load_design(overrides={"legs.LB.cylinders.sw.max_force": 4000.0})
    legs = {leg: {n: {"peak_n": 5000.0, "p99_n": 3000.0} for n in NAMES} for leg in LEGS}
    judged = judge_dynamic(d, legs, "flat", 1.0)
    sw = judged["sw"]
    assert sw["over"] and sw["max_force_n"] == 4000.0
    assert [leg for leg, c in sw["legs"].items() if c["over"]] == ["LB"]
    assert sw["legs"]["RF"]["max_force_n"] == design.cylinders.sw.max_force
    assert not judged["up"]["over"] and not judged["dn"]["over"]


@pytest.mark.slow
def test_dynamic_names_the_leg_beyond_its_own_max_force(tmp_path, capsys):
    # Before, the dynamic peaks were judged against [cylinders] alone: LB's sw, at 5.9 kN in
    # this run against its own 3 kN, came out WITHIN LIMITS.
    path = tmp_path / "lbf.toml"
    path.write_text("[legs.LB]\ncylinders.sw = {max_force = 3000}\n", encoding="utf-8")
    code = main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "o"),
                 "--no-figures", "--dynamic", "--duration", "1"])
    out = capsys.readouterr().out
    assert code == 1 and "LB sw (dynamic)" in out.splitlines()[-1]
    assert out.splitlines()[-1].startswith("NOT WITHIN LIMITS (quasi-static and dynamic)")
    assert "dynamic LB sw:" in out and "of its 3.00 kN" in out


@pytest.mark.slow
def test_dynamic_results_go_into_the_report_and_the_json(tmp_path, capsys):
    # Before, hydraulics.md and hydraulics.json held nothing of the run (stdout alone).
    path = tmp_path / "lbf.toml"
    path.write_text("[legs.LB]\ncylinders.sw = {max_force = 3000}\n", encoding="utf-8")
    main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "o"), "--no-figures",
          "--dynamic", "--duration", "1"])
    capsys.readouterr()
    data = json.loads((tmp_path / "o" / "hydraulics.json").read_text(encoding="utf-8"))
    assert data["dynamic_run"]["fell"] is False and data["dynamic_run"]["duration_s"] == 1.0
    assert data["dynamic"]["sw"]["legs"]["LB"] == {**data["dynamic"]["sw"]["legs"]["LB"],
                                                  "max_force_n": 3000.0, "over": True}
    report = (tmp_path / "o" / "hydraulics.md").read_text(encoding="utf-8")
    section = report.split("## Dynamic check")[1]
    assert "did not fall" in section and "| LB sw |" in section and "| RF up |" in section


def test_a_fall_in_the_dynamic_run_is_not_within_limits(design):
    from quadcrawl.cli.hydraulics import _verdict, fall_reason, judge_dynamic
    from quadcrawl.reports.hydraulics_files import sizing_files

    run = {"terrain": "flat", "duration_s": 2.0, "fell": True, "distance_m": 0.01,
           "fall_reason": "the body dropped by more than 0.1 m", "fall_time_s": 0.8}
    reason = fall_reason(run)
    assert "fell" in reason and "dropped" in reason and "0.80 s" in reason
    assert _verdict([reason], True).startswith("NOT WITHIN LIMITS")
    assert fall_reason({**run, "fell": False, "fall_time_s": None}) == ""
    legs = {leg: {n: {"peak_n": 100.0, "p99_n": 90.0} for n in NAMES} for leg in LEGS}
    files = sizing_files(size_hydraulics(design, rate=50.0), figures=False,
                         dynamic=judge_dynamic(design, legs, "flat", 2.0), dynamic_run=run)
    assert "**The robot fell** (the body dropped" in files["hydraulics.md"]
    assert json.loads(files["hydraulics.json"])["dynamic_run"]["fell"] is True


# --- the design's own supply ------------------------------------------------------------

SUPPLY_CASES = [  # (pump l/min, accumulator l) -> carries the gait, words of the verdict
    ((20.0, 1.0), True, "at or above the gait's mean flow"),
    ((30.0, 0.0), True, "no accumulator"),  # above the peak flow: no deficit to hold
    ((0.1, 1.0), False, "hydraulics.pump_flow_l_min = 0.1 l/min is below"),
    ((0.0, 1.0), False, "no pump (hydraulics.pump_flow_l_min = 0)"),
    ((0.0, 0.0), False, "no supply"),
    ((17.0, 0.0), False, "set hydraulics.accumulator_volume_l to at least"),
]


@pytest.mark.parametrize(("supply", "ok", "words"), SUPPLY_CASES)
def test_the_designs_own_supply_is_judged(supply, ok, words):
    from quadcrawl.hydraulics.recommend import advise_supply, check_supply

    pump, volume = supply
    design = load_design(overrides={"hydraulics.pump_flow_l_min": pump,
                                    "hydraulics.accumulator_volume_l": volume})
    sizing = size_hydraulics(design, rate=RATE)
    check = check_supply(sizing, advise_supply(sizing))
    assert check.ok is ok and words in check.verdict, check.verdict
    mean = sizing.summary()["mean_flow_l_min"]
    assert check.needed_pump_flow_l_min == pytest.approx(mean)
    if not ok and pump < mean:
        assert f"at least {mean:.1f} l/min" in check.verdict
    if check.needed_accumulator_l is not None and not ok:  # the value named is enough
        bigger = load_design(overrides={"hydraulics.pump_flow_l_min": pump,
                                        "hydraulics.accumulator_volume_l":
                                            check.needed_accumulator_l})
        resized = size_hydraulics(bigger, rate=RATE)
        assert check_supply(resized, advise_supply(resized)).ok


def test_units_are_l_min_and_l_and_no_accumulator_is_said_so(tmp_path, capsys):
    # Before: "L/min" and "l/min" side by side, "accumulator 0.0 L precharged to 16.1 MPa"
    # for a slow gait, and "at least 0.3472 l" where the other volumes had 2 decimals.
    import re

    path = tmp_path / "slow.toml"
    path.write_text("[gait]\nperiod_s = 60\n", encoding="utf-8")
    main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "o"), "--no-figures"])
    out = capsys.readouterr().out
    report = (tmp_path / "o" / "hydraulics.md").read_text(encoding="utf-8")
    for text in (out, report):
        assert "L/min" not in text and not re.search(r"\d L\b", text)
        assert "accumulator 0" not in text and "of 0 l" not in text
    assert "no accumulator (the pump covers the gait's largest deficit)" in out
    assert "no accumulator (the pump covers" in report
    small = load_design(overrides={"hydraulics.pump_flow_l_min": 17.0,
                                   "hydraulics.accumulator_volume_l": 0.0})
    from quadcrawl.hydraulics.recommend import advise_supply, check_supply

    sizing = size_hydraulics(small, rate=RATE)
    verdict = check_supply(sizing, advise_supply(sizing)).verdict
    assert re.search(r"at least \d+\.\d\d l,", verdict), verdict


def test_the_command_refuses_a_pump_short_of_the_mean_flow(tmp_path, capsys):
    path = tmp_path / "small_pump.toml"
    path.write_text("[hydraulics]\npump_flow_l_min = 0.1\n")
    code = main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "h"),
                 "--no-figures", "--rate", str(RATE)])
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert code == 1 and last.startswith("NOT WITHIN LIMITS")
    assert "hydraulics.pump_flow_l_min = 0.1 l/min" in last and "at least" in last
    assert "does NOT carry the gait" in (tmp_path / "h" / "hydraulics.md").read_text()
    code = main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "j"),
                 "--no-figures", "--rate", str(RATE), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 1 and data["supply_ok"] is False and data["within_limits"] is False
    assert "hydraulics.pump_flow_l_min" in data["supply_check"]["verdict"]


@pytest.mark.parametrize("rate", ["1", "5"])
def test_a_rate_that_steps_over_the_swings_is_refused_as_trajectory_does(tmp_path, capsys,
                                                                         rate):
    """At 1 Hz the mean flow read 8.7 L/min (15.8 at 200 Hz): a 12 L/min pump passed."""
    assert main(["hydraulics", "--rate", rate, "--no-figures", "--out", str(tmp_path / "h")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{rate} Hz" in err and "raise the rate" in err
    assert not (tmp_path / "h").exists()
    assert main(["trajectory", "--rate", rate, "--no-figures", "--out", str(tmp_path / "t")]) == 1
    assert "raise the rate" in capsys.readouterr().out


@pytest.mark.parametrize("figures", [False, True])
def test_the_page_links_only_files_that_exist(tmp_path, capsys, figures):
    import re

    out = tmp_path / "h"
    assert main(["hydraulics", "--out", str(out), "--rate", str(RATE),
                 *([] if figures else ["--no-figures"])]) == 0
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (out / "hydraulics.md").read_text())
    assert bool(links) is figures
    for link in links:
        assert (out / link).is_file(), link
