"""The runnable examples run and print what their docstrings promise."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str, *args: str) -> str:
    result = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True,
                            text=True, timeout=300, cwd=EXAMPLES.parent)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_every_example_says_what_it_shows() -> None:
    scripts = sorted(EXAMPLES.glob("[0-9][0-9]_*.py"))
    assert [p.name[:2] for p in scripts] == [f"{k:02d}" for k in range(1, len(scripts) + 1)]
    for path in scripts:
        doc = ast.get_docstring(ast.parse(path.read_text()))
        assert doc and len(doc.splitlines()[0]) > 20, path.name
        assert f"python examples/{path.name}" in doc, path.name


def test_ik_one_foot() -> None:
    from quadcrawl.design import load_design
    from quadcrawl.kinematics.leg import inverse_kinematics

    design = load_design()
    expected = inverse_kinematics(design.leg, [0.05, 0.0, 0.85], design.cylinders)
    out = _run("01_ik_one_foot.py")
    assert f"cylinders (up, dn, sw) {np.round(expected, 6)} m" in out
    error = float(out.split("(error ")[1].split(" m)")[0])
    assert error < 1e-9
    assert "violated by" in out


def test_paper_coefficients() -> None:
    out = _run("02_paper_coefficients.py")
    for printed in ("3560.41", "-54775.54", "224720.19", "17262.59", "-531156.83", "4358209.92"):
        assert printed in out
    assert "6.35 m/s" in out


def test_margins_custom_payload() -> None:
    lines = _run("03_margins_custom_payload.py").splitlines()
    rows = [line for line in lines if " kg at x = " in line]
    assert len(rows) == 5
    paper, mcghee = zip(*(map(float, row.replace("mm", "").split()[-2:]) for row in rows),
                        strict=True)
    assert all(p < 0 for p in paper)  # the paper's order is never statically stable
    assert mcghee[1] > 0 and mcghee[2] < mcghee[1]  # a forward payload costs margin


@pytest.mark.slow
def test_custom_terrain_run() -> None:
    if not (EXAMPLES / "terrain.toml").is_file():
        pytest.fail("examples/terrain.toml is missing")
    out = _run("04_custom_terrain_run.py", "2")
    assert out.count("peak pitch") == 2 and "terrain" in out
