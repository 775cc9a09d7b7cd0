"""The project's own tooling takes effect: ruff's settings and a clean lint."""

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: ruff of the interpreter running the tests (the dev extra), found without $PATH, so
#: that the lint is checked whether or not the virtual environment is activated.
RUFF = [sys.executable, "-m", "ruff"]


def test_ruff_is_installed_with_the_tests():
    assert importlib.util.find_spec("ruff") is not None, (
        f"ruff is not installed for {sys.executable}: pip install -e '.[dev]'")


def test_ruff_uses_the_project_settings():
    settings = subprocess.run([*RUFF, "check", "--show-settings", "quadcrawl/cli/__init__.py"],
                              cwd=ROOT, capture_output=True, text=True, check=True).stdout
    enabled = settings.split("linter.rules.enabled = [", 1)[1].split("]", 1)[0]
    assert "(D417)" in enabled  # pydocstyle is on
    assert "(D401)" not in enabled  # and our ignores apply
    assert "line_length = 100" in settings


def test_ruff_is_clean():
    result = subprocess.run([*RUFF, "check", "--quiet", "."], cwd=ROOT, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_console_script_entry_point():
    result = subprocess.run([sys.executable, "-m", "quadcrawl", "--help"], cwd=ROOT,
                            capture_output=True, text=True, check=True)
    assert "ik" in result.stdout and "derive" in result.stdout
