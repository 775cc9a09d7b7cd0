"""Terrains: named ones, seeded random ones, TOML files and their errors, PyBullet geometry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet
import pytest
from hypothesis import given
from hypothesis import strategies as st

from quadcrawl.errors import QuadcrawlError, SimulationError
from quadcrawl.simulation.ground import Ramp, Stairs, base_range
from quadcrawl.simulation.terrain import (
    NAMED,
    RANDOM_HOLE_DEPTH,
    RANDOM_HUMP_HEIGHT,
    Hole,
    Hump,
    Roughness,
    Terrain,
    load_terrain,
    random_terrain,
)
from quadcrawl.simulation.terrain_builder import build_terrain

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "terrain.toml"

VALID = """
name = "t"
[[hump]]
x = 1.2
y = 0.3
height = 0.06
length = 0.35
width = 0.45
shape = "box"
[[hump]]
x = 2.0
y = 0.3
height = 0.04
length = 0.35
width = 0.45
[[hole]]
x = 2.4
y = -0.3
depth = 0.05
length = 0.35
width = 0.45
"""


def write(tmp_path: Path, text: str, name: str = "terrain.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_every_named_terrain_loads():
    for name in NAMED:
        terrain = load_terrain(name, seed=1)
        assert isinstance(terrain, Terrain)
        assert np.isfinite(terrain.heights(np.linspace(-1, 4, 50), 0.3)).all()


def test_unknown_name_lists_the_names():
    with pytest.raises(SimulationError, match=r"unknown terrain 'moon'.*paper-humps"):
        load_terrain("moon")


def test_paper_humps_are_a_4_and_a_6_cm_box_under_the_left_feet():
    terrain = load_terrain("paper-humps")
    assert sorted(h.height for h in terrain.humps) == [0.04, 0.06]
    assert all(h.shape == "box" and h.y > 0 for h in terrain.humps)
    assert not terrain.holes
    bumps = load_terrain("paper-bumps")
    assert [h.shape for h in bumps.humps] == ["bump", "bump"]
    assert [(h.x, h.height) for h in bumps.humps] == [(h.x, h.height) for h in terrain.humps]


def test_random_terrain_is_seeded_and_in_range():
    assert random_terrain(3) == load_terrain("random", seed=3)
    assert random_terrain(3) != random_terrain(4)
    for seed in range(20):
        terrain = random_terrain(seed)
        assert terrain.humps and terrain.holes
        for hump in terrain.humps:
            assert RANDOM_HUMP_HEIGHT[0] <= hump.height <= RANDOM_HUMP_HEIGHT[1]
        for hole in terrain.holes:
            assert RANDOM_HOLE_DEPTH[0] <= hole.depth <= RANDOM_HOLE_DEPTH[1] <= 0.05
        features = [*terrain.humps, *terrain.holes]
        for i, a in enumerate(features):
            for b in features[i + 1:]:
                apart_x = abs(a.x - b.x) >= (a.length + b.length) / 2
                apart_y = abs(a.y - b.y) >= (a.width + b.width) / 2
                assert apart_x or apart_y


def test_heights_of_box_bump_and_hole():
    box = Hump(1.0, 0.3, 0.05, 0.4, 0.4, "box")
    bump = Hump(2.0, 0.3, 0.05, 0.4, 0.4, "bump")
    hole = Hole(3.0, -0.3, 0.04, 0.4, 0.4)
    terrain = Terrain("t", humps=(box, bump), holes=(hole,))
    assert terrain.heights(1.0, 0.3) == pytest.approx(0.05)
    assert terrain.heights(1.19, 0.49) == pytest.approx(0.05)
    assert terrain.heights(1.21, 0.3) == 0.0
    assert terrain.heights(2.0, 0.3) == pytest.approx(0.05)
    assert terrain.heights(2.2, 0.3) == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < terrain.heights(2.1, 0.35) < 0.05
    assert terrain.heights(3.0, -0.3) == pytest.approx(-0.04)
    assert terrain.heights(3.0, 0.3) == 0.0


@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_bump_is_smooth_and_bounded(dx, dy):
    bump = Hump(0.0, 0.0, 0.07, 0.4, 0.5, "bump")
    h = bump.heights(np.array(dx), np.array(dy))
    assert 0.0 <= h <= 0.07 + 1e-15
    step = 1e-4
    slope = (bump.heights(np.array(dx + step), np.array(dy)) - h) / step
    assert abs(slope) <= 0.07 * np.pi / 0.4 + 1e-3  # the raised cosine's steepest slope


def test_rough_ground_is_seeded_bounded_and_fades_out():
    rough = Roughness(0.02, 0.3, 1.0, 3.0, seed=5)
    x, y = np.meshgrid(np.linspace(0, 4, 200), np.linspace(-1.5, 1.5, 60))
    h = rough.heights(x, y)
    assert np.abs(h).max() <= 0.02
    assert np.abs(h).max() > 0.005
    assert np.all(h[(x < 1.0) | (x > 3.0) | (np.abs(y) > 1.0)] == 0.0)
    assert np.array_equal(h, Roughness(0.02, 0.3, 1.0, 3.0, seed=5).heights(x, y))
    assert not np.array_equal(h, Roughness(0.02, 0.3, 1.0, 3.0, seed=6).heights(x, y))


def test_valid_file_and_the_example(tmp_path):
    terrain = load_terrain(str(write(tmp_path, VALID)))
    assert terrain.name == "t"
    assert [h.height for h in terrain.humps] == [0.06, 0.04]
    assert terrain.humps[1].shape == "box"  # the default
    assert terrain.holes == (Hole(2.4, -0.3, 0.05, 0.35, 0.45),)
    example = load_terrain(str(EXAMPLE))
    assert example.humps and example.holes


@pytest.mark.parametrize(("change", "message"), [
    (("height = 0.04", "height = -1"),
     r"hump\[1\]\.height: expected a positive number in m up to 20, got -1"),
    (("depth = 0.05", 'depth = "deep"'), r"hole\[0\]\.depth: expected a positive number in m"),
    (('shape = "box"', 'shape = "cone"'), r'hump\[0\]\.shape: expected "box" or "bump"'),
    (("width = 0.45\n[[hole]]", "width = 0.45\nradius = 2\n[[hole]]"),
     r"hump\[1\]\.radius: unknown key"),
    (("x = 2.4\n", ""), r"hole\[0\]\.x: missing key"),
    (('name = "t"', 'name = "t"\nspeed = 3'), r"speed: unknown key"),
    (('name = "t"', 'name = "t"\nfriction = 0'),
     r"friction: expected a friction coefficient in \[1e-06, 100\], got 0"),
    # the range, not "a positive number in no unit" for a positive value below it
    (('name = "t"', 'name = "t"\nfriction = 1e-9'),
     r"friction: expected a friction coefficient in \[1e-06, 100\], got 1e-09$"),
    (("x = 2.4", "x = inf"), r"hole\[0\]\.x: expected a number in m, got inf"),
])
def test_bad_entries_are_named(tmp_path, change, message):
    old, new = change
    assert old in VALID
    path = write(tmp_path, VALID.replace(old, new, 1))
    with pytest.raises(SimulationError, match=message) as caught:
        load_terrain(str(path))
    assert str(caught.value).startswith(str(path) + ": ")


def test_file_errors(tmp_path):
    with pytest.raises(SimulationError, match="file not found"):
        load_terrain(str(tmp_path / "missing.toml"))
    with pytest.raises(SimulationError, match="not valid TOML"):
        load_terrain(str(write(tmp_path, "[[hump]\n")))
    with pytest.raises(SimulationError, match=r"hump: expected an array of tables"):
        load_terrain(str(write(tmp_path, "hump = 3\n")))
    with pytest.raises(SimulationError, match=r"rough\.end: expected a value > rough\.start"):
        load_terrain(str(write(tmp_path, "[rough]\namplitude = 0.01\nwavelength = 0.3\n"
                                         "start = 2.0\nend = 1.0\n")))
    overlap = VALID.replace("x = 2.4", "x = 1.3").replace("y = -0.3", "y = 0.3")
    with pytest.raises(SimulationError, match=r"hump\[0\]: overlaps hole\[0\]"):
        load_terrain(str(write(tmp_path, overlap)))
    assert issubclass(SimulationError, QuadcrawlError)


def test_rough_file_takes_the_seed_unless_it_has_one(tmp_path):
    text = "[rough]\namplitude = 0.01\nwavelength = 0.3\nstart = 1.0\nend = 3.0\n"
    path = str(write(tmp_path, text))
    assert load_terrain(path, seed=7).rough.seed == 7
    assert load_terrain(str(write(tmp_path, text + "seed = 2\n", "b.toml")), seed=7).rough.seed == 2


@pytest.mark.parametrize("spec", ["flat", "paper-humps", "paper-bumps", "holes", "rough",
                                  "random", str(EXAMPLE)])
def test_pybullet_ground_matches_the_height_function(spec):
    terrain = load_terrain(spec, seed=2)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        build_terrain(terrain, client)
        rng = np.random.default_rng(0)
        points = rng.uniform([-1.0, -0.9], [3.5, 0.9], (400, 2))
        rays = pybullet.rayTestBatch([[x, y, 1.0] for x, y in points],
                                     [[x, y, -1.0] for x, y in points],
                                     physicsClientId=client)
    finally:
        pybullet.disconnect(client)
    hit = np.array([r[3][2] for r in rays])
    expected = terrain.heights(points[:, 0], points[:, 1])
    # heightfields are piecewise linear between samples 1.5-2.5 cm apart
    assert np.abs(hit - expected).max() < 2e-3


# --- ramps and stairs (the base ground) -------------------------------------------------

BASED = VALID + """
[[ramp]]
x = 0.5
length = 0.6
rise = 0.06
[[ramp]]
x = 3.0
length = 0.5
rise = -0.05
y = 0.3
width = 0.4
[[stairs]]
x = 1.8
count = 2
rise = -0.04
run = 0.3
"""


def test_ramp_and_stairs_heights():
    ramp = Ramp(1.0, 0.5, 0.05)
    stairs = Stairs(2.0, 3, -0.04, 0.3)
    terrain = Terrain("t", ramps=(ramp,), stairs=(stairs,))
    x = np.array([0.9, 1.0, 1.25, 1.5, 1.9, 1.99, 2.01, 2.31, 2.61, 3.5])
    expected = [0.0, 0.0, 0.025, 0.05, 0.05, 0.05, 0.01, -0.03, -0.07, -0.07]
    assert terrain.heights(x, 0.3) == pytest.approx(expected)
    assert ramp.angle_deg == pytest.approx(np.degrees(np.arctan(0.1)))
    band = Ramp(1.0, 0.5, 0.05, y=0.3, width=0.2)
    assert band.heights(np.array(2.0), np.array([0.3, 0.0])) == pytest.approx([0.05, 0.0])
    assert base_range((ramp,), (stairs,)) == pytest.approx((-0.07, 0.05))
    assert terrain.extent() == pytest.approx((1.0, 2.9))
    assert terrain.top() == pytest.approx(0.05)


def test_humps_and_holes_stand_on_the_local_ground():
    ramp = Ramp(0.0, 1.0, 0.1)
    terrain = Terrain("t", humps=(Hump(0.5, 0.3, 0.04, 0.2, 0.2),),
                      holes=(Hole(0.5, -0.3, 0.03, 0.2, 0.2),), ramps=(ramp,))
    assert terrain.heights(0.5, 0.3) == pytest.approx(0.05 + 0.04)
    assert terrain.heights(0.45, 0.3) == pytest.approx(0.045 + 0.04)
    assert terrain.heights(0.5, -0.3) == pytest.approx(0.05 - 0.03)
    assert terrain.heights(0.5, 0.0) == pytest.approx(0.05)


def test_named_ramp_stairs_and_mixed():
    ramp = load_terrain("ramp")
    assert [round(r.angle_deg, 6) for r in ramp.ramps] == [6.0, -6.0]
    assert ramp.heights(5.0, 0.0) == pytest.approx(0.0, abs=1e-12)  # down again
    stairs = load_terrain("stairs")
    assert stairs.stairs == (Stairs(0.9, 3, 0.06, 0.4),)
    assert stairs.heights(5.0, 0.3) == pytest.approx(0.18)
    mixed = load_terrain("mixed")
    assert mixed.ramps and mixed.stairs and mixed.humps and mixed.holes


def test_extended_random_class_has_ramps_or_stairs_in_range():
    kinds = set()
    for seed in range(40):
        terrain = random_terrain(seed)
        assert len(terrain.ramps) + len(terrain.stairs) == 1
        for ramp in terrain.ramps:
            assert 2.0 - 1e-9 <= abs(ramp.angle_deg) <= 6.0 + 1e-9
            kinds.add("ramp+" if ramp.rise > 0 else "ramp-")
        for flight in terrain.stairs:
            assert 0.02 <= abs(flight.rise) <= 0.06 and 1 <= flight.count <= 3
            kinds.add("stairs+" if flight.rise > 0 else "stairs-")
        flat = random_terrain(seed, base=False)
        assert (flat.humps, flat.holes) == (terrain.humps, terrain.holes)
        assert not flat.ramps and not flat.stairs
    assert kinds == {"ramp+", "ramp-", "stairs+", "stairs-"}


def test_file_with_ramps_and_stairs(tmp_path):
    terrain = load_terrain(str(write(tmp_path, BASED)))
    assert terrain.ramps == (Ramp(0.5, 0.6, 0.06), Ramp(3.0, 0.5, -0.05, 0.3, 0.4))
    assert terrain.stairs == (Stairs(1.8, 2, -0.04, 0.3),)
    assert terrain.summary()["stairs"] == [vars(terrain.stairs[0])]


@pytest.mark.parametrize(("change", "message"), [
    (("count = 2", "count = 0"),
     r"stairs\[0\]\.count: expected an integer in \[1, 100\] \(steps of one flight\), got 0"),
    (("count = 2", "count = 101"), r"stairs\[0\]\.count: expected an integer in \[1, 100\]"),
    (("count = 2", "count = 1.5"),
     r"stairs\[0\]\.count: expected an integer in \[1, 100\].*, got 1\.5"),
    (("run = 0.3", "run = -0.3"), r"stairs\[0\]\.run: expected a positive number in m"),
    (("rise = 0.06", 'rise = "up"'), r'ramp\[0\]\.rise: expected a number in m, got "up"'),
    (("length = 0.6", "length = 0"), r"ramp\[0\]\.length: expected a positive number in m"),
    (("width = 0.4\n[[stairs]]", "width = 0.4\nslope = 3\n[[stairs]]"),
     r"ramp\[1\]\.slope: unknown key"),
    (("run = 0.3\n", ""), r"stairs\[0\]\.run: missing key"),
])
def test_bad_ramp_and_stairs_entries_are_named(tmp_path, change, message):
    old, new = change
    assert old in BASED
    path = write(tmp_path, BASED.replace(old, new, 1))
    with pytest.raises(SimulationError, match=message) as caught:
        load_terrain(str(path))
    assert str(caught.value).startswith(str(path) + ": ")


def _edges(terrain: Terrain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xs, ys = [], []
    for f in (*terrain.humps, *terrain.holes):
        xs += [f.x - f.length / 2, f.x + f.length / 2]
        ys += [f.y - f.width / 2, f.y + f.width / 2]
    risers = [s.x + k * s.run for s in terrain.stairs for k in range(s.count)]
    xs += risers + [v for r in terrain.ramps for v in (r.x, r.end)]
    return np.array(xs), np.array(ys), np.array(risers)


@pytest.mark.parametrize("spec", [("ramp", 0), ("stairs", 0), ("mixed", 0), ("random", 0),
                                  ("random", 2), ("random", 5), ("random", 7)])
def test_pybullet_ramps_and_stairs_match_the_height_function(spec, tmp_path):
    name, seed = spec
    terrain = load_terrain(name, seed=seed)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        build_terrain(terrain, client)
        points = np.random.default_rng(0).uniform([-1.0, -0.9], [3.5, 0.9], (1500, 2))
        rays = pybullet.rayTestBatch([[x, y, 1.0] for x, y in points],
                                     [[x, y, -1.0] for x, y in points],
                                     physicsClientId=client)
    finally:
        pybullet.disconnect(client)
    hit = np.array([r[3][2] for r in rays])
    expected = terrain.heights(points[:, 0], points[:, 1])
    # away from the vertical edges (a convex hull's rounded margin, 1-2 mm) and from
    # risers under a bump (a heightfield is linear between samples 1.5 cm apart)
    xs, ys, risers = _edges(terrain)
    near = (np.abs(points[:, :1] - xs[None, :]) < 0.003).any(axis=1)
    near |= (np.abs(points[:, 1:] - ys[None, :]) < 0.003).any(axis=1)
    bumps = [h for h in terrain.humps if h.shape == "bump"]
    for bump in bumps:
        over = bump.heights(points[:, 0], points[:, 1]) > 0
        near |= over & (np.abs(points[:, :1] - risers[None, :]) < 0.03).any(axis=1)
    assert (~near).sum() > 1300
    assert np.abs(hit - expected)[~near].max() < 2e-3
