"""One JSON shape for every command, errors as JSON under --json, progress on long work."""

from __future__ import annotations

import json

import pytest

from quadcrawl.cli import COMMANDS, main
from quadcrawl.cli.common import SHAPE

#: A cheap invocation of every command (``{out}`` is the output folder).
CHEAP: dict[str, list[str]] = {
    "ik": ["--foot", "0.1", "0.05", "0.8"],
    "fk": ["--cylinders", "0.37", "0.37", "0.265"],
    "bezier": ["--start", "0.5", "--delta", "-0.2", "--duration", "0.1"],
    "derive": ["--out", "{out}"],
    "urdf": ["--out", "{out}"],
    "export": ["--out", "{out}"],
    "trajectory": ["--out", "{out}", "--no-figures", "--rate", "50", "--no-sway"],
    "margins": ["--out", "{out}", "--rate", "25", "--no-study", "--no-sway"],
    "hydraulics": ["--out", "{out}", "--no-figures", "--rate", "50"],
    "optimize": ["--out", "{out}", "--vary", "leg.D_h", "--starts", "1", "--no-figures",
                 "--catalogue", "none"],
    "simulate": ["--out", "{out}", "--terrain", "flat", "--controller", "none",
                 "--duration", "0.1", "--frames", "0"],
    "report": ["--out", "{out}", "--stages", "gait"],
    "sweep": ["{study}", "--out", "{out}", "--runner", "synthetic", "--workers", "1"],
}


#: Commands that can take over 5 s on a loaded machine: they show their steps on stderr.
LONG = ("derive", "margins", "export", "optimize")


def test_every_command_has_a_cheap_invocation():
    assert set(CHEAP) == set(COMMANDS)


@pytest.mark.parametrize("command", sorted(CHEAP))
def test_the_json_shape(command, tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text('duration_s = 1.0\ncontrollers = ["none"]\nterrain = "flat"\n')
    argv = [a.format(out=tmp_path / "out", study=study) for a in CHEAP[command]]
    code = main([command, *argv, "--json"])
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert code in (0, 1), data
    assert tuple(data)[:len(SHAPE)] == SHAPE
    assert data["command"] == command
    assert isinstance(data["files"], list)
    verdict = data["verdict"]  # capitals, then what it covers: "WITHIN LIMITS (quasi-...)"
    assert verdict is None or verdict.split(" (")[0].isupper()
    if "--out" in argv:
        assert data["out"] == str(tmp_path / "out") and data["files"]
        for name in data["files"]:
            assert (tmp_path / "out" / name).exists(), name
    else:
        assert data["out"] is None
    if command in LONG:  # the steps of a long command, in a log: a line each, then done
        steps = [line for line in captured.err.splitlines()
                 if line.startswith(f"{command}: ") and " steps" in line]
        assert len(steps) >= 3 and "done" in steps[-1], captured.err


def test_an_error_is_json_on_stdout_too(tmp_path, capsys):
    assert main(["ik", "--foot", "5", "5", "5", "--json"]) == 2
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["exit"] == 2 and data["command"] == "ik"
    assert data["error"] == captured.err.strip() and "outside the workspace" in data["error"]
    assert main(["ik", "--foot", "5", "5", "5"]) == 2
    assert capsys.readouterr().out == ""  # no JSON without --json


def test_a_usage_error_is_json_on_stdout_too(capsys):
    with pytest.raises(SystemExit) as info:
        main(["margins", "--out", "x", "--rate", "nan", "--json"])
    assert info.value.code == 2
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data == {"command": "margins", "error": captured.err.strip(), "exit": 2}


@pytest.mark.parametrize("argv, command", [
    (["ik", "--foot", "0", "0", "1", "--bogus", "--json"], "ik"),  # was "command": null
    (["--json", "margins", "--bogus"], "margins"),
    (["--json", "frobnicate"], None),  # no such command: none to name
])
def test_a_usage_error_names_its_command_when_known(capsys, argv, command):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["command"] == command and data["error"] == captured.err.strip()
    if command is not None:
        assert data["error"].startswith(f"quadcrawl {command}: error: ")
        assert f"'quadcrawl {command} --help'" in data["error"]


@pytest.mark.slow
def test_the_report_announces_its_ramp_and_stairs_runs():
    from quadcrawl.design import load_design
    from quadcrawl.reports.terrain_runs import terrain_blocks

    lines: list[str] = []
    terrain_blocks(load_design(), 0.2, lines.append)
    for terrain in ("ramp", "stairs"):
        for controller in ("none", "fpfc"):
            assert any(f"simulation {terrain} {controller}: done" in line for line in lines)
