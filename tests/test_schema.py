"""The schema module: checks are objects, refusals are located, files are read safely."""

import math
import subprocess
import sys
import typing
from dataclasses import fields

import pytest

from quadcrawl import schema
from quadcrawl.design import Design
from quadcrawl.design.loader import load_design
from quadcrawl.errors import DesignError, QuadcrawlError, StudyError, TerrainError
from quadcrawl.schema import (
    Check,
    Expect,
    InRange,
    IntAtLeast,
    IntInRange,
    Invalid,
    Number,
    OneOf,
    Positive,
    Vector,
    describe,
    located,
    read_toml,
)
from quadcrawl.simulation.terrain import load_terrain
from quadcrawl.studies.spec import load_study


def _every_check(cls: type) -> list[object]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in fields(cls):
        check = f.metadata.get("check")
        out += [check] if check is not None else _every_check(hints[f.name])
    return out


def test_every_design_field_carries_a_callable_check():
    checks = _every_check(Design)
    assert len(checks) > 40
    assert all(isinstance(c, Check) and callable(c) for c in checks)


def test_a_misspelt_check_fails_at_import(tmp_path):
    module = tmp_path / "bad_schema.py"
    module.write_text("from quadcrawl.schema import Postive\nCHECK = Postive('m')\n")
    result = subprocess.run([sys.executable, str(module)], capture_output=True, text=True,
                            check=False)
    assert result.returncode != 0 and "ImportError" in result.stderr
    with pytest.raises(AttributeError):
        schema.Postive("m")  # type: ignore[attr-defined]


def test_a_check_cannot_be_named_by_a_string():
    with pytest.raises(TypeError):
        located("positive", 1.0, DesignError, "f.toml", "leg.L")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="ends"):
        InRange(0.0, 1.0, "(>")


@pytest.mark.parametrize(("check", "value", "message"), [
    (Number("m"), "a", 'expected a number in m, got "a"'),
    (Number("m"), True, "expected a number in m, got true"),
    (Number("m"), math.inf, "expected a finite number, got inf"),
    (Positive("kg"), -1, "expected a positive value in kg, got -1.0"),
    (InRange(0.75, 1.0, "[)", what="a duty factor"), 1.0,
     "expected a duty factor in [0.75, 1), got 1.0"),
    (IntAtLeast(1), 1.5, "expected an integer >= 1, got 1.5"),
    (IntInRange(1, 1000, "(memory)"), 1001, "expected an integer in [1, 1000] (memory), got 1001"),
    # the choices in TOML spelling, not a Python list
    (OneOf(("box", "bump")), "cone", 'expected "box" or "bump", got "cone"'),
    (OneOf(("a", "b", "c")), 1, 'expected one of "a", "b" or "c", got 1'),
    (Expect("a positive number in m", Positive("m")), "deep",
     'expected a positive number in m, got "deep"'),
])
def test_refusals_say_what_was_expected(check, value, message):
    with pytest.raises(Invalid) as info:
        check(value)
    assert info.value.message == message


def test_checks_convert():
    assert InRange(-360.0, 360.0, scale=math.pi / 180.0)(90) == math.radians(90)
    assert InRange(0.75, 1.0, "[)")(0.75) == 0.75
    assert Vector("m")([1, 2, 3]) == (1.0, 2.0, 3.0)
    assert IntAtLeast(0)(0) == 0


def test_located_names_source_key_and_element():
    with pytest.raises(DesignError) as info:
        located(Vector("m"), [0.1, "x", 0.2], DesignError, "robot.toml", "hips.LF")
    assert info.value.source == "robot.toml" and info.value.key == "hips.LF[1]"
    assert str(info.value) == 'robot.toml: hips.LF[1]: expected a number in m, got "x"'


def test_describe_spells_values_as_toml():
    assert describe("deep") == '"deep"'
    assert describe(False) == "false"
    assert describe(-1) == "-1"
    assert describe(float("nan")) == "nan"
    assert describe(-math.inf) == "-inf"
    assert describe([1, "a"]) == '[1, "a"]'
    assert describe({"min": 0.5}) == "{min = 0.5}"
    # TOML dates and times as they are written, not datetime.datetime(1979, ...)
    from quadcrawl import schema

    data = schema.tomllib.loads("a = 1979-05-27T07:32:00Z\nb = 1979-05-27\nc = 07:32:00\n"
                         "d = 1979-05-27T07:32:00")
    assert describe(data["a"]) == "1979-05-27T07:32:00+00:00"
    assert describe(data["b"]) == "1979-05-27" and describe(data["c"]) == "07:32:00"
    assert describe(data["d"]) == "1979-05-27T07:32:00"


def test_unknown_keys_suggest_the_close_one(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text("[leg]\nD_hh = 0.2\n")
    with pytest.raises(DesignError, match=r"leg\.D_hh: unknown key \(did you mean 'D_h'\?\)"):
        load_design(path)


@pytest.mark.parametrize(("load", "error"), [
    (load_design, DesignError), (load_terrain, TerrainError), (load_study, StudyError)])
def test_undecodable_files_are_located_errors(tmp_path, load, error):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(error) as info:
        load(str(path))
    assert info.value.source == str(path)
    assert str(info.value) == (f"{path}: not UTF-8 text (byte 0xe9 at line 1); save the file "
                               "as UTF-8")


def test_read_toml_reports_missing_and_malformed_files(tmp_path):
    with pytest.raises(StudyError, match="file not found"):
        read_toml(tmp_path / "none.toml", StudyError)
    (tmp_path / "bad.toml").write_text("a = = 1\n")
    with pytest.raises(TerrainError, match=r"bad\.toml: not valid TOML: .*line 1"):
        read_toml(tmp_path / "bad.toml", TerrainError)
    (tmp_path / "good.toml").write_text("a = 1\n")
    assert read_toml(tmp_path / "good.toml", StudyError) == {"a": 1}


def test_a_fifo_or_a_folder_is_refused_without_reading_it(tmp_path):
    import os

    from quadcrawl.errors import DesignError
    from quadcrawl.schema import read_toml

    fifo = tmp_path / "design.toml"
    os.mkfifo(fifo)  # reading it would block until a writer came
    with pytest.raises(DesignError, match="not a regular file"):
        read_toml(fifo, DesignError)
    with pytest.raises(DesignError, match="not a regular file"):
        read_toml(tmp_path, DesignError)


def test_a_byte_order_mark_is_read_as_utf8(tmp_path):
    from quadcrawl.errors import DesignError
    from quadcrawl.schema import read_toml

    path = tmp_path / "d.toml"
    path.write_bytes(b"\xef\xbb\xbf[payload]\nmass = 50.0\n")
    assert read_toml(path, DesignError) == {"payload": {"mass": 50.0}}


def test_settings_carry_their_units_and_describe_themselves():
    from dataclasses import dataclass, field

    from quadcrawl.schema import described, setting

    @dataclass(frozen=True)
    class Inner:
        near: float = setting(0.1, "m")

    @dataclass(frozen=True)
    class Outer:
        rate: float = setting(1000.0, "Hz")
        count: int = setting(3, "", integer=True)
        inner: Inner = field(default_factory=Inner)

    outer = Outer()
    assert described(outer) == ["rate 1000 Hz", "count 3"]
    assert described(outer.inner, "inner.") == ["inner.near 0.1 m"]
    assert Outer.__dataclass_fields__["count"].metadata["integer"] is True


def test_toml_text_writes_tables_that_read_back():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    from quadcrawl.schema import toml_text, toml_value

    data = {"name": "a \"b\"", "flag": True, "xs": [1, 2.5], "odd key": {"x": 1,
            "y": {"z": "deep"}}, "inline": [{"a": 1}]}
    assert tomllib.loads(toml_text(data)) == data
    assert toml_value(float("inf"), finite=False) == "inf"
    with pytest.raises(QuadcrawlError, match="non-finite"):
        toml_value(float("nan"))


def test_quantity_never_shows_nan_inf_or_minus_zero():
    from quadcrawl.schema import quantity

    assert quantity(-0.00004, "mm", ".1f", 1e3) == "0.0 mm"
    assert quantity(-0.0, "m") == "0 m"
    assert quantity(float("nan"), "m") == "undefined"
    assert quantity(float("inf"), "m") == "unbounded"
    assert quantity(-float("inf")) == "negative without bound"
    assert quantity(-0.0812, "mm", ".1f", 1e3) == "-81.2 mm"
