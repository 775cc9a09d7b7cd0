import math

import pytest

from quadcrawl.design import LEGS, load_design, reference_toml
from quadcrawl.design.loader import design_from_dict
from quadcrawl.errors import DesignError
from quadcrawl.kinematics import check_design


def write(tmp_path, text, name="robot.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reference_robot_is_plausible(design):
    assert 0.8 <= design.gait.stance_height + design.leg_masses.foot_radius <= 1.0
    assert math.isclose(design.leg.lambda_l, math.radians(100.0))
    assert sorted(design.gait.sequence) == sorted(LEGS)
    assert 200 < design.total_mass < 400
    check_design(design)


def test_partial_file_keeps_the_rest_from_the_reference(tmp_path):
    path = write(tmp_path, "[payload]\nmass = 150.0\n[leg]\nlambda_up_deg = 41.0\n")
    d = load_design(path)
    assert d.payload.mass == 150.0
    assert math.isclose(d.leg.lambda_up, math.radians(41.0))
    assert d.leg.D_up == load_design().leg.D_up
    assert d.source == str(path)


def test_inline_table_merges_per_key(tmp_path):
    d = load_design(write(tmp_path, "[cylinders]\nup = { max = 0.45 }\n"))
    assert d.cylinders.up.max == 0.45 and d.cylinders.up.min == 0.28


def test_dotted_overrides():
    assert load_design(overrides={"payload.mass": 10.0}).payload.mass == 10.0


def test_design_is_frozen(design):
    with pytest.raises(AttributeError):
        design.leg.L = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("text", "key", "expected"),
    [
        ("[leg]\nLL = 0.2\n", "leg.LL", "unknown key"),
        ("[legz]\nL = 0.2\n", "legz", "unknown key"),
        ("[legs]\nL = 0.2\n", "legs.L", "unknown key"),
        ('[leg]\nL = "long"\n', "leg.L", "expected a number in m"),
        ("[leg]\nL = true\n", "leg.L", "expected a number"),
        ("[leg]\nL = -0.2\n", "leg.L", "expected a positive value in m"),
        ("[leg]\nD_h = 0.0\n", "leg.D_h", "expected a positive value in m"),
        ("[leg]\nL_ft = nan\n", "leg.L_ft", "expected a finite number"),
        ("[leg]\nlambda_l_deg = inf\n", "leg.lambda_l_deg", "expected a finite number"),
        ("[leg]\nlambda_l_deg = 400.0\n", "leg.lambda_l_deg", "(-360, 360)"),
        ("[cylinders]\nup = { min = 0.5, max = 0.4 }\n", "cylinders.up", "min < max"),
        ("[cylinders]\nup = { max = 0.6 }\n", "cylinders.up", "law of cosines"),
        ("[cylinders]\nsw = { max_speed = -1.0 }\n", "cylinders.sw.max_speed", "positive"),
        ("[gait]\nsequence = ['LF', 'LF', 'RF', 'RB']\n", "gait.sequence", "permutation"),
        # accepted by every command but export and simulate, and by sweep --check
        ("[fpfc]\nextensions = ['load_sharing', 'diagonal_balance']\n", "fpfc.extensions",
         "at most one of ['diagonal_balance', 'load_sharing']"),
        ("[gait]\nduty_factor = 0.5\n", "gait.duty_factor", "[0.75, 1)"),
        ("[fpfc]\nmode = 'fancy'\n", "fpfc.mode", 'expected "derived" or "paper"'),
        ("[fpfc]\ntheta1_deg = 0.0\n", "fpfc.theta1_deg", "(0, 90)"),
        ("[body]\nsize = [1.0, 2.0]\n", "body.size", "list of 3 numbers"),
        ("[hips]\nLF = [0.6, 'a', 0.0]\n", "hips.LF[1]", "expected a number"),
        ("[stability]\nsway = 1\n", "stability.sway", "true or false"),
        ("[hydraulics]\nswing_force_fraction = 0.0\n", "hydraulics.swing_force_fraction",
         "fraction in (0, 1]"),
        ("[hydraulics]\nswing_force_fraction = 1.5\n", "hydraulics.swing_force_fraction",
         "fraction in (0, 1]"),
        ("leg = 3\n", "leg", "expected a table"),
        # two legs on one hip used to be accepted
        ("[hips]\nRF = [0.6, 0.3, 0.0]\n", "hips.RF", "coincides with hips.LF"),
        ("[hips]\nRB = [0.6, 0.3, 0.0005]\n", "hips.RB", "at least 1 mm from the others"),
        # the stoppable sway's keys (issue 21.4)
        # the braking time the event crawl can honour: the servo's 25 ms to twice the swing
        # (one message for every refusal, with its range)
        ("[stability]\nbraking_time_s = 0.0\n", "stability.braking_time_s",
         "expected a braking time in s in [0.025, 1.2] (at least the cylinders' servo time "
         "constant 1 / hydraulics.bandwidth_per_s, at most twice the swing"),
        ("[stability]\nbraking_time_s = -0.3\n", "stability.braking_time_s",
         "in [0.025, 1.2] (at least the cylinders' servo time constant"),
        ("[stability]\nbraking_time_s = 0.0005\n", "stability.braking_time_s",
         "in [0.025, 1.2] (at least the cylinders' servo time constant"),
        ("[stability]\nbraking_time_s = 0.02\n", "stability.braking_time_s",
         "in [0.025, 1.2]"),
        ("[stability]\nbraking_time_s = 1.25\n", "stability.braking_time_s",
         "in [0.025, 1.2]"),
        ("[stability]\nbraking_time_s = 1e9\n", "stability.braking_time_s",
         "in [0.025, 1.2]"),
        ("[stability]\nbraking_time_s = inf\n", "stability.braking_time_s",
         "expected a finite number, got inf"),
        ("[stability]\nbraking_time_s = 0.3\n[hydraulics]\nbandwidth_per_s = 2.5\n",
         "stability.braking_time_s", "in [0.4, 1.2]"),  # a slower servo
        ("[stability]\nbraking_time_s = 0.5\n[gait]\nperiod_s = 1.0\n",
         "stability.braking_time_s", "in [0.025, 0.3]"),  # a shorter swing
        ("[gait]\nduty_factor = 0.998\n", "stability.braking_time_s",
         "no braking time fits this design: expected one in [0.025, 0.016]"),
        ("[stability]\nstoppable = true\nsway = false\n", "stability.stoppable",
         "applies to the body sway; set stability.sway = true"),
        ("[stability]\nstoppable = true\n[gait]\ntiming = \"clock\"\n",
         "stability.stoppable", 'with gait.timing = "clock" the gait never stops'),
        ("[stability]\nbraking_time_s = \"fast\"\n", "stability.braking_time_s", "fast"),
        ("[stability]\nstoppable = 1\n", "stability.stoppable", "expected true or false"),
        ('[stability]\nstoppable = "yes"\n', "stability.stoppable", "expected true or false"),
        ("[stability]\nbraking_time = 0.3\n", "stability.braking_time",
         "did you mean 'braking_time_s'"),
    ],
)
def test_bad_values_name_file_key_and_expectation(tmp_path, text, key, expected):
    path = write(tmp_path, text)
    with pytest.raises(DesignError) as info:
        load_design(path)
    message = str(info.value)
    assert info.value.key == key
    assert message.startswith(f"{path}: {key}: ")
    assert expected in message


def test_missing_key_is_reported():
    data = reference_toml()
    del data["leg"]["D_up"]
    with pytest.raises(DesignError, match=r"<x>: leg.D_up: missing key"):
        design_from_dict(data, "<x>")


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(DesignError, match="file not found"):
        load_design(tmp_path / "nope.toml")
    with pytest.raises(DesignError, match="not valid TOML"):
        load_design(write(tmp_path, "[leg\nL = 1"))


@pytest.mark.parametrize(
    ("text", "suspect"),
    [
        # beta_up = gamma_l + 180 - lambda_l - lambda_up leaves (0, 180) deg
        ("[leg]\nlambda_up_deg = -60.0\n", "lambda_up_deg"),
        ("[leg]\nlambda_dn_deg = 120.0\n", "lambda_dn_deg"),
        ("[leg]\nlambda_dn_s_deg = 150.0\n", "lambda_dn_s_deg"),
        # a leg too short for the stance height: acos domain of eq 7
        ("[leg]\nL = 0.2\n", "leg.L"),
        # strokes too short for the stride
        ("[cylinders]\nup = { max = 0.40 }\n", "cylinders.up"),
    ],
)
def test_impossible_mechanisms_are_design_errors(tmp_path, text, suspect):
    d = load_design(write(tmp_path, text))
    with pytest.raises(DesignError) as info:
        check_design(d)
    assert suspect in str(info.value)
    assert "not reachable" in str(info.value)


def test_the_sequence_is_read_in_any_case_as_on_the_command_line(tmp_path):
    path = write(tmp_path, "[gait]\nsequence = ['lf', 'Rb', 'RF', 'lb']\n")
    assert load_design(path).gait.sequence == ("LF", "RB", "RF", "LB")
    with pytest.raises(DesignError, match="permutation"):
        load_design(write(tmp_path, "[gait]\nsequence = ['lf', 'LF', 'RF', 'RB']\n"))


def test_a_short_period_names_the_default_braking_time_it_outgrew(tmp_path):
    """The design set only the period; the refusal says the 0.3 s is the reference's."""
    with pytest.raises(DesignError, match=r"reference's 0.3 s does not fit this design's gait: "
                                          r"expected a braking time in s in \[0.025, 0.24\]"):
        load_design(write(tmp_path, "[gait]\nperiod_s = 0.8\n"))
    load_design(write(tmp_path, "[gait]\nperiod_s = 0.8\n[stability]\nbraking_time_s = 0.2\n"))
