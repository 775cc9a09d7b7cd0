"""The body sway kept on disk, so that a design's sway is optimised once per machine.

:func:`~quadcrawl.stability.design_gait.design_gait` takes about 10 s to optimise and
check a sway; every command, test and sweep worker would pay it again. :func:`cached_sway`
keeps the result as an entry of the cache folder (:func:`quadcrawl.cache.cache_dir`),
``sway-<hash>.json``, keyed on

* the design's values (:func:`~quadcrawl.design.digest.design_digest`);
* the code that computes the sway: the source of quadcrawl's base and of every layer up to
  :mod:`quadcrawl.stability` (:data:`CODE`), and the versions of the engines it runs on
  (:data:`ENGINES`), so a changed optimiser never reuses an old sway;
* :data:`SCHEMA`, the entry's format.

The entry holds the sway's Bezier pieces (floats round-trip exactly, so the loaded gait is
bit-identical to the optimised one) or, when no sway keeps the required margin, the
:class:`~quadcrawl.errors.TrajectoryError`'s message, which a later call raises again.
A missing, corrupted, truncated or foreign entry is computed again and rewritten; a cache
folder that cannot be written only costs the time. The entry's check is sealed with the
user's private key, the one that tags the output manifests (:func:`quadcrawl.output.seal`),
so an entry that quadcrawl, run by this user, did not write (a forged one, whose plain hash
anyone could compute) is computed again, never believed. Where no private key can be kept
(a cache folder others may write), the key lasts one process and entries one process too.

Set ``QUADCRAWL_SWAY_CACHE=off`` (or ``0``, ``no``, ``false``) to optimise in every process.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import platform
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

from quadcrawl.cache import cache_dir, locked, read_entry, source_digest, write_entry
from quadcrawl.design.design import Design
from quadcrawl.design.digest import design_digest
from quadcrawl.errors import QuadcrawlError, TrajectoryError
from quadcrawl.gait.bezier import BezierCurve, PiecewiseBezier
from quadcrawl.output import seal

#: Environment variable that turns the sway cache off (``off``, ``0``, ``no``, ``false``).
SWAY_CACHE_ENV = "QUADCRAWL_SWAY_CACHE"
#: Format of an entry; raise it when the payload changes.
SCHEMA = 1
#: The code a sway is computed by, relative to the package folder: the base and every
#: layer up to stability (what the layer contract lets stability import).
CODE = ("errors.py", "version.py", "constants.py", "output.py", "schema.py", "cache.py",
        "mathbackend", "design", "kinematics", "model", "gait", "stability")
#: Distributions whose numbers the sway depends on (the optimiser, the mass model).
ENGINES = ("numpy", "scipy", "casadi", "pin")
#: Values of :data:`SWAY_CACHE_ENV` that turn the cache off.
_OFF = frozenset({"0", "off", "no", "false"})


def enabled() -> bool:
    """Whether sways are kept on disk (:data:`SWAY_CACHE_ENV` not set to ``off``)."""
    return os.environ.get(SWAY_CACHE_ENV, "").strip().lower() not in _OFF


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "absent"


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """What besides a design decides its sway: quadcrawl's :data:`CODE` and :data:`ENGINES`."""
    engines = " ".join(f"{name}={_version(name)}" for name in ENGINES)
    return "\n".join((f"schema {SCHEMA}", source_digest(CODE), engines,
                      f"python {platform.python_version()} {platform.machine()}"))


def sway_key(design: Design) -> str:
    """The full key of a design's sway entry (64 hex digits)."""
    text = f"sway\n{design_digest(design)}\n{code_fingerprint()}"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def entry_path(design: Design) -> Path:
    """The file of a design's sway entry in the cache folder."""
    return cache_dir() / f"sway-{sway_key(design)[:24]}.json"


def _payload(curve: PiecewiseBezier) -> dict[str, Any]:
    return {"pieces": [{"t0": p.t0, "t1": p.t1, "control_points": p.control_points.tolist()}
                       for p in curve.pieces]}


def _curve(payload: Any) -> PiecewiseBezier:
    """The sway of a payload; raises (TrajectoryError, KeyError, ...) if it is not one."""
    return PiecewiseBezier(tuple(BezierCurve(p["control_points"], p["t0"], p["t1"])
                                 for p in payload["pieces"]))


def _seal(digest: str) -> str:
    """The keyed check of an entry's hash (the manifests' HMAC, under the user's key)."""
    return seal("sway entry", digest)


def _loaded(path: Path, key: str) -> PiecewiseBezier | None:
    """The sway of a valid entry; raises the cached TrajectoryError; ``None`` if none."""
    payload = read_entry(path, key, _seal)
    if isinstance(payload, dict) and isinstance(payload.get("error"), str):
        raise TrajectoryError(payload["error"])
    try:
        return None if payload is None else _curve(payload)
    except (KeyError, TypeError, ValueError, IndexError, QuadcrawlError):
        return None  # a well-formed entry of nonsense: computed again


def _computed(path: Path, key: str, compute: Callable[[], PiecewiseBezier]) -> PiecewiseBezier:
    """Run ``compute`` and keep its sway, or its TrajectoryError's message, in the entry."""
    try:
        curve = compute()
    except TrajectoryError as error:
        with contextlib.suppress(OSError):
            write_entry(path, key, {"error": str(error)}, _seal)
        raise
    with contextlib.suppress(OSError):
        write_entry(path, key, _payload(curve), _seal)
    return curve


def cached_sway(design: Design, compute: Callable[[], PiecewiseBezier]) -> PiecewiseBezier:
    """The sway of ``design`` from the cache, else ``compute()`` kept in it.

    Processes that miss together compute it once: the others wait for the entry.

    Args:
        design: The robot (its values are the key).
        compute: Optimises the sway; returns the gait's ``body_offset``.

    Raises:
        TrajectoryError: No sway keeps the required margin (computed now or cached).
    """
    if not enabled():
        return compute()
    key, path = sway_key(design), entry_path(design)
    curve = _loaded(path, key)
    if curve is not None:
        return curve
    hold = contextlib.ExitStack()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        hold.enter_context(locked(path.with_name(f".{path.name}.lock")))
    except OSError:  # a folder we cannot write: compute, keep nothing
        return compute()
    with hold:
        curve = _loaded(path, key)  # another process may have kept it while we waited
        return _computed(path, key, compute) if curve is None else curve
