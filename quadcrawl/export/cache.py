"""Compiled libraries cached on disk, so that each design's C is compiled once per machine.

A library is stored under :func:`cache_dir` in a folder named by a key: the hash of what
the C is generated from (the design's values, the settings, the gait) together with
:func:`generator_fingerprint` (quadcrawl's own source, CasADi's version, the compiler and
its flags), so a changed generator never reuses an old library. :func:`cached_library`

* returns the library at once when its folder exists;
* else generates the sources, compiles them in a temporary folder beside it and renames
  that folder into place (atomic), so no process ever sees a half-written library;
* holds a lock file per key meanwhile, so processes that miss together compile once
  (the others wait and then find the library).

The cache folder is ``$QUADCRAWL_CACHE_DIR``, else ``$XDG_CACHE_HOME/quadcrawl``, else
``~/.cache/quadcrawl``. Deleting it is always safe.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import casadi

from quadcrawl.errors import ExportError
from quadcrawl.export.codegen import SourceFile
from quadcrawl.export.compiler import CFLAGS, compile_shared, find_compiler

try:  # POSIX; elsewhere two processes that miss together may both compile (still safe)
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


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """Hash of every Python file of the installed quadcrawl package (the generator)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def generator_fingerprint(compiler: str | None = None) -> str:
    """What besides a design decides a compiled library.

    quadcrawl's own source, CasADi's version, the compiler's path and
    :data:`~quadcrawl.export.compiler.CFLAGS`.
    """
    return "\n".join((_source_digest(), casadi.__version__, str(find_compiler(compiler)),
                      " ".join(CFLAGS)))


def cache_key(kind: str, description: str, compiler: str | None = None) -> str:
    """Folder name of a library: ``kind`` and the hash of ``description`` and the generator."""
    text = f"{description}\n{generator_fingerprint(compiler)}"
    return f"{kind}-{hashlib.sha256(text.encode('utf-8')).hexdigest()[:24]}"


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    with open(path, "a+b") as handle:
        if fcntl is not None:
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(handle, fcntl.LOCK_UN)


def cached_library(key: str, library: str, sources: Callable[[], Sequence[SourceFile]],
                   compiler: str | None = None) -> Path:
    """The compiled ``library`` of ``key`` in the cache, built from ``sources()`` if missing.

    Args:
        key: The library's folder name (:func:`cache_key`).
        library: File name of the shared library (``libquadcrawl.so``).
        sources: Returns the files to write; the ``.c`` files among them are compiled.
        compiler: C compiler to use (default: :func:`~quadcrawl.export.compiler.find_compiler`).

    Raises:
        ExportError: The cache folder cannot be written, or compilation failed.
    """
    root = cache_dir()
    target = root / key / library
    if target.is_file():
        return target
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ExportError(f"{root}: cannot create the cache folder of compiled libraries "
                          f"({error}); set {CACHE_ENV} to a writable folder") from error
    with _locked(root / f".{key}.lock"):
        if target.is_file():  # another process built it while we waited
            return target
        shutil.rmtree(root / key, ignore_errors=True)  # a folder someone emptied
        partial = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=root))
        try:
            files = sources()
            for f in files:
                (partial / f.name).write_text(f.text, encoding="utf-8")
            compile_shared([partial / f.name for f in files if f.name.endswith(".c")],
                           partial / library, compiler)
            os.replace(partial, root / key)  # atomic: the folder appears complete
        except OSError as error:
            raise ExportError(f"{root / key}: cannot store the compiled library: "
                              f"{error}") from error
        finally:
            shutil.rmtree(partial, ignore_errors=True)
    return target
