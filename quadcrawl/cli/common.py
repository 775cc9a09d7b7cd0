"""Helpers shared by the subcommands: design loading, output folders, JSON printing."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from quadcrawl.design import LEGS, MCGHEE_FRANK_SEQUENCE, PAPER_SEQUENCE, Design, load_design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.schema import SCALES, clip

#: Library parameters -> the flags that set them. A library message names a parameter in
#: backticks, alone (`out`) or with its value (`workers=0`, `resume=True`).
FLAGS: dict[str, str] = {"out": "--out", "resume": "--resume", "workers": "--workers",
                         "scheduler": "--scheduler", "retry_errors": "--retry-errors",
                         "robot_name": "--name", "runner": "--runner",
                         "compiler": "--compiler"}
_PARAMETER = re.compile(r"`(\w+)(?:=([^`]*))?`")


def flag_message(message: str) -> str:
    """A library message with its parameters spelled as this command line's flags.

    ``"add `resume=True`, or choose another `out`"`` becomes
    ``"add --resume, or choose another --out"``; ``"`workers=0`: ..."`` becomes
    ``"--workers 0: ..."``. Names that are not in :data:`FLAGS` stay as they are.
    """

    def flag(match: re.Match[str]) -> str:
        name, value = match.group(1), match.group(2)
        if name not in FLAGS:
            return match.group(0)
        return FLAGS[name] if value in (None, "True") else f"{FLAGS[name]} {value}"

    return _PARAMETER.sub(flag, message)


def add_design_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--design FILE`` (default: the reference robot)."""
    parser.add_argument("--design", metavar="FILE", default=None,
                        help="robot design TOML (default: the reference robot)")


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--json`` (machine-readable output on stdout)."""
    parser.add_argument("--json", action="store_true", help="print JSON on stdout")


def design_of(args: argparse.Namespace) -> Design:
    """Load and check the design named by ``--design`` (mechanism check included)."""
    from quadcrawl.kinematics.workspace import check_design

    design = load_design(args.design)
    check_design(design)
    return design


def only_with(needed: str, present: bool, add: str | None = None, **given: bool) -> None:
    """Refuse options that mean something only with ``needed`` when it is absent.

    Every command treats such an option alike: one line, exit 2, before any work, rather
    than running without it. ``only_with("--dynamic", args.dynamic, terrain=...)`` names
    the options by their flags (``terrain`` -> ``--terrain``).

    Args:
        needed: The option (or condition) they depend on, as the user writes it.
        present: Whether it was given.
        add: How to meet the condition (default: ``"add <needed>"``).
        **given: Option name -> whether the user gave it.

    Raises:
        QuadcrawlError: Some were given without ``needed``.
    """
    flags = ["--" + name.replace("_", "-") for name, used in given.items() if used]
    if present or not flags:
        return
    them = "them" if len(flags) > 1 else "it"
    raise QuadcrawlError(f"{' and '.join(flags)} appl{'y' if len(flags) > 1 else 'ies'} "
                         f"only with {needed}: {add or 'add ' + needed}, or leave {them} "
                         "out")


def finite_float(text: str) -> float:
    """An argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {clip(text)!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {clip(text)!r}")
    return value


def positive_float(what: str) -> Callable[[str], float]:
    """An argparse type: a finite float > 0; ``what`` names it, e.g. ``"duration [s]"``."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if value <= 0:
            raise argparse.ArgumentTypeError(f"expected a positive {what}, got {clip(text)!r}")
        return value

    return parse


def bounded_float(what: str, low: float, high: float, note: str = "") -> Callable[[str], float]:
    """An argparse type: a finite float in ``[low, high]``.

    Args:
        what: The quantity and its unit, e.g. ``"duration [s]"``.
        low: Smallest value allowed.
        high: Largest value allowed.
        note: Why the bounds, said after them, e.g. ``"(the sample budget)"``.
    """

    def parse(text: str) -> float:
        value = finite_float(text)
        if not low <= value <= high:
            extra = f" {note}" if note else ""
            raise argparse.ArgumentTypeError(
                f"expected a {what} in [{low:g}, {high:g}]{extra}, got {clip(text)!r}")
        return value

    return parse


#: Bounds of the command line's numbers, the same scale as the files' (schema.SCALES):
#: a foot or cylinder coordinate within 100 m, a duration from 1 ms to an hour.
LENGTH = bounded_float("length [m]", -SCALES["m"][1], SCALES["m"][1])
#: A swing height: a positive length, as in the design file (gait.step_height).
STEP_HEIGHT = bounded_float("step height [m]", *SCALES["m"])
#: A stride: forward, a positive length as in the design file (gait.step_length).
STEP_LENGTH = bounded_float("step length [m]", *SCALES["m"])
DURATION = bounded_float("duration [s]", *SCALES["s"])
#: A gait period: the design file's range (gait.period_s).
PERIOD = bounded_float("period [s]", 0.01, 60.0, "(a crawl cycle)")
#: A plan's sampling rate: 10 kHz at most, ten times a hydraulic servo loop, which keeps
#: a plan of one 4 s cycle at 40 000 samples (the budget of trajectory.plan.sample_times).
RATE = bounded_float("rate [Hz]", 1.0, 10_000.0)
#: The margins sample the sway optimiser's plan: 1 kHz takes about 20 s on the reference
#: robot (the sway itself keeps 64 to 1000 samples a cycle, design_gait.sway_rate).
MARGINS_RATE = bounded_float("rate [Hz]", 1.0, 1000.0, "(1 kHz takes about 20 s)")
#: Plan cycles: 100 at most (a plan of 100 cycles at 1 kHz is 400 000 samples).
CYCLES = bounded_float("number of cycles", 1e-3, 100.0)


def duty_factor(text: str) -> float:
    """An argparse type: a crawl's duty factor in [0.75, 1), the design file's range.

    Below 0.75 two legs would swing at once; at 1 none would.
    """
    value = finite_float(text)
    if not 0.75 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a duty factor in [0.75, 1) (a crawl lifts "
                                         f"one leg at a time), got {clip(text)!r}")
    return value


def integer_at_least(minimum: int, maximum: int = 10**9) -> Callable[[str], int]:
    """An argparse type: a whole number in ``[minimum, maximum]``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got "
                                             f"{clip(text)!r}") from None
        if not minimum <= value <= maximum:
            shown = value if abs(value) < 10**20 else clip(text, 24)
            raise argparse.ArgumentTypeError(f"expected a whole number in [{minimum}, "
                                             f"{maximum}], got {shown}")
        return value

    return parse


NAMED_SEQUENCES = {"paper": PAPER_SEQUENCE, "mcghee-frank": MCGHEE_FRANK_SEQUENCE}


def leg_sequence(text: str) -> tuple[str, ...]:
    """An argparse type: ``paper``, ``mcghee-frank`` or a permutation like ``LF,LB,RF,RB``."""
    if text.lower() in NAMED_SEQUENCES:
        return NAMED_SEQUENCES[text.lower()]
    legs = tuple(part.strip().upper() for part in text.split(","))
    if sorted(legs) != sorted(LEGS):
        raise argparse.ArgumentTypeError(
            f"expected 'paper', 'mcghee-frank' or a comma-separated permutation of "
            f"{','.join(LEGS)}, got {clip(text)!r}")
    return legs


#: The folders :func:`output_dir` created in this process, the deepest first: a command that
#: fails removes those it left empty (:func:`discard_empty_outputs`).
_CREATED: list[Path] = []


def output_dir(path: str) -> Path:
    """Create (if needed) and return an output folder; refuse one that cannot be written.

    Refused before any work: an empty path, a file, a path under a file, a name too long,
    a read-only folder (:func:`quadcrawl.output.check_folder`). The folders it creates
    are remembered, so that a command which then fails leaves none of them behind empty.
    """
    from quadcrawl.output import check_folder

    out = check_folder(path)
    missing = [folder for folder in (out, *out.parents) if not folder.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise QuadcrawlError(f"--out {clip(path)}: cannot create the folder "
                             f"({error.strerror})") from error
    _CREATED.extend(missing)
    return out


def discard_empty_outputs(keep: bool = False) -> None:
    """Remove the folders :func:`output_dir` created that are still empty.

    Called after a failure, or a verdict that wrote nothing.

    Only an empty folder is removed (``rmdir``), the deepest first, so nothing written,
    and nothing the user had, is ever lost; a folder that holds a file stays. ``keep``
    (after a command that succeeded) forgets the folders instead of removing them.
    """
    if keep:
        _CREATED.clear()
    while _CREATED:
        folder = _CREATED.pop(0)
        try:
            folder.rmdir()
        except OSError:
            _CREATED.clear()  # not empty (or not ours any more): its parents are not either
            return


def print_json(data: Any) -> None:
    """Print ``data`` as indented JSON on stdout."""
    json.dump(data, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


#: The keys every command's ``--json`` output starts with, in this order.
SHAPE: tuple[str, ...] = ("command", "out", "files", "verdict")


def result_json(command: str, out: str | Path | None, files: Sequence[str | Path],
                verdict: str | None, **keys: Any) -> dict[str, Any]:
    """The one JSON shape of the commands: ``command``, ``out``, ``files``, ``verdict``, keys.

    Args:
        command: The subcommand, e.g. ``"margins"``.
        out: The output folder (``None`` for a command that writes nothing).
        files: What it wrote, relative to ``out``.
        verdict: The judgement in capitals (``"STABLE"``, ``"NOT WITHIN LIMITS"``), or
            ``None`` for a command that does not judge.
        **keys: The command's own keys, after the shared ones (none may repeat them).
    """
    clash = set(SHAPE) & set(keys)
    if clash:
        raise ValueError(f"result_json: {sorted(clash)} are shared keys")
    return {"command": command, "out": None if out is None else str(out),
            "files": [str(f) for f in files], "verdict": verdict, **keys}


def print_result(command: str, out: str | Path | None, files: Sequence[str | Path],
                 verdict: str | None, **keys: Any) -> None:
    """Print :func:`result_json` on stdout."""
    print_json(result_json(command, out, files, verdict, **keys))


def print_error_json(command: str | None, message: str, code: int) -> None:
    """An error as JSON on stdout (``--json``): ``{"command", "error", "exit"}``."""
    print_json({"command": command, "error": message, "exit": code})
