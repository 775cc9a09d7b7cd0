"""Helpers shared by the subcommands: design loading, output folders, JSON printing."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from quadcrawl.design import LEGS, MCGHEE_FRANK_SEQUENCE, PAPER_SEQUENCE, Design, load_design
from quadcrawl.errors import QuadcrawlError

#: Library parameters -> the flags that set them. A library message names a parameter in
#: backticks, alone (`out`) or with its value (`workers=0`, `resume=True`).
FLAGS: dict[str, str] = {"out": "--out", "resume": "--resume", "workers": "--workers",
                         "scheduler": "--scheduler", "retry_errors": "--retry-errors"}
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


def finite_float(text: str) -> float:
    """An argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(what: str) -> Callable[[str], float]:
    """An argparse type: a finite float > 0; ``what`` names it, e.g. ``"duration [s]"``."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if value <= 0:
            raise argparse.ArgumentTypeError(f"expected a positive {what}, got {text!r}")
        return value

    return parse


def integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {value}")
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
            f"{','.join(LEGS)}, got {text!r}")
    return legs


def output_dir(path: str) -> Path:
    """Create (if needed) and return an output folder; refuse a path that is a file."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise QuadcrawlError(f"--out {path}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    return out


def print_json(data: Any) -> None:
    """Print ``data`` as indented JSON on stdout."""
    json.dump(data, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")
