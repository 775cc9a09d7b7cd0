"""Issue 14.1: every input checked where it enters, in one line naming the key and range."""

from __future__ import annotations

import warnings

import pytest

from quadcrawl.cli import MAX_LINE, main
from quadcrawl.design import load_design
from quadcrawl.errors import TrajectoryError, WorkspaceError
from quadcrawl.gait.plan import MAX_SAMPLES, sample_times
from quadcrawl.kinematics.leg import forward_kinematics, inverse_kinematics

STUDY = 'duration_s = 1.0\ncontrollers = ["none"]\n'


def _err(argv, capsys) -> str:
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err[:300]
    assert len(err) <= MAX_LINE + 1
    return err


@pytest.mark.parametrize(("toml", "words"), [
    ("[gait]\nperiod_s = 1e308\n",
     "gait.period_s: expected a gait period in s in [0.01, 60] (a crawl cycle), got 1e+308"),
    ("[gait]\nperiod_s = 1e-300\n", "gait.period_s: expected a gait period in s in [0.01, 60]"),
    ("[gait]\nperiod_s = 3600\n", "gait.period_s: expected a gait period in s in [0.01, 60]"),
    (f"[body]\nmass = {'1' * 400}\n", "body.mass: expected a finite number, got an integer of 400"),
    ("[hips]\nLF = [1e308, 0.3, 0.0]\n", "hips.LF[0]: expected a value in m in [-100, 100]"),
    ("[body]\ninertia = [1e308, 1, 1]\n", "body.inertia[0]: expected a positive value in kg m^2"),
    ("[payload]\nmass = 1e308\n", "payload.mass: expected a value in kg in [0, 100000]"),
    ('name = "a\\u0000b"\n', "name: expected a string without control characters"),
])
def test_a_design_value_out_of_scale_names_its_key_and_range(tmp_path, capsys, toml, words):
    path = tmp_path / "d.toml"
    path.write_text(toml)
    err = _err(["ik", "--foot", "0", "0", "0.85", "--design", str(path)], capsys)
    assert f"{path}: {words}" in err


def test_a_huge_unknown_key_is_quoted_short(tmp_path, capsys):
    path = tmp_path / "d.toml"
    path.write_text("k" * 100_000 + " = 1\n")
    err = _err(["ik", "--foot", "0", "0", "0.85", "--design", str(path)], capsys)
    assert "kkk...kkk" in err and "unknown key" in err


@pytest.mark.parametrize(("argv", "words"), [
    (["trajectory", "--rate", "1e9", "--out", "x"], "expected a rate [Hz] in [1, 10000]"),
    (["margins", "--rate", "1e7", "--out", "x"], "in [1, 1000] (1 kHz takes about 20 s)"),
    (["simulate", "--duration", "1e308", "--out", "x"], "a duration [s] in [0.001, 3600]"),
    (["bezier", "--start", "0", "--delta", "0.3", "--duration", "1e-300"], "[0.001, 3600]"),
    (["simulate", "--frames", "9" * 400, "--out", "x"], "expected a whole number in [0, 10000]"),
    (["ik", "--foot", "1e308", "0", "0.85"], "a length [m] in [-100, 100]"),
])
def test_flags_are_bounded(capsys, argv, words):
    assert words in _err(argv, capsys)


@pytest.mark.parametrize(("extra", "words"), [
    ('samples = 100000000\n[parameters]\n"payload.mass" = { uniform = [0.0, 100.0] }\n',
     "samples: expected an integer in [1, 100000] (the budget of a study)"),
    ("terrain = { random = 10000000 }\n", "terrain.random: expected an integer in [1, 100000]"),
    ('terrain = { random = 60000 }\ncontrollers = ["none", "fpfc"]\n', None),
])
def test_a_study_beyond_its_budget_is_refused_under_check(tmp_path, capsys, extra, words):
    path = tmp_path / "s.toml"
    body = STUDY + extra if "controllers" not in extra else "duration_s = 1.0\n" + extra
    path.write_text(body)
    err = _err(["sweep", str(path), "--check"], capsys)
    assert (words or "expands to 120000 runs, more than 100000") in err


def test_a_huge_bump_and_a_far_terrain_are_refused(tmp_path, capsys):
    hump = '[[hump]]\nx = {x}\ny = 0.3\nheight = 0.05\nlength = {l}\nwidth = 0.4\nshape = "bump"\n'
    for x, length, words in ((1.2, 1e5, "hump[0].length: expected a positive number in m up "
                                        "to 20"),
                             (1e308, 0.35, "hump[0].x: expected a number in m")):
        path = tmp_path / "t.toml"
        path.write_text(hump.format(x=x, l=length))
        assert words in _err(["simulate", "--terrain", str(path), "--out", str(tmp_path / "o")],
                             capsys)


def test_the_numpy_kinematics_warn_nothing_on_huge_inputs():
    leg = load_design().leg
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(WorkspaceError):
            inverse_kinematics(leg, [1e308, 1e308, 1e308])
        with pytest.raises(WorkspaceError):
            forward_kinematics(leg, [1e300, 1e300, 1e300])


def test_a_plan_beyond_its_sample_budget_is_refused_before_allocating():
    with pytest.raises(TrajectoryError, match=f"more than {MAX_SAMPLES} samples"):
        sample_times(1e9, 4.0)
