"""Per-leg geometry (issue 23): the [legs] keys, the mirror frame change, per-leg kinematics."""

import json
import math
from dataclasses import replace as dataclasses_replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_kinematics import angles, geometries, reachable_foot

from quadcrawl.design import LEGS, load_design
from quadcrawl.design.writer import design_toml
from quadcrawl.errors import DesignError, WorkspaceError
from quadcrawl.kinematics import casadi_functions as cf
from quadcrawl.kinematics import forward_kinematics, inverse_kinematics
from quadcrawl.kinematics import symbolic as sy
from quadcrawl.kinematics.frames import IDENTITY, Mirror
from quadcrawl.kinematics.mirror import LegKinematics
from quadcrawl.kinematics.workspace import check_design, gait_box, workspace_summary

MIRRORS = [Mirror(False, True), Mirror(True, False), Mirror(True, True)]

MIRRORED_HIND = """
[legs]
mirror_left = true
hind = "mirrored"
"""

ONE_LEG_OVERRIDDEN = MIRRORED_HIND + """
[legs.LB]
D_h = 0.16
lambda_l_deg = 101.0
cylinders.up = { max = 0.47, min = 0.29 }
"""


def design_file(tmp_path, text, name="legs.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_design(path)


# --- Design keys and loader ---------------------------------------------------------------


def test_reference_legs_are_four_copies_of_the_drawn_leg(design):
    assert design.legs.mirror_left is False and design.legs.hind == "same"
    groups = design.leg_groups()
    assert [g[0] for g in groups] == [LEGS]
    assert all(design.leg_of(leg) is design.leg for leg in LEGS)
    assert all(design.cylinders_of(leg) is design.cylinders for leg in LEGS)
    assert {design.mirror_of(leg) for leg in LEGS} == {(False, False)}


def test_mirror_keys(tmp_path):
    d = design_file(tmp_path, MIRRORED_HIND)
    assert [d.mirror_of(leg) for leg in LEGS] == [(False, True), (False, False),
                                                  (True, True), (True, False)]
    assert [g[0] for g in d.leg_groups()] == [("LF",), ("RF",), ("LB",), ("RB",)]
    d = design_file(tmp_path, "[legs]\nmirror_left = true\n")
    assert [g[0] for g in d.leg_groups()] == [("LF", "LB"), ("RF", "RB")]


def test_per_leg_table_overrides_that_leg_alone(tmp_path):
    d = design_file(tmp_path, ONE_LEG_OVERRIDDEN)
    assert d.leg_of("LB").D_h == 0.16 and d.leg.D_h == 0.15
    assert d.leg_of("LB").lambda_l == pytest.approx(math.radians(101.0))
    assert d.cylinders_of("LB").up.max == 0.47 and d.cylinders_of("LB").up.min == 0.29
    assert d.cylinders_of("LB").dn == d.cylinders.dn
    for leg in ("LF", "RF", "RB"):
        assert d.leg_of(leg) == d.leg and d.cylinders_of(leg) == d.cylinders


def test_per_leg_bore_without_force_gets_the_stall_force(tmp_path):
    d = design_file(tmp_path, "[legs.RB.cylinders.up]\nbore = 0.045\n")
    assert d.cylinders_of("RB").up.max_force == pytest.approx(math.pi * 0.045**2 / 4 * 21e6)
    assert d.cylinders.up.max_force == 26000.0


def test_per_leg_tables_written_and_read_back(tmp_path):
    d = design_file(tmp_path, ONE_LEG_OVERRIDDEN)
    again = design_file(tmp_path, design_toml(d, "test"), "again.toml")
    assert again.legs == d.legs
    assert [again.leg_of(leg) for leg in LEGS] == [d.leg_of(leg) for leg in LEGS]


def test_dotted_overrides_reach_one_leg():
    d = load_design(overrides={"legs.RB.D_h": 0.16})
    assert d.leg_of("RB").D_h == 0.16 and d.leg_of("LB").D_h == 0.15


@pytest.mark.parametrize(("text", "key", "words"), [
    ("[legs.LX]\nD_h = 0.1\n", "legs.LX", "unknown leg name"),
    ("[legs.LF]\nstance_height = 0.8\n", "legs.LF.stance_height", "not a leg key"),
    ("[legs.LF]\nD_h = -0.1\n", "legs.LF.D_h", "positive"),
    ("[legs.LF.cylinders.xx]\nmin = 0.3\n", "legs.LF.cylinders.xx", "unknown key"),
    ("[legs.LF.cylinders.up]\nmin = 0.6\n", "legs.LF.cylinders.up", "min < max"),
    ("[legs.LF.cylinders.up]\nmax = 0.48\n", "legs.LF.cylinders.up.min", "retracted length"),
    ("[legs]\nhind = \"backwards\"\n", "legs.hind", 'expected "same" or "mirrored"'),
    # a leg's name with a value: it said "unknown key (expected one of: hind, ...)"
    ("[legs]\nLB = 3\n", "legs.LB", "expected a table of the leg's values ([legs.LB]), got 3"),
    ("[legs]\nmirror_left = 1\n", "legs.mirror_left", "true or false"),
])
def test_located_errors(tmp_path, text, key, words):
    with pytest.raises(DesignError) as info:
        design_file(tmp_path, text)
    assert info.value.key == key and words in str(info.value)


def test_per_leg_stroke_that_cannot_hold_its_workspace(tmp_path):
    d = design_file(tmp_path, "[legs.LB.cylinders.up]\nmax = 0.40\nmin = 0.29\n")
    with pytest.raises(DesignError) as info:
        check_design(d)
    assert "legs.LB.cylinders.up" in info.value.key and "of leg LB" in str(info.value)
    check_design(design_file(tmp_path, ONE_LEG_OVERRIDDEN))


def test_workspace_summary_per_distinct_leg(tmp_path, design):
    assert "legs" not in workspace_summary(design)
    summary = workspace_summary(design_file(tmp_path, ONE_LEG_OVERRIDDEN))
    assert [e["legs"] for e in summary["legs"]] == [["LF"], ["RF"], ["LB"], ["RB"]]
    assert summary["legs"][2]["mirror"] == "(-x, -y, z)"
    assert summary["legs"][2]["gait_workspace"]["cylinders"]["cy_up"]["stroke_m"] == [0.29, 0.47]


# --- The mirror: one frame change, every backend ------------------------------------------


def _sympy_ik(leg, mirror, foot):
    values = {**leg.as_dict(), "x_p": foot[0], "y_p": foot[1], "z_p": foot[2]}
    subs = {sy.symbol(n): v for n, v in values.items()}
    return np.array([float(e.xreplace(subs).evalf(30)) for e in sy.ik_expressions(mirror)])


def _sympy_fk(leg, mirror, lengths):
    values = {**leg.as_dict(), "cy_up": lengths[0], "cy_dn": lengths[1], "cy_sw": lengths[2]}
    subs = {sy.symbol(n): v for n, v in values.items()}
    return np.array([float(e.xreplace(subs).evalf(30)) for e in sy.fk_expressions(mirror)])


def _mirror_errors(leg, mirror, foot):
    """|IK_mirrored(p) - IK_drawn(S p)| and |FK_mirrored(cy) - S FK_drawn(cy)| per backend."""
    s = mirror.point(foot)
    cy = inverse_kinematics(leg, s)
    numeric = LegKinematics("X", leg, None, mirror)
    out = {
        "numpy": max(np.abs(numeric.ik(foot, check_strokes=False) - cy).max(),
                     np.abs(numeric.fk(cy, check_strokes=False) - foot).max()),
        "casadi": max(
            np.abs(np.asarray(cf.ik_function(leg, mirror)(foot)).ravel()
                   - np.asarray(cf.ik_function(leg)(s)).ravel()).max(),
            np.abs(np.asarray(cf.fk_function(leg, mirror)(cy)).ravel()
                   - mirror.point(np.asarray(cf.fk_function(leg)(cy)).ravel())).max()),
        "sympy": max(np.abs(_sympy_ik(leg, mirror, foot) - _sympy_ik(leg, IDENTITY, s)).max(),
                     np.abs(_sympy_fk(leg, mirror, cy)
                            - mirror.point(_sympy_fk(leg, IDENTITY, cy))).max()),
    }
    # and the mirrored leg's own round trip, FK(IK(p)) = p
    out["round trip"] = np.abs(numeric.fk(numeric.ik(foot, False), False) - foot).max()
    return out


@pytest.mark.parametrize("mirror", MIRRORS, ids=lambda m: m.describe())
def test_mirror_identities_reference_geometry(design, mirror):
    for foot in ([0.05, 0.03, 0.85], [-0.12, -0.08, 0.7], [0.15, 0.1, 0.9]):
        errors = _mirror_errors(design.leg, mirror, np.array(foot))
        assert max(errors.values()) < 1e-12, errors


@settings(max_examples=25, deadline=None)
@given(geometries(), angles, st.sampled_from(MIRRORS))
def test_mirror_identities_random_geometries(leg, a, mirror):
    foot = mirror.point(reachable_foot(leg, *a))  # reachable by the mirrored leg
    try:
        inverse_kinematics(leg, mirror.point(foot))
    except WorkspaceError as error:  # a random geometry may put beta outside (0, pi)
        assert error.condition.startswith("beta_")
        return
    errors = _mirror_errors(leg, mirror, foot)
    assert max(errors.values()) < 1e-12, errors


def test_mirrored_left_leg_is_the_drawn_leg_seen_in_a_mirror(tmp_path):
    """Independent of the Mirror class: the left leg at (x, y, z) = the right leg at (x, -y, z)."""
    d = design_file(tmp_path, MIRRORED_HIND)
    foot = np.array([0.07, 0.04, 0.83])
    flip_y, flip_x = np.array([1.0, -1.0, 1.0]), np.array([-1.0, 1.0, 1.0])
    lf, rf, lb, rb = (LegKinematics.of(d, leg).ik(foot * f) for leg, f in
                      (("LF", flip_y), ("RF", 1.0), ("LB", flip_x * flip_y), ("RB", flip_x)))
    np.testing.assert_allclose(lf, rf, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lb, rf * 0 + inverse_kinematics(d.leg, foot), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rb, lb, rtol=0, atol=1e-12)
    # the abduction cylinder of a mirrored left leg moves the other way for the same foot
    assert LegKinematics.of(d, "LF").ik(foot)[2] != pytest.approx(rf[2], abs=1e-4)


def test_round_trip_every_leg_of_a_design_that_overrides_one(tmp_path):
    d = design_file(tmp_path, ONE_LEG_OVERRIDDEN)
    feet = gait_box(d, 0.3, 0.15)
    side = np.array([0.0, 0.06, 0.0])
    feet = np.concatenate([feet, feet + side, feet - side])
    lengths = {}
    for leg in LEGS:
        k = LegKinematics.of(d, leg)
        lengths[leg] = k.ik(feet)
        assert np.abs(k.fk(lengths[leg]) - feet).max() < 1e-12
    assert np.abs(lengths["LB"] - lengths["RB"]).max() > 1e-3  # LB is not RB mirrored
    # and the Jacobian is the mirrored leg's own: finite differences of its IK
    k = LegKinematics.of(d, "LB")
    foot, h = feet[5], 1e-6
    numeric = np.stack([(k.ik(foot + h * e) - k.ik(foot - h * e)) / (2 * h)
                        for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(k.ik_jacobian(foot), numeric, rtol=0, atol=1e-7)


def test_drawn_leg_graphs_are_unchanged(design):
    """The drawn leg's CasADi graphs carry no mirror (the generated C stays the same)."""
    assert str(cf.ik_function(design.leg)) == str(cf.ik_function(design.leg, IDENTITY))
    p = np.array([0.05, 0.03, 0.85])
    np.testing.assert_array_equal(np.asarray(cf.ik_function(design.leg)(p)).ravel(),
                                  inverse_kinematics(design.leg, p))
    np.testing.assert_array_equal(forward_kinematics(design.leg, inverse_kinematics(
        design.leg, p)), LegKinematics.of(design, "LF").fk(inverse_kinematics(design.leg, p)))


# --- Commands name the leg ---------------------------------------------------------------


def test_ik_fk_commands_name_the_leg(tmp_path, capsys):
    import json

    from quadcrawl.cli import main

    path = tmp_path / "legs.toml"
    path.write_text(ONE_LEG_OVERRIDDEN, encoding="utf-8")
    d = load_design(path)
    foot = ["0.05", "0.03", "0.85"]
    results = {}
    for leg in LEGS:
        assert main(["ik", "--foot", *foot, "--leg", leg, "--design", str(path), "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["leg"] == leg
        results[leg] = [out["cy_up"], out["cy_dn"], out["cy_sw"]]
        np.testing.assert_allclose(results[leg], LegKinematics.of(d, leg).ik(
            [float(v) for v in foot]), rtol=0, atol=1e-15)
        assert main(["fk", "--cylinders", *map(repr, results[leg]), "--leg", leg,
                     "--design", str(path), "--json"]) == 0
        back = json.loads(capsys.readouterr().out)
        assert back["leg"] == leg
        np.testing.assert_allclose([back["x"], back["y"], back["z"]],
                                   [float(v) for v in foot], rtol=0, atol=1e-12)
    assert main(["ik", "--foot", *foot, "--json"]) == 0  # default: RF, the drawn leg
    assert json.loads(capsys.readouterr().out)["leg"] == "RF"
    assert len({tuple(r) for r in results.values()}) == 4


def test_derive_prints_each_distinct_geometry_once(tmp_path, capsys):
    import json

    from quadcrawl.cli import main

    path = tmp_path / "legs.toml"
    path.write_text("[legs]\nmirror_left = true\n[legs.RB]\nD_h = 0.16\n", encoding="utf-8")
    assert main(["derive", "--out", str(tmp_path / "d"), "--design", str(path), "--json"]) == 0
    legs = json.loads(capsys.readouterr().out)["legs"]
    assert [e["legs"] for e in legs] == [["LF", "LB"], ["RF"], ["RB"]]
    assert [e["mirror"] for e in legs] == ["(x, -y, z)", "(x, y, z)", "(x, y, z)"]
    assert [e["overrides"] for e in legs] == [[], [], ["D_h"]]
    assert main(["derive", "--out", str(tmp_path / "e"), "--design", str(path)]) == 0
    text = capsys.readouterr().out
    assert "(legs LF, LB): eqs 1-25 as the drawn leg's equations at (x, -y, z)" in text
    assert "(legs RB): eqs 1-25 as the drawn leg's equations; overrides D_h = 0.16" in text


# --- Consumers per leg: plan, feasibility, loads, hydraulics ------------------------------


@pytest.fixture(scope="module")
def mirrored_hind():
    return load_design(overrides={"legs.hind": "mirrored", "legs.mirror_left": True})


def _plain_plan(design):
    from quadcrawl.gait.crawl import CrawlGait
    from quadcrawl.gait.plan import plan_gait

    return plan_gait(design, CrawlGait.from_design(design), rate=100.0)


def test_gait_plan_cylinders_are_each_legs_own(design, mirrored_hind):
    plan, reference = _plain_plan(mirrored_hind), _plain_plan(design)
    np.testing.assert_array_equal(plan.foot_leg.position, reference.foot_leg.position)
    for i, leg in enumerate(LEGS):
        own = LegKinematics.of(mirrored_hind, leg).ik(plan.foot_leg.position[:, i])
        np.testing.assert_allclose(plan.cylinder_lengths[:, i], own, rtol=0, atol=1e-12)
    # the front legs are the drawn leg's; a mirrored hind leg's up and dn trade places
    np.testing.assert_array_equal(plan.cylinder_lengths[:, 1], reference.cylinder_lengths[:, 1])
    assert np.abs(plan.cylinder_lengths[:, 3] - reference.cylinder_lengths[:, 3]).max() > 1e-3


def test_feasibility_names_a_legs_own_stroke(tmp_path):
    from quadcrawl.stability.feasibility import check_plan

    d = load_design(overrides={"legs.LB.cylinders.up.max": 0.41,
                               "legs.LB.cylinders.up.min": 0.30})
    report = check_plan(d, _plain_plan(d))
    keys = {(f.leg, f.limit_name) for f in report.findings}
    assert ("LB", "legs.LB.cylinders.up.max") in keys
    assert all(f.leg == "LB" for f in report.findings if f.kind == "stroke")
    assert {row[0] for row in report.strokes} >= {"LB cy_up", "RB cy_up", "cy_dn", "cy_sw"}


def test_hydraulics_per_leg(design, mirrored_hind):
    from quadcrawl.gait.crawl import CrawlGait
    from quadcrawl.hydraulics.sizing import size_hydraulics

    ref = size_hydraulics(design, CrawlGait.from_design(design), rate=100.0)
    mh = size_hydraulics(mirrored_hind, CrawlGait.from_design(mirrored_hind), rate=100.0)
    # The mass model mirrors the hind legs' links (the URDF per leg): the robot's centre
    # of mass moves back by 6.9 mm, so the feet share the same weight differently.
    np.testing.assert_allclose(mh.reactions.sum(axis=1), ref.reactions.sum(axis=1), rtol=1e-9)
    assert 1.0 < np.abs(mh.reactions - ref.reactions).max() < 0.02 * ref.reactions.max()
    summary, reference = mh.summary()["legs"], ref.summary()["legs"]
    assert set(summary) == set(LEGS)
    for leg in LEGS:  # the same feet: every stroke used is the drawn leg's, or its trade
        for name, other in (("up", "dn"), ("dn", "up"), ("sw", "sw")):
            own = other if leg in ("LB", "RB") else name
            assert summary[leg][name]["stroke_used_m"] == pytest.approx(
                reference[leg][own]["stroke_used_m"], rel=1e-9, abs=1e-12)
    for leg in ("LB", "RB"):
        up, dn = summary[leg]["up"], summary[leg]["dn"]
        # The reference's mounts make beta_up = 40 deg + theta - alpha and beta_dn = 220 deg
        # - theta - alpha with D_up = D_dn: theta -> 180 deg - theta (x -> -x) trades them,
        # so a hind leg mirrored front-to-back has its up cylinder do the drawn leg's dn
        # work, under foot forces that differ by the moved centre of mass (within 2 %).
        assert up["peak_force_n"] == pytest.approx(reference[leg]["dn"]["peak_force_n"], rel=0.02)
        assert dn["peak_force_n"] == pytest.approx(reference[leg]["up"]["peak_force_n"], rel=0.02)
        assert np.abs(mh.forces[:, LEGS.index(leg)] - ref.forces[:, LEGS.index(leg)]).max() > 100


def test_mirrored_hind_leg_trades_up_and_dn_exactly_under_one_foot_force(design, mirrored_hind):
    foot, force = np.array([0.07, 0.02, 0.84]), np.array([150.0, -80.0, -1600.0])
    drawn = LegKinematics.of(design, "RB").cylinder_forces(foot, force)
    mirrored = LegKinematics.of(mirrored_hind, "RB").cylinder_forces(foot, force)
    np.testing.assert_allclose(mirrored, drawn[[1, 0, 2]], rtol=1e-9)


def test_parts_not_yet_per_leg_refuse_a_design_whose_legs_differ(design, mirrored_hind):
    from quadcrawl.control.parameters import FpfcModel
    from quadcrawl.hydraulics.optimisation import optimise_design
    from quadcrawl.simulation.servo import ServoModel

    assert design.uniform_legs and not mirrored_hind.uniform_legs
    # optimize keeps the legs of a pair mirror images of one geometry
    with pytest.raises(DesignError) as info:
        optimise_design(load_design(overrides={"legs.LB.D_h": 0.16}), pairs="separate")
    assert info.value.key == "legs.LB" and "LB and RB built differently" in str(info.value)
    # the controller and the servo model are per leg: they take it
    assert len(FpfcModel.from_design(mirrored_hind, gait=_plain_plan(mirrored_hind).gait).legs)
    assert ServoModel.from_design(mirrored_hind).legs == ()  # a mirror is not a geometry
    assert ServoModel.from_design(design).legs == ()


def test_servo_model_takes_each_legs_own_geometry(tmp_path, design):
    from quadcrawl.simulation.servo import N_CYLINDERS, N_JOINTS, ServoModel, evaluate_numpy

    d = design_file(tmp_path, ONE_LEG_OVERRIDDEN)
    model, reference = ServoModel.from_design(d), ServoModel.from_design(design)
    rng = np.random.default_rng(2)
    stance = LegKinematics.of(design, "RF").joints(np.array([0.03, 0.02, 0.85]))
    q = np.tile(stance, 4) + rng.uniform(-0.02, 0.02, N_JOINTS)
    torques, commands = rng.uniform(-50, 50, N_JOINTS), np.full(N_CYLINDERS, 0.37)
    out = evaluate_numpy(model, q, torques, commands, np.zeros(N_CYLINDERS))
    ref = evaluate_numpy(reference, q, torques, commands, np.zeros(N_CYLINDERS))
    lb = slice(3 * LEGS.index("LB"), 3 * LEGS.index("LB") + 3)
    others = np.ones(N_CYLINDERS, dtype=bool)
    others[lb] = False
    np.testing.assert_array_equal(out["lengths"][others], ref["lengths"][others])
    assert np.abs(out["lengths"][lb] - ref["lengths"][lb]).max() > 1e-3
    # LB's lengths are its own mechanism's at the angles its IK gives
    own = LegKinematics.of(d, "LB")
    foot = own.fk(out["lengths"][lb], check_strokes=False)
    np.testing.assert_allclose(own.joints(foot, False)[:3], q[4 * 2:4 * 2 + 3], atol=1e-9)


def test_python_api_names_the_leg(mirrored_hind):
    import quadcrawl

    foot = np.array([0.05, 0.03, 0.85])
    for leg in LEGS:
        lengths = quadcrawl.inverse_kinematics(mirrored_hind, foot, leg=leg)
        np.testing.assert_array_equal(lengths, LegKinematics.of(mirrored_hind, leg).ik(foot))
        np.testing.assert_allclose(quadcrawl.forward_kinematics(mirrored_hind, lengths, leg=leg),
                                   foot, rtol=0, atol=1e-12)
    # the parameter is wrong, not the design file (a DesignError blamed the file)
    with pytest.raises(quadcrawl.errors.ArgumentError, match="`leg`: unknown leg 'XX'"):
        quadcrawl.inverse_kinematics(mirrored_hind, foot, leg="XX")


@pytest.mark.slow
def test_howto_page_shows_the_computed_table():
    """docs/howto/mirrored-legs.md's table is the one the code computes (with the sway)."""
    from pathlib import Path

    from howto_legs_table import rows

    page = (Path(__file__).parents[1] / "docs" / "howto" / "mirrored-legs.md").read_text("utf-8")
    computed = rows()
    assert len(computed) == 12
    for row in computed:
        assert row in page, row
    # and the symmetries the page states: every stroke used is the reference's, the hind
    # legs' up and dn trading theirs; the forces move by the centre of mass (a few %)
    split = [r.strip("| ").split(" | ") for r in computed]
    cells = {(c[0], c[1]): c[2:] for c in split}
    trade = {"up": "dn", "dn": "up", "sw": "sw"}
    for (leg, name), c in cells.items():
        own = trade[name] if leg in ("LB", "RB") else name
        assert c[5] == cells[(leg, own)][2]
        for k in (0, 1):
            reference, mirrored = float(cells[(leg, own)][k]), float(c[3 + k])
            assert abs(mirrored - reference) <= 0.03 * max(reference, 100.0)


def test_mirror_identities_in_generated_c(tmp_path, design):
    """The C that CasADi generates from a mirrored leg's graphs keeps the identities."""
    import casadi

    from quadcrawl.export.casadi_c import generate_c
    from quadcrawl.export.compiler import compile_shared, find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    leg = dataclasses_replace(design.leg, D_h=0.16, lambda_l=math.radians(101.0))
    functions = []
    for k, mirror in enumerate([IDENTITY, *MIRRORS]):
        ik = cf.ik_checked_function(leg, mirror)
        fk = cf.fk_function(leg, mirror)
        functions += [casadi.Function(f"ik_{k}", ik.sx_in(), ik.call(ik.sx_in())),
                      casadi.Function(f"fk_{k}", fk.sx_in(), fk.call(fk.sx_in()))]
    code, _ = generate_c("legs_mirror", functions)
    source = tmp_path / "legs_mirror.c"
    source.write_text(code, encoding="utf-8")
    library = compile_shared([source], tmp_path / "legs_mirror.so")
    c = {f.name(): casadi.external(f.name(), str(library)) for f in functions}
    worst = 0.0
    rng = np.random.default_rng(3)
    for foot in rng.uniform([-0.15, -0.1, 0.7], [0.15, 0.1, 0.9], size=(20, 3)):
        for k, mirror in enumerate(MIRRORS, start=1):
            cy, code_ = c[f"ik_{k}"](foot)
            drawn_cy, drawn_code = c["ik_0"](mirror.point(foot))
            assert float(code_) == float(drawn_code) == 0.0
            p = np.asarray(c[f"fk_{k}"](cy)).ravel()
            worst = max(worst, float(np.abs(np.asarray(cy - drawn_cy)).max()),
                        float(np.abs(p - mirror.point(np.asarray(c["fk_0"](cy)).ravel())).max()),
                        float(np.abs(p - foot).max()))
    assert worst < 1e-12, worst


def test_optimize_refuses_a_per_leg_table_in_one_line(tmp_path, capsys):
    from quadcrawl.cli import main

    path = tmp_path / "legs.toml"
    path.write_text(ONE_LEG_OVERRIDDEN, encoding="utf-8")
    for pairs in ("shared", "separate"):
        out = tmp_path / f"out-{pairs}"
        assert main(["optimize", "--out", str(out), "--design", str(path), "--pairs",
                     pairs]) != 0
        err = capsys.readouterr().err
        assert "legs.LB: " in err and "mirror images of one geometry" in err
        assert len(err.strip().splitlines()) == 1
        assert not out.exists() or not any(out.iterdir())


PAIR_OVERRIDDEN = MIRRORED_HIND + """
[legs.LB]
D_h = 0.16
[legs.RB]
D_h = 0.16
[hydraulics]
accumulator_volume_l = 2.0  # the optimum's peak flow needs 1.15 l beside the 20 l/min pump
"""


def test_optimize_takes_pair_consistent_tables_and_varies_each_pair(tmp_path, capsys):
    import json

    from quadcrawl.cli import main

    path = tmp_path / "pairs.toml"
    path.write_text(PAIR_OVERRIDDEN, encoding="utf-8")
    common = ["optimize", "--design", str(path), "--vary", "leg.D_h", "--starts", "1",
              "--no-figures"]
    # one geometry cannot hold two pairs: refused, pointing at the pairs
    assert main([*common, "--out", str(tmp_path / "shared")]) != 0
    err = capsys.readouterr().err
    assert "legs.LB: " in err and 'pairs = "separate"' in err and err.count("\n") == 1
    out = tmp_path / "separate"
    assert main([*common, "--pairs", "separate", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["varied"] == ["front.leg.D_h", "hind.leg.D_h"]
    assert summary["catalogue"] == "iso3320" and "hind_cylinders" not in summary
    assert all(v is True for k, v in summary["checks"].items() if k != "min_static_margin_m")
    written = load_design(summary["design_file"])
    assert written.leg.D_h == pytest.approx(summary["values"]["front.leg.D_h"])
    for leg in ("LB", "RB"):
        assert written.leg_of(leg).D_h == pytest.approx(summary["values"]["hind.leg.D_h"])
    assert written.legs.hind == "mirrored" and written.legs.mirror_left
    assert "(was 0.16)" in (out / "optimized.toml").read_text().split("[legs.LB]")[1]


# --- The URDF and the Pinocchio model, per leg ----------------------------------------------


def _urdf_legs(text):
    """The URDF's text of each leg (from its ``<!-- leg X -->`` to the next)."""
    parts = text.split("  <!-- leg ")
    return {part[:2]: part for part in parts[1:]}


def test_urdf_builds_each_leg_from_its_own_table(design):
    from quadcrawl.model.mass_model import robot_urdf

    reference = _urdf_legs(robot_urdf(design))
    d = load_design(overrides={"legs.LB.D_h": 0.16, "legs.LB.L": 0.255,
                               "legs.LB.cylinders.up.max": 0.47,
                               "legs.LB.cylinders.up.min": 0.29})
    legs = _urdf_legs(robot_urdf(d))
    assert set(legs) == set(LEGS)
    for leg in ("LF", "RF", "RB"):
        assert legs[leg] == reference[leg]
    assert legs["LB"] != reference["LB"]
    assert f'<origin xyz="{2 * 0.255:.12g} 0 0"' in legs["LB"]  # its own link length


def test_urdf_mirrors_the_chain_not_the_angles(mirrored_hind):
    from quadcrawl.model.mass_model import robot_urdf

    legs = _urdf_legs(robot_urdf(mirrored_hind))
    assert '<axis xyz="-1 0 0"/>' in legs["LF"] and '<axis xyz="-1 0 0"/>' in legs["LB"]
    assert '<axis xyz="1 0 0"/>' in legs["RF"] and '<axis xyz="1 0 0"/>' in legs["RB"]
    turned = f'rpy="0 0 {np.pi:.12g}"'
    assert [turned in legs[leg] for leg in LEGS] == [False, False, True, True]


@pytest.mark.parametrize("text", [MIRRORED_HIND, ONE_LEG_OVERRIDDEN])
def test_pinocchio_puts_each_foot_where_its_legs_ik_says(tmp_path, text):
    """Pinocchio's FK of the per-leg URDF at each leg's IK joint angles is the foot."""
    from quadcrawl.kinematics.frames import leg_to_body
    from quadcrawl.model.mass_model import robot_model

    d = design_file(tmp_path, text)
    model = robot_model(d)
    body = np.array([0.1, -0.05, 0.9])
    rng = np.random.default_rng(5)
    worst = 0.0
    for foot in rng.uniform([-0.1, -0.06, 0.78], [0.1, 0.06, 0.88], size=(8, 3)):
        feet = np.array([leg_to_body(foot, d.hips.of(leg)) for leg in LEGS])
        q = model.configuration_from_feet(body, feet)
        worst = max(worst, float(np.abs(model.foot_positions(q) - body - feet).max()))
    assert worst < 1e-12, worst


def test_urdf_files_of_a_mirrored_design_keep_the_pose_inside_each_legs_limits(
        tmp_path, mirrored_hind):
    import json

    from quadcrawl.export.robot_description import write_urdf

    write_urdf(mirrored_hind, tmp_path)
    pose = json.loads((tmp_path / "standing_pose.json").read_text("utf-8"))
    for name, angle in pose["joints_rad"].items():
        lower, upper = pose["limits_rad"][name]
        assert lower - 1e-12 <= angle <= upper + 1e-12, name


# --- The FPFC step and its export, per leg ----------------------------------------------


@pytest.fixture(scope="module")
def overridden(tmp_path_factory):
    """A mirrored-hind design whose LB leg has its own geometry and up cylinder."""
    return design_file(tmp_path_factory.mktemp("legs"), ONE_LEG_OVERRIDDEN)


def test_fpfc_step_runs_each_legs_own_kinematics(design, overridden):
    from quadcrawl.control.fpfc import _cylinders, _measured_foot
    from quadcrawl.control.parameters import FpfcModel
    from quadcrawl.kinematics.frames import leg_to_body, vector_leg_to_body
    from quadcrawl.mathbackend.backend import NUMPY

    gait = _plain_plan(overridden).gait
    model = FpfcModel.from_design(overridden, gait=gait)
    reference = FpfcModel.from_design(design, gait=gait)
    assert reference.legs == () and len(model.legs) == 4
    foot, velocity = np.array([0.06, 0.02, 0.84]), np.array([0.1, -0.05, 0.2])
    for leg in LEGS:
        own = LegKinematics.of(overridden, leg)
        body = leg_to_body(foot, gait.hip(leg))
        commands, rates = _cylinders(NUMPY, model, leg, body, vector_leg_to_body(velocity))
        np.testing.assert_allclose(commands, own.ik(foot), rtol=0, atol=1e-12)
        np.testing.assert_allclose(rates, own.ik_jacobian(foot) @ velocity, rtol=0, atol=1e-12)
        np.testing.assert_allclose(_measured_foot(NUMPY, model, leg, commands), body,
                                   rtol=0, atol=1e-12)
    drawn = _cylinders(NUMPY, reference, "RF", leg_to_body(foot, gait.hip("RF")), velocity)
    mirrored = _cylinders(NUMPY, model, "RB", leg_to_body(foot * [-1, 1, 1], gait.hip("RB")),
                          velocity * [-1, 1, 1])
    np.testing.assert_allclose(mirrored[0], drawn[0], rtol=0, atol=1e-12)


def test_export_generates_one_kinematics_per_distinct_geometry(tmp_path, design, overridden):
    import ctypes

    from quadcrawl.export import library
    from quadcrawl.export.compiler import find_compiler

    files = {f.name: f.text for f in library.export_files(
        overridden, gait=_plain_plan(overridden).gait)}
    header = files["quadcrawl.h"]
    assert "int quadcrawl_leg_ik_LB(const double p[3], double cy[3]);" in header
    assert "quadcrawl_leg_ik_RB" not in header  # a mirror shares the drawn leg's functions
    assert "#define QUADCRAWL_LEG_LB_MIRROR_X 1" in header
    assert "RB: quadcrawl_leg_ik / quadcrawl_leg_fk at (-x, y, z)" in header
    plain = {f.name: f.text for f in library.export_files(design, gait=_plain_plan(design).gait)}
    assert "Per-leg geometry" not in plain["quadcrawl.h"]
    module = tmp_path / "module"
    library.write_files([library.SourceFile(n, t) for n, t in files.items()], module, "export")
    generated = library.load_python_module(module / "quadcrawl_generated.py").module
    if find_compiler() is None:
        pytest.skip("no C compiler")
    lib = ctypes.CDLL(str(library.build_library(module)))
    rng = np.random.default_rng(11)
    for foot in rng.uniform([-0.1, -0.06, 0.78], [0.1, 0.06, 0.88], size=(6, 3)):
        for leg in LEGS:
            own = LegKinematics.of(overridden, leg)
            suffix = "_LB" if leg == "LB" else ""
            p = (ctypes.c_double * 3)(*own.mirror.point(foot))
            cy, back = (ctypes.c_double * 3)(), (ctypes.c_double * 3)()
            assert getattr(lib, f"quadcrawl_leg_ik{suffix}")(p, cy) == 0
            np.testing.assert_allclose(list(cy), own.ik(foot), rtol=0, atol=1e-12)
            assert getattr(lib, f"quadcrawl_leg_fk{suffix}")(cy, back) == 0
            np.testing.assert_allclose(own.mirror.point(list(back)), foot, rtol=0, atol=1e-12)
            numpy_ik = getattr(generated, f"leg_ik{suffix}")
            np.testing.assert_allclose(numpy_ik(own.mirror.point(foot)), own.ik(foot),
                                       rtol=0, atol=1e-12)


def test_optimiser_sees_each_mirrored_leg_through_its_mirror(mirrored_hind):
    """The optimiser's rod forces at the start are the per-leg sizing's (one geometry,
    each mirrored leg's feet, velocities and pushes mirrored into it)."""
    from quadcrawl.gait.crawl import CrawlGait
    from quadcrawl.hydraulics import optimisation
    from quadcrawl.hydraulics.sizing import size_hydraulics

    sizing = size_hydraulics(mirrored_hind, CrawlGait.from_design(mirrored_hind), rate=20.0)
    data = optimisation.problem_data(sizing)
    geometry = np.array([getattr(mirrored_hind.leg, n) for n in optimisation._GEOMETRY])
    point = optimisation.point_function()
    stance = data.stance_p.shape[1]
    _, _, force, _ = point.map(stance)(data.stance_p, np.zeros_like(data.stance_p),
                                       data.stance_f, geometry)
    expected = sizing.forces[sizing.plan.contact]
    np.testing.assert_allclose(np.asarray(force).T, expected, rtol=0, atol=1e-9)
    moving = data.moving_p.shape[1]
    _, speed, _, _ = point.map(moving)(data.moving_p, data.moving_v,
                                       np.zeros_like(data.moving_p), geometry)
    speeds = np.asarray(speed).T.reshape(sizing.plan.times.size, len(LEGS), 3)
    np.testing.assert_allclose(speeds, sizing.plan.cylinder_speeds, rtol=0, atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(geometries(), angles)
def test_urdf_chain_of_random_geometries_reaches_each_legs_foot(leg, a):
    """Pinocchio's feet of the per-leg URDF, on geometries never seen, at each leg's IK
    joint angles: the mirrored chain (abduction axis, hip turn) is the mirror's."""
    import pinocchio as pin

    from quadcrawl.design import load_design as reference
    from quadcrawl.design.design import Legs
    from quadcrawl.kinematics.frames import leg_to_body
    from quadcrawl.model.urdf import foot_frame, joint_name, urdf_text

    d = dataclasses_replace(reference(), leg=leg, legs=Legs(True, "mirrored"))
    model = pin.buildModelFromXML(urdf_text(d, [(-3.0, 3.0, 1.0, 1.0)] * 4))
    data = model.createData()
    q = pin.neutral(model)
    drawn = reachable_foot(leg, *a)
    for name in LEGS:
        own = LegKinematics.of(d, name)
        foot = own.mirror.point(drawn)  # reachable by this leg
        try:
            angles = own.joints(foot, check_strokes=False)
        except WorkspaceError as error:  # a random geometry may put beta outside (0, pi)
            assert error.condition.startswith("beta_")
            return
        for joint, value in zip(("abduction", "hip", "knee", "ankle"), angles, strict=True):
            q[model.joints[model.getJointId(joint_name(name, joint))].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    for name in LEGS:
        tip = data.oMf[model.getFrameId(foot_frame(name))].translation
        expected = leg_to_body(LegKinematics.of(d, name).mirror.point(drawn), d.hips.of(name))
        np.testing.assert_allclose(tip, expected, rtol=0, atol=1e-12)


def test_hydraulics_reports_each_leg_against_its_own_limits(tmp_path, capsys):
    # Before, the verdict said "cylinder(s) sw" without the leg, the table showed
    # [cylinders]'s 0.30 m/s and legs.LB.sw in the JSON had no speed data.
    from quadcrawl.cli import main

    path = tmp_path / "lb.toml"
    path.write_text("[legs.LB]\nD_h = 0.16\ncylinders.up = {min = 0.29, max = 0.47}\n"
                    "cylinders.sw = {max_speed = 0.01}\n", encoding="utf-8")
    assert main(["hydraulics", "--design", str(path), "--out", str(tmp_path / "o"),
                 "--no-figures"]) == 1
    assert "cylinder(s) LB sw beyond" in capsys.readouterr().out.splitlines()[-1]
    report = (tmp_path / "o" / "hydraulics.md").read_text(encoding="utf-8")
    assert "## Cylinders (per leg, each against its own limits)" in report
    lb_up = next(r for r in report.splitlines() if r.startswith("| LB up |"))
    assert lb_up.endswith("| 0.290-0.470 |")
    lb_sw = next(r for r in report.splitlines() if r.startswith("| LB sw |"))
    assert lb_sw.split(" | ")[5] == "0.01"
    data = json.loads((tmp_path / "o" / "hydraulics.json").read_text(encoding="utf-8"))
    sw = data["legs"]["LB"]["sw"]
    assert sw["max_speed_m_s"] == 0.01 and sw["speed_ratio"] > 1.0
    assert sw["speed_ratio"] == pytest.approx(sw["peak_speed_m_s"] / 0.01)
    assert data["legs"]["RF"]["sw"]["speed_ratio"] < 1.0
    assert data["cylinders"]["sw"]["worst_leg"] == "LB"


def test_the_reference_comment_example_of_a_per_leg_table_loads(tmp_path):
    # Before, the example (cylinders.up = { max = 0.47 }) was refused: min 0.28 m cannot
    # hold the 0.19 m stroke.
    from importlib import resources

    text = resources.files("quadcrawl.design").joinpath("reference.toml").read_text("utf-8")
    lines = text.splitlines()
    start = lines.index("#   [legs.LB]")
    end = next(i for i in range(start, len(lines)) if not lines[i].startswith("#   "))
    example = [line[4:] for line in lines[start:end]]
    d = design_file(tmp_path, "\n".join(example) + "\n")
    assert d.leg_of("LB").D_h == 0.16 and d.cylinders_of("LB").up.max == 0.47


def test_an_inherited_min_is_named_as_inherited(tmp_path):
    with pytest.raises(DesignError) as info:
        design_file(tmp_path, "[legs.LB.cylinders.up]\nmax = 0.48\n")
    assert info.value.key == "legs.LB.cylinders.up.min"
    assert "min = 0.28 m (inherited from cylinders.up.min) cannot hold" in str(info.value)
    with pytest.raises(DesignError) as info:
        design_file(tmp_path, "[legs.LB.cylinders.up]\nmax = 0.48\nmin = 0.285\n")
    assert "(inherited from" not in str(info.value)
