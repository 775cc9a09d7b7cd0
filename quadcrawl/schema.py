"""The schema of quadcrawl's input files: checks as callables, one way to quote a value.

Every TOML file quadcrawl reads (a design, a terrain, a study) is checked with the
objects of this module. A check is a frozen dataclass called on a value: it returns the
value converted (a float, radians, a tuple) or raises :class:`Invalid` saying what was
expected. Since checks are objects, a misspelt check is a ``NameError`` when the module
naming it is imported, never a value silently left unchecked.

:func:`located` turns an :class:`Invalid` into the file's own
:class:`~quadcrawl.errors.LocatedError` subclass, naming the file and the dotted key;
:func:`read_toml` reads a file and reports an unreadable, undecodable or malformed one the
same way. :func:`describe` quotes a value in TOML spelling (``"deep"``, ``true``, ``inf``,
``[1, 2]``), the way the user wrote it; :func:`toml_value` and :func:`toml_text` write
TOML, the one writer of values and tables.

Bounds are data (``InRange(0.75, 1.0, "[)")``), so later limits (a memory budget for a
sample count, a physical range for a length) are one more check, not a new if-chain.
"""

from __future__ import annotations

import datetime
import difflib
import errno
import json
import math
import os
import re
import stat
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

from quadcrawl.errors import LocatedError, QuadcrawlError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "MAX_TEXT",
    "SCALES",
    "Bool",
    "Check",
    "Expect",
    "InRange",
    "IntAtLeast",
    "IntInRange",
    "Internal",
    "Invalid",
    "NonNegative",
    "Number",
    "OneOf",
    "Permutation",
    "Positive",
    "Subset",
    "Text",
    "Vector",
    "clip",
    "describe",
    "described",
    "located",
    "quantity",
    "read_toml",
    "setting",
    "table_keys",
    "toml_text",
    "toml_value",
    "unknown_key",
]


_BARE = re.compile(r"[A-Za-z0-9_-]+")
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")

#: Longest quoted value or key in a message [characters]: an unknown key of 100k characters
#: is quoted by its start and end, so an error stays one readable line.
MAX_TEXT = 80

#: The physical scale of each unit a file speaks: ``unit -> (smallest positive, largest
#: magnitude)``. These are design choices, wide around a hydraulic quadruped of some
#: hundred kilograms, so that no value can overflow a later product to inf or NaN:
#: lengths up to 100 m (a robot, a terrain course) and down to 1 um; masses up to 100 t;
#: inertias up to 1e6 kg m^2; times from 1 ms to an hour (a gait period, a simulated
#: run); forces up to 10 MN; pressures up to 1 GPa (hydraulics run below 70 MPa); speeds
#: up to 100 m/s; rates up to 10 kHz; gains up to 1000 m/rad (a fall test uses 400).
#: A unit not listed has only the finiteness check.
SCALES: dict[str, tuple[float, float]] = {
    "m": (1e-6, 100.0),
    "kg": (1e-6, 1e5),
    "kg m^2": (1e-9, 1e6),
    "s": (1e-3, 3600.0),
    "N": (1e-6, 1e7),
    "Pa": (1.0, 1e9),
    "m/s": (1e-6, 100.0),
    "1/s": (1e-6, 1e4),
    "m/rad": (1e-6, 1000.0),
    "deg": (1e-6, 360.0),
    "l": (1e-6, 1e4),
    "l/min": (1e-6, 1e5),
    "Hz": (1e-3, 1e5),
    "no unit": (1e-6, 100.0),
}

#: Most local worker processes a sweep starts (``sweep --workers``, ``sweep(workers=)``,
#: :func:`quadcrawl.studies.sweep.run_sweep`): far above any machine's cores, low enough
#: that a typo cannot fork thousands of processes.
MAX_WORKERS = 1024


def clip(text: str, limit: int = MAX_TEXT) -> str:
    """``text`` cut in its middle to at most ``limit`` characters (``"abc...xyz"``)."""
    if len(text) <= limit:
        return text
    half = (limit - 3) // 2
    return f"{text[:half]}...{text[len(text) - half:]}"


def quantity(value: float, unit: str = "", spec: str = ".4g", scale: float = 1.0) -> str:
    """A number as a user reads it, e.g. ``quantity(-0.00004, "mm", ".1f", 1e3)`` -> ``0.0 mm``.

    Never "nan", "inf" or "-0": NaN reads "undefined", an infinity "unbounded" (with its
    sign), and a value that rounds to zero loses its minus sign.

    Args:
        value: The number, in SI units.
        unit: Said after it (``""``: none).
        spec: Format specification of the scaled value.
        scale: Factor to the unit shown (``1e3`` for mm of a value in m).
    """
    if math.isnan(value):
        return "undefined"
    if math.isinf(value):
        return "unbounded" if value > 0 else "negative without bound"
    text = f"{value * scale:{spec}}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return f"{text} {unit}" if unit else text


class Invalid(Exception):  # noqa: N818 - a verdict, caught and re-raised as LocatedError
    """A value refused by a check.

    Attributes:
        message: What was expected and what was got, e.g. ``expected a number, got "a"``.
        suffix: Appended to the value's key to locate an element, e.g. ``"[1]"``.
    """

    def __init__(self, message: str, suffix: str = ""):
        self.message = message
        self.suffix = suffix
        super().__init__(message)


def describe(value: Any) -> str:
    """A value in TOML spelling: ``"deep"``, ``true``, ``-1``, ``inf``, ``[1, 2]``, ``{a = 1}``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        digits = repr(value)
        return digits if len(digits) <= 20 else f"an integer of {len(digits)} digits"
    if isinstance(value, str):
        return clip(json.dumps(value, ensure_ascii=True))
    if isinstance(value, list | tuple):
        return clip("[" + ", ".join(describe(v) for v in value[:20]) + "]")
    if isinstance(value, Mapping):
        items = list(value.items())[:20]
        return clip("{" + ", ".join(f"{_key(str(k))} = {describe(v)}" for k, v in items) + "}")
    if isinstance(value, datetime.date | datetime.time):  # a TOML date, time or datetime
        return value.isoformat()
    return clip(repr(value))


def _key(name: str) -> str:
    """A TOML key: bare if it can be, else quoted."""
    return clip(name if _BARE.fullmatch(name) else json.dumps(name, ensure_ascii=True))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _bound(number: float) -> str:
    return f"{number:g}"


class Check:
    """Base of the checks: ``check(value)`` returns the converted value or raises Invalid."""

    def __call__(self, value: Any) -> Any:
        """Check ``value`` and return it converted."""
        raise NotImplementedError


@dataclass(frozen=True)
class Internal(Check):
    """Marks a field that no file sets (e.g. where a design came from); calling it refuses."""

    def __call__(self, value: Any) -> Any:
        """Refuse: an internal field has no value in a file."""
        raise Invalid(f"not a key of the file, got {describe(value)}")


@dataclass(frozen=True)
class Text(Check):
    """A string without control characters (a NUL would reach C libraries such as urdfdom).

    Attributes:
        longest: Most characters allowed.
    """

    longest: int = 1000

    def __call__(self, value: Any) -> str:
        """The string itself."""
        if not isinstance(value, str):
            raise Invalid(f"expected a string, got {describe(value)}")
        control = _CONTROL.search(value)
        if control:
            raise Invalid(f"expected a string without control characters, got "
                          f"{describe(value)} (character {ord(control.group()):#04x} at "
                          f"{control.start()})")
        if len(value) > self.longest:
            raise Invalid(f"expected a string of at most {self.longest} characters, got "
                          f"{len(value)}")
        return value


@dataclass(frozen=True)
class Bool(Check):
    """A boolean (``true`` or ``false``)."""

    def __call__(self, value: Any) -> bool:
        """The boolean itself."""
        if not isinstance(value, bool):
            raise Invalid(f"expected true or false, got {describe(value)}")
        return value


@dataclass(frozen=True)
class OneOf(Check):
    """One of a few values, e.g. ``OneOf(("box", "bump"))``."""

    choices: tuple[Any, ...]

    def __call__(self, value: Any) -> Any:
        """The value itself."""
        if isinstance(value, list | dict) or value not in self.choices:
            raise Invalid(f"expected {alternatives(self.choices)}, got {describe(value)}")
        return value


def alternatives(choices: Iterable[Any]) -> str:
    """``"a" or "b"``, ``one of "a", "b" or "c"``: values in TOML spelling."""
    spelled = [describe(choice) for choice in choices]
    if len(spelled) <= 2:
        return " or ".join(spelled)
    return f"one of {', '.join(spelled[:-1])} or {spelled[-1]}"


@dataclass(frozen=True)
class Permutation(Check):
    """A list holding each of ``items`` once (strings, in any case), returned as a tuple.

    The names are matched regardless of case (``"lf"`` is ``"LF"``, as on the command
    line) and returned spelled as in ``items``.
    """

    items: tuple[str, ...]

    def __call__(self, value: Any) -> tuple[str, ...]:
        """The permutation as a tuple of ``items``' spellings."""
        spelling = {item.casefold(): item for item in self.items}
        names = (tuple(spelling.get(v.casefold(), v) for v in value)
                 if isinstance(value, list) and all(isinstance(v, str) for v in value)
                 else None)
        if names is None or sorted(names) != sorted(self.items):
            raise Invalid(f"expected a permutation of {list(self.items)}, got "
                          f"{describe(value)}")
        return names


@dataclass(frozen=True)
class Subset(Check):
    """A list of distinct names from ``items``, returned as a tuple in the order of ``items``.

    ``exclusive``: groups of names of which the list may hold at most one each.
    """

    items: tuple[str, ...]
    exclusive: tuple[tuple[str, ...], ...] = ()

    def __call__(self, value: Any) -> tuple[str, ...]:
        """The names as a tuple, in the order of ``items``."""
        known = list(self.items)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise Invalid(f"expected a list of names from {known}, got {describe(value)}")
        for v in value:
            if v not in self.items:
                raise Invalid(f"expected names from {known}, got the unknown name {describe(v)}")
        if len(set(value)) != len(value):
            raise Invalid(f"expected each name once, got {describe(value)}")
        for group in self.exclusive:
            if len(set(group) & set(value)) > 1:
                raise Invalid(f"expected at most one of {list(group)}, got "
                              f"{describe([v for v in value if v in group])}")
        return tuple(item for item in self.items if item in value)


@dataclass(frozen=True)
class IntAtLeast(Check):
    """An integer (not a boolean) of at least ``minimum``."""

    minimum: int

    def __call__(self, value: Any) -> int:
        """The integer itself."""
        if not isinstance(value, int) or isinstance(value, bool) or value < self.minimum:
            raise Invalid(f"expected an integer >= {self.minimum}, got {describe(value)}")
        return value


def _finite(value: Any, unit: str) -> float:
    """A finite number as a float, or Invalid naming ``unit``."""
    if not _is_number(value):
        raise Invalid(f"expected a number in {unit or 'no unit'}, got {describe(value)}")
    try:
        number = float(value)
    except OverflowError:  # an integer of hundreds of digits
        raise Invalid(f"expected a finite number, got {describe(value)}") from None
    if not math.isfinite(number):
        raise Invalid(f"expected a finite number, got {describe(value)}")
    return number


def _scaled(number: float, unit: str, positive: bool, low: float | None = None) -> float:
    """``number`` if within :data:`SCALES` of ``unit``, else Invalid naming the range.

    ``low`` is the lower end of a non-negative value's range (0), else ``-largest``.
    """
    if unit not in SCALES:
        return number
    smallest, largest = SCALES[unit]
    if positive and not smallest <= number <= largest:
        raise Invalid(f"expected a positive value in {unit} in [{_bound(smallest)}, "
                      f"{_bound(largest)}], got {describe(number)}")
    if abs(number) > largest:
        bottom = -largest if low is None else low
        raise Invalid(f"expected a value in {unit} in [{_bound(bottom)}, {_bound(largest)}], "
                      f"got {describe(number)}")
    return number


@dataclass(frozen=True)
class IntInRange(Check):
    """An integer (not a boolean) in ``[minimum, maximum]``, e.g. a count a memory budget bounds.

    Attributes:
        minimum: Smallest value allowed.
        maximum: Largest value allowed.
        note: Why the bound, said after it, e.g. ``"(about 1 GB of samples)"``.
    """

    minimum: int
    maximum: int
    note: str = ""

    def __call__(self, value: Any) -> int:
        """The integer itself."""
        if (not isinstance(value, int) or isinstance(value, bool)
                or not self.minimum <= value <= self.maximum):
            note = f" {self.note}" if self.note else ""
            raise Invalid(f"expected an integer in [{self.minimum}, {self.maximum}]{note}, got "
                          f"{describe(value)}")
        return value


@dataclass(frozen=True)
class Number(Check):
    """A finite number in ``unit`` (as written in the file), returned as a float."""

    unit: str = ""

    def __call__(self, value: Any) -> float:
        """The number as a float."""
        return self.bounded(_finite(value, self.unit))

    def bounded(self, number: float) -> float:
        """Check the finite ``number`` against the unit's scale (:data:`SCALES`)."""
        return _scaled(number, self.unit, positive=False)


@dataclass(frozen=True)
class Positive(Number):
    """A finite number > 0."""

    def bounded(self, number: float) -> float:
        """The number, if positive."""
        if number <= 0.0:
            raise Invalid(f"expected a positive value in {self.unit}, got {describe(number)}")
        return _scaled(number, self.unit, positive=True)


@dataclass(frozen=True)
class NonNegative(Number):
    """A finite number >= 0."""

    def bounded(self, number: float) -> float:
        """The number, if not negative."""
        if number < 0.0:
            raise Invalid(f"expected a value >= 0 in {self.unit}, got {describe(number)}")
        return _scaled(number, self.unit, positive=False, low=0.0)


@dataclass(frozen=True)
class InRange(Check):
    """A finite number between ``low`` and ``high``; ``ends`` says which are included.

    Attributes:
        low: Lower bound, in the file's unit.
        high: Upper bound, in the file's unit.
        ends: ``"()"``, ``"(]"``, ``"[)"`` or ``"[]"``: open or closed at each end.
        what: The noun of the message, e.g. ``"a fraction"``, ``"an angle in degrees"``.
        note: Said after the range, e.g. ``"for a crawl (at most one foot in the air)"``.
        scale: Factor applied to the checked number, e.g. ``math.pi / 180`` (deg -> rad).
        unit: The unit of a value that is not a number at all.
    """

    low: float
    high: float
    ends: str = "()"
    what: str = "a value"
    note: str = ""
    scale: float = 1.0
    unit: str = ""

    def __post_init__(self) -> None:
        if self.ends not in ("()", "(]", "[)", "[]"):
            raise ValueError(f"InRange.ends: expected (), (], [) or [], got {self.ends!r}")

    def __call__(self, value: Any) -> float:
        """The number times :attr:`scale`, if inside the range."""
        number = _finite(value, self.unit)
        above = number >= self.low if self.ends[0] == "[" else number > self.low
        below = number <= self.high if self.ends[1] == "]" else number < self.high
        if not (above and below):
            note = f" {self.note}" if self.note else ""
            raise Invalid(f"expected {self.what} in {self.ends[0]}{_bound(self.low)}, "
                          f"{_bound(self.high)}{self.ends[1]}{note}, got {describe(number)}")
        return number * self.scale


@dataclass(frozen=True)
class Vector(Check):
    """A list of ``size`` numbers in ``unit``, each checked by Number; a tuple of floats.

    Attributes:
        unit: The unit of every element.
        size: How many numbers.
        positive: Whether every element must be > 0.
    """

    unit: str = ""
    size: int = 3
    positive: bool = False

    def __call__(self, value: Any) -> tuple[float, ...]:
        """The numbers as a tuple of floats."""
        if not isinstance(value, list) or len(value) != self.size:
            raise Invalid(f"expected a list of {self.size} numbers in {self.unit}, got "
                          f"{describe(value)}")
        element = Positive(self.unit) if self.positive else Number(self.unit)
        numbers = []
        for i, item in enumerate(value):
            try:
                numbers.append(element(item))
            except Invalid as error:
                raise Invalid(error.message, f"[{i}]{error.suffix}") from None
        if self.positive and min(numbers) <= 0.0:
            raise Invalid(f"expected {self.size} positive numbers in {self.unit}, got "
                          f"{describe(value)}")
        return tuple(numbers)


@dataclass(frozen=True)
class Expect(Check):
    """Another check whose every refusal states one expectation, ``expected <phrase>``.

    ``Expect("a positive number in m", Positive("m"))`` says
    ``expected a positive number in m, got "deep"`` whether the value was not a number,
    not finite or not positive.
    """

    phrase: str
    check: Check

    def __call__(self, value: Any) -> Any:
        """The value as the inner check converts it."""
        try:
            return self.check(value)
        except Invalid as error:
            raise Invalid(f"expected {self.phrase}, got {describe(value)}",
                          error.suffix) from None


def located(check: Check, value: Any, error: Callable[..., LocatedError], source: str,
            key: str) -> Any:
    """Apply ``check`` to ``value``; a refusal becomes ``error(message, source, key)``."""
    try:
        return check(value)
    except Invalid as refusal:
        raise error(refusal.message, source, key + refusal.suffix) from None


def unknown_key(key: str, known: Iterable[str]) -> str:
    """The message for an unknown key: a close match if any, and the keys expected."""
    names = list(known)
    close = difflib.get_close_matches(key, names, n=1) if len(key) <= 4 * MAX_TEXT else []
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown key{hint} (expected one of: {', '.join(names)})"


def table_keys(table: Mapping[str, Any], known: Iterable[str], error: Callable[..., LocatedError],
               source: str, prefix: str = "", required: Iterable[str] = ()) -> None:
    """Refuse the first unknown key of ``table``, then the first missing ``required`` key.

    Keys are reported as ``prefix + key`` (``prefix`` such as ``"hump[0]."``).
    """
    names = list(known)
    for key in table:
        if key not in names:
            raise error(unknown_key(key, names), source, prefix + _key(str(key)))
    for key in required:
        if key not in table:
            raise error("missing key", source, prefix + key)


def toml_key(name: str) -> str:
    """A TOML key: bare if it can be, else a quoted string."""
    return name if _BARE.fullmatch(name) else json.dumps(name)


def toml_value(value: Any, finite: bool = True) -> str:
    """``value`` written as TOML: ``true``, ``0.5``, ``"deep"``, ``[1, 2]``, ``{ a = 1 }``.

    Args:
        value: A boolean, number, string, list, tuple or mapping of those.
        finite: Refuse ``nan`` and ``inf`` (else they are written as TOML spells them).

    Raises:
        QuadcrawlError: A non-finite number (with ``finite``) or a value TOML cannot hold.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            if finite:
                raise QuadcrawlError(f"cannot write the non-finite value {value!r} to TOML")
            return "nan" if math.isnan(value) else "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v, finite) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{toml_key(str(k))} = {toml_value(v, finite)}"
                                for k, v in value.items()) + " }"
    raise QuadcrawlError(f"cannot write {type(value).__name__} {value!r} to TOML")


def toml_text(data: Mapping[str, Any], prefix: str = "") -> str:
    """TOML text of nested tables of numbers, strings, booleans and lists (no dates).

    Raises:
        QuadcrawlError: A value :func:`toml_value` cannot write.
    """
    lines = [f"{toml_key(k)} = {toml_value(v)}" for k, v in data.items()
             if not isinstance(v, Mapping)]
    text = "\n".join(lines) + ("\n" if lines else "")
    for key, value in data.items():
        if isinstance(value, Mapping):
            name = f"{prefix}.{toml_key(key)}" if prefix else toml_key(key)
            text += f"\n[{name}]\n" + toml_text(value, name)
    return text


def setting(default: Any, unit: str, **flags: Any) -> Any:
    """A dataclass field of a settings class, with its unit (and ``flags``) in its metadata.

    Args:
        default: The default value.
        unit: Its unit as written in messages and headers (``"m/s"``; ``""``: none).
        flags: More metadata the class's own checks read (``integer=True``).
    """
    return field(default=default, metadata={"unit": unit, **flags})


def described(settings: Any, prefix: str = "") -> list[str]:
    """Every :func:`setting` of a settings object as ``"name value unit"``.

    Fields holding a dataclass (a nested group of settings) are left to the caller, who
    describes them with their own ``prefix``.
    """
    return [" ".join(filter(None, (prefix + item.name, f"{getattr(settings, item.name):g}",
                                   item.metadata["unit"])))
            for item in fields(settings) if not is_dataclass(getattr(settings, item.name))]


#: Largest TOML file read [bytes]: the reference design is about 10 kB.
MAX_TOML_BYTES = 10_000_000


#: Deepest nesting of tables and arrays in an input file (the reference design: 2).
MAX_TOML_DEPTH = 50
#: Most parts of one dotted key (``parameters.fpfc.delta1``: 3).
MAX_KEY_PARTS = 50


def read_input(path: str | Path, limit: int = MAX_TOML_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, opened without blocking.

    A FIFO, a device or a folder is refused before a byte is read (``/dev/zero`` would
    never end, a FIFO would wait for a writer).

    Raises:
        FileNotFoundError: No such file.
        OSError: Not a regular file (``errno.EINVAL``), larger than ``limit``
            (``errno.EFBIG``), or unreadable.
    """
    descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    if not stat.S_ISREG(os.fstat(descriptor).st_mode):
        os.close(descriptor)
        raise OSError(errno.EINVAL, "not a regular file (a FIFO, a device or a folder)")
    with os.fdopen(descriptor, "rb") as handle:
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise OSError(errno.EFBIG, f"larger than an input file can be (at most {limit} bytes)")
    return data


def _skip_string(text: str, i: int) -> int:
    """The index after the TOML string starting at ``text[i]`` (basic, literal, multi-line)."""
    quote = text[i] * 3 if text.startswith(text[i] * 3, i) else text[i]
    j = i + len(quote)
    while j < len(text):
        if quote[0] == '"' and text[j] == "\\":
            j += 2
            continue
        if text.startswith(quote, j) or (len(quote) == 1 and text[j] == "\n"):
            break
        j += 1
    return j + len(quote)


def check_shape(text: str) -> str | None:
    """Why a TOML text is too deep or its keys too long to parse, or None (a linear scan).

    Bounds the parser's recursion (:data:`MAX_TOML_DEPTH`) and the size of one dotted key
    (:data:`MAX_KEY_PARTS`) before ``tomllib`` sees the text.
    """
    depth, parts, on_key, i = 0, 1, True, 0
    inline: list[bool] = []  # per open bracket: an inline table (keys follow its commas)
    while i < len(text):
        c = text[i]
        if c in "\"'":
            i = _skip_string(text, i)
            continue
        if c == "#":
            end = text.find("\n", i)
            i = len(text) if end < 0 else end
            continue
        if c in "[{":
            inline.append(c == "{")
            depth += 1
            if depth > MAX_TOML_DEPTH:
                return f"nested more than {MAX_TOML_DEPTH} levels deep"
            on_key, parts = (c == "{") or (depth == 1 and on_key), 1
        elif c in "]}":
            depth = max(depth - 1, 0)
            if inline:
                inline.pop()
        elif c == "." and on_key:
            parts += 1
            if parts > MAX_KEY_PARTS:
                return f"a dotted key of more than {MAX_KEY_PARTS} parts"
        elif c == "=":
            on_key = False
        elif c == "," and inline and inline[-1]:
            on_key, parts = True, 1
        elif c == "\n" and not inline:
            on_key, parts, depth = True, 1, 0
        i += 1
    return None


def read_toml(path: str | Path, error: Callable[..., LocatedError]) -> dict[str, Any]:
    """Parse one TOML file; a missing, unreadable, undecodable or malformed file is ``error``.

    The error names the file, and where the parser or the decoder knows it, the line. A
    FIFO or device, a file over :data:`MAX_TOML_BYTES`, nesting deeper than
    :data:`MAX_TOML_DEPTH` or a key of more than :data:`MAX_KEY_PARTS` parts is refused
    before parsing.

    Raises:
        LocatedError: Of the class ``error``, e.g. DesignError.
    """
    file = Path(path)
    source = str(file)
    try:
        data = read_input(file)
    except FileNotFoundError as failure:
        raise error("file not found", source) from failure
    except OSError as failure:
        if failure.errno == errno.EINVAL:
            raise error("not a regular file (a TOML file was expected)", source) from failure
        if failure.errno == errno.EFBIG:
            raise error(f"larger than a design, terrain or study file can be (at most "
                        f"{MAX_TOML_BYTES} bytes)", source) from failure
        raise error(f"cannot read the file ({failure.strerror})", source) from failure
    if data.startswith(b"\xef\xbb\xbf"):  # a byte-order mark: UTF-8 all the same
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as failure:
        line = data[:failure.start].count(b"\n") + 1
        raise error(f"not UTF-8 text (byte {data[failure.start]:#04x} at line {line}); "
                    "save the file as UTF-8", source) from failure
    shape = check_shape(text)
    if shape is not None:
        raise error(f"not a design, terrain or study file: {shape}", source)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as failure:
        raise error(f"not valid TOML: {failure}", source) from failure
    except RecursionError as failure:  # pragma: no cover - check_shape bounds the depth
        raise error("not valid TOML: nested too deep", source) from failure
