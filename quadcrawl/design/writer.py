"""A design as a complete, commented TOML file that :func:`~quadcrawl.design.load_design` reads.

Every table and key of :class:`~quadcrawl.design.design.Design` is written, in the
dataclasses' order, with the unit of each value as a comment (angles back in degrees,
the ``_deg`` keys). ``notes`` adds a comment to chosen dotted keys (e.g. what an
optimiser changed). The first line carries :data:`quadcrawl.output.MARKER`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from quadcrawl.design.design import Design
from quadcrawl.output import MARKER
from quadcrawl.schema import Check, Expect, Internal, toml_value


def _inner(check: Check) -> Check:
    """The check an :class:`~quadcrawl.schema.Expect` wraps (itself otherwise)."""
    return _inner(check.check) if isinstance(check, Expect) else check


def _unit(check: Check) -> str:
    """The unit a value is written in, as its TOML check names it ("" if none)."""
    return str(getattr(_inner(check), "unit", ""))


def _written(value: Any, scale: float = 1.0) -> Any:
    """The value as the file holds it: numbers as floats, scaled ones (deg) rounded."""
    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, (tuple, list)):
        return [_written(v) for v in value]
    if scale != 1.0 and isinstance(value, float):  # stored in SI, written as in TOML (deg)
        return round(value / scale, 12)
    return float(value)


def key_unit(key: str, design: Design | None = None) -> str:
    """The unit of a dotted design key as its TOML file writes it, e.g. ``"kg"``.

    ``"payload.mass"`` gives ``"kg"``, ``"fpfc.theta1_deg"`` ``"deg"``; ``""`` for a key
    without a unit or one that names no field.
    """
    from quadcrawl.design import load_design

    obj: Any = load_design() if design is None else design
    check: Check | None = None
    for part in key.split("."):
        if not dataclasses.is_dataclass(obj):
            return ""
        field = next((f for f in dataclasses.fields(obj)
                      if (f.metadata.get("toml") or f.name) == part), None)
        if field is None:
            return ""
        check, obj = field.metadata.get("check"), getattr(obj, field.name)
    return _unit(check) if check is not None else ""


def _value(value: Any, check: Check | None) -> str:
    scale = float(getattr(_inner(check), "scale", 1.0)) if check is not None else 1.0
    return toml_value(_written(value, scale))


def _lines(obj: Any, prefix: str, notes: dict[str, str]) -> list[str]:
    lines: list[str] = []
    tables: list[tuple[str, Any]] = []
    for f in dataclasses.fields(obj):
        meta = f.metadata
        check = meta.get("check")
        if isinstance(check, Internal):
            continue
        key = meta.get("toml") or f.name
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            tables.append((key, value))
            continue
        comment = [_unit(check)] if check is not None and _unit(check) else []
        if prefix + key in notes:
            comment.append(notes[prefix + key])
        tail = f"   # {'; '.join(comment)}" if comment else ""
        lines.append(f"{key} = {_value(value, check)}{tail}")
    for key, value in tables:
        lines += ["", f"[{prefix}{key}]"]
        lines += _lines(value, f"{prefix}{key}.", notes)
    return lines


def design_toml(design: Design, command: str, notes: dict[str, str] | None = None) -> str:
    """The whole design as TOML text (SI units, degrees for ``_deg`` keys).

    Args:
        design: The design.
        command: What wrote it, for the header (e.g. ``"quadcrawl optimize"``).
        notes: Comments for dotted keys (``"leg.D_h"``), appended to the unit comment.
    """
    head = [f"# {MARKER} ({command}) from {design.source}.",
            "# A complete design: every key is given; units as commented (SI, angles in deg).",
            "# Load it with --design."]
    return "\n".join([*head, "", *_lines(design, "", notes or {}),
                      *_override_lines(design, notes or {})]) + "\n"


def _note(notes: dict[str, str], key: str) -> str:
    return f"   # {notes[key]}" if key in notes else ""


def _override_lines(design: Design, notes: dict[str, str]) -> list[str]:
    """The per-leg tables ``[legs.LF]``, ``[legs.LF.cylinders.up]``, ... of a design.

    ``notes`` comment their keys by dotted name (``"legs.LB.D_h"``).
    """
    checks = {f.name: (f.metadata.get("toml") or f.name, f.metadata["check"])
              for f in dataclasses.fields(type(design.leg))}
    lines: list[str] = []
    for name, override in design.legs.overrides:
        lines += ["", f"[legs.{name}]"]
        for field_name, value in override.leg:
            key, check = checks[field_name]
            lines.append(f"{key} = {_value(value, check)}{_note(notes, f'legs.{name}.{key}')}")
        for cylinder, values in override.cylinders:
            lines += ["", f"[legs.{name}.cylinders.{cylinder}]"]
            where = f"legs.{name}.cylinders.{cylinder}"
            lines += [f"{key} = {_value(value, None)}{_note(notes, f'{where}.{key}')}"
                      for key, value in values]
    return lines
