"""Load a robot design from TOML, on top of the reference robot.

A file may give only some tables or keys; everything else comes from the reference robot
shipped as ``quadcrawl/design/reference.toml``. Every value is checked against the field
metadata of :mod:`quadcrawl.design.design`: unknown keys, wrong types, non-finite numbers,
non-positive lengths and out-of-range angles raise :class:`~quadcrawl.errors.DesignError`
naming the file, the dotted key and what was expected. Degrees become radians here and
nowhere else.

This module checks values one by one. Whether the mechanism can actually stand (the
standing pose inside the strokes, eqs 1-14) needs the kinematics and is checked by
:func:`quadcrawl.kinematics.workspace.check_design`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import sys
import typing
from importlib import resources
from pathlib import Path
from typing import Any

from quadcrawl.design.design import LEGS, Cylinder, Design
from quadcrawl.errors import DesignError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REFERENCE_SOURCE = "<reference>"
FPFC_MODES = ("derived", "paper")
#: Gait timings (``gait.timing``).
GAIT_TIMINGS = ("events", "clock")


def reference_toml() -> dict[str, Any]:
    """The reference robot as a TOML dictionary (a fresh copy)."""
    text = resources.files("quadcrawl.design").joinpath("reference.toml").read_text("utf-8")
    return tomllib.loads(text)


def load_design(path: str | Path | None = None,
                overrides: dict[str, Any] | None = None) -> Design:
    """Load a design file on top of the reference robot.

    Args:
        path: A TOML file, or ``None`` for the reference robot.
        overrides: Extra values applied last, as nested tables or dotted keys
            (``{"payload.mass": 150.0}``), e.g. from a parameter sweep.

    Returns:
        The validated :class:`Design` (SI units, radians).

    Raises:
        DesignError: The file cannot be read or a value is invalid.
    """
    data = reference_toml()
    source = REFERENCE_SOURCE
    if path is not None:
        source = str(path)
        merge(data, read_toml(Path(path)), source)
    if overrides:
        merge(data, expand_dotted(overrides, source), source)
    return design_from_dict(data, source)


def read_toml(path: Path) -> dict[str, Any]:
    """Parse one TOML file, turning I/O and syntax errors into DesignError."""
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError as error:
        raise DesignError("file not found", str(path)) from error
    except OSError as error:
        raise DesignError(f"cannot read the file ({error.strerror})", str(path)) from error
    except tomllib.TOMLDecodeError as error:
        raise DesignError(f"not valid TOML: {error}", str(path)) from error


def expand_dotted(values: dict[str, Any], source: str) -> dict[str, Any]:
    """Turn ``{"a.b": 1}`` into ``{"a": {"b": 1}}`` (nested dicts pass through)."""
    out: dict[str, Any] = {}
    for dotted, value in values.items():
        parts = dotted.split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise DesignError("is both a value and a table", source, dotted)
        node[parts[-1]] = value
    return out


def merge(base: dict[str, Any], update: dict[str, Any], source: str, prefix: str = "") -> None:
    """Merge ``update`` into ``base`` in place; every key must already exist in ``base``."""
    for key, value in update.items():
        dotted = f"{prefix}{key}"
        if key not in base:
            known = ", ".join(sorted(base))
            raise DesignError(f"unknown key (expected one of: {known})", source, dotted)
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise DesignError(f"expected a table, got {_describe(value)}", source, dotted)
            merge(base[key], value, source, dotted + ".")
        else:
            base[key] = copy.deepcopy(value)


def design_from_dict(data: dict[str, Any], source: str) -> Design:
    """Build and validate a Design from a complete TOML dictionary."""
    design = _build(Design, data, source, "")
    design = dataclasses.replace(design, source=source)
    _check_cylinders(design, source)
    return design


def _build(cls: type, data: Any, source: str, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise DesignError(f"expected a table, got {_describe(data)}", source, prefix.rstrip("."))
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    expected_keys = set()
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if meta.get("check") == "internal":
            continue
        key = meta.get("toml") or f.name
        expected_keys.add(key)
        dotted = prefix + key
        if key not in data:
            raise DesignError("missing key", source, dotted)
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            kwargs[f.name] = _build(hint, data[key], source, dotted + ".")
        else:
            kwargs[f.name] = _convert(data[key], meta, source, dotted)
    for key in data:
        if key not in expected_keys:
            known = ", ".join(sorted(expected_keys))
            raise DesignError(f"unknown key (expected one of: {known})", source, prefix + key)
    return cls(**kwargs)


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def _number(value: Any, source: str, key: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"expected a number in {unit or 'no unit'}, got {_describe(value)}",
                          source, key)
    number = float(value)
    if not math.isfinite(number):
        raise DesignError(f"expected a finite number, got {value!r}", source, key)
    return number


def _vector3(value: Any, source: str, key: str, unit: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise DesignError(f"expected a list of 3 numbers in {unit}, got {_describe(value)}",
                          source, key)
    x, y, z = (_number(v, source, f"{key}[{i}]", unit) for i, v in enumerate(value))
    return (x, y, z)


def _convert(value: Any, meta: Any, source: str, key: str) -> Any:
    """Check one value against its field metadata and convert it to SI units."""
    check, unit = meta["check"], meta["unit"]
    if check == "text":
        if not isinstance(value, str):
            raise DesignError(f"expected a string, got {_describe(value)}", source, key)
        return value
    if check == "bool":
        if not isinstance(value, bool):
            raise DesignError(f"expected true or false, got {_describe(value)}", source, key)
        return value
    if check == "sequence":
        return _sequence(value, source, key)
    if check == "gait_timing":
        if value not in GAIT_TIMINGS:
            raise DesignError(f"expected one of {GAIT_TIMINGS}, got {value!r}", source, key)
        return value
    if check == "fpfc_mode":
        if value not in FPFC_MODES:
            raise DesignError(f"expected one of {FPFC_MODES}, got {value!r}", source, key)
        return value
    if check in ("vector3", "positive_vector3"):
        vector = _vector3(value, source, key, unit)
        if check == "positive_vector3" and min(vector) <= 0.0:
            raise DesignError(f"expected 3 positive numbers in {unit}, got {value!r}",
                              source, key)
        return vector
    number = _number(value, source, key, unit)
    return _check_number(number, check, unit, source, key)


def _check_number(number: float, check: str, unit: str, source: str, key: str) -> float:
    if check == "positive" and number <= 0.0:
        raise DesignError(f"expected a positive value in {unit}, got {number!r}", source, key)
    if check == "nonnegative" and number < 0.0:
        raise DesignError(f"expected a value >= 0 in {unit}, got {number!r}", source, key)
    if check == "fraction" and not 0.0 < number <= 1.0:
        raise DesignError(f"expected a fraction in (0, 1], got {number!r}", source, key)
    if check == "duty_factor" and not 0.75 <= number < 1.0:
        raise DesignError(
            f"expected a duty factor in [0.75, 1) for a crawl (at most one foot in the air), "
            f"got {number!r}", source, key)
    if check == "angle":
        if not -360.0 < number < 360.0:
            raise DesignError(f"expected an angle in degrees in (-360, 360), got {number!r}",
                              source, key)
        return math.radians(number)
    if check == "positive_angle":
        if not 0.0 < number < 90.0:
            raise DesignError(f"expected an angle in degrees in (0, 90), got {number!r}",
                              source, key)
        return math.radians(number)
    return number


def _sequence(value: Any, source: str, key: str) -> tuple[str, ...]:
    if (not isinstance(value, list) or sorted(map(str, value)) != sorted(LEGS)
            or not all(isinstance(v, str) for v in value)):
        raise DesignError(
            f"expected a permutation of {list(LEGS)}, got {value!r}", source, key)
    return tuple(value)


def _check_cylinders(design: Design, source: str) -> None:
    """Strokes must be ordered and reachable by the triangle of their mounts."""
    leg = design.leg
    sides = {"up": (leg.D_up, leg.D_h), "dn": (leg.D_dn, leg.D_h),
             "sw": (leg.D_dn_s, leg.D_up_s)}
    for name, (a, b) in sides.items():
        cylinder: Cylinder = getattr(design.cylinders, name)
        key = f"cylinders.{name}"
        if cylinder.min >= cylinder.max:
            raise DesignError(
                f"expected min < max, got min = {cylinder.min} m, max = {cylinder.max} m",
                source, key)
        lowest, highest = abs(a - b), a + b
        if cylinder.min <= lowest or cylinder.max >= highest:
            raise DesignError(
                f"stroke [{cylinder.min}, {cylinder.max}] m must lie strictly inside "
                f"({lowest:.6g}, {highest:.6g}) m, the lengths the mount triangle can take "
                "(law of cosines, eqs 12-14)", source, key)
