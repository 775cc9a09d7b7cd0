"""Issue 14.6: bad inputs over the design, terrain and study schemas and the flags.

Hypothesis draws inputs that are wrong for sure (a value of the wrong type, non-finite,
beyond every unit's scale in ``schema.SCALES``, an integer of hundreds of digits, an
unknown key, a file that is not UTF-8 TOML) and runs the command in-process. Each must
exit 2 with exactly one line on stderr and no traceback. About 3000 cases in ~30 s; the
slow variant multiplies them.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import signal
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadcrawl.cli import MAX_LINE, main
from quadcrawl.schema import toml_value

FOLDER = Path(tempfile.mkdtemp(prefix="quadcrawl-fuzz-"))
#: 3.5 times the profile's examples: 700 a test in CI, 175 in the quick loop (conftest.py).
FAST = settings(max_examples=round(3.5 * settings.default.max_examples), deadline=None,
                derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def _toml(value: object) -> str:
    """A TOML spelling of ``value``, ``nan`` and ``inf`` included."""
    return toml_value(value, finite=False)


#: Numbers no quantity of any file accepts: beyond 1e10 (the largest scale is 1e9 Pa),
#: non-finite, or integers of 20 to 400 digits.
HUGE = st.one_of(
    st.floats(min_value=1e10, max_value=1e308), st.floats(min_value=-1e308, max_value=-1e10),
    st.sampled_from([math.inf, -math.inf, math.nan]),
    st.integers(min_value=20, max_value=400).map(lambda n: int("9" * n)),
)
TEXT = st.text(st.characters(codec="utf-8"), max_size=300)
WRONG_TYPE = st.one_of(TEXT, st.booleans(), st.lists(st.integers(-3, 3), max_size=4),
                       st.dictionaries(st.sampled_from(["a", "b"]), st.integers(0, 2),
                                       max_size=2))
BAD_NUMBER = st.one_of(HUGE, WRONG_TYPE)
#: Keys none of the files has: long, odd or control-character names.
UNKNOWN_KEY = st.one_of(st.text(st.characters(codec="utf-8", exclude_characters="\r"),
                                min_size=1, max_size=50),
                        st.integers(1000, 100_000).map(lambda n: "k" * n)).filter(
    lambda k: "." not in k and k not in {
        "name", "design", "duration_s", "terrain", "friction", "hump", "hole", "rough", "seed",
        "samples", "tilt_limit_deg", "controllers", "metrics", "parameters"})


def _not_utf8(data: bytes) -> bool:
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        return True
    return False


BROKEN_FILE = st.one_of(st.binary(min_size=1, max_size=200).filter(_not_utf8),
                        st.just("x = 'a'\n".encode("utf-16")), st.just(b"[[[\n"),
                        st.just(b"a = 1\na = 2\n"))


class _Hang(Exception):  # noqa: N818 - raised by the alarm
    pass


def _alarm(signum, frame):
    raise _Hang


def refused(argv: list[str]) -> str:
    """Run ``argv``; assert exit 2, one line on stderr, no traceback; return the line."""
    err = io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(30)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exit_:
                code = exit_.code
    except _Hang:
        pytest.fail(f"hang: {argv!r:.300}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    text = err.getvalue()
    assert code == 2, (argv, code, text[:300])
    assert text.count("\n") == 1 and text.endswith("\n"), (argv, text[:500])
    assert "Traceback" not in text and len(text) <= MAX_LINE + 1, (argv, text[:300])
    assert "Warning" not in text, text[:300]
    return text


def _write(name: str, content: str | bytes) -> str:
    path = FOLDER / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return str(path)


DESIGN_NUMBERS = {
    "leg": ["L", "L_ft", "D_h", "D_up", "D_dn", "D_up_s", "D_dn_s", "lambda_l_deg",
            "lambda_s_deg", "lambda_up_deg"],
    "body": ["mass"], "payload": ["mass"],
    "leg_masses": ["hip", "thigh", "shank", "foot", "foot_radius"],
    "gait": ["duty_factor", "period_s", "step_length", "step_height", "stance_height",
             "foot_x", "foot_y"],
    "fpfc": ["theta1_deg", "theta2_deg", "delta1", "delta2", "contact_force", "level_rate"],
    "stability": ["required_margin"],
    "hydraulics": ["bandwidth_per_s", "swing_force_fraction", "supply_pressure"],
}
DESIGN_VECTORS = {"hips": ["LF", "RF", "LB", "RB"], "body": ["size", "inertia", "com"],
                  "payload": ["com", "size"]}
DESIGN_KEYS = [(t, k) for t, keys in DESIGN_NUMBERS.items() for k in keys]
VECTOR_KEYS = [(t, k) for t, keys in DESIGN_VECTORS.items() for k in keys]


@st.composite
def bad_designs(draw) -> str | bytes:
    kind = draw(st.sampled_from(["number", "vector", "cylinder", "unknown", "name", "broken"]))
    if kind == "number":
        table, key = draw(st.sampled_from(DESIGN_KEYS))
        return f"[{table}]\n{key} = {_toml(draw(BAD_NUMBER))}\n"
    if kind == "vector":
        table, key = draw(st.sampled_from(VECTOR_KEYS))
        good = [0.1, 0.1, 0.1]
        good[draw(st.integers(0, 2))] = draw(HUGE)
        value = draw(st.one_of(st.just(good), TEXT, st.booleans(),
                               st.lists(st.integers(-3, 3), max_size=2),
                               st.lists(st.integers(-3, 3), min_size=4, max_size=6)))
        return f"[{table}]\n{key} = {_toml(value)}\n"
    if kind == "cylinder":
        name = draw(st.sampled_from(["up", "dn", "sw"]))
        field = draw(st.sampled_from(["min", "max", "max_speed", "bore", "rod", "max_force"]))
        entry = {"min": 0.28, "max": 0.46, "max_speed": 0.4, "bore": 0.04, "rod": 0.022,
                 field: draw(BAD_NUMBER)}
        return f"[cylinders]\n{name} = {_toml(entry)}\n"
    if kind == "unknown":
        return f"{json.dumps(draw(UNKNOWN_KEY))} = 1\n"
    if kind == "name":
        bad = draw(st.one_of(st.text(min_size=1).map(lambda s: s + "\x00"),
                             st.integers(1001, 5000).map(lambda n: "n" * n), HUGE))
        return f"name = {_toml(bad)}\n"
    return draw(BROKEN_FILE)


@FAST
@given(bad_designs())
def test_bad_designs_are_one_line(content):
    refused(["ik", "--foot", "0", "0", "0.85", "--design", _write("design.toml", content)])


TERRAIN_NUMBERS = {"hump": ["x", "y", "height", "length", "width"],
                   "hole": ["x", "y", "depth", "length", "width"]}
HUMP = {"x": 1.2, "y": 0.3, "height": 0.05, "length": 0.35, "width": 0.4}
HOLE = {"x": 1.4, "y": -0.3, "depth": 0.04, "length": 0.35, "width": 0.4}


@st.composite
def bad_terrains(draw) -> str | bytes:
    kind = draw(st.sampled_from(["feature", "size", "rough", "friction", "unknown", "broken"]))
    if kind in ("feature", "size"):
        table = draw(st.sampled_from(["hump", "hole"]))
        entry = dict(HUMP if table == "hump" else HOLE)
        key = draw(st.sampled_from(TERRAIN_NUMBERS[table]))
        entry[key] = draw(BAD_NUMBER if kind == "feature" else st.one_of(
            st.floats(20.001, 1e6), st.floats(-1e6, 0.0)) if key not in ("x", "y") else HUGE)
        return f"[[{table}]]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in entry.items())
    if kind == "rough":
        entry = {"amplitude": 0.01, "wavelength": 0.3, "start": 0.9, "end": 3.0}
        key = draw(st.sampled_from(sorted(entry)))
        entry[key] = draw(st.one_of(BAD_NUMBER, st.floats(0.0, 0.049)) if key == "wavelength"
                          else BAD_NUMBER)
        return "[rough]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in entry.items())
    if kind == "friction":
        return f"friction = {_toml(draw(BAD_NUMBER))}\n"
    if kind == "unknown":
        return f"{json.dumps(draw(UNKNOWN_KEY))} = 1\n"
    return draw(BROKEN_FILE)


@FAST
@given(bad_terrains())
def test_bad_terrains_are_one_line(content):
    refused(["simulate", "--terrain", _write("terrain.toml", content), "--duration", "0.1",
             "--out", str(FOLDER / "out")])


STUDY = 'duration_s = 1.0\ncontrollers = ["none"]\n'


@st.composite
def bad_studies(draw) -> str | bytes:
    kind = draw(st.sampled_from(["duration", "samples", "random", "seed", "parameter",
                                 "unknown", "broken", "budget"]))
    if kind == "duration":
        return f"duration_s = {_toml(draw(st.one_of(BAD_NUMBER, st.floats(3601, 1e300))))}\n"
    if kind == "samples":
        value = draw(st.one_of(HUGE, WRONG_TYPE, st.integers(100_001, 10**12),
                               st.integers(-10**6, 0)))
        return (STUDY + f"samples = {_toml(value)}\n[parameters]\n"
                '"payload.mass" = { uniform = [0.0, 100.0] }\n')
    if kind == "random":
        value = draw(st.one_of(HUGE, WRONG_TYPE, st.integers(100_001, 10**12)))
        return STUDY + f"terrain = {{ random = {_toml(value)} }}\n"
    if kind == "seed":
        return STUDY + f"seed = {_toml(draw(st.one_of(HUGE, WRONG_TYPE, st.integers(2**32, 10**30), st.integers(-10**6, -1))))}\n"  # noqa: E501
    if kind == "parameter":
        key = draw(st.sampled_from(["payload.mass", "fpfc.delta1", "gait.period_s",
                                    "body.mass", "gait.duty_factor"]))
        return STUDY + f'[parameters]\n"{key}" = [{_toml(draw(HUGE))}]\n'
    if kind == "budget":
        grid = ", ".join(f"{0.1 + 0.01 * i:.2f}" for i in range(400))
        return (STUDY.replace('["none"]', '["none", "fpfc"]') +
                f'terrain = {{ random = {draw(st.integers(126, 100_000))} }}\n'
                f'[parameters]\n"fpfc.delta1" = [{grid}]\n')
    if kind == "unknown":
        return STUDY + f"{json.dumps(draw(UNKNOWN_KEY))} = 1\n"
    return draw(BROKEN_FILE)


@FAST
@given(bad_studies())
def test_bad_studies_are_one_line_even_under_check(content):
    refused(["sweep", _write("study.toml", content), "--check"])


#: Flag values no flag takes: beyond 1e6 in size, non-finite, not a number.
BIG_FLAG = st.one_of(
    st.floats(min_value=1e6, max_value=1e308).map(repr),
    st.floats(min_value=-1e308, max_value=-1e6).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "", "1e400", "0x10", "one"]),
    st.integers(20, 400).map(lambda n: "9" * n), TEXT.filter(lambda t: not _number(t)),
)
#: And, for the flags that must be positive (rates, durations, counts), zero and below.
BAD_FLAG = st.one_of(BIG_FLAG, st.sampled_from(["1e-300", "0", "-0", "-1", "5e-324"]))


def _number(text: str) -> bool:
    try:
        return math.isfinite(float(text)) and abs(float(text)) < 1e6
    except ValueError:
        return False


@st.composite
def bad_flags(draw) -> list[str]:
    out = str(FOLDER / "flags")
    value, big = draw(BAD_FLAG), draw(BIG_FLAG)
    return draw(st.sampled_from([
        ["trajectory", "--rate", value, "--out", out],
        ["trajectory", "--cycles", value, "--out", out],
        ["trajectory", "--period", value, "--out", out],
        ["trajectory", "--step-length", big, "--out", out],
        ["margins", "--rate", value, "--out", out],
        ["hydraulics", "--rate", value, "--out", out],
        ["simulate", "--duration", value, "--out", out],
        ["simulate", "--frames", big, "--out", out],
        ["simulate", "--seed", big, "--out", out],
        ["report", "--duration", value, "--out", out],
        ["bezier", "--start", "0", "--delta", "0.3", "--duration", value],
        ["bezier", "--start", big, "--delta", "0.3", "--duration", "1"],
        ["ik", "--foot", big, "0", "0.85"],
        ["fk", "--cylinders", "0.3", big, "0.25"],
        ["optimize", "--starts", value, "--out", out],
        ["optimize", "--headroom", value, "--out", out],
    ]))


@FAST
@given(bad_flags())
def test_bad_flags_are_one_line(argv):
    refused(argv)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.sampled_from(["derive", "trajectory", "hydraulics", "urdf", "export", "margins"]),
       st.sampled_from(["", "under a file", "long"]))
def test_bad_out_folders_are_one_line(command, where):
    (FOLDER / "file").write_text("x")
    out = {"": "", "under a file": str(FOLDER / "file" / "o"),
           "long": str(FOLDER / ("n" * 300))}[where]
    refused([command, "--out", out])


@pytest.mark.slow(minutes=2)
@settings(max_examples=2000, deadline=None)
@given(st.one_of(bad_designs().map(lambda c: ("design", c)),
                 bad_terrains().map(lambda c: ("terrain", c)),
                 bad_studies().map(lambda c: ("study", c)), bad_flags().map(lambda a: ("argv", a))))
def test_the_long_fuzz(case):
    kind, content = case
    if kind == "argv":
        refused(content)
    elif kind == "design":
        refused(["ik", "--foot", "0", "0", "0.85", "--design", _write("d.toml", content)])
    elif kind == "terrain":
        refused(["simulate", "--terrain", _write("t.toml", content), "--out", str(FOLDER / "o")])
    else:
        refused(["sweep", _write("s.toml", content), "--check"])
