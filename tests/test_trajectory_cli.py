"""``quadcrawl trajectory``: files, figures, verdict, exit codes, foreign files."""

from __future__ import annotations

import pytest

from quadcrawl.cli import main
from quadcrawl.output import MARKER, is_generated

CSV = ("feet.csv", "cylinders.csv", "feasibility.txt")
PNG = ("gait_sequence.png", "foot_positions.png", "foot_velocities.png", "foot_body.png",
       "cylinder_lengths.png", "cylinder_speeds.png")


def test_writes_the_plan_and_figures_and_rewrites_its_own_files(tmp_path, capsys):
    assert main(["trajectory", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("FEASIBLE")
    for name in CSV + PNG:
        assert (tmp_path / name).is_file() and is_generated(tmp_path / name), name
    for name in PNG:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = (tmp_path / "feet.csv").read_text().splitlines()[:2]
    assert MARKER in header[0] and header[1].startswith("t,body_x")
    assert (tmp_path / "feasibility.txt").read_text().splitlines()[1].startswith("FEASIBLE")
    assert main(["trajectory", "--out", str(tmp_path), "--no-figures", "--rate", "100"]) == 0


def test_refuses_to_overwrite_a_foreign_file(tmp_path, capsys):
    foreign = tmp_path / "cylinders.csv"
    foreign.write_text("my own measurements\n")
    assert main(["trajectory", "--out", str(tmp_path), "--no-figures"]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert foreign.read_text() == "my own measurements\n"
    assert not (tmp_path / "feet.csv").exists()  # nothing written at all


def test_paper_gait_is_reported_infeasible_with_exit_1(tmp_path, capsys):
    code = main(["trajectory", "--out", str(tmp_path), "--paper", "--no-figures"])
    out = capsys.readouterr().out
    assert code == 1
    assert out.startswith("NOT FEASIBLE") and "foot acceleration" in out
    assert "crawl LF-LB-RF-RB" in out and "period 0.65 s" in out
    assert (tmp_path / "cylinders.csv").is_file()


def test_gait_options_override_the_design(tmp_path, capsys):
    args = ["trajectory", "--out", str(tmp_path), "--no-figures", "--sequence", "paper",
            "--period", "6", "--step-height", "0.05", "--rate", "250"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "crawl LF-LB-RF-RB" in out and "period 6 s" in out and "1500 samples" in out


@pytest.mark.parametrize("bad", [["--sequence", "LF,LF,RF,RB"], ["--rate", "nan"]])
def test_bad_options_exit_2(tmp_path, bad):
    with pytest.raises(SystemExit) as info:
        main(["trajectory", "--out", str(tmp_path), *bad])
    assert info.value.code == 2


@pytest.mark.parametrize("flag, value, expected", [
    ("--duty-factor", "0.5", "in [0.75, 1) (a crawl lifts one leg at a time)"),
    ("--step-height", "-0.1", "expected a step height [m] in [1e-06, 100]"),  # named no option
    # the design file's bound (gait.step_height > 0): 0 was accepted
    ("--step-height", "0", "expected a step height [m] in [1e-06, 100]"),
    ("--step-length", "0", "expected a step length [m] in [1e-06, 100]"),  # was accepted
    ("--step-length", "-0.3", "expected a step length [m] in [1e-06, 100]"),
])
def test_bad_gait_values_are_one_line_errors_naming_the_option(tmp_path, capsys, flag, value,
                                                                expected):
    with pytest.raises(SystemExit) as info:
        main(["trajectory", "--out", str(tmp_path), flag, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"quadcrawl trajectory: error: argument {flag}: ")
    assert expected in err and err.count("\n") == 1


def test_feet_outside_the_workspace_are_findings_not_errors(tmp_path, capsys):
    args = ["trajectory", "--out", str(tmp_path), "--no-figures", "--rate", "100",
            "--step-height", "0.9"]
    assert main(args) == 1
    out = capsys.readouterr().out
    assert out.count("outside the workspace") == 4 and "no cylinder plan" in out
    assert (tmp_path / "feet.csv").is_file() and not (tmp_path / "cylinders.csv").exists()


def test_a_period_of_10_ms_is_a_verdict_on_the_period_not_an_error(tmp_path, capsys):
    # The sway used to be sampled at 100 Hz whatever the period: one sample a cycle, and
    # its Pinocchio check failed as an internal error (exit 2) naming nothing.
    code = main(["trajectory", "--out", str(tmp_path), "--period", "0.01", "--no-figures",
                 "--json"])
    captured = capsys.readouterr()
    assert code == 1, captured.err
    import json

    result = json.loads(captured.out)
    assert result["verdict"] == "NOT FEASIBLE"
    assert result["body_sway"] == "the design's (stability.sway)"
    assert "period 0.01 s" in result["title"]
    assert {"foot acceleration", "speed"} <= {f["kind"] for f in result["findings"]}
