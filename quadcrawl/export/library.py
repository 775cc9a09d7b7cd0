"""The export on disk and loaded back: files, compilation, ctypes, and the fallbacks.

* :func:`export_files` is every generated file of a design; :func:`write_files` writes
  them into a folder, never outside it and never over a file quadcrawl did not write.
* :func:`build_library` compiles the C in that folder; :func:`load_library` loads the
  shared library with ctypes as a :class:`CompiledFunctions`.
* :func:`load_functions` does all of it and, when no C compiler is found, warns
  (:class:`~quadcrawl.export.compiler.CompilerNotFoundWarning`) and returns the
  in-process CasADi functions (:class:`CasadiFunctions`) with the same interface.

Every function set evaluates one sample per call (the control-loop use); the NumPy
reference and the generated NumPy module are the batch paths.
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import tempfile
import warnings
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
from quadcrawl.export.codegen import (
    C_SOURCES,
    LIBRARY_NAME,
    Provenance,
    SourceFile,
    c_sources,
    design_digest,
    exported_functions,
    makefile,
    model_of,
    readme,
)
from quadcrawl.export.compiler import CFLAGS, CompilerNotFoundWarning, compile_shared, find_compiler
from quadcrawl.export.python_module import MODULE_NAME, generated_module, load_module
from quadcrawl.kinematics.equations import INVERSE_CONDITIONS
from quadcrawl.output import check_writable, write_generated
from quadcrawl.trajectory.gait import CrawlGait

Array = NDArray[np.float64]
N_STATE, N_INPUT, N_OUTPUT = len(STATE_NAMES), len(INPUT_NAMES), len(OUTPUT_NAMES)


def export_files(design: Design, settings: FpfcSettings | None = None,
                 gait: CrawlGait | None = None) -> tuple[SourceFile, ...]:
    """Return every file of ``quadcrawl export``: C, headers, Makefile, README, NumPy module.

    Args:
        design: The robot.
        settings: FPFC settings (default :class:`FpfcSettings`).
        gait: The nominal gait (default: the design's; pass one with a body sway).
    """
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


def write_files(files: Sequence[SourceFile], directory: str | Path) -> list[Path]:
    """Write ``files`` into ``directory`` (created if needed); return their paths.

    Every target is checked first, so nothing is written when one is refused.

    Raises:
        ExportError: A path would leave the folder.
        QuadcrawlError: A file exists that quadcrawl did not generate.
    """
    folder = Path(directory)
    if folder.exists() and not folder.is_dir():
        raise ExportError(f"{folder}: exists and is not a directory")
    folder.mkdir(parents=True, exist_ok=True)
    targets = [inside(folder, f.name) for f in files]
    check_writable(targets)
    return [write_generated(target, f.text) for target, f in zip(targets, files, strict=True)]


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
    check_writable([output], anywhere=True, verb="built")
    partial = folder / f".{LIBRARY_NAME}.tmp{os.getpid()}"
    try:
        compile_shared(sources, partial, compiler)
        partial.replace(output)
    finally:
        partial.unlink(missing_ok=True)
    return output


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


def _checked_ik(lengths: Array, code: int) -> Array:
    """The IK result, or :class:`WorkspaceError` for a nonzero code of the generated IK."""
    if code == 0:
        return lengths
    if not 1 <= code <= len(INVERSE_CONDITIONS):
        raise ExportError(f"quadcrawl_leg_ik returned {code}, not a workspace code")
    condition = INVERSE_CONDITIONS[code - 1]
    raise WorkspaceError(condition.name, math.inf, condition.unit,
                         detail=f"code {code} of the generated IK, which does not report by "
                                "how much")


def _vector(values: ArrayLike, size: int, what: str) -> Array:
    array = np.ascontiguousarray(values, dtype=float).reshape(-1)
    if array.shape != (size,):
        raise QuadcrawlError(f"{what}: expected {size} values, got shape {np.shape(values)}")
    return array


_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


class CompiledFunctions(ControllerFunctions):
    """The compiled shared library, called through ctypes.

    Args:
        path: The library file.
        expected_digest: Design hash it must have been generated from, if given.
        keep: An object to keep alive as long as the library (its temporary folder).

    Attributes:
        path: The library file.
        digest: The design hash the library was generated from.
    """

    backend = "c"

    def __init__(self, path: str | Path, expected_digest: str | None = None,
                 keep: Any = None):
        self.path = Path(path)
        # dlopen returns an already loaded library of the same path even when the file was
        # rebuilt since; a private copy per load avoids a stale handle.
        self._copy = tempfile.TemporaryDirectory(prefix="quadcrawl-lib-")
        self._keep = keep
        private = Path(self._copy.name, self.path.name)
        try:
            shutil.copyfile(self.path, private)
            self._lib = ctypes.CDLL(str(private))
        except OSError as error:
            raise ExportError(f"{self.path}: cannot load the shared library: {error}") from error
        self._declare()
        sizes = [ctypes.c_int() for _ in range(3)]
        self._lib.quadcrawl_layout(*(ctypes.byref(s) for s in sizes))
        found = tuple(s.value for s in sizes)
        if found != (N_STATE, N_INPUT, N_OUTPUT):
            raise ExportError(f"{self.path}: state/input/output sizes {found} differ from this "
                              f"quadcrawl's {(N_STATE, N_INPUT, N_OUTPUT)}; regenerate it")
        self.digest = self._lib.quadcrawl_design_hash().decode("ascii")
        if expected_digest is not None and self.digest != expected_digest:
            raise ExportError(f"{self.path}: generated from design {self.digest}, expected "
                              f"{expected_digest}; regenerate it")
        self._buffers = {name: (ctypes.c_double * size)() for name, size in (
            ("p", 3), ("q", 3), ("jac", 9), ("pp", 12), ("pv", 12), ("pa", 12),
            ("x", N_STATE), ("u", N_INPUT), ("nx", N_STATE), ("y", N_OUTPUT))}
        self._views = {name: np.frombuffer(b, dtype=np.float64)
                       for name, b in self._buffers.items()}

    def _declare(self) -> None:
        lib = self._lib
        for name, count in (("leg_ik", 2), ("leg_fk", 2), ("leg_ik_jacobian", 2),
                            ("leg_fk_jacobian", 2), ("fpfc_step", 4)):
            function = getattr(lib, f"quadcrawl_{name}")
            function.argtypes = [_DOUBLE_P] * count
            function.restype = ctypes.c_int
        lib.quadcrawl_foot_plan.argtypes = [ctypes.c_double] + [_DOUBLE_P] * 3
        lib.quadcrawl_foot_plan.restype = ctypes.c_int
        lib.quadcrawl_fpfc_initial_state.argtypes = [ctypes.c_double, _DOUBLE_P]
        lib.quadcrawl_fpfc_initial_state.restype = ctypes.c_int
        lib.quadcrawl_layout.restype = ctypes.c_int
        lib.quadcrawl_design_hash.restype = ctypes.c_char_p
        lib.quadcrawl_design_hash.argtypes = []

    def _call(self, name: str, *buffers: Any) -> None:
        status = getattr(self._lib, f"quadcrawl_{name}")(*buffers)
        if status != 0:
            raise ExportError(f"quadcrawl_{name} returned {status}")

    def _three(self, name: str, values: ArrayLike, out: str) -> Array:
        self._views["p"][:] = _vector(values, 3, name)
        self._call(name, self._buffers["p"], self._buffers[out])
        return self._views[out].copy()

    def leg_ik(self, p: ArrayLike) -> Array:  # noqa: D102
        self._views["p"][:] = _vector(p, 3, "leg_ik")
        code = self._lib.quadcrawl_leg_ik(self._buffers["p"], self._buffers["q"])
        return _checked_ik(self._views["q"].copy(), int(code))

    def leg_fk(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self._three("leg_fk", cy, "q")

    def leg_ik_jacobian(self, p: ArrayLike) -> Array:  # noqa: D102
        return self._three("leg_ik_jacobian", p, "jac").reshape(3, 3)

    def leg_fk_jacobian(self, cy: ArrayLike) -> Array:  # noqa: D102
        return self._three("leg_fk_jacobian", cy, "jac").reshape(3, 3)

    def foot_plan(self, t: float) -> tuple[Array, Array, Array]:  # noqa: D102
        b = self._buffers
        self._call("foot_plan", float(t), b["pp"], b["pv"], b["pa"])
        return tuple(self._views[k].copy().reshape(4, 3)  # type: ignore[return-value]
                     for k in ("pp", "pv", "pa"))

    def fpfc_initial_state(self, t: float) -> Array:  # noqa: D102
        self._call("fpfc_initial_state", float(t), self._buffers["x"])
        return self._views["x"].copy()

    def fpfc_step(self, state: ArrayLike, inputs: ArrayLike) -> tuple[Array, Array]:  # noqa: D102
        v, b = self._views, self._buffers
        v["x"][:] = state
        v["u"][:] = inputs
        self._lib.quadcrawl_fpfc_step(b["x"], b["u"], b["nx"], b["y"])
        return v["nx"].copy(), v["y"].copy()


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
        directory: Where to write and build; ``None``: a temporary folder kept for the
            life of the returned object.
        settings: FPFC settings (default :class:`FpfcSettings`).
        compiler: C compiler to use (default: ``$CC``, ``cc``, ``gcc``, ``clang``).
        gait: The nominal gait (default: the design's; pass one with a body sway).

    Returns:
        The compiled library, or, when no C compiler is found, the CasADi functions
        (with a :class:`CompilerNotFoundWarning`).

    Raises:
        ExportError: Generation or compilation failed.
    """
    if find_compiler(compiler) is None:
        warnings.warn(CompilerNotFoundWarning(
            "no C compiler found (tried $CC, cc, gcc, clang): the FPFC runs as the "
            "in-process CasADi function instead of compiled C (same results, slower); "
            "install a C compiler to use the generated code"), stacklevel=2)
        return CasadiFunctions(model_of(design, settings, gait))
    keep = None
    if directory is None:
        keep = tempfile.TemporaryDirectory(prefix="quadcrawl-export-")
        directory = keep.name
    write_files(c_sources(design, settings, gait), directory)
    return CompiledFunctions(build_library(directory, compiler), design_digest(design), keep)
