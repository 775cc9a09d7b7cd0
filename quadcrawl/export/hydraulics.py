"""The hydraulic circuit's tick as generated C: twelve cylinders and the supply, sub-stepped.

:func:`casadi_function` builds ``hydraulic_step`` from
:func:`quadcrawl.hydraulics.circuit.circuit_step` evaluated on CasADi symbols (the same
equations as the NumPy reference), the sub-steps unrolled. :func:`c_source` is its C, in a
file and library of its own (``quadcrawl_hydraulics.c``, ``libquadcrawl_hydraulics.so``), so
the exported controller is untouched. :func:`hydraulic_functions` returns it compiled (once
per circuit and machine, the cache of :mod:`quadcrawl.export.cache`) on preallocated
buffers, or as the CasADi function without a C compiler.

Inputs ``state`` (3n + 1), ``commands``, ``positions``, ``speeds`` (n each); outputs
``next_state`` (3n + 1), ``forces`` (n) and ``means`` (the tick means of
:data:`~quadcrawl.hydraulics.circuit.MEANS`).
"""

from __future__ import annotations

import ctypes
import warnings
from pathlib import Path

import casadi
import numpy as np

from quadcrawl.errors import ExportError
from quadcrawl.export.cache import cache_key, cached_library, private_copy
from quadcrawl.export.casadi_c import CasadiEntry, generate_c
from quadcrawl.export.codegen import SourceFile
from quadcrawl.export.compiler import CompilerNotFoundWarning, find_compiler
from quadcrawl.hydraulics.circuit import MEANS, SUBSTEPS, Circuit, circuit_step
from quadcrawl.mathbackend.backend import CASADI
from quadcrawl.output import MARKER

#: The control tick the generated step advances [s] (the loop's 1 kHz).
TICK = 1e-3
#: Name of the C function and of its library.
FUNCTION = "hydraulic_step"
LIBRARY = "libquadcrawl_hydraulics.so"


def io_sizes(circuit: Circuit) -> tuple[tuple[tuple[str, int], ...], tuple[tuple[str, int], ...]]:
    """``(inputs, outputs)`` of ``hydraulic_step``: (name, size) each."""
    n = circuit.size
    return ((("state", circuit.state_size), ("commands", n), ("positions", n), ("speeds", n)),
            (("next_state", circuit.state_size), ("forces", n), ("means", len(MEANS))))


def casadi_function(circuit: Circuit, tick: float = TICK,
                    substeps: int = SUBSTEPS) -> casadi.Function:
    """``hydraulic_step`` as a CasADi SX function (see the module docstring)."""
    inputs, outputs = io_sizes(circuit)
    symbols = [casadi.SX.sym(name, size) for name, size in inputs]
    args = [[s[k] for k in range(s.shape[0])] for s in symbols]
    out = circuit_step(CASADI, circuit, *args, tick, substeps)
    results = [out["state"], out["forces"], [out[name] for name in MEANS]]
    return casadi.Function(FUNCTION, symbols,
                           [casadi.densify(casadi.vertcat(*r)) for r in results],
                           [n for n, _ in inputs], [n for n, _ in outputs])


#: CasADi's C99 bodies of its ``fmax``/``fmin`` helpers and the branch-free selections that
#: replace them: libm's ``fmax`` is a call at -O2 (it must order NaNs), the selection one
#: ``maxsd``. Equal for every number; the second argument is always a constant here, so a
#: NaN first argument still gives the constant, as ``fmax`` does.
_MIN_MAX = (("  return fmax(x, y);", "  return x>y ? x : y;"),
            ("  return fmin(x, y);", "  return x<y ? x : y;"))


def c_source(circuit: Circuit, tick: float = TICK, substeps: int = SUBSTEPS) -> str:
    """C99 of ``hydraulic_step`` (CasADi's generator), with quadcrawl's marker."""
    code, _ = generate_c("quadcrawl_hydraulics", [casadi_function(circuit, tick, substeps)])
    for call, selection in _MIN_MAX:
        code = code.replace(call, selection)
    header = (f"/* {MARKER} (quadcrawl simulate): hydraulic circuit of the simulation loop, "
              f"{circuit.size} cylinders and the supply, {substeps} sub-steps of a "
              f"{tick:g} s tick; do not edit. */\n")
    return header + code


def compiled_library(circuit: Circuit, tick: float = TICK, substeps: int = SUBSTEPS) -> Path:
    """The compiled library of ``circuit``, from the cache of compiled libraries."""
    key = cache_key("hydraulics", f"{circuit!r} {tick!r} {substeps}")
    return cached_library(key, LIBRARY,
                          lambda: [SourceFile("quadcrawl_hydraulics.c",
                                              c_source(circuit, tick, substeps))])


class HydraulicFunctions:
    """``hydraulic_step`` on preallocated buffers, one tick per :meth:`step`.

    Write :attr:`inputs` (NumPy views by name), call :meth:`step`, read :attr:`outputs`
    (``next_state``, ``forces``, ``means``). Nothing is allocated per call.

    Attributes:
        backend: ``"c"`` (compiled) or ``"casadi"`` (the fallback).
    """

    backend = ""

    def __init__(self, circuit: Circuit):
        inputs, outputs = io_sizes(circuit)
        self._io = (inputs, outputs)
        self._arrays = {n: (ctypes.c_double * s)() for n, s in (*inputs, *outputs)}
        views = {n: np.frombuffer(a, dtype=np.float64) for n, a in self._arrays.items()}
        self.inputs = {n: views[n] for n, _ in inputs}
        self.outputs = {n: views[n] for n, _ in outputs}

    def step(self) -> None:
        """Advance one tick from :attr:`inputs` into :attr:`outputs`."""
        raise NotImplementedError


class _CompiledHydraulics(HydraulicFunctions):
    backend = "c"

    def __init__(self, circuit: Circuit, library: Path):
        super().__init__(circuit)
        try:
            self._lib = ctypes.CDLL(str(private_copy(library)))
        except OSError as error:
            raise ExportError(f"{library}: cannot load the hydraulic library: {error}") from error
        inputs, outputs = self._io
        self._entry = CasadiEntry(self._lib, FUNCTION, [self._arrays[n] for n, _ in inputs],
                                  [self._arrays[n] for n, _ in outputs])

    def step(self) -> None:
        self._entry()


class _CasadiHydraulics(HydraulicFunctions):
    backend = "casadi"

    def __init__(self, circuit: Circuit, tick: float, substeps: int):
        super().__init__(circuit)
        self._function = casadi_function(circuit, tick, substeps)

    def step(self) -> None:
        inputs, outputs = self._io
        results = self._function(*(self.inputs[n] for n, _ in inputs))
        for (n, _), value in zip(outputs, results, strict=True):
            self.outputs[n][:] = np.asarray(value, dtype=float).ravel()


def hydraulic_functions(circuit: Circuit, compiled: bool = True, tick: float = TICK,
                        substeps: int = SUBSTEPS) -> HydraulicFunctions:
    """Return ``hydraulic_step`` of ``circuit``: compiled C, or CasADi without a compiler.

    Args:
        circuit: The cylinders and the supply.
        compiled: Use the compiled C (``False``: the CasADi function, e.g. for tests).
        tick: The tick one call advances [s].
        substeps: Sub-steps per tick.

    Raises:
        ExportError: Generation or compilation failed.
    """
    if compiled and find_compiler() is None:
        warnings.warn(CompilerNotFoundWarning(
            "no C compiler found: the hydraulic circuit runs as a CasADi function (slower)"),
            stacklevel=2)
        compiled = False
    if not compiled:
        return _CasadiHydraulics(circuit, tick, substeps)
    return _CompiledHydraulics(circuit, compiled_library(circuit, tick, substeps))
