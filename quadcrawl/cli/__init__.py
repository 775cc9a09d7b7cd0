"""The ``quadcrawl`` command.

A thin dispatcher: each subcommand lives in ``quadcrawl/cli/<name>.py`` with two
functions, ``add_arguments(parser)`` and ``run(args) -> int``, imported only when that
subcommand runs so that ``quadcrawl ik`` does not pay for PyBullet. Errors derived from
:class:`~quadcrawl.errors.QuadcrawlError` are printed as one line on stderr and exit with
code 2, never as a traceback; so are argument errors, with a hint to ``--help``. Ctrl-C
and SIGTERM end any command with 130 or 143 and the word "interrupted", also when a
solver (IPOPT) caught the interrupt (:func:`quadcrawl.errors.raise_if_interrupted`).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

from quadcrawl.errors import Interrupted, QuadcrawlError, note_signal
from quadcrawl.version import __version__

#: Subcommand name -> one-line help. The module is ``quadcrawl.cli.<name>``.
COMMANDS: dict[str, str] = {
    "ik": "cylinder lengths of one foot tip (inverse kinematics, eqs 1-14)",
    "fk": "foot tip of three cylinder lengths (forward kinematics, eqs 15-25)",
    "derive": "write the derived equations (LaTeX, Markdown) and a workspace summary",
    "bezier": "Bezier swing trajectories of the paper (eqs 26-36)",
    "urdf": "write the robot's URDF (mimic ankles, stroke limits) and a standing pose",
    "export": "generate C (and NumPy) code of the leg kinematics, foot plan and FPFC step",
    "trajectory": "plan the crawl gait: CSV, figures (Figs 4-6), cylinder plan, feasibility",
    "margins": "static stability margins (Pinocchio COM), body sway, crawl sequence study",
    "hydraulics": "cylinder forces, oil flow and pump power along the design's gait",
    "optimize": "cylinder mounts, strokes and bores by IPOPT over the leg equations",
    "simulate": "crawl over humps and holes in PyBullet with and without FPFC (Figs 8-10)",
    "report": "run the whole pipeline on a design and write one self-contained HTML page",
    "sweep": "run a study over gains, payloads, terrains and controllers; report it",
}

EXIT_USAGE = 2
#: Longest error line printed [characters]: a message quoting a huge input is cut.
MAX_LINE = 400


def one_line(message: str) -> str:
    """``message`` on one line of at most :data:`MAX_LINE` characters."""
    from quadcrawl.schema import clip

    return clip(" ".join(message.split()), MAX_LINE)


#: Whether the command line being parsed asks for ``--json`` (its errors are JSON too).
_JSON_ERRORS = [False]
#: The subcommand of the command line being parsed, once known (``None``: none yet).
_COMMAND: list[str | None] = [None]


def command_of(words: Sequence[str]) -> str | None:
    """The subcommand a command line names: its first word that is not an option.

    ``None`` when that word is no command (or there is none).
    """
    first = next((word for word in words if not word.startswith("-")), None)
    return first if first in COMMANDS else None


def _error_json(command: str | None, line: str, code: int) -> None:
    """With ``--json``, the error ``line`` as JSON on stdout too (it stays on stderr)."""
    if _JSON_ERRORS[0]:
        from quadcrawl.cli.common import print_error_json

        print_error_json(command, line, code)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line with a hint, not the usage block."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see 'PROG --help')`` on stderr; exit with 2.

        An error the top-level parser finds in a subcommand's words (``unrecognized
        arguments``) is that subcommand's: its name is in the line and in the JSON.
        """
        words = self.prog.split()
        command = words[1] if len(words) > 1 else _COMMAND[0]
        prog = self.prog if len(words) > 1 or command is None else f"{self.prog} {command}"
        line = one_line(f"{prog}: error: {message} (see '{prog} --help')")
        _error_json(command, line, EXIT_USAGE)
        self.exit(EXIT_USAGE, line + "\n")


def _module_name(command: str) -> str:
    return "quadcrawl.cli." + command


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered subcommand."""
    parser = _Parser(
        prog="quadcrawl",
        description="Crawl gaits for hydraulic quadrupeds: derive, export, report, validate.",
    )
    parser.add_argument("--version", action="version", version=f"quadcrawl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, help_text in COMMANDS.items():
        module = importlib.import_module(_module_name(name))
        command_parser = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(command_parser)
        command_parser.set_defaults(_module=module)
    return parser


def _on_signal(signum: int, frame: Any) -> None:
    """SIGINT and SIGTERM: remember the signal (a solver may swallow it) and stop."""
    note_signal(signum)
    raise Interrupted(signum)


@contextlib.contextmanager
def _interruptible() -> Iterator[None]:
    """Within the block, Ctrl-C and SIGTERM raise :class:`Interrupted` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def exit_code(error: BaseException) -> int:
    """The exit code of an error that ended a command (the one mapping of the CLI).

    :class:`~quadcrawl.errors.QuadcrawlError` -> 2; an interrupt -> 128 + its signal
    (130 for Ctrl-C, 143 for SIGTERM).
    """
    if isinstance(error, KeyboardInterrupt):
        return 128 + getattr(error, "signum", signal.SIGINT)
    return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    words = list(sys.argv[1:] if argv is None else argv)
    _JSON_ERRORS[0] = "--json" in words
    _COMMAND[0] = command_of(words)
    parser = build_parser()
    args = parser.parse_args(words)
    try:
        from quadcrawl.cli.common import discard_empty_outputs

        try:
            with _interruptible():
                code = int(args._module.run(args) or 0)
        except BaseException:
            discard_empty_outputs()  # an output folder is complete or absent
            raise
        # a verdict (exit 1) may come before anything is written; a later main() in
        # this process starts afresh either way
        discard_empty_outputs(keep=code == 0)
        return code
    except QuadcrawlError as error:
        from quadcrawl.cli.common import flag_message

        line = one_line(f"quadcrawl {args.command}: error: {flag_message(str(error))}")
        print(line, file=sys.stderr)
        code = exit_code(error)
        _error_json(args.command, line, code)
        return code
    except KeyboardInterrupt as error:  # Ctrl-C or SIGTERM, whichever solver was running
        reason = f" ({error})" if str(error) else ""
        line = f"quadcrawl {args.command}: interrupted{reason}"
        print(line, file=sys.stderr)
        code = exit_code(error)
        _error_json(args.command, line, code)
        return code
    except BrokenPipeError:  # e.g. `quadcrawl margins --json | head`: the reader left
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
