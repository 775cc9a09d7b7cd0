"""The export on disk and loaded back: files, compilation, ctypes, and the fallbacks.

* :func:`export_files` is every generated file of a design; :func:`write_files` writes
  them into a folder, never outside it and never over a file quadcrawl did not write.
* :func:`build_library` compiles the C in that folder (:func:`write_compiled` writes and
  compiles in one step, both or nothing); :func:`load_library` loads the
  shared library with ctypes as a :class:`CompiledFunctions`.
* :func:`load_functions` does all of it and, when no C compiler is found, warns
  (:class:`~quadcrawl.export.compiler.CompilerNotFoundWarning`) and returns the
  in-process CasADi functions (:class:`CasadiFunctions`) with the same interface.

Every function set evaluates one sample per call (the control-loop use); the NumPy
reference and the generated NumPy module are the batch paths.
"""

from __future__ import annotations

import ctypes
import functools
import math
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.control.fpfc import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, FpfcModel, FpfcSettings
from quadcrawl.design.design import Design
from quadcrawl.errors import ExportError, QuadcrawlError, WorkspaceError
from quadcrawl.export.cache import cache_key, cached_library, private_copy
from quadcrawl.export.casadi_c import CasadiEntry, double_buffers
from quadcrawl.export.codegen import (
    C_SOURCES,
    CASADI_PREFIX,
    LIBRARY_NAME,
    Provenance,
    SourceFile,
    c_sources,
    design_digest,
    exported_functions,
    makefile,
    model_of,
    readme,
    walked_gait,
)
from quadcrawl.export.compiler import CFLAGS, compile_shared, compiler_found
from quadcrawl.export.python_module import MODULE_NAME, generated_module, load_module
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics.equations import INVERSE_CONDITIONS
from quadcrawl.output import check_folder, check_writable, is_generated, record
from quadcrawl.output import write_files as write_outputs

Array = NDArray[np.float64]
N_STATE, N_INPUT, N_OUTPUT = len(STATE_NAMES), len(INPUT_NAMES), len(OUTPUT_NAMES)


def export_files(design: Design, settings: FpfcSettings | None = None,
                 gait: CrawlGait | None = None) -> tuple[SourceFile, ...]:
    """Return every file of ``quadcrawl export``: C, headers, Makefile, README, NumPy module.

    Args:
        design: The robot.
        settings: FPFC settings (default :class:`FpfcSettings`).
        gait: The nominal gait (default: the one the design walks, :func:`walked_gait`).
    """
    gait = walked_gait(design, gait)
    provenance = Provenance.of(design, model_of(design, settings, gait))
    return (*c_sources(design, settings, gait),
            SourceFile("Makefile", makefile(provenance, CFLAGS)),
            SourceFile("README.md", readme(provenance, CFLAGS)),
            SourceFile(MODULE_NAME, generated_module(design, settings, gait)))


def inside(directory: Path, name: str) -> Path:
    """``directory / name``, checked to stay inside ``directory`` (symlinks resolved).

    Raises:
        ExportError: ``name`` is not a plain file name or its path leaves the folder.
    """
    if not name or Path(name).name != name or name in (".", ".."):
        raise ExportError(f"{name!r}: expected a plain file name inside {directory}")
    root = directory.resolve()
    target = (directory / name).resolve()
    if target.parent != root:
        raise ExportError(f"{directory / name}: resolves to {target}, outside {root}; "
                          "refusing to write there")
    return directory / name


def write_files(files: Sequence[SourceFile], directory: str | Path,
                command: str = "export") -> list[Path]:
    """Write ``files`` into ``directory`` (created if needed); return their paths.

    Every target is checked first, so nothing is written when one is refused. ``command``
    owns the files in the folder's manifest: another command's files there are kept.

    Raises:
        ExportError: A path would leave the folder.
        QuadcrawlError: A file exists that quadcrawl did not generate.
    """
    folder = check_folder(directory)  # empty, a file, under a file, too long, read-only
    for f in files:
        inside(folder, f.name)
    stale = _stale_library(folder, files)
    paths = write_outputs(folder, {f.name: f.text for f in files}, command)
    if stale is not None:
        stale.unlink(missing_ok=True)
    return paths


def _stale_library(folder: Path, files: Sequence[SourceFile]) -> Path | None:
    """The compiled library in ``folder`` that ``files`` would make stale, if any.

    A library is stale when a C source or header it was built from changes. It is removed
    after the new sources are written (an export folder never pairs one robot's library
    with another's sources); the user's own library in the way is refused before anything
    is written.

    Raises:
        ExportError: A library quadcrawl did not build would no longer match the sources.
    """
    library = folder / LIBRARY_NAME
    if not library.exists():
        return None
    changed = [f.name for f in files if f.name.endswith((".c", ".h"))
               and not _same_text(folder / f.name, f.text)]
    if not changed:
        return None
    if not is_generated(library):
        raise ExportError(f"{library}: a library quadcrawl did not build, which would not "
                          f"match the new sources ({', '.join(changed[:3])} change); move it "
                          "away or export into another folder")
    return library


def _same_text(path: Path, text: str) -> bool:
    try:
        return path.read_bytes() == text.encode("utf-8")
    except OSError:
        return False


def build_library(directory: str | Path, compiler: str | None = None) -> Path:
    """Compile the generated C in ``directory`` into ``directory/libquadcrawl.so``.

    Raises:
        ExportError: No compiler, a source is missing, or compilation failed.
    """
    folder = Path(directory)
    sources = [inside(folder, name) for name in C_SOURCES]
    missing = [str(s) for s in sources if not s.is_file()]
    if missing:
        raise ExportError(f"cannot compile: missing {', '.join(missing)} (run quadcrawl "
                          "export first)")
    output = inside(folder, LIBRARY_NAME)
    check_writable([output], verb="built")
    scratch = Path(tempfile.mkdtemp(prefix=f".{LIBRARY_NAME}.", dir=folder))  # unpredictable
    try:
        compile_shared(sources, scratch / LIBRARY_NAME, compiler)
        return _install(scratch / LIBRARY_NAME, output)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def write_compiled(files: Sequence[SourceFile], directory: str | Path,
                   compiler: str | None = None) -> list[Path]:
    """:func:`write_files`, and the library built from ``files``: both, or nothing.

    The C is compiled first, in a private scratch folder, so that a compiler that is
    missing or fails leaves ``directory`` as it was (created or not); then the files are
    written and the library is moved in beside them.

    Raises:
        ExportError: No compiler, compilation failed, or a path is refused (as
            :func:`write_files` and :func:`build_library`).
    """
    folder = check_folder(directory)
    output = inside(folder, LIBRARY_NAME)
    check_writable([output], verb="built")
    scratch = Path(tempfile.mkdtemp(prefix="quadcrawl-export-"))
    try:
        for file in files:
            if file.name.endswith((".c", ".h")):
                (scratch / file.name).write_text(file.text, encoding="utf-8")
        compile_shared([scratch / name for name in C_SOURCES], scratch / LIBRARY_NAME,
                       compiler)
        paths = write_files(files, folder)
        staging = Path(tempfile.mkdtemp(prefix=f".{LIBRARY_NAME}.", dir=folder))
        try:
            shutil.copyfile(scratch / LIBRARY_NAME, staging / LIBRARY_NAME)
            return [*paths, _install(staging / LIBRARY_NAME, output)]
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _install(built: Path, output: Path) -> Path:
    """Move ``built`` (a file in ``output``'s folder) onto ``output`` and record it."""
    if output.is_symlink():
        raise ExportError(f"{output}: a symbolic link appeared; refusing to replace it")
    built.replace(output)
    return record(output, "export --compile")


# --- Function sets --------------------------------------------------------------------


class ControllerFunctions:
    """The exported functions, one sample per call.

    Attributes:
        backend: ``"c"``, ``"casadi"`` or ``"numpy"``.
    """

    backend = ""

    def leg_ik(self, p: ArrayLike) -> Array:
        """Cylinder lengths (up, dn, sw) [m] of a foot tip ``p`` [m] in the leg frame.

        Raises:
            WorkspaceError: ``p`` is outside the workspace (the code of the generated IK).
        """
        raise NotImplementedError

    def leg_fk(self, cy: ArrayLike) -> Array:
        """Foot tip [m] (leg frame) of cylinder lengths ``cy`` [m]."""
        raise NotImplementedError

    def leg_ik_jacobian(self, p: ArrayLike) -> Array:
        """``d cy / d p`` [m/m], shape (3, 3)."""
        raise NotImplementedError

    def leg_fk_jacobian(self, cy: ArrayLike) -> Array:
        """``d p / d cy`` [m/m], shape (3, 3)."""
        raise NotImplementedError

    def foot_plan(self, t: float) -> tuple[Array, Array, Array]:
        """Nominal feet at ``t`` [s]: position, velocity, acceleration, each (4, 3)."""
        raise NotImplementedError

    def fpfc_initial_state(self, t: float) -> Array:
        """Return the FPFC state at ``t`` [s], standing on nominal ground."""
        raise NotImplementedError

    def fpfc_step(self, state: ArrayLike, inputs: ArrayLike) -> tuple[Array, Array]:
        """One FPFC tick: ``(new_state, outputs)``."""
        raise NotImplementedError

    def fpfc_buffers(self) -> tuple[Array, Array, Array]:
        """The set's own state, input and output vectors, read and written by :meth:`fpfc_tick`.

        The arrays stay the same for the life of the set, so a control loop writes its
        inputs and reads its outputs in place, without a conversion per tick.
        """
        if not hasattr(self, "_tick_buffers"):
            self._tick_buffers = (np.zeros(N_STATE), np.zeros(N_INPUT), np.zeros(N_OUTPUT))
        return self._tick_buffers

    def fpfc_tick(self) -> None:
        """One FPFC tick on :meth:`fpfc_buffers`: the state is advanced in place."""
        state, inputs, outputs = self.fpfc_buffers()
        new, out = self.fpfc_step(state, inputs)
        state[:] = new
        outputs[:] = out


def _checked_ik(lengths: Array, code: int) -> Array:
    """The IK result, or :class:`WorkspaceError` for a nonzero code of the generated IK."""
    if code == 0:
        return lengths
    if not 1 <= code <= len(INVERSE_CONDITIONS):
        raise ExportError(f"quadcrawl_leg_ik returned {code}, not a workspace code")
    condition = INVERSE_CONDITIONS[code - 1]
    raise WorkspaceError(condition.name, math.nan, condition.unit,
                         detail=f"code {code} of the generated IK, which does not report by "
                                "how much")


def _vector(values: ArrayLike, size: int, what: str) -> Array:
    array = np.ascontiguousarray(values, dtype=float).reshape(-1)
    if array.shape != (size,):
        raise QuadcrawlError(f"{what}: expected {size} values, got shape {np.shape(values)}")
    return array


#: The exported functions' inputs and outputs: name -> (input sizes, output sizes); a
#: scalar has size 0.
_SIGNATURES: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "leg_ik": ((3,), (3, 0)), "leg_fk": ((3,), (3,)),
    "leg_ik_jacobian": ((3,), (9,)), "leg_fk_jacobian": ((3,), (9,)),
    "foot_plan": ((0,), (12, 12, 12)),
    "fpfc_initial_state": ((0,), (N_STATE,)),
    "fpfc_step": ((N_STATE, N_INPUT), (N_STATE, N_OUTPUT)),
}


@functools.lru_cache(maxsize=32)
def _loaded(copy: Path) -> ctypes.CDLL:
    return ctypes.CDLL(str(copy))


def _shared(path: Path) -> ctypes.CDLL:
    """One handle per process of a cache entry: its checked private copy (never the entry).

    Raises:
        ExportError: The entry is not what quadcrawl built (:func:`private_copy`).
    """
    return _loaded(private_copy(path))


class CompiledFunctions(ControllerFunctions):
    """The compiled shared library, called through ctypes.

    Each object owns its buffers (arguments, results and CasADi's work arrays) and calls
    CasADi's reentrant entry points, so objects of one library run side by side, in
    threads too; one object is for one caller at a time (one controller).

    Args:
        path: The library file.
        expected_digest: Design hash it must have been generated from, if given.
        keep: An object to keep alive as long as the library (its temporary folder).
        shared: The file never changes (a cache entry): load it once per process.
            Otherwise a private copy is loaded, since ``dlopen`` returns an already loaded
            library of the same path even when the file was rebuilt since.

    Attributes:
        path: The library file.
        digest: The design hash the library was generated from.
    """

    backend = "c"

    def __init__(self, path: str | Path, expected_digest: str | None = None,
                 keep: Any = None, shared: bool = False):
        self.path = Path(path)
        self._keep = keep
        try:
            if shared:
                self._lib = _shared(self.path)
            else:
                self._copy = tempfile.TemporaryDirectory(prefix="quadcrawl-lib-")
                private = Path(self._copy.name, self.path.name)
                shutil.copyfile(self.path, private)
                self._lib = ctypes.CDLL(str(private))
        except OSError as error:
            raise ExportError(f"{self.path}: cannot load the shared library: {error}") from error
        self._check(expected_digest)
        try:
            self._entries = {name: CasadiEntry(self._lib, CASADI_PREFIX + name,
                                               double_buffers(inputs), double_buffers(outputs))
                             for name, (inputs, outputs) in _SIGNATURES.items()}
        except AttributeError as error:
            raise ExportError(f"{self.path}: lacks an entry point ({error}); regenerate "
                              "it") from error
        step = self._entries["fpfc_step"]
        self._state, self._inputs = step.input_views
        self._new_state, self._outputs = step.output_views
        self._state_bytes = ctypes.sizeof(step.inputs[0])

    def _check(self, expected_digest: str | None) -> None:
        lib = self._lib
        lib.quadcrawl_layout.restype = ctypes.c_int
        lib.quadcrawl_design_hash.restype = ctypes.c_char_p
        lib.quadcrawl_design_hash.argtypes = []
        sizes = [ctypes.c_int() for _ in range(3)]
        lib.quadcrawl_layout(*(ctypes.byref(s) for s in sizes))
        found = tuple(s.value for s in sizes)
        if found != (N_STATE, N_INPUT, N_OUTPUT):
            raise ExportError(f"{self.path}: state/input/output sizes {found} differ from this "
                              f"quadcrawl's {(N_STATE, N_INPUT, N_OUTPUT)}; regenerate it")
        self.digest = lib.quadcrawl_design_hash().decode("ascii")
        if expected_digest is not None and self.digest != expected_digest:
            raise ExportError(f"{self.path}: generated from design {self.digest}, expected "
                              f"{expected_digest}; regenerate it")

    def _eval(self, name: str, *values: Any) -> list[Array]:
        entry = self._entries[name]
        for view, value in zip(entry.input_views, values, strict=True):
            view[:] = value
        entry()
        return [v.copy() for v in entry.output_views]

    def _three(self, name: str, values: ArrayLike) -> Array:
        return self._eval(name, _vector(values, 3, name))[0]

    def leg_ik(self, p: ArrayLike) -> Array:  # noqa: D102
        lengths, code = self._eval("leg_ik", _vector(p, 3, "leg_ik"))
        return _checked_ik(lengths, int(code[0]))

    def leg_fk(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self._three("leg_fk", cy)

    def leg_ik_jacobian(self, p: ArrayLike) -> Array:  # noqa: D102
        return self._three("leg_ik_jacobian", p).reshape(3, 3)

    def leg_fk_jacobian(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self._three("leg_fk_jacobian", cy).reshape(3, 3)

    def foot_plan(self, t: float) -> tuple[Array, Array, Array]:  # noqa: D102
        return tuple(r.reshape(4, 3)  # type: ignore[return-value]
                     for r in self._eval("foot_plan", float(t)))

    def fpfc_initial_state(self, t: float) -> Array:  # noqa: D102
        return self._eval("fpfc_initial_state", float(t))[0]

    def fpfc_step(self, state: ArrayLike, inputs: ArrayLike) -> tuple[Array, Array]:  # noqa: D102
        new, out = self._eval("fpfc_step", state, inputs)
        return new, out

    def fpfc_buffers(self) -> tuple[Array, Array, Array]:  # noqa: D102
        return self._state, self._inputs, self._outputs

    def fpfc_tick(self) -> None:  # noqa: D102
        step = self._entries["fpfc_step"]
        step()
        ctypes.memmove(step.inputs[0], step.outputs[0], self._state_bytes)


class CasadiFunctions(ControllerFunctions):
    """The in-process CasADi functions (the fallback without a C compiler)."""

    backend = "casadi"

    def __init__(self, model: FpfcModel):
        self._functions = exported_functions(model)

    def _eval(self, name: str, *args: Any) -> list[Array]:
        results = self._functions[name](*args)
        if isinstance(results, casadi.DM):
            results = [results]
        return [np.asarray(r, dtype=float).reshape(-1) for r in results]

    def leg_ik(self, p: ArrayLike) -> Array:  # noqa: D102
        lengths, code = self._eval("leg_ik", _vector(p, 3, "leg_ik"))
        return _checked_ik(lengths, int(code[0]))

    def leg_fk(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self._eval("leg_fk", _vector(cy, 3, "leg_fk"))[0]

    def leg_ik_jacobian(self, p: ArrayLike) -> Array:  # noqa: D102
        return self._eval("leg_ik_jacobian", _vector(p, 3, "leg_ik_jacobian"))[0].reshape(3, 3)

    def leg_fk_jacobian(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self._eval("leg_fk_jacobian",
                          _vector(cy, 3, "leg_fk_jacobian"))[0].reshape(3, 3)

    def foot_plan(self, t: float) -> tuple[Array, Array, Array]:  # noqa: D102
        return tuple(r.reshape(4, 3)  # type: ignore[return-value]
                     for r in self._eval("foot_plan", float(t)))

    def fpfc_initial_state(self, t: float) -> Array:  # noqa: D102
        return self._eval("fpfc_initial_state", float(t))[0]

    def fpfc_step(self, state: ArrayLike, inputs: ArrayLike) -> tuple[Array, Array]:  # noqa: D102
        new, out = self._eval("fpfc_step", _vector(state, N_STATE, "state"),
                              _vector(inputs, N_INPUT, "inputs"))
        return new, out


class ModuleFunctions(ControllerFunctions):
    """The generated NumPy module, one sample per call (it also takes batches directly)."""

    backend = "numpy"

    def __init__(self, module: ModuleType):
        self.module = module

    def leg_ik(self, p: ArrayLike) -> Array:  # noqa: D102
        lengths, code = self.module.leg_ik_checked(p)
        return _checked_ik(np.asarray(lengths, dtype=float), int(np.max(code)))

    def leg_fk(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self.module.leg_fk(cy)

    def leg_ik_jacobian(self, p: ArrayLike) -> Array:  # noqa: D102
        return self.module.leg_ik_jacobian(p)

    def leg_fk_jacobian(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self.module.leg_fk_jacobian(cy)

    def foot_plan(self, t: float) -> tuple[Array, Array, Array]:  # noqa: D102
        return self.module.foot_plan(t)

    def fpfc_initial_state(self, t: float) -> Array:  # noqa: D102
        return self.module.fpfc_initial_state(t)

    def fpfc_step(self, state: ArrayLike, inputs: ArrayLike) -> tuple[Array, Array]:  # noqa: D102
        return self.module.fpfc_step(state, inputs)


def load_library(path: str | Path, expected_digest: str | None = None) -> CompiledFunctions:
    """Load a compiled ``libquadcrawl.so`` (checking its layout and, if given, its design).

    Raises:
        ExportError: It cannot be loaded or does not match.
    """
    return CompiledFunctions(path, expected_digest)


def load_python_module(path: str | Path) -> ModuleFunctions:
    """Load a generated ``quadcrawl_generated.py`` as a function set."""
    return ModuleFunctions(load_module(path))


def load_functions(design: Design, directory: str | Path | None = None,
                   settings: FpfcSettings | None = None, compiler: str | None = None,
                   gait: CrawlGait | None = None) -> ControllerFunctions:
    """Generate, compile and load the controller of ``design``.

    Args:
        design: The robot.
        directory: Where to write and build; ``None``: the cache of compiled libraries
            (:mod:`quadcrawl.export.cache`), so each design compiles once per machine.
        settings: FPFC settings (default :class:`FpfcSettings`).
        compiler: C compiler to use (default: ``$CC``, ``cc``, ``gcc``, ``clang``).
        gait: The nominal gait (default: the one the design walks, :func:`walked_gait`).

    Returns:
        The compiled library, or, when no C compiler is found, the CasADi functions
        (with a :class:`~quadcrawl.export.compiler.CompilerNotFoundWarning`); a new
        object with its own buffers at every call.

    Raises:
        ExportError: Generation or compilation failed.
    """
    gait = walked_gait(design, gait)
    if not compiler_found("the FPFC", compiler):
        return CasadiFunctions(model_of(design, settings, gait))
    digest = design_digest(design)
    if directory is None:
        model = model_of(design, settings, gait)
        key = cache_key("controller", f"{digest}\n{model.settings!r}\n{model.gait.digest()}",
                        compiler)
        path = cached_library(key, LIBRARY_NAME, lambda: c_sources(design, settings, gait),
                              compiler)
        return CompiledFunctions(path, digest, shared=True)
    write_files(c_sources(design, settings, gait), directory)
    return CompiledFunctions(build_library(directory, compiler), digest)
