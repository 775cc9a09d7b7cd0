"""``quadcrawl optimize``: IPOPT over the leg equations, the recheck, the design it writes."""

from __future__ import annotations

import dataclasses
import json
import math

import casadi
import numpy as np
import pytest

from quadcrawl.cli import main
from quadcrawl.design import load_design
from quadcrawl.errors import OptimisationError
from quadcrawl.gait.plan import plan_gait
from quadcrawl.hydraulics.optimisation import (
    _GEOMETRY,
    BETA_MARGIN,
    MOUNT_KEYS,
    STROKE_KEYS,
    optimise_design,
    point_function,
    resolve_keys,
    workspace_points,
)
from quadcrawl.kinematics.leg import cylinder_forces, cylinder_speeds, inverse_solution
from quadcrawl.output import is_generated
from quadcrawl.stability.design_gait import design_gait, gait_margins
from quadcrawl.stability.feasibility import check_plan


@pytest.fixture(scope="module")
def optimised(design):
    return optimise_design(design, "peak_force")


def test_the_casadi_point_function_is_the_numeric_kinematics(design):
    """One equation code: the symbolic-geometry graph equals the NumPy path."""
    rng = np.random.default_rng(1)
    feet = np.column_stack([rng.uniform(-0.15, 0.15, 20), rng.uniform(-0.05, 0.05, 20),
                            rng.uniform(0.72, 0.9, 20)])
    velocity = rng.normal(size=(20, 3))
    push = rng.normal(size=(20, 3)) * 1000.0
    geometry = [getattr(design.leg, n) for n in _GEOMETRY]
    cy, cy_dot, force, _ = point_function().map(20)(feet.T, velocity.T, push.T, geometry)
    expected = inverse_solution(design.leg, feet)
    np.testing.assert_allclose(np.asarray(cy)[0], expected["cy_up"], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(cy_dot).T, cylinder_speeds(design.leg, feet, velocity),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.asarray(force).T, cylinder_forces(design.leg, feet, push),
                               rtol=1e-9, atol=1e-6)


def test_its_geometry_derivatives_match_finite_differences(design):
    """The exact derivatives IPOPT gets, checked once against central differences."""
    p, geometry = casadi.SX.sym("p", 3), casadi.SX.sym("g", len(_GEOMETRY))
    _, _, force, _ = point_function()(p, casadi.DM.zeros(3), casadi.DM([0, 0, 1000.0]),
                                      geometry)
    jac = casadi.Function("j", [p, geometry], [casadi.jacobian(force, geometry)])
    f = casadi.Function("f", [p, geometry], [force])
    g0 = np.array([getattr(design.leg, n) for n in _GEOMETRY])
    foot = [0.05, 0.02, 0.82]
    exact = np.asarray(jac(foot, g0))
    h = 1e-6
    for k in range(len(g0)):
        step = np.zeros_like(g0)
        step[k] = h
        difference = np.asarray(f(foot, g0 + step)) - np.asarray(f(foot, g0 - step))
        numeric = difference.ravel() / (2 * h)
        np.testing.assert_allclose(exact[:, k], numeric, rtol=1e-5, atol=1e-3)


def test_peak_force_falls_by_at_least_15_percent(optimised):
    before = optimised.summary()["before"]["peak_cylinder_force_n"]
    after = optimised.summary()["after"]["peak_cylinder_force_n"]
    assert after <= 0.85 * before
    assert set(optimised.varied) == set(MOUNT_KEYS + STROKE_KEYS)
    assert any(s["feasible"] for s in optimised.starts)


def test_the_workspace_is_kept(design, optimised):
    """Every foot tip the starting design had to reach, the optimised one reaches too."""
    points = workspace_points(optimised.before_sizing)
    solution = inverse_solution(optimised.after.leg, points, optimised.after.cylinders)
    for name in ("up", "dn", "sw"):
        beta = solution[f"beta_{name}"]
        assert np.all((beta >= BETA_MARGIN - 1e-6) & (beta <= math.pi - BETA_MARGIN + 1e-6))
    inverse_solution(design.leg, points, design.cylinders)  # the start reached them as well


def test_the_optimised_design_passes_feasibility_and_margins(optimised):
    after = optimised.after
    gait = design_gait(after)
    assert check_plan(after, plan_gait(after, gait)).feasible
    margins = gait_margins(after, gait)
    assert margins.static.min() >= after.stability.required_margin - 1e-6
    assert all(v is True for k, v in optimised.checks.items()
               if k not in ("min_static_margin_m", "supply"))


def test_command_writes_a_design_that_loads(tmp_path, capsys, optimised):
    out = tmp_path / "opt"
    # the lower peak force costs flow: the optimum draws more than the reference's pump
    assert main(["optimize", "--objective", "peak_force", "--vary", "leg.D_h,strokes",
                 "--starts", "1", "--out", str(out), "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["supply_ok"] is False
    assert "hydraulics.pump_flow_l_min = 20 l/min is below" in summary["checks"]["supply"]
    assert set(summary) >= {"objective", "before", "after", "design_file", "varied"}
    assert summary["varied"] == ["leg.D_h", *STROKE_KEYS]
    for name in ("optimized.toml", "optimize.md", "optimize.json", "flow_before_after.png",
                 "force_stroke_after.png"):
        assert is_generated(out / name), name
    loaded = load_design(summary["design_file"])
    reference = load_design()
    assert loaded.leg.D_up == reference.leg.D_up  # not varied
    assert loaded.leg.D_h == pytest.approx(summary["values"]["leg.D_h"])
    assert summary["after"]["peak_cylinder_force_n"] <= summary["before"]["peak_cylinder_force_n"]
    assert main(["trajectory", "--design", summary["design_file"], "--out",
                 str(tmp_path / "t"), "--no-figures"]) == 0
    text = (out / "optimized.toml").read_text()
    assert "optimised for peak_force (was 0.15)" in text


def test_unknown_keys_and_objectives_are_refused(tmp_path, capsys):
    with pytest.raises(OptimisationError, match=r"cannot vary 'leg\.L'"):
        resolve_keys(["leg.L"])
    assert resolve_keys(["bores"]) == ("cylinders.up.bore", "cylinders.dn.bore",
                                       "cylinders.sw.bore")
    with pytest.raises(OptimisationError, match="unknown objective"):
        optimise_design(load_design(), "weight")
    assert main(["optimize", "--vary", "leg.mass", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot vary 'leg.mass'" in err
    assert not (tmp_path / "o" / "optimized.toml").exists()


def test_keys_the_objective_does_not_depend_on_are_refused(tmp_path, capsys):
    """peak_force does not depend on the bores: varied, they drifted to 63 mm (more flow)."""
    assert main(["optimize", "--vary", "bores", "--objective", "peak_force", "--starts", "1",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "peak_force" in err and "cylinders.up.bore" in err
    assert not (tmp_path / "o").exists()


def test_the_recheck_judges_the_supply_as_hydraulics_does(tmp_path, capsys):
    """A pump below the gait's mean flow: optimize exits 1 naming it, as ``hydraulics`` does."""
    design = tmp_path / "p5.toml"
    design.write_text("[hydraulics]\npump_flow_l_min = 5\n")
    assert main(["optimize", "--design", str(design), "--vary", "leg.D_h", "--starts", "1",
                 "--no-figures", "--out", str(tmp_path / "o")]) == 1
    last = capsys.readouterr().out.splitlines()[-1]
    assert "supply does NOT carry" in last and "hydraulics.pump_flow_l_min = 5" in last
    assert main(["hydraulics", "--design", str(tmp_path / "o" / "optimized.toml"),
                 "--no-figures", "--out", str(tmp_path / "h")]) == 1
    assert "NOT WITHIN LIMITS" in capsys.readouterr().out


@pytest.mark.parametrize("vary", ["", " , "])
def test_an_empty_vary_is_refused_as_the_api_refuses_vary_empty(tmp_path, capsys, vary):
    """``--vary ""`` ran the default set (exit 0) while ``optimize(vary=[])`` is refused."""
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as info:  # an argparse error
        main(["optimize", "--vary", vary, "--starts", "1", "--out", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--vary" in err and "names no key" in err
    assert not out.exists()


def test_an_infeasible_problem_gives_the_reason_not_a_solver_dump(tmp_path, capfd):
    """Quasi-static forces below a hundredth of the limits cannot be had by the strokes."""
    assert main(["optimize", "--vary", "strokes", "--headroom", "100", "--starts", "1",
                 "--out", str(tmp_path)]) == 2
    captured = capfd.readouterr()
    assert "quasi-static force" in captured.err and "max_force / 100" in captured.err
    assert "Ipopt" not in captured.out + captured.err and "EXIT" not in captured.out
    assert not (tmp_path / "optimized.toml").exists()


@pytest.mark.slow(minutes=1)
def test_the_optimised_design_crawls_paper_humps_with_fpfc(design, optimised):
    """Within the reference's tilt bound of the paper scenario (1.5 deg, test_simulation)."""
    from quadcrawl.simulation.loop import simulate

    m = simulate(optimised.after, "paper-humps", "fpfc", 38.0).metrics
    assert not m["fell"]
    assert max(m["peak_pitch_deg"], m["peak_roll_deg"]) <= 1.5


def test_catalogue_sizes_are_iso_3320():
    from quadcrawl.hydraulics.catalogue import (
        ISO3320_BORES_MM,
        ISO3320_RODS_MM,
        catalogue_bore,
        catalogue_cylinder,
        catalogue_rod,
    )

    assert catalogue_bore(0.031) == 0.032 and catalogue_bore(0.030) == 0.032
    assert catalogue_bore(0.016) == 0.016 and catalogue_bore(0.0160000001) == 0.016
    assert catalogue_rod(0.0165, 0.032) == 0.016 and catalogue_rod(0.03, 0.032) == 0.028
    with pytest.raises(OptimisationError, match="largest ISO 3320 bore"):
        catalogue_bore(0.6)
    assert 31 not in ISO3320_BORES_MM and 30 not in ISO3320_BORES_MM
    cylinder = load_design().cylinders.sw
    odd = dataclasses.replace(cylinder, bore=0.03, rod=0.016)
    snapped = catalogue_cylinder(odd)
    assert 1e3 * snapped.bore in ISO3320_BORES_MM and 1e3 * snapped.rod in ISO3320_RODS_MM
    assert snapped.max_force == pytest.approx(odd.max_force * (0.032 / 0.03) ** 2)


def test_optimize_snaps_bores_to_the_catalogue_and_reports_both(tmp_path, capsys):
    from quadcrawl.hydraulics.catalogue import ISO3320_BORES_MM, ISO3320_RODS_MM

    out = tmp_path / "opt"
    assert main(["optimize", "--objective", "peak_flow", "--vary", "bores", "--starts", "1",
                 "--no-figures", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["command"] == "optimize" and summary["catalogue"] == "iso3320"
    assert summary["verdict"] == "ISO 3320 DESIGN RECHECKED"
    loaded = load_design(summary["design_file"])
    for name, sizes in summary["cylinders"].items():
        cylinder = getattr(loaded.cylinders, name)
        assert round(1e3 * cylinder.bore, 6) in ISO3320_BORES_MM
        assert round(1e3 * cylinder.rod, 6) in ISO3320_RODS_MM
        assert cylinder.bore >= sizes["continuous_bore_m"] - 1e-12
    assert any(round(1e3 * s["continuous_bore_m"], 6) not in ISO3320_BORES_MM
               for s in summary["cylinders"].values())  # the optimum itself is not ISO
    assert summary["continuous"]["peak_flow_l_min"] <= summary["after"]["peak_flow_l_min"]
    assert all(v is True for k, v in summary["checks"].items() if k != "min_static_margin_m")
    assert "Catalogue sizes (ISO 3320)" in (out / "optimize.md").read_text()


# --- front and hind pairs apart (pairs = "separate") -----------------------------------------

#: A payload 0.3 m aft of the body centre loads the hind feet more than the front feet;
#: the left legs are mirror images of the right ones.
AFT_PAYLOAD = {"payload.com": [-0.3, 0.0, 0.3], "legs.mirror_left": True}


@pytest.fixture(scope="module")
def aft_pairs():
    """The aft-payload design optimised with one geometry and with the pairs apart."""
    aft = load_design(overrides=AFT_PAYLOAD)
    return {pairs: optimise_design(aft, "peak_force", starts=1, catalogue="none", pairs=pairs)
            for pairs in ("shared", "separate")}


def test_separate_pairs_give_the_more_loaded_hind_pair_its_own_geometry(aft_pairs):
    separate = aft_pairs["separate"]
    values = separate.values
    assert set(separate.varied) == {f"{pair}.{key}" for pair in ("front", "hind")
                                    for key in MOUNT_KEYS + STROKE_KEYS}
    gaps = {key: abs(values[f"front.{key}"] - values[f"hind.{key}"])
            for key in MOUNT_KEYS + STROKE_KEYS}
    assert gaps["leg.lambda_l_deg"] > 1.0, gaps
    assert max(gaps[k] for k in STROKE_KEYS) > 0.01, gaps
    after = separate.after
    assert after.leg_of("LF") == after.leg_of("RF") == after.leg
    assert after.leg_of("LB") == after.leg_of("RB") != after.leg
    assert after.cylinders_of("LB") == after.cylinders_of("RB") != after.cylinders
    assert after.leg_of("RB").lambda_l == pytest.approx(
        math.radians(values["hind.leg.lambda_l_deg"]), abs=1e-12)
    # the supply is reported, not required: the aft payload's flow exceeds the 20 L/min pump
    assert all(v is True for k, v in separate.checks.items()
               if k not in ("min_static_margin_m", "supply"))


def test_separate_pairs_are_no_worse_than_one_geometry(aft_pairs):
    """One geometry is a feasible point of the pairs' problem: the optimum cannot be worse."""
    shared, separate = aft_pairs["shared"], aft_pairs["separate"]
    assert separate.starts[0]["objective"] <= shared.starts[0]["objective"] * (1 + 1e-6)
    assert (separate.after_sizing.peak_force
            <= shared.after_sizing.peak_force * (1 + 1e-6))
    assert shared.after.legs.overrides == ()


def test_the_written_pairs_design_loads_with_left_and_right_mirror_images(tmp_path, aft_pairs):
    separate = aft_pairs["separate"]
    path = tmp_path / "optimized.toml"
    path.write_text(separate.toml, encoding="utf-8")
    loaded = load_design(path)
    assert [leg for leg, _ in loaded.legs.overrides] == ["LB", "RB"]
    assert loaded.legs.mirror_left and loaded.legs.hind == "same"
    for leg in ("LF", "RF", "LB", "RB"):
        assert loaded.leg_of(leg) == pytest.approx(separate.after.leg_of(leg))
    groups = [legs for legs, *_ in loaded.leg_groups()]
    assert sorted(map(sorted, groups)) == [["LB"], ["LF"], ["RB"], ["RF"]]  # mirrors apart
    assert "[legs.LB]" in separate.toml and "--pairs separate" in separate.toml
    assert "optimised for peak_force (was" in separate.toml.split("[legs.LB]")[1]
