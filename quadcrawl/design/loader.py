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

from quadcrawl import schema
from quadcrawl.design.design import (
    BRAKING_TIME,
    BRAKING_TIME_BOUNDS,
    LEGS,
    Cylinder,
    Cylinders,
    Design,
    LegGeometry,
    LegOverride,
    braking_time_range,
)
from quadcrawl.errors import DesignError
from quadcrawl.schema import Internal, describe, located, table_keys, unknown_key

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REFERENCE_SOURCE = "<reference>"
#: Keys a file may give although the reference leaves them out (their default is derived).
OPTIONAL_KEYS = frozenset(f"cylinders.{name}.max_force" for name in ("up", "dn", "sw"))
#: Slack [m] of the retracted-length check (float rounding of min + stroke).
LENGTH_TOLERANCE = 1e-9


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
    given: list[dict[str, Any]] = []
    if path is not None:
        source = str(path)
        given.append(read_toml(Path(path)))
        merge(data, given[-1], source)
    if overrides:
        given.append(expand_dotted(overrides, source))
        merge(data, given[-1], source)
    _forget_stale_max_forces(data, given)
    _follow_supply_pressure(data, given)
    return design_from_dict(data, source)


#: Relief and accumulator precharge over the supply pressure when a file changes the supply
#: pressure without giving them: the relief 10 % above, the precharge 0.9 of the lowest
#: working pressure at a 15 % droop (:mod:`quadcrawl.hydraulics.recommend`).
SUPPLY_RATIOS = {"relief_pressure": 1.1, "accumulator_precharge_pa": 0.9 * 0.85}


def _follow_supply_pressure(data: dict[str, Any], given: list[dict[str, Any]]) -> None:
    """Derive the relief and precharge from a changed ``supply_pressure`` not giving them."""
    tables = [g["hydraulics"] for g in given if isinstance(g.get("hydraulics"), dict)]
    if not any("supply_pressure" in t for t in tables):
        return
    hydraulics = data.get("hydraulics")
    pressure = hydraulics.get("supply_pressure") if isinstance(hydraulics, dict) else None
    if not isinstance(pressure, int | float) or isinstance(pressure, bool):
        return  # the checks report it
    for key, ratio in SUPPLY_RATIOS.items():
        if not any(key in t for t in tables):
            hydraulics[key] = ratio * float(pressure)


def _forget_stale_max_forces(data: dict[str, Any], given: list[dict[str, Any]]) -> None:
    """Drop a ``max_force`` that a change of bore or supply pressure leaves stale.

    The reference gives each cylinder's rated force. A file or override that changes a
    cylinder's ``bore`` or the ``hydraulics.supply_pressure`` but gives no ``max_force``
    means a different cylinder: its force is then derived again (piston area x pressure,
    :func:`_default_max_forces`).
    """
    def cylinder_table(table: dict[str, Any], name: str) -> dict[str, Any]:
        tables = table.get("cylinders")
        entry = tables.get(name) if isinstance(tables, dict) else None
        return entry if isinstance(entry, dict) else {}

    pressure = any(isinstance(g.get("hydraulics"), dict) and "supply_pressure" in g["hydraulics"]
                   for g in given)
    for name in ("up", "dn", "sw"):
        tables = [cylinder_table(g, name) for g in given]
        if any("max_force" in t for t in tables):
            continue
        if pressure or any("bore" in t for t in tables):
            cylinder_table(data, name).pop("max_force", None)


def read_toml(path: Path) -> dict[str, Any]:
    """Parse one TOML file, turning I/O, decoding and syntax errors into DesignError."""
    return schema.read_toml(path, DesignError)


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
        if prefix == "legs." and isinstance(value, dict):
            if key not in LEGS:
                raise DesignError(f"unknown leg name (expected one of {', '.join(LEGS)})",
                                  source, dotted)
            _merge_free(base.setdefault(key, {}), value)
            continue
        if prefix == "legs." and key in LEGS:  # [legs] LB = 3: a leg's table, not a value
            raise DesignError(f"expected a table of the leg's values ([legs.{key}]), got "
                              f"{describe(value)}", source, dotted)
        if key not in base and dotted in OPTIONAL_KEYS:
            base[key] = copy.deepcopy(value)
        elif key not in base:
            raise DesignError(unknown_key(key, sorted(base)), source, dotted)
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise DesignError(f"expected a table, got {describe(value)}", source, dotted)
            merge(base[key], value, source, dotted + ".")
        else:
            base[key] = copy.deepcopy(value)


def _merge_free(base: dict[str, Any], update: dict[str, Any]) -> None:
    """Merge a per-leg table: its keys are checked when the design is built."""
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge_free(base[key], value)
        else:
            base[key] = copy.deepcopy(value)


def design_from_dict(data: dict[str, Any], source: str) -> Design:
    """Build and validate a Design from a complete TOML dictionary."""
    _default_max_forces(data, source)
    legs = data.get("legs")
    tables = ({k: legs.pop(k) for k in [k for k, v in legs.items() if isinstance(v, dict)]}
              if isinstance(legs, dict) else {})
    design = _build(Design, data, source, "")
    overrides = _leg_overrides(tables, data, source)
    design = dataclasses.replace(design, source=source, legs=dataclasses.replace(
        design.legs, overrides=overrides))
    if isinstance(legs, dict):
        legs.update(tables)
    _check_cylinders(design, source)
    _check_supply(design, source)
    _check_hips(design, source)
    _check_stability(design, source)
    return design


#: Closest two hips may be [m]: closer, they are one point (a typing slip, a copied row).
HIP_SEPARATION = 1e-3


def _check_hips(design: Design, source: str) -> None:
    """Every leg its own abduction axis: no two hips at one point."""
    hips = design.hips
    for i, leg in enumerate(LEGS):
        for other in LEGS[:i]:
            gap = math.dist(hips.of(leg), hips.of(other))
            if gap < HIP_SEPARATION:
                raise DesignError(
                    f"coincides with hips.{other} = {list(hips.of(other))} m (expected every "
                    f"leg's hip at least {1e3 * HIP_SEPARATION:g} mm from the others, got "
                    f"{1e3 * gap:.3g} mm)", source, f"hips.{leg}")


def _check_stability(design: Design, source: str) -> None:
    """A braking time the event crawl can honour; a stoppable sway only where it acts."""
    shortest, longest = braking_time_range(design.gait, design.hydraulics)
    key = "stability.braking_time_s"
    value = design.stability.braking_time
    if shortest > longest:
        raise DesignError(
            f"no braking time fits this design: expected one in [{shortest:g}, {longest:g}] "
            f"s {BRAKING_TIME_BOUNDS}, an empty range, got {describe(value)} (raise "
            "hydraulics.bandwidth_per_s, or lengthen the swing: a lower gait.duty_factor or a "
            "longer gait.period_s)", source, key)
    if value == BRAKING_TIME and not shortest <= value <= longest:  # the default, unsaid
        raise DesignError(
            f"the reference's {BRAKING_TIME:g} s does not fit this design's gait: expected a "
            f"braking time in s in [{shortest:g}, {longest:g}] {BRAKING_TIME_BOUNDS}; set "
            f"{key} in that range", source, key)
    located(schema.InRange(shortest, longest, "[]", what="a braking time in s",
                           note=BRAKING_TIME_BOUNDS, unit="s"), value, DesignError, source, key)
    if not design.stability.stoppable:
        return
    if not design.stability.sway:
        raise DesignError("applies to the body sway; set stability.sway = true (or "
                          "stability.stoppable = false)", source, "stability.stoppable")
    if design.gait.timing == "clock":
        raise DesignError(
            'plans a stop of the event crawl, and with gait.timing = "clock" the gait never '
            'stops; set gait.timing = "events" (or stability.stoppable = false)', source,
            "stability.stoppable")


def _check_supply(design: Design, source: str) -> None:
    """The relief above the supply pressure; an accumulator's precharge below it."""
    h = design.hydraulics
    if h.relief_pressure <= h.supply_pressure:
        raise DesignError(
            f"expected relief_pressure > supply_pressure = {h.supply_pressure:.6g} Pa, got "
            f"{h.relief_pressure:.6g} Pa (the relief would open at the pump's setting)",
            source, "hydraulics.relief_pressure")
    if h.accumulator_volume_l > 0.0 and h.accumulator_precharge_pa >= h.supply_pressure:
        raise DesignError(
            f"expected accumulator_precharge_pa < supply_pressure = {h.supply_pressure:.6g} "
            f"Pa, got {h.accumulator_precharge_pa:.6g} Pa (the accumulator would never take "
            "oil; or set accumulator_volume_l = 0)", source,
            "hydraulics.accumulator_precharge_pa")


#: TOML key -> field of the leg geometry (``lambda_l_deg`` -> ``lambda_l``).
_LEG_FIELDS = {f.metadata.get("toml") or f.name: f for f in dataclasses.fields(LegGeometry)}
_CYLINDER_FIELDS = {f.name: f for f in dataclasses.fields(Cylinder)}
_CYLINDER_NAMES = tuple(f.name for f in dataclasses.fields(Cylinders))


def _leg_overrides(tables: dict[str, Any], data: dict[str, Any],
                   source: str) -> tuple[tuple[str, LegOverride], ...]:
    """The per-leg tables ``[legs.LF]``, ... checked and converted (SI, radians)."""
    out = []
    for name in LEGS:
        if name not in tables:
            continue
        prefix = f"legs.{name}"
        table = tables[name]
        leg = []
        cylinders = []
        for key, value in table.items():
            dotted = f"{prefix}.{key}"
            if key == "cylinders":
                cylinders = _cylinder_overrides(value, data, source, dotted)
            elif key in _LEG_FIELDS:
                f = _LEG_FIELDS[key]
                leg.append((f.name, located(f.metadata["check"], value, DesignError, source,
                                            dotted)))
            else:
                raise DesignError(f"not a leg key: {unknown_key(key, [*_LEG_FIELDS, 'cylinders'])}",
                                  source, dotted)
        if leg or cylinders:
            out.append((name, LegOverride(tuple(leg), tuple(cylinders))))
    return tuple(out)


def _cylinder_overrides(value: Any, data: dict[str, Any], source: str,
                        prefix: str) -> list[tuple[str, tuple[tuple[str, float], ...]]]:
    if not isinstance(value, dict):
        raise DesignError(f"expected a table, got {describe(value)}", source, prefix)
    out = []
    for name, entry in value.items():
        dotted = f"{prefix}.{name}"
        if name not in _CYLINDER_NAMES:
            raise DesignError(unknown_key(name, _CYLINDER_NAMES), source, dotted)
        if not isinstance(entry, dict):
            raise DesignError(f"expected a table, got {describe(entry)}", source, dotted)
        values = {}
        for key, v in entry.items():
            if key not in _CYLINDER_FIELDS:
                raise DesignError(unknown_key(key, list(_CYLINDER_FIELDS)), source,
                                  f"{dotted}.{key}")
            values[key] = located(_CYLINDER_FIELDS[key].metadata["check"], v, DesignError,
                                  source, f"{dotted}.{key}")
        if "bore" in values and "max_force" not in values:
            # A different bore is a different cylinder: its stall force (as in [cylinders]).
            values["max_force"] = (math.pi * values["bore"] ** 2 / 4
                                   * float(data["hydraulics"]["supply_pressure"]))
        if values:
            out.append((name, tuple(values.items())))
    return out


def _build(cls: type, data: Any, source: str, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise DesignError(f"expected a table, got {describe(data)}", source, prefix.rstrip("."))
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    expected_keys = set()
    for f in dataclasses.fields(cls):
        check = f.metadata.get("check")
        if isinstance(check, Internal):
            continue
        key = f.metadata.get("toml") or f.name
        expected_keys.add(key)
        dotted = prefix + key
        if key not in data:
            raise DesignError("missing key", source, dotted)
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            kwargs[f.name] = _build(hint, data[key], source, dotted + ".")
        else:
            kwargs[f.name] = located(check, data[key], DesignError, source, dotted)
    table_keys(data, sorted(expected_keys), DesignError, source, prefix)
    return cls(**kwargs)


def _default_max_forces(data: dict[str, Any], source: str) -> None:
    """Fill a cylinder's missing ``max_force`` with piston area x supply pressure [N]."""
    tables = data.get("cylinders")
    if not isinstance(tables, dict):
        return
    for name, table in tables.items():
        if not isinstance(table, dict) or "max_force" in table:
            continue
        key = f"cylinders.{name}"
        hydraulics = data.get("hydraulics")
        if "bore" not in table:
            raise DesignError("missing key (needed for the default max_force)", source,
                              f"{key}.bore")
        if not isinstance(hydraulics, dict) or "supply_pressure" not in hydraulics:
            raise DesignError(f"missing key (needed for the default {key}.max_force)",
                              source, "hydraulics.supply_pressure")
        bore = located(schema.Positive("m"), table["bore"], DesignError, source, f"{key}.bore")
        pressure = located(schema.Positive("Pa"), hydraulics["supply_pressure"], DesignError,
                           source, "hydraulics.supply_pressure")
        table["max_force"] = math.pi * bore**2 / 4 * pressure


def _check_cylinders(design: Design, source: str) -> None:
    """Every leg's cylinders checked (:func:`_check_leg_cylinders`), each leg's table once."""
    _check_leg_cylinders(design, design.leg, design.cylinders, source, "cylinders")
    for name, _ in design.legs.overrides:
        given = {cyl: set(dict(values))
                 for cyl, values in design.legs.override_of(name).cylinders}
        _check_leg_cylinders(design, design.leg_of(name), design.cylinders_of(name), source,
                             f"legs.{name}.cylinders", given)


def _check_leg_cylinders(design: Design, leg: LegGeometry, cylinders: Cylinders, source: str,
                         table: str, given: dict[str, set[str]] | None = None) -> None:
    """Strokes ordered, reachable by the mount triangles, held by the body; rod < bore.

    ``given``: the keys a per-leg table sets, cylinder by cylinder (``None``: the
    ``[cylinders]`` table itself); an error on a key it does not set says the value was
    inherited from ``[cylinders]``.
    """
    sides = {"up": (leg.D_up, leg.D_h), "dn": (leg.D_dn, leg.D_h),
             "sw": (leg.D_dn_s, leg.D_up_s)}
    for name, (a, b) in sides.items():
        cylinder: Cylinder = getattr(cylinders, name)
        key = f"{table}.{name}"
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
        stall = cylinder.piston_area * design.hydraulics.supply_pressure
        if cylinder.max_force > stall * (1.0 + 1e-9):
            raise DesignError(
                f"max_force = {cylinder.max_force:.6g} N exceeds what the piston can push, "
                f"{stall:.6g} N (bore {cylinder.bore} m at hydraulics.supply_pressure "
                f"{design.hydraulics.supply_pressure:.6g} Pa): expected max_force <= "
                f"{stall:.6g} N, or a larger bore", source, f"{key}.max_force")
        if cylinder.rod >= cylinder.bore:
            raise DesignError(
                f"expected rod < bore, got rod = {cylinder.rod} m, bore = {cylinder.bore} m",
                source, f"{key}.rod")
        dead = design.hydraulics.dead_length
        if cylinder.min + LENGTH_TOLERANCE < cylinder.stroke + dead:
            inherited = (given is not None and "min" not in given.get(name, set()))
            raise DesignError(
                f"retracted length min = {cylinder.min} m"
                + (f" (inherited from cylinders.{name}.min)" if inherited else "")
                + " cannot hold the stroke "
                f"{cylinder.stroke:.6g} m plus the dead length {dead} m "
                f"(hydraulics.dead_length): expected min >= {cylinder.stroke + dead:.6g} m",
                source, f"{key}.min")
