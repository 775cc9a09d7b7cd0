"""The design gait's sway on disk: loaded by a second process, verified, rewritten when bad.

The session's cache folder is a temporary one (conftest.py), so these tests never touch the
user's cache. Whether the optimiser ran is counted, never inferred from a time.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from quadcrawl import cache
from quadcrawl.design import load_design
from quadcrawl.errors import TrajectoryError
from quadcrawl.stability import design_gait as design_gait_module
from quadcrawl.stability import gait_cache
from quadcrawl.stability.design_gait import design_gait, plan_sway

#: A design no sway can serve: the margin is larger than any support triangle's inradius.
IMPOSSIBLE = {"stability.required_margin": 0.3}


@pytest.fixture
def counted(monkeypatch):
    """Run the real optimiser, keeping each call's (design, result); forget the in-process
    gaits before and after."""
    calls = []

    def counting(*args, **kwargs):
        calls.append((args[0], None))  # counted even when it raises
        result = plan_sway(*args, **kwargs)
        calls[-1] = (args[0], result)
        return result

    monkeypatch.setattr(design_gait_module, "plan_sway", counting)
    design_gait.cache_clear()
    yield calls
    design_gait.cache_clear()


def _designs(calls):
    return [design for design, _ in calls]


def _pieces(gait):
    return [(p.t0, p.t1, p.control_points) for p in gait.body_offset.pieces]


def test_the_cached_gait_is_the_optimised_one_bit_for_bit(design, counted):
    gait_cache.entry_path(design).unlink(missing_ok=True)
    computed = design_gait(design)
    assert _designs(counted) == [design] and gait_cache.entry_path(design).is_file()
    fresh = counted[0][1].gait  # what the optimiser returned
    design_gait.cache_clear()
    loaded = design_gait(design)
    assert len(counted) == 1  # read from the disk, not optimised again
    for gait in (computed, loaded):
        assert gait.digest() == fresh.digest()
        for (t0, t1, points), (f0, f1, expected) in zip(_pieces(gait), _pieces(fresh),
                                                        strict=True):
            assert (t0, t1) == (f0, f1)
            assert np.array_equal(points, expected) and points.dtype == expected.dtype


#: A second process: the optimiser raises, so only the cache can give the gait.
SECOND_PROCESS = """
import json
from quadcrawl.design import load_design
from quadcrawl.stability import design_gait as module

def refuse(*args, **kwargs):
    raise AssertionError("the sway was optimised again")

module.plan_sway = refuse
print(json.dumps(module.design_gait(load_design()).digest()))
"""


def test_a_second_process_loads_the_sway(design):
    design_gait.cache_clear()
    expected = design_gait(design).digest()  # the entry exists after this
    done = subprocess.run([sys.executable, "-c", SECOND_PROCESS], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == expected


def test_the_cache_can_be_turned_off(counted, monkeypatch):
    monkeypatch.setenv(gait_cache.SWAY_CACHE_ENV, "off")
    impossible = load_design(overrides=IMPOSSIBLE)
    gait_cache.entry_path(impossible).unlink(missing_ok=True)
    for _ in range(2):
        with pytest.raises(TrajectoryError):
            design_gait(impossible)
        design_gait.cache_clear()
    assert _designs(counted) == [impossible, impossible]
    assert not gait_cache.entry_path(impossible).exists()


def test_a_failure_is_cached_with_its_message(counted):
    impossible = load_design(overrides=IMPOSSIBLE)
    gait_cache.entry_path(impossible).unlink(missing_ok=True)
    with pytest.raises(TrajectoryError, match="no body sway can keep") as first:
        design_gait(impossible)
    design_gait.cache_clear()
    with pytest.raises(TrajectoryError) as again:
        design_gait(impossible)
    assert str(again.value) == str(first.value)
    assert _designs(counted) == [impossible]


def _truncated(path, valid):
    path.write_text(valid[: len(valid) // 2])


def _forged(path, valid):  # still JSON with the right key, but another payload
    entry = json.loads(valid)
    entry["payload"] = {"error": "a forged message"}
    path.write_text(json.dumps(entry))


def _garbage(path, valid):
    path.write_bytes(b"\x00\xff not json")


def _list(path, valid):
    path.write_text("[1, 2, 3]")


@pytest.mark.parametrize("spoil", [_truncated, _forged, _garbage, _list])
def test_a_spoiled_entry_is_computed_again_and_rewritten(spoil, counted):
    impossible = load_design(overrides=IMPOSSIBLE)
    path = gait_cache.entry_path(impossible)
    with pytest.raises(TrajectoryError):
        design_gait(impossible)
    valid = path.read_text()
    spoil(path, valid)
    design_gait.cache_clear()
    before = len(counted)
    with pytest.raises(TrajectoryError, match="no body sway can keep"):
        design_gait(impossible)
    assert _designs(counted)[before:] == [impossible]
    assert path.read_text() == valid  # rewritten whole


def test_a_forged_entry_is_computed_again_not_believed(counted):
    """An entry whose check is the plain hash of its content (anyone can compute it) is not
    quadcrawl's: it used to be believed, and its forged message raised as the verdict."""
    impossible = load_design(overrides=IMPOSSIBLE)
    path = gait_cache.entry_path(impossible)
    cache.write_entry(path, gait_cache.sway_key(impossible), {"error": "a forged message"})
    design_gait.cache_clear()
    with pytest.raises(TrajectoryError, match="no body sway can keep"):
        design_gait(impossible)
    assert _designs(counted) == [impossible]
    assert "a forged message" not in path.read_text()  # rewritten, sealed
    design_gait.cache_clear()
    with pytest.raises(TrajectoryError, match="no body sway can keep"):
        design_gait(impossible)
    assert _designs(counted) == [impossible]  # the sealed entry is believed


def test_a_sealed_entry_reads_back_only_with_its_seal(tmp_path):
    from quadcrawl.output import seal

    path = tmp_path / "entry.json"
    cache.write_entry(path, "key-a", {"x": 1.0}, seal=lambda digest: seal("a", digest))
    assert cache.read_entry(path, "key-a", lambda digest: seal("a", digest)) == {"x": 1.0}
    assert cache.read_entry(path, "key-a", lambda digest: seal("b", digest)) is None
    assert cache.read_entry(path, "key-a") is None  # nor by its plain hash


def test_a_foreign_entry_is_refused(design, counted):
    """The reference robot's valid entry under another design's name is not that design's."""
    impossible = load_design(overrides=IMPOSSIBLE)
    design_gait(design)
    gait_cache.entry_path(impossible).write_bytes(gait_cache.entry_path(design).read_bytes())
    counted.clear()
    with pytest.raises(TrajectoryError, match="no body sway can keep"):
        design_gait(impossible)
    assert _designs(counted) == [impossible]


def test_the_key_covers_the_design_and_the_code(design, monkeypatch):
    key = gait_cache.sway_key(design)
    assert gait_cache.sway_key(load_design(overrides=IMPOSSIBLE)) != key
    monkeypatch.setattr(gait_cache, "SCHEMA", gait_cache.SCHEMA + 1)
    gait_cache.code_fingerprint.cache_clear()
    try:
        assert gait_cache.sway_key(design) != key
    finally:
        monkeypatch.undo()
        gait_cache.code_fingerprint.cache_clear()
    assert gait_cache.sway_key(design) == key


def test_the_stop_keys_change_the_key_and_their_defaults_keep_it(design):
    """A stoppable sway or another braking time is another sway (issue 21.4); the default
    values spell the design as it was before the keys existed (the goldens' hash)."""
    from quadcrawl.design.digest import design_digest

    key = gait_cache.sway_key(design)
    stoppable = load_design(overrides={"stability.stoppable": True})
    slower = load_design(overrides={"stability.braking_time_s": 0.45})
    keys = {key, gait_cache.sway_key(stoppable), gait_cache.sway_key(slower)}
    assert len(keys) == 3
    assert len({design_digest(d) for d in (design, stoppable, slower)}) == 3
    spelled = load_design(overrides={"stability.stoppable": False,
                                     "stability.braking_time_s": 0.3})
    assert gait_cache.sway_key(spelled) == key
    golden = Path(__file__).parent / "golden" / "export" / "quadcrawl_plan.c"
    assert f"Design hash: {design_digest(design)}" in golden.read_text(encoding="utf-8")


def test_the_code_covers_every_layer_the_sway_may_import():
    """CODE holds the stability layer and every layer below it in the import contract.

    The contract (lazy imports included) keeps stability from importing anything else.
    """
    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml")
                            .read_text(encoding="utf-8"))
    layers = project["tool"]["importlinter"]["contracts"][0]["layers"]
    below = layers[layers.index("quadcrawl.stability"):]
    modules = [name.strip() for layer in below for name in layer.split(":")]
    assert "quadcrawl.cache" in modules
    for name in modules:
        part = name.removeprefix("quadcrawl.")
        assert part in gait_cache.CODE or f"{part}.py" in gait_cache.CODE, name


def test_an_unwritable_cache_only_costs_the_time(tmp_path, monkeypatch, counted):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv(cache.CACHE_ENV, str(blocked / "cache"))
    impossible = load_design(overrides=IMPOSSIBLE)
    with pytest.raises(TrajectoryError, match="no body sway can keep"):
        design_gait(impossible)
    assert _designs(counted) == [impossible]


def test_an_entry_reads_back_only_whole_and_with_its_key(tmp_path):
    path = tmp_path / "entry.json"
    payload = {"x": [0.1, 1 / 3, -2.5e-300], "text": "é"}
    cache.write_entry(path, "key-a", payload)
    assert cache.read_entry(path, "key-a") == payload
    assert cache.read_entry(path, "key-b") is None
    text = path.read_text()
    path.write_text(text.replace("0.1", "0.2"))
    assert cache.read_entry(path, "key-a") is None
    path.write_text(text[:-3])
    assert cache.read_entry(path, "key-a") is None
    assert cache.read_entry(tmp_path / "missing.json", "key-a") is None
    assert [p.name for p in tmp_path.iterdir()] == ["entry.json"]  # no temporary left
    with pytest.raises(ValueError):
        cache.write_entry(path, "key-a", {"x": float("nan")})
    assert [p.name for p in tmp_path.iterdir()] == ["entry.json"]
