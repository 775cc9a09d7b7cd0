"""Issue 16.1: the README's and getting-started's commands run as they are written.

The fast tests check that the commands parse and that the README's test command is the one
``.ci/run`` runs. The slow ones run them verbatim in a shell: getting-started's commands
one at a time against this checkout, and the README's quick start from an empty folder
(clone, fresh virtual environment, install, report), which takes minutes. The only change
made to the text is the clone's address, which the README cannot know: this checkout.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadcrawl.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
GETTING_STARTED = ROOT / "docs" / "getting-started.md"
CI = ROOT / ".ci" / "run"
#: What the reader replaces by the repository's address; the test clones this checkout.
PLACEHOLDER = "<address of this repository>"


def sh_blocks(path: Path) -> list[list[str]]:
    """The command lines of every ```sh block of a Markdown file, in order."""
    blocks = re.findall(r"^```sh\n(.*?)^```", path.read_text(), re.MULTILINE | re.DOTALL)
    return [[line for line in block.splitlines() if line.strip()] for block in blocks]


def _setup(path: Path) -> list[str]:
    lines = [line for block in sh_blocks(path) for line in block]
    return [line for line in lines if not line.startswith("quadcrawl ")]


def test_the_readme_quick_start_starts_from_nothing():
    setup = _setup(README)
    assert setup[0] == f"git clone {PLACEHOLDER} quadcrawl && cd quadcrawl"
    assert setup[1] == "python3 -m venv .venv && . .venv/bin/activate"
    assert setup[2] == "pip install . && quadcrawl report --out report"
    assert setup[3] == 'pip install -e ".[dev]" && pytest'


def test_ci_runs_the_readmes_test_command():
    lines = CI.read_text().splitlines()
    after = lines[lines.index("# The README's test command:") + 1]
    assert after == _setup(README)[3]


def test_getting_started_agrees_with_the_readme():
    assert _setup(GETTING_STARTED) == _setup(README)


@pytest.mark.parametrize("path", [README, GETTING_STARTED], ids=lambda p: p.name)
def test_every_documented_command_parses(path):
    parser = build_parser()
    lines = [part.strip() for block in sh_blocks(path) for line in block
             for part in line.split("&&") if part.strip().startswith("quadcrawl ")]
    assert lines
    for line in lines:
        parser.parse_args(shlex.split(line, comments=True)[1:])  # exits 2 on a bad one


def _timed_script(lines: list[str]) -> str:
    """A bash script running ``lines`` verbatim, one by one, with a time mark around each."""
    script = ["set -euo pipefail"]
    for number, line in enumerate(lines):
        script += [f'echo "@@ {number} $(date +%s.%N)" >&2', line]
    script.append(f'echo "@@ {len(lines)} $(date +%s.%N)" >&2')
    return "\n".join(script) + "\n"


def _times(stderr: str, lines: list[str]) -> list[tuple[str, float]]:
    marks = dict(re.findall(r"^@@ (\d+) ([\d.]+)$", stderr, re.MULTILINE))
    return [(line, float(marks[str(k + 1)]) - float(marks[str(k)]))
            for k, line in enumerate(lines) if str(k + 1) in marks]


def _run(lines: list[str], cwd: Path, env: dict[str, str], timeout: float
         ) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(["bash", "-c", _timed_script(lines)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)
    for line, seconds in _times(done.stderr, lines):
        print(f"{seconds:8.1f} s  {line}")
    return done


@pytest.mark.slow(minutes=2)
def test_getting_started_commands_run_verbatim(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    shim = bin_dir / "quadcrawl"  # the console script of this checkout
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m quadcrawl "$@"\n')
    shim.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
           "PYTHONPATH": str(ROOT)}
    lines = [line for block in sh_blocks(GETTING_STARTED) for line in block
             if line.startswith("quadcrawl ")]
    work = tmp_path / "work"
    work.mkdir()
    done = _run(lines, work, env, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (work / "controller" / "libquadcrawl.so").is_file()
    assert (work / "urdf" / "quadcrawl.urdf").is_file()


@pytest.mark.slow(minutes=4)
def test_the_readme_quick_start_from_an_empty_folder(tmp_path):
    """Clone, fresh venv, ``pip install . && quadcrawl report``, then the test command.

    The test command runs verbatim, with ``PYTEST_ADDOPTS=--collect-only`` in its
    environment: the dev install and the collection of every test are checked, and the
    suite is not run a second time inside itself.
    """
    setup = _setup(README)
    lines = [setup[0].replace(PLACEHOLDER, shlex.quote(str(ROOT))), *setup[1:]]
    env = {key: value for key, value in os.environ.items()
           if key not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    venv_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join(p for p in env["PATH"].split(os.pathsep) if p != venv_bin)
    env["PYTEST_ADDOPTS"] = "--collect-only -q"
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    started = time.perf_counter()
    done = _run(lines, tmp_path, env, timeout=3000)
    print(f"{time.perf_counter() - started:8.1f} s  in all")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    clone = tmp_path / "quadcrawl"
    assert (clone / "report" / "index.html").is_file()
    assert re.search(r"^\d+ tests collected", done.stdout, re.MULTILINE), done.stdout[-2000:]
