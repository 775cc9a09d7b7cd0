"""Terrains for the simulation: flat ground, humps, holes, rough ground, TOML files.

A :class:`Terrain` is a list of features on a nominal ground at world z = 0. Positions
are relative to the body centre at the start (the world origin), REP-103 axes (x along
the walk, y to the left), SI units:

* :class:`Hump`: a raised patch of ``height`` over ``length`` (along x) by ``width``
  (along y) centred at (x, y); ``shape = "box"`` is a block with vertical sides,
  ``"bump"`` a smooth raised cosine in both directions (zero slope at its rim and top);
* :class:`Hole`: a pit of ``depth`` with a flat floor and vertical sides;
* :class:`Roughness`: seeded smooth random ground of a peak ``amplitude`` and a
  ``wavelength`` over ``start <= x <= end``, faded in and out over one wavelength.

* :class:`Soft`: ground that gives under load, a spring-damper of ``stiffness`` and
  ``damping`` whose surface at rest is the ground's (a loaded foot sinks into it);

* :class:`~quadcrawl.simulation.ground.Ramp` and
  :class:`~quadcrawl.simulation.ground.Stairs`: the base ground, on which
  humps, holes and rough ground stand (:mod:`~quadcrawl.simulation.ground`).

Named terrains (:data:`NAMED`): ``flat``, ``paper-humps`` (a 4 cm and a 6 cm box hump
under the left feet, as the paper's section 5), ``paper-bumps`` (the same as smooth
bumps), ``holes`` (a 3 cm and a 5 cm hole under the right feet), ``rough`` (seeded rough
ground) and ``random`` (seeded humps of 2-8 cm and holes up to 5 cm along both feet's
tracks, on a random ramp of 2-6 deg or 1-3 steps of 2-6 cm, up or down), ``ramp`` (6 deg
up, a plateau, 6 deg down), ``stairs`` (three 6 cm steps up) and ``mixed`` (a 4 deg ramp,
a hump and a hole on its plateau, two 4 cm steps down) and ``soft-left`` (soft ground
under the left feet from x = 0.9 m, where a foot carrying a third of the robot's weight
sinks 3 cm). The humps sit where the reference
robot's feet really land with its default gait (the sphere feet roll, so the body travels a
few percent further than planned).

A terrain file is TOML::

    name = "two humps"          # optional
    friction = 1.0              # optional, ground friction coefficient
    [[hump]]
    x = 1.2                     # m, centre along the walking direction
    y = 0.3                     # m, centre, lateral
    height = 0.06               # m
    length = 0.35               # m, along x
    width = 0.45                # m, along y
    shape = "box"               # or "bump" (smooth)
    [[hole]]
    x = 2.4
    y = -0.3
    depth = 0.05
    length = 0.35
    width = 0.45
    [[ramp]]
    x = 0.9                     # m, where it starts
    length = 0.6                # m, along x
    rise = 0.06                 # m over its length (negative: it falls); kept after it
    y = 0.0                     # optional, m, lateral centre of its band (with width)
    width = 1.0                 # optional, m; without it: the whole width
    [[stairs]]
    x = 2.0                     # m, the first riser
    count = 3                   # steps
    rise = -0.04                # m a step (negative: down); the last height is kept
    run = 0.4                   # m, each step's length
    [[soft]]                    # ground that gives under load (soil, sand)
    x = 2.7                     # m, centre along the walking direction
    length = 3.6                # m, along x
    y = 0.3                     # m, centre, lateral
    width = 0.5                 # m, along y
    stiffness = 37500.0         # N/m: a foot carrying F sinks F / stiffness
    damping = 2000.0            # N s/m
    [rough]                     # optional
    amplitude = 0.02            # m
    wavelength = 0.3            # m
    start = 0.9                 # m
    end = 4.0                   # m
    seed = 1                    # optional; else the seed given to load_terrain

A malformed file raises :class:`~quadcrawl.errors.TerrainError` (a ``SimulationError``)
naming the file and the entry, e.g.
``terrain.toml: hump[2].height: expected a positive number in m, got -1``.

This module is the pure model (heights, extents, the TOML) and imports no physics engine;
:mod:`quadcrawl.simulation.terrain_builder` builds it in PyBullet.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import SimulationError, TerrainError
from quadcrawl.schema import (
    SCALES,
    Check,
    Expect,
    InRange,
    IntAtLeast,
    IntInRange,
    NonNegative,
    Number,
    OneOf,
    Positive,
    Text,
    clip,
    describe,
    located,
    read_toml,
    table_keys,
)
from quadcrawl.simulation.ground import Ramp, Stairs, base_heights, base_range

Array = NDArray[np.float64]

#: Hump shapes.
SHAPES: tuple[str, ...] = ("box", "bump")
#: Default ground friction coefficient (PyBullet multiplies it with the foot's).
FRICTION = 1.0


@dataclass(frozen=True)
class Hump:
    """A raised patch of ground (world frame, REP-103, metres).

    Attributes:
        x: Centre along the walk [m].
        y: Lateral centre [m].
        height: Height above the nominal ground [m].
        length: Extent along x [m].
        width: Extent along y [m].
        shape: ``"box"`` (vertical sides) or ``"bump"`` (smooth raised cosine).
    """

    x: float
    y: float
    height: float
    length: float
    width: float
    shape: str = "box"

    def heights(self, x: Array, y: Array) -> Array:
        """Height [m] of the hump at world points (zero outside its footprint)."""
        u = (x - self.x) / (self.length / 2)
        v = (y - self.y) / (self.width / 2)
        inside = (np.abs(u) <= 1.0) & (np.abs(v) <= 1.0)
        if self.shape == "box":
            return np.where(inside, self.height, 0.0)
        profile = 0.25 * (1 + np.cos(np.pi * np.clip(u, -1, 1))) * (
            1 + np.cos(np.pi * np.clip(v, -1, 1)))
        return np.where(inside, self.height * profile, 0.0)


@dataclass(frozen=True)
class Hole:
    """A pit in the ground with a flat floor (world frame, REP-103, metres).

    Attributes:
        x: Centre along the walk [m].
        y: Lateral centre [m].
        depth: Depth below the nominal ground [m].
        length: Extent along x [m].
        width: Extent along y [m].
    """

    x: float
    y: float
    depth: float
    length: float
    width: float

    def inside(self, x: Array, y: Array) -> NDArray[np.bool_]:
        """Whether world points lie over the hole."""
        return (np.abs(x - self.x) <= self.length / 2) & (np.abs(y - self.y) <= self.width / 2)


@dataclass(frozen=True)
class Soft:
    """Ground that gives under load (soil, sand): a linear spring-damper under the surface.

    At rest its surface is the ground's; a foot pressing on it with force F sinks by
    F / ``stiffness`` (in series with the foot pad), after ``damping`` / ``stiffness`` s
    or so, so a foot keeps sinking after its contact is latched.

    Attributes:
        x: Centre along the walk [m].
        length: Extent along x [m].
        y: Lateral centre [m].
        width: Extent along y [m].
        stiffness: Contact stiffness of the ground [N/m].
        damping: Contact damping of the ground [N s/m].
    """

    x: float
    length: float
    y: float
    width: float
    stiffness: float
    damping: float

    def inside(self, x: Array, y: Array) -> NDArray[np.bool_]:
        """Whether world points lie over the patch."""
        return (np.abs(x - self.x) <= self.length / 2) & (np.abs(y - self.y) <= self.width / 2)


@dataclass(frozen=True)
class Roughness:
    """Seeded smooth random ground: a sum of plane waves, faded out at its borders.

    Attributes:
        amplitude: Largest deviation from the nominal ground [m].
        wavelength: Shortest wavelength of the waves [m].
        start: Where it begins along x [m].
        end: Where it ends along x [m].
        seed: Seed of the wave directions and phases.
        half_width: It fades out at this lateral distance from y = 0 [m].
        waves: Number of plane waves summed.
    """

    amplitude: float
    wavelength: float
    start: float
    end: float
    seed: int = 0
    half_width: float = 1.0
    waves: int = 24

    def heights(self, x: Array, y: Array) -> Array:
        """Height [m] of the rough ground at world points."""
        rng = np.random.default_rng(self.seed)
        angle = rng.uniform(0.0, 2 * np.pi, self.waves)
        scale = rng.uniform(1.0, 3.0, self.waves) * self.wavelength
        phase = rng.uniform(0.0, 2 * np.pi, self.waves)
        k = 2 * np.pi / scale
        total = np.zeros(np.broadcast_shapes(np.shape(x), np.shape(y)))
        for a, kk, ph in zip(angle, k, phase, strict=True):
            total = total + np.sin(kk * (np.cos(a) * x + np.sin(a) * y) + ph)
        total = total / np.sqrt(self.waves / 2)  # unit RMS
        fade = np.clip(np.minimum(np.minimum(x - self.start, self.end - x),
                                  self.half_width - np.abs(y)) / self.wavelength, 0.0, 1.0)
        fade = 0.5 - 0.5 * np.cos(np.pi * fade)
        return self.amplitude * np.tanh(total / 2.0) * fade


@dataclass(frozen=True)
class Terrain:
    """A terrain: features on a nominal ground at z = 0.

    Attributes:
        name: Its name (the named terrain, or the file's ``name``).
        humps: Raised patches.
        holes: Pits.
        rough: Rough ground, or ``None``.
        friction: Ground friction coefficient.
        source: File it came from, or ``"<named>"``.
        ramps: Slopes of the base ground (:mod:`~quadcrawl.simulation.ground`).
        stairs: Flights of steps of the base ground.
        soft: Patches of ground that give under load (:class:`Soft`).
    """

    name: str
    humps: tuple[Hump, ...] = ()
    holes: tuple[Hole, ...] = ()
    rough: Roughness | None = None
    friction: float = FRICTION
    source: str = "<named>"
    ramps: tuple[Ramp, ...] = ()
    stairs: tuple[Stairs, ...] = ()
    soft: tuple[Soft, ...] = ()

    def heights(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Ground height [m] at world points (x, y) [m], as built in PyBullet.

        Humps, holes and rough ground stand on the base ground of the ramps and stairs.
        Humps and rough ground combine by their maximum; over a hole the ground is its
        floor, ``depth`` below the base ground (the shallower floor where holes overlap).
        """
        xs, ys = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        base = base_heights(self.ramps, self.stairs, xs, ys)
        ground = base.copy()
        if self.rough is not None:
            ground = ground + self.rough.heights(xs, ys)
        for hump in self.humps:
            ground = np.maximum(ground, base + hump.heights(xs, ys))
        floor = np.full(ground.shape, -np.inf)
        for hole in self.holes:
            floor = np.where(hole.inside(xs, ys), np.maximum(floor, base - hole.depth), floor)
        return np.where(np.isfinite(floor), floor, ground)

    def top(self) -> float:
        """An upper bound [m] of the ground height anywhere."""
        rough = self.rough.amplitude if self.rough is not None else 0.0
        return base_range(self.ramps, self.stairs)[1] + max(
            [0.0, *(h.height for h in self.humps)]) + rough

    def extent(self) -> tuple[float, float]:
        """Smallest and largest x [m] of the features (0, 0 without any)."""
        lows = [f.x - f.length / 2 for f in (*self.humps, *self.holes, *self.soft)]
        highs = [f.x + f.length / 2 for f in (*self.humps, *self.holes, *self.soft)]
        if self.rough is not None:
            lows.append(self.rough.start)
            highs.append(self.rough.end)
        lows += [f.x for f in (*self.ramps, *self.stairs)]
        highs += [f.end for f in (*self.ramps, *self.stairs)]
        return (min(lows), max(highs)) if lows else (0.0, 0.0)

    def summary(self) -> dict[str, Any]:
        """The terrain as JSON-ready data."""
        out: dict[str, Any] = {
            "name": self.name, "source": self.source, "friction": self.friction,
            "humps": [vars(h) for h in self.humps], "holes": [vars(h) for h in self.holes]}
        if self.rough is not None:
            out["rough"] = vars(self.rough)
        if self.ramps or self.stairs:
            out["ramps"] = [vars(r) for r in self.ramps]
            out["stairs"] = [vars(s) for s in self.stairs]
        if self.soft:
            out["soft"] = [vars(s) for s in self.soft]
        return out


# --- Named terrains -------------------------------------------------------------------

#: Where the reference robot's feet land with its default gait on flat ground [m]: the
#: left feet (LF at t = 4.6 s and 16.6 s, LB at 21.6 s and 33.6 s) and the right feet
#: (RF at 6.6 s and 14.6 s, RB at 23.6 s and 31.6 s) each step once on each feature.
LEFT_FEATURES = (1.18, 2.20)
RIGHT_FEATURES = (1.35, 2.04)


def _paper(shape: str) -> Terrain:
    x4, x6 = LEFT_FEATURES
    return Terrain(f"paper-{'humps' if shape == 'box' else 'bumps'}", humps=(
        Hump(x4, 0.3, 0.04, 0.35, 0.40, shape), Hump(x6, 0.3, 0.06, 0.35, 0.40, shape)))


def _holes() -> Terrain:
    x3, x5 = RIGHT_FEATURES
    return Terrain("holes", holes=(Hole(x3, -0.3, 0.03, 0.35, 0.40),
                                   Hole(x5, -0.3, 0.05, 0.35, 0.40)))


def _rough(seed: int) -> Terrain:
    return Terrain("rough", rough=Roughness(0.02, 0.3, 0.9, 4.5, seed))


#: Random terrain: features along x in this range [m].
RANDOM_RANGE = (0.95, 2.45)
#: Random terrain: hump heights and hole depths [m].
RANDOM_HUMP_HEIGHT = (0.02, 0.08)
RANDOM_HOLE_DEPTH = (0.02, 0.05)
#: Random terrain: feature sizes along x and y [m], smallest gap between two [m].
RANDOM_SIZE = (0.30, 0.40)
RANDOM_GAP = 0.08
#: Random terrain: the feet's tracks (y of the left and right feet) [m].
TRACKS = (0.3, -0.3)


def random_terrain(seed: int, humps: int = 3, holes: int = 2, base: bool = True) -> Terrain:
    """Seeded random humps (2-8 cm, box or bump) and holes (2-5 cm) under the feet's tracks.

    The features are shuffled onto the left and right feet's tracks (at most three per
    track), sized :data:`RANDOM_SIZE`, laid out along :data:`RANDOM_RANGE` with random gaps
    of at least :data:`RANDOM_GAP`, and jittered by up to 4 cm sideways. With ``base``
    they stand on a random ramp (up to :data:`RANDOM_RAMP_DEG`, up or down) or flight of
    stairs (up to :data:`RANDOM_STEP` a step, up or down), drawn after them
    (:func:`random_base`), so a seed's humps and holes are those of the flat class.

    Raises:
        SimulationError: More features than fit on two tracks.
    """
    count = humps + holes
    if humps < 0 or holes < 0 or count > 6:
        raise SimulationError(f"random terrain: expected 0 to 6 features in all, got {humps} "
                              f"humps and {holes} holes")
    rng = np.random.default_rng(seed)
    kinds = ["hump"] * humps + ["hole"] * holes
    rng.shuffle(kinds)
    tracks = rng.permutation([0, 0, 0, 1, 1, 1])[:count]
    features: list[Hump | Hole] = []
    low, high = RANDOM_RANGE
    for track in (0, 1):
        mine = [kind for kind, t in zip(kinds, tracks, strict=True) if t == track]
        if not mine:
            continue
        lengths = rng.uniform(*RANDOM_SIZE, len(mine))
        slack = high - low - lengths.sum() - RANDOM_GAP * (len(mine) - 1)
        parts = np.diff(np.concatenate([[0.0], np.sort(rng.uniform(0, slack, len(mine))),
                                        [slack]]))
        x = low
        for kind, length, extra in zip(mine, lengths, parts[:-1], strict=True):
            x += extra
            centre, width = x + length / 2, float(rng.uniform(*RANDOM_SIZE))
            y = TRACKS[track] + float(rng.uniform(-0.04, 0.04))
            if kind == "hump":
                shape = SHAPES[int(rng.integers(0, len(SHAPES)))]
                features.append(Hump(float(centre), y, float(rng.uniform(*RANDOM_HUMP_HEIGHT)),
                                     float(length), width, shape))
            else:
                features.append(Hole(float(centre), y, float(rng.uniform(*RANDOM_HOLE_DEPTH)),
                                     float(length), width))
            x += length + RANDOM_GAP
    ramps, stairs = random_base(rng) if base else ((), ())
    return Terrain(f"random-{seed}", humps=tuple(f for f in features if isinstance(f, Hump)),
                   holes=tuple(f for f in features if isinstance(f, Hole)), ramps=ramps,
                   stairs=stairs)


#: Random base ground: slope range of a ramp [deg], its length [m].
RANDOM_RAMP_DEG = (2.0, 6.0)
RANDOM_RAMP_LENGTH = (0.4, 0.8)
#: Random base ground: step height [m], count and run [m] of the stairs.
RANDOM_STEP = (0.02, 0.06)
RANDOM_STEPS = (1, 3)
RANDOM_RUN = (0.3, 0.5)
#: Random base ground: where the ramp or stairs start along x [m].
RANDOM_BASE_START = (0.85, 1.3)


def random_base(rng: np.random.Generator) -> tuple[tuple[Ramp, ...], tuple[Stairs, ...]]:
    """One random ramp or flight of stairs, up or down, for :func:`random_terrain`."""
    start = float(rng.uniform(*RANDOM_BASE_START))
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    if rng.uniform() < 0.5:
        length = float(rng.uniform(*RANDOM_RAMP_LENGTH))
        angle = math.radians(float(rng.uniform(*RANDOM_RAMP_DEG)))
        return (Ramp(start, length, sign * length * math.tan(angle)),), ()
    count = int(rng.integers(RANDOM_STEPS[0], RANDOM_STEPS[1] + 1))
    return (), (Stairs(start, count, sign * float(rng.uniform(*RANDOM_STEP)),
                       float(rng.uniform(*RANDOM_RUN))),)


#: Slope of the named ``ramp`` terrain [deg].
RAMP_DEG = 6.0


def _ramp() -> Terrain:
    """6 deg up over 0.6 m, a 0.5 m plateau, 6 deg down over 0.6 m."""
    rise = 0.6 * math.tan(math.radians(RAMP_DEG))
    return Terrain("ramp", ramps=(Ramp(0.85, 0.6, rise), Ramp(1.95, 0.6, -rise)))


def _stairs() -> Terrain:
    """Three 6 cm steps up, each 0.4 m long."""
    return Terrain("stairs", stairs=(Stairs(0.9, 3, 0.06, 0.4),))


def _mixed() -> Terrain:
    """A 4 deg ramp up, a hump and a hole on its plateau, two 4 cm steps down."""
    rise = 0.5 * math.tan(math.radians(4.0))
    return Terrain("mixed", humps=(Hump(1.55, 0.3, 0.04, 0.3, 0.4, "box"),),
                   holes=(Hole(1.65, -0.3, 0.03, 0.3, 0.4),),
                   ramps=(Ramp(0.85, 0.5, rise),), stairs=(Stairs(1.95, 2, -0.04, 0.3),))


#: Sinking [m] of the ``soft-left`` ground under a foot carrying a third of the reference
#: robot's weight (344 kg): its stiffness is (m g / 3) / SOFT_LEFT_SINK.
SOFT_LEFT_SINK = 0.03
#: Mass [kg] of the reference robot (body 160, payload 100, four 21 kg legs).
_REFERENCE_MASS = 344.0


def _soft_left() -> Terrain:
    """A soft patch under the left feet from x = 0.9 m on (the right feet on firm ground).

    Stiffness (m g / 3) / 3 cm = 37.5 kN/m; damping 2 kN s/m, a time constant of 53 ms
    (soft soil settles within a few of the 50 Hz samples, not within a tick).
    """
    stiffness = _REFERENCE_MASS * GRAVITY / 3.0 / SOFT_LEFT_SINK
    return Terrain("soft-left", soft=(Soft(2.7, 3.6, 0.3, 0.5, round(stiffness, -2), 2000.0),))


#: Named terrains: name -> builder of the seed.
NAMED: dict[str, Callable[[int], Terrain]] = {
    "flat": lambda seed: Terrain("flat"),
    "paper-humps": lambda seed: _paper("box"),
    "paper-bumps": lambda seed: _paper("bump"),
    "holes": lambda seed: _holes(),
    "rough": _rough,
    "random": random_terrain,
    "ramp": lambda seed: _ramp(),
    "stairs": lambda seed: _stairs(),
    "mixed": lambda seed: _mixed(),
    "soft-left": lambda seed: _soft_left(),
}


def load_terrain(spec: str, seed: int | None = None) -> Terrain:
    """Return a named terrain (:data:`NAMED`) or the terrain of a TOML file.

    Args:
        spec: A name or a path to a TOML file.
        seed: Seed of the random terrains (``rough``, ``random``, a file's ``[rough]``
            without its own seed); ``None``: 0.

    Raises:
        SimulationError: Unknown name, unreadable file or invalid entry.
    """
    seed = 0 if seed is None else int(seed)
    if spec in NAMED:
        return NAMED[spec](seed)
    path = Path(spec)
    if path.suffix.lower() != ".toml" and not os.path.exists(spec):  # False on a bad name
        raise SimulationError(f"unknown terrain {clip(spec)!r}: expected one of "
                              f"{', '.join(NAMED)} or a TOML file")
    return terrain_from_file(path, seed)



def uses_seed(spec: str) -> bool:
    """Whether the terrain ``spec`` (as :func:`load_terrain` takes it) depends on a seed.

    ``rough``, ``random`` and a file whose ``[rough]`` has no seed of its own do; the
    others are the same terrain whatever the seed.

    Raises:
        SimulationError: As :func:`load_terrain`.
    """
    return load_terrain(spec, 0) != load_terrain(spec, 1)


def crossing_duration(design: Design, terrain: Terrain) -> float:
    """Simulated time [s] for the hind feet to step past the terrain's last feature.

    The body starts at x = 0 and moves at the gait's speed; the hind feet start at the
    rearmost hip (plus ``gait.foot_x``) and must travel past the far end of the last
    feature, plus one stride so that they land beyond it.
    """
    gait = design.gait
    hind = min(design.hips.of(leg)[0] for leg in LEGS) + gait.foot_x
    travel = terrain.extent()[1] - hind + gait.step_length
    return max(travel, gait.step_length) / gait.body_speed

# --- TOML files ---------------------------------------------------------------------

#: The checks of a terrain file's entries; every refusal states the whole expectation.
_POSITION = Expect("a number in m", Number("m"))
#: A feature's largest size [m], a design choice: 20 m spans a test course, and keeps a
#: bump's height grid (1.5 cm cells, heightfield.BUMP_CELL) under 2 million cells.
_SIZE = Expect("a positive number in m up to 20", InRange(0.0, 20.0, "(]", unit="m"))
#: Most steps of one flight (each is a PyBullet body per cell across the width).
MAX_STEPS = 100
_FEATURE_KEYS: dict[str, dict[str, Check]] = {
    "hump": {"x": _POSITION, "y": _POSITION, "height": _SIZE, "length": _SIZE, "width": _SIZE,
             "shape": OneOf(SHAPES)},
    "hole": {"x": _POSITION, "y": _POSITION, "depth": _SIZE, "length": _SIZE, "width": _SIZE},
    "ramp": {"x": _POSITION, "length": _SIZE, "rise": _POSITION, "y": _POSITION,
             "width": _SIZE},
    "stairs": {"x": _POSITION, "count": IntInRange(1, MAX_STEPS, "(steps of one flight)"),
               "rise": _POSITION, "run": _SIZE},
    "soft": {"x": _POSITION, "length": _SIZE, "y": _POSITION, "width": _SIZE,
             "stiffness": Expect("a positive number in N/m", Positive("N/m")),
             "damping": Expect("a number >= 0 in N s/m", NonNegative("N s/m"))},
}
#: Keys a feature may leave out.
_OPTIONAL = {"hump": frozenset({"shape"}), "ramp": frozenset({"y", "width"})}
#: At least two cells of the rough ground's 2.5 cm grid (heightfield.ROUGH_CELL).
_WAVELENGTH = Expect("a number in m in [0.05, 20]", InRange(0.05, 20.0, "[]", unit="m"))
_ROUGH_KEYS: dict[str, Check] = {"amplitude": _SIZE, "wavelength": _WAVELENGTH,
                                 "start": _POSITION,
                                 "end": _POSITION, "seed": IntAtLeast(0)}
#: A friction coefficient: the files' range of a dimensionless value (schema.SCALES).
_FRICTION = Expect("a friction coefficient in [{:g}, {:g}]".format(*SCALES["no unit"]),
                   Positive("no unit"))
_TOP_KEYS = ("friction", "hole", "hump", "name", "ramp", "rough", "soft", "stairs")


def _table(entry: Any, source: str, key: str, known: dict[str, Check],
           optional: frozenset[str] = frozenset()) -> dict[str, Any]:
    if not isinstance(entry, dict):
        raise TerrainError(f"expected a table, got {describe(entry)}", source, key)
    table_keys(entry, known, TerrainError, source, f"{key}.",
               required=[name for name in known if name not in optional])
    return {name: located(known[name], value, TerrainError, source, f"{key}.{name}")
            for name, value in entry.items()}


def _features(data: dict[str, Any], kind: str, source: str) -> list[dict[str, Any]]:
    entries = data.get(kind, [])
    if not isinstance(entries, list):
        raise TerrainError(f"expected an array of tables [[{kind}]], got {describe(entries)}",
                           source, kind)
    optional = _OPTIONAL.get(kind, frozenset())
    return [_table(entry, source, f"{kind}[{i}]", _FEATURE_KEYS[kind], optional)
            for i, entry in enumerate(entries)]


def terrain_from_dict(data: dict[str, Any], source: str, seed: int = 0) -> Terrain:
    """Build and check a terrain from a parsed TOML dictionary.

    Raises:
        TerrainError: An entry is invalid (a SimulationError naming the file and the key).
    """
    table_keys(data, _TOP_KEYS, TerrainError, source)
    name = located(Text(), data.get("name", Path(source).stem), TerrainError, source, "name")
    friction = located(_FRICTION, data.get("friction", FRICTION), TerrainError, source,
                       "friction")
    humps = tuple(Hump(**v) for v in _features(data, "hump", source))
    holes = tuple(Hole(**v) for v in _features(data, "hole", source))
    ramps = tuple(Ramp(**v) for v in _features(data, "ramp", source))
    stairs = tuple(Stairs(**v) for v in _features(data, "stairs", source))
    soft = tuple(Soft(**v) for v in _features(data, "soft", source))
    rough = None
    if "rough" in data:
        values = _table(data["rough"], source, "rough", _ROUGH_KEYS, frozenset({"seed"}))
        if values["end"] <= values["start"]:
            raise TerrainError(f"expected a value > rough.start = {values['start']!r} m, got "
                               f"{values['end']!r}", source, "rough.end")
        rough = Roughness(**{"seed": seed, **values})
    for i, hump in enumerate(humps):
        for j, hole in enumerate(holes):
            if _overlap(hump, hole):
                raise TerrainError(f"overlaps hole[{j}] (a hump cannot stand in a hole; move "
                                   "one of them)", source, f"hump[{i}]")
    _check_soft(soft, humps, holes, source)
    return Terrain(name, humps, holes, rough, friction, source, ramps, stairs, soft)


def _check_soft(soft: tuple[Soft, ...], humps: tuple[Hump, ...], holes: tuple[Hole, ...],
                source: str) -> None:
    """A soft patch lies on open ground: on no hump, hole or other patch."""
    for i, patch in enumerate(soft):
        others = [(f"hump[{j}]", h) for j, h in enumerate(humps)] + [
            (f"hole[{j}]", h) for j, h in enumerate(holes)] + [
            (f"soft[{j}]", p) for j, p in enumerate(soft[:i])]
        for name, other in others:
            if _overlap(patch, other):
                raise TerrainError(f"overlaps {name} (soft ground lies on open ground; move "
                                   "one of them)", source, f"soft[{i}]")


def _overlap(a: Hump | Hole | Soft, b: Hump | Hole | Soft) -> bool:
    return (abs(a.x - b.x) < (a.length + b.length) / 2
            and abs(a.y - b.y) < (a.width + b.width) / 2)


def terrain_from_file(path: str | Path, seed: int = 0) -> Terrain:
    """Read a terrain TOML file (format in the module docstring).

    Raises:
        TerrainError: The file cannot be read, is not UTF-8 TOML, or an entry is invalid.
    """
    data = read_toml(path, TerrainError)
    source = str(Path(path))
    return terrain_from_dict(data, source, seed)
