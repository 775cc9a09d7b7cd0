"""Issue 16.4: a sweep's numbers say which runner made them; resuming with another refuses."""

from __future__ import annotations

import json

import pytest

from quadcrawl.cli import main
from quadcrawl.errors import QuadcrawlError
from quadcrawl.studies.spec import load_study
from quadcrawl.studies.sweep import RESULTS, read_results, run_sweep

STUDY = """\
duration_s = 1.0
controllers = ["fpfc", "none"]
terrain = { random = 2, seed = 1 }
"""


@pytest.fixture
def study(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    return path


def test_synthetic_numbers_are_labelled_everywhere(study, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(study), "--out", str(out), "--runner", "synthetic",
                 "--workers", "1"]) == 0
    rows = read_results(out / RESULTS)
    assert rows and {row["runner"] for row in rows} == {"synthetic"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runners"] == ["synthetic"] and summary["simulated"] is False
    title = (out / "report.md").read_text().splitlines()[1]
    assert title.startswith("# Sweep report") and "SYNTHETIC" in title
    assert json.loads((out / "study.json").read_text())["runner"] == "synthetic"
    figures = sorted(out.rglob("*.png"))
    assert figures  # each says so, for when it travels without its page
    for figure in figures:
        assert b"SYNTHETIC numbers, not simulated" in figure.read_bytes()[:4096], figure.name


def test_resume_with_another_runner_is_refused_and_nothing_runs(study, tmp_path, capsys):
    out = tmp_path / "out"
    run_sweep(load_study(study), out, workers=1, runner="synthetic")
    before = (out / RESULTS).read_bytes()
    with pytest.raises(QuadcrawlError, match="runner 'synthetic', not 'simulation'") as info:
        run_sweep(load_study(study), out, workers=1, runner="simulation", resume=True)
    # the library speaks of its parameters (it said --runner and --out), the CLI of flags
    assert "resume with `runner=synthetic`, or choose another `out`" in str(info.value)
    assert "--" not in str(info.value)
    assert main(["sweep", str(study), "--out", str(out), "--resume", "--no-report"]) == 2
    err = capsys.readouterr().err
    assert "resume with --runner synthetic, or choose another --out" in err
    assert (out / RESULTS).read_bytes() == before


def test_simulated_sweep_report_has_no_label(study, tmp_path):
    from quadcrawl.reports.sweep import Run, _markdown, simulated

    spec = load_study(study).runs[0]
    runs = [Run(spec, "ok", "", {}, "simulation")]
    assert simulated(runs) and not simulated([*runs, Run(spec, "ok", "", {}, "synthetic")])
    text = _markdown(load_study(study), runs, {"runners": ["simulation"], "controllers": {},
                                               "best": [], "worst": [], "errors": []}, [])
    assert "SYNTHETIC" not in text


def broken_runner(spec):
    """A runner that always fails."""
    raise RuntimeError("no physics here")


def test_a_sweep_whose_every_run_fails_exits_1_and_names_its_runner(tmp_path, capsys):
    import os
    import sys

    from quadcrawl import cli

    study = tmp_path / "study.toml"
    study.write_text('duration_s = 1.0\ncontrollers = ["fpfc"]\nterrain = "flat"\n')
    sys.path.insert(0, os.path.dirname(__file__))
    try:
        code = cli.main(["sweep", str(study), "--out", str(tmp_path / "out"), "--workers", "1",
                         "--runner", "test_sweep_runner:broken_runner"])
    finally:
        sys.path.remove(os.path.dirname(__file__))
    assert code == 1
    title = (tmp_path / "out" / "report.md").read_text().splitlines()[1]
    assert "test_sweep_runner:broken_runner" in title and "SYNTHETIC" not in title
    assert "Warning" not in capsys.readouterr().err
