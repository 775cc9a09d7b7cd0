"""The system C compiler: find it, build the generated library with strict warnings.

Flags are :data:`CFLAGS` (C99, ``-O2 -Wall -Wextra -Werror``, position independent);
the generated Makefile uses the same. A failed compilation raises
:class:`~quadcrawl.errors.ExportError` carrying the compiler's messages.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import warnings
from collections.abc import Sequence
from pathlib import Path

from quadcrawl.errors import ExportError

#: Compiler flags of every build.
CFLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC")
#: Compilers tried, in order, when none is given (after the ``CC`` environment variable).
CANDIDATES: tuple[str, ...] = ("cc", "gcc", "clang")
#: Seconds a compilation may take.
TIMEOUT = 300.0


class CompilerNotFoundWarning(UserWarning):
    """No C compiler was found; the in-process CasADi functions are used instead."""


def find_compiler(compiler: str | None = None) -> str | None:
    """Path of the C compiler: ``compiler``, else ``$CC``, else the first of :data:`CANDIDATES`.

    Returns:
        The executable's path, or ``None`` when there is none.
    """
    names = [compiler] if compiler else [os.environ.get("CC", ""), *CANDIDATES]
    for name in names:
        if name:
            path = shutil.which(name)
            if path:
                return path
    return None


def compiler_found(what: str, compiler: str | None = None, stacklevel: int = 2) -> bool:
    """Whether a C compiler is found; without one, warn once that ``what`` falls back.

    The one no-compiler fallback of the package: the caller runs the in-process CasADi
    functions when this returns ``False``.

    Args:
        what: What runs as CasADi functions instead, e.g. ``"the FPFC"``.
        compiler: The compiler asked for (default: ``$CC``, then :data:`CANDIDATES`).
        stacklevel: Where the warning points, as for :func:`warnings.warn` (2: the caller).
    """
    if find_compiler(compiler) is not None:
        return True
    warnings.warn(CompilerNotFoundWarning(
        f"no C compiler found (tried {compiler or '$CC, ' + ', '.join(CANDIDATES)}): {what} "
        "runs as in-process CasADi functions instead of compiled C (same results, slower); "
        "install a C compiler to use the generated code"), stacklevel=stacklevel + 1)
    return False


def _run(command: Sequence[str], what: str, output: Path | None = None) -> None:
    """Run a compiler ``command``; ``output`` must exist after it.

    (A "compiler" such as ``true`` exits 0 and makes nothing.)
    """
    try:
        result = subprocess.run(list(command), capture_output=True, text=True,
                                timeout=TIMEOUT, check=False)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise ExportError(f"{what}: could not run {command[0]}: {error}") from error
    if result.returncode != 0:
        messages = (result.stderr or result.stdout).strip()
        raise ExportError(f"{what} failed (exit {result.returncode}) with "
                          f"{' '.join(command)}:\n{messages}")
    if output is not None and not output.is_file():
        raise ExportError(f"`compiler={command[0]}`: exited 0 but made no {output.name}; "
                          "expected a C compiler (cc, gcc or clang)")


def no_compiler(compiler: str | None = None) -> str:
    """Why no compiler was found: the ``compiler`` given and its fault, or the defaults."""
    if not compiler:
        return "no C compiler found (tried $CC, " + ", ".join(CANDIDATES) + ")"
    if os.sep in compiler or (os.altsep and os.altsep in compiler):
        if not os.path.lexists(compiler):
            why = "no such file"
        elif os.path.isdir(compiler):
            why = "it is a folder"
        else:
            why = "it is not an executable file"
    else:
        why = "no such program on the PATH"
    return f"`compiler={compiler}`: cannot be used as a C compiler: {why}"


def compiler_path(compiler: str | None = None) -> str:
    """The compiler's path (:func:`find_compiler`); an empty name is refused, not defaulted.

    Raises:
        ExportError: ``compiler`` is empty, or no compiler is found (:func:`no_compiler`).
    """
    if compiler is not None and not compiler.strip():
        raise ExportError(f"`compiler={compiler!r}`: expected the name or path of a C compiler "
                          "(or none, for $CC, " + ", ".join(CANDIDATES) + ")")
    cc = find_compiler(compiler)
    if cc is None:
        raise ExportError(no_compiler(compiler))
    return cc


def compile_shared(sources: Sequence[Path], output: Path, compiler: str | None = None) -> Path:
    """Compile C ``sources`` into the shared library ``output``.

    Raises:
        ExportError: No compiler, or the compilation failed (its messages included).
    """
    cc = compiler_path(compiler)
    include = sorted({str(Path(s).parent) for s in sources})
    command = [cc, *CFLAGS, *(f"-I{d}" for d in include), "-shared", "-o", str(output),
               *map(str, sources), "-lm"]
    _run(command, f"compiling {output.name}", output)
    return output


def compile_executable(sources: Sequence[Path], output: Path, compiler: str | None = None,
                       flags: Sequence[str] = ()) -> Path:
    """Compile C ``sources`` (one with a ``main``) into the program ``output``.

    Raises:
        ExportError: No compiler, or the compilation failed.
    """
    cc = compiler_path(compiler)
    include = sorted({str(Path(s).parent) for s in sources})
    command = [cc, *CFLAGS, *flags, *(f"-I{d}" for d in include), "-o", str(output),
               *map(str, sources), "-lm"]
    _run(command, f"compiling {output.name}", output)
    return output
