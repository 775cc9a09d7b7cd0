"""Issue 16.6: the public calls of ``import quadcrawl`` and the docs page that tours them."""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

import quadcrawl
from quadcrawl.cli import COMMANDS

ROOT = Path(__file__).parents[1]
PAGE = ROOT / "docs" / "python-api.md"
#: Each public call and the command whose docstring it must name.
MATCHES = {"load_design": "--design", "crawl_gait": "quadcrawl trajectory",
           "plan_gait": "quadcrawl trajectory", "check_plan": "quadcrawl trajectory",
           "inverse_kinematics": "quadcrawl ik", "forward_kinematics": "quadcrawl fk",
           "margins": "quadcrawl margins", "simulate": "quadcrawl simulate",
           "export_controller": "quadcrawl export", "write_urdf": "quadcrawl urdf",
           "report": "quadcrawl report", "size_hydraulics": "quadcrawl hydraulics",
           "optimize": "quadcrawl optimize", "derive": "quadcrawl derive",
           "bezier": "quadcrawl bezier", "trajectory": "quadcrawl trajectory",
           "sweep": "quadcrawl sweep"}


def test_import_quadcrawl_loads_neither_pybullet_nor_pinocchio():
    code = ("import sys, quadcrawl; quadcrawl.__all__; dir(quadcrawl); "
            "print(sorted(m for m in ('pybullet', 'pinocchio', 'casadi', 'matplotlib') "
            "if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, check=True, timeout=60)
    assert done.stdout.strip() == "[]"


def test_every_call_is_public_and_names_its_command():
    assert set(MATCHES) <= set(quadcrawl.__all__) <= set(dir(quadcrawl))
    for name, command in MATCHES.items():
        doc = inspect.getdoc(getattr(quadcrawl, name))
        assert doc and f"``{command}" in doc, name
    covered = {c.split()[-1] for c in MATCHES.values() if c.startswith("quadcrawl ")}
    assert covered >= set(COMMANDS)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        quadcrawl.nothing  # noqa: B018


def test_the_pages_table_names_a_call_for_every_command():
    rows = dict(re.findall(r"^\| `([\w-]+)[^`]*` \| `quadcrawl\.(\w+)`", PAGE.read_text(),
                           re.MULTILINE))
    assert set(COMMANDS) <= set(rows)
    for command, call in rows.items():
        assert call in quadcrawl.__all__, (command, call)
        if command in COMMANDS:
            assert f"``quadcrawl {command}" in inspect.getdoc(getattr(quadcrawl, call))


def test_the_new_calls_work(tmp_path):
    plan, verdict = quadcrawl.trajectory(quadcrawl.load_design(), rate=50.0, sway=False)
    assert plan.times.size > 10 and isinstance(verdict.feasible, bool)
    curve = quadcrawl.bezier(0.5, 0.1, delta=-0.2)
    assert abs(float(curve(0.1)) - 0.3) < 1e-12
    with pytest.raises(quadcrawl.TrajectoryError, match="exactly one"):
        quadcrawl.bezier(0.5, 0.1)


def _snippets() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", PAGE.read_text(), re.MULTILINE | re.DOTALL)


def test_the_page_is_in_the_toctree_and_has_snippets():
    assert "python-api" in (ROOT / "docs" / "index.md").read_text()
    assert PAGE.read_text().startswith("# The Python API in five minutes")
    assert len(_snippets()) >= 6


@pytest.mark.slow
def test_the_pages_snippets_run_in_order(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    for number, code in enumerate(_snippets(), start=1):
        exec(compile(code, f"{PAGE.name} snippet {number}", "exec"), namespace)
    assert (tmp_path / "feet.csv").is_file()
    assert (tmp_path / "urdf" / "quadcrawl.urdf").is_file()
    assert (tmp_path / "controller" / "quadcrawl.c").is_file()


def test_the_sweep_docs_say_to_guard_a_script_with_main():
    """Spawned workers import the calling script again: without the guard it re-runs."""
    from quadcrawl.studies.sweep import run_sweep

    guard = 'if __name__ == "__main__":'
    assert guard in inspect.getdoc(quadcrawl.sweep) and guard in inspect.getdoc(run_sweep)
    assert guard in PAGE.read_text()
    assert guard in (ROOT / "docs" / "api" / "studies.md").read_text()
