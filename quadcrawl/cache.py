"""The cache folder on disk: where results that take long to compute are kept between runs.

Two layers keep entries here: the compiled controller and servo libraries
(:mod:`quadcrawl.export.cache`) and the body sway of a design
(:mod:`quadcrawl.stability.gait_cache`). Each entry's name is a hash of everything it is
computed from, so an entry is never stale, only unused; deleting the folder is always safe.

A result kept as data (not as a library) is one JSON file, an *entry*, written by
:func:`write_entry` to a temporary file beside it and renamed into place (atomic), and read
back by :func:`read_entry` only if it is whole and holds its own key: a truncated,
corrupted or foreign file reads as missing, so the caller computes the result again and
rewrites it. A hash alone tells corruption, not forgery (anyone can compute it): a caller
that believes an entry's content passes ``seal``, a keyed hash (the HMAC of
:func:`quadcrawl.output.seal` under the user's private key), and an entry that quadcrawl,
run by this user, did not write reads as missing too.

The folder is ``$QUADCRAWL_CACHE_DIR``, else ``$XDG_CACHE_HOME/quadcrawl``, else
``~/.cache/quadcrawl``.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

try:  # POSIX; elsewhere two processes that miss together may both compute (still safe)
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

#: Environment variable naming the cache folder.
CACHE_ENV = "QUADCRAWL_CACHE_DIR"


def cache_dir() -> Path:
    """The cache folder (not created here).

    ``$QUADCRAWL_CACHE_DIR``, else ``$XDG_CACHE_HOME/quadcrawl``, else ``~/.cache/quadcrawl``.
    """
    explicit = os.environ.get(CACHE_ENV)
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg, "quadcrawl") if xdg else Path.home() / ".cache" / "quadcrawl"


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on the file ``path`` (created if missing) meanwhile.

    Processes that miss the same entry together compute it once: the others wait here,
    then find it. The operating system releases the lock of a process that dies.
    """
    descriptor = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
    with os.fdopen(descriptor, "r+b") as handle:  # never through a planted link
        if fcntl is not None:
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(handle, fcntl.LOCK_UN)


def source_digest(parts: Sequence[str] = ()) -> str:
    """Hash of quadcrawl's own Python files: all of them, or those under ``parts``.

    Args:
        parts: Paths relative to the package folder, e.g. ``("errors.py", "stability")``.
    """
    root = Path(__file__).resolve().parent
    tops = [root / part for part in parts] if parts else [root]
    files = {path for top in tops
             for path in ([top] if top.suffix == ".py" else top.rglob("*.py"))}
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


#: A keyed hash of a text (an HMAC under a secret), e.g. :func:`quadcrawl.output.seal`.
Seal = Callable[[str], str]


def _check(key: str, payload: Any, seal: Seal | None = None) -> str:
    """Hash of an entry's key and payload (what :func:`read_entry` verifies), sealed if asked."""
    text = json.dumps([key, payload], sort_keys=True, allow_nan=False)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return digest if seal is None else seal(digest)


def read_entry(path: Path, key: str, seal: Seal | None = None) -> Any | None:
    """The payload of the entry at ``path`` if it is whole and holds ``key``, else ``None``.

    ``None`` too when the file is missing or unreadable, is not JSON, lacks a field, holds
    another key or fails its check (a corrupted or truncated file; with ``seal``, also one
    that was not written with the same ``seal``: a forged one).
    """
    try:
        entry = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(entry, dict) or entry.get("key") != key or "payload" not in entry:
        return None
    try:
        expected = _check(key, entry["payload"], seal)
    except (TypeError, ValueError):
        return None
    check = entry.get("check")
    ok = isinstance(check, str) and hmac.compare_digest(check, expected)
    return entry["payload"] if ok else None


def write_entry(path: Path, key: str, payload: Any, seal: Seal | None = None) -> None:
    """Write the entry of ``key`` atomically: a temporary file beside ``path``, then renamed.

    ``payload`` must be JSON (finite floats round-trip exactly). Concurrent writers of one
    key leave one whole entry; a reader never sees a partial one. ``seal``: the keyed hash
    its check is made with (:func:`read_entry` must be given the same).

    Raises:
        OSError: The folder cannot be written.
    """
    text = json.dumps({"key": key, "check": _check(key, payload, seal), "payload": payload},
                      allow_nan=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle = tempfile.NamedTemporaryFile("w", encoding="utf-8", dir=path.parent,  # noqa: SIM115
                                         prefix=f".{path.name}.", suffix=".tmp", delete=False)
    try:
        with handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(handle.name, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(handle.name)
        raise
