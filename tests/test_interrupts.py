"""Issue 24.3: an interrupt is an interrupt, whichever solver runs.

IPOPT, through CasADi, turns the KeyboardInterrupt of Ctrl-C into a failed solve; the
command must still exit 130 (143 for SIGTERM) with the word "interrupted", never with a
verdict on the design, and the next run into the same folder must complete.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from quadcrawl.errors import _SIGNALLED, Interrupted, raise_if_interrupted

ROOT = Path(__file__).parents[1]

#: Runs the CLI with a signal sent to itself from inside IPOPT's first iteration callback
#: (Python code running inside the solve: exactly where IPOPT swallows the interrupt).
INSIDE_IPOPT = """
import os, signal, sys
import casadi
which = getattr(signal, sys.argv[1])
real = casadi.Opti.solve
def solve(self):
    self.callback(lambda i: os.kill(os.getpid(), which) if i == 1 else None)
    return real(self)
casadi.Opti.solve = solve
from quadcrawl.cli import main
sys.exit(main(sys.argv[2:]))
"""

#: The same for the solvers built with ``casadi.nlpsol`` (the design optimisation): the
#: signal comes from IPOPT's iteration callback, a ``casadi.Callback`` run inside the solve.
INSIDE_NLPSOL = """
import os, signal, sys
import casadi
which = getattr(signal, sys.argv[1])
real, keep = casadi.nlpsol, []
class Kill(casadi.Callback):
    def __init__(self, nx, ng):
        casadi.Callback.__init__(self)
        self.nx, self.ng, self.calls = nx, ng, 0
        self.construct("kill", {})
    def get_n_in(self): return casadi.nlpsol_n_out()
    def get_n_out(self): return 1
    def get_name_in(self, i): return casadi.nlpsol_out(i)
    def get_name_out(self, i): return "ret"
    def get_sparsity_in(self, i):
        name = casadi.nlpsol_out(i)
        if name == "f": return casadi.Sparsity.scalar()
        if name in ("x", "lam_x"): return casadi.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"): return casadi.Sparsity.dense(self.ng)
        return casadi.Sparsity(0, 0)
    def eval(self, arg):
        self.calls += 1
        if self.calls == 2:
            os.kill(os.getpid(), which)
        return [0]
def nlpsol(name, plugin, problem, options=None):
    keep.append(Kill(problem["x"].numel(), problem["g"].numel()))
    return real(name, plugin, problem, {**(options or {}), "iteration_callback": keep[-1]})
casadi.nlpsol = nlpsol
from quadcrawl.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _run(*args: str, script: str = INSIDE_IPOPT) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", script, *args], env=env,
                          capture_output=True, text=True, timeout=900, check=False)


def _interrupted(done: subprocess.CompletedProcess[str], code: int) -> None:
    """Exit ``code``, the word "interrupted" on the last line, no traceback."""
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    assert "interrupted" in done.stderr.strip().splitlines()[-1], done.stderr


@pytest.mark.parametrize("name, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_inside_ipopt_is_an_interrupt_not_a_verdict(tmp_path, name, code):
    out = tmp_path / "out"
    done = _run(name, "margins", "--sway", "--no-study", "--rate", "50", "--out", str(out))
    assert done.returncode == code, done.stderr
    assert "interrupted" in done.stderr and "Traceback" not in done.stderr
    # The last line is the interrupt, not a verdict on the sway (the progress lines above it
    # may name the step that ran); nothing says the design is unstable.
    last = done.stderr.strip().splitlines()[-1]
    assert "interrupted" in last and "sway" not in last.lower()
    assert "NOT STABLE" not in done.stdout + done.stderr
    from quadcrawl.cli import main

    # The next run into the folder completes (its verdict: the fixed body is NOT STABLE, 1).
    assert main(["margins", "--no-sway", "--no-study", "--rate", "50", "--out", str(out)]) == 1
    assert (out / "margins.json").is_file() and (out / "margins.md").is_file()


def test_a_solver_status_of_a_user_stop_is_an_interrupt(monkeypatch):
    monkeypatch.setattr("quadcrawl.errors._SIGNALLED", [])
    raise_if_interrupted("Solve_Succeeded")
    with pytest.raises(Interrupted):
        raise_if_interrupted("User_Requested_Stop")
    assert _SIGNALLED == []


def test_the_exit_code_mapping():
    from quadcrawl.cli import exit_code
    from quadcrawl.errors import QuadcrawlError

    assert exit_code(Interrupted(signal.SIGTERM)) == 143
    assert exit_code(KeyboardInterrupt()) == 130
    assert exit_code(QuadcrawlError("x")) == 2


def test_sigint_inside_the_design_optimisation_is_an_interrupt(tmp_path):
    """Not "no start converged" (a verdict on the design): IPOPT stops, the command says so."""
    out = tmp_path / "out"
    argv = ["optimize", "--vary", "leg.D_h", "--starts", "1", "--no-figures", "--out", str(out)]
    done = _run("SIGINT", *argv, script=INSIDE_NLPSOL)
    _interrupted(done, 130)
    assert "IPOPT start 1" in done.stderr  # it was inside the optimisation
    assert "converged" not in done.stderr and "RECHECKED" not in done.stdout
    assert not (out / "optimized.toml").exists()
    from quadcrawl.cli import main

    # The next run into the folder completes: a verdict (0, or 1 where the optimum's flow
    # needs a larger supply than the design's pump), not a refusal (2) of the folder.
    assert main(argv) in (0, 1)
    assert (out / "optimized.toml").is_file() and (out / "optimize.json").is_file()
