"""Issue 16.10: getting-started's ``fk`` example goes back to the foot tip of its ``ik``."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from quadcrawl.cli import main

PAGE = Path(__file__).parents[1] / "docs" / "getting-started.md"


def _command(name: str) -> list[str]:
    line = next(line for line in PAGE.read_text().splitlines()
                if line.startswith(f"quadcrawl {name} "))
    return shlex.split(line, comments=True)[1:]


def test_fk_example_inverts_the_ik_example(capsys):
    ik, fk = _command("ik"), _command("fk")
    foot = [float(v) for v in ik[ik.index("--foot") + 1:][:3]]
    assert main(ik) == 0
    printed = [float(v) for v in re.findall(r"= ([-\d.]+) m", capsys.readouterr().out)]
    lengths = [float(v) for v in fk[fk.index("--cylinders") + 1:][:3]]
    assert lengths == printed  # fk takes exactly what ik printed
    assert main(fk) == 0
    tip = [float(v) for v in re.findall(r"= ([-\d.]+) m", capsys.readouterr().out)]
    assert tip == pytest.approx(foot, abs=2e-6)
