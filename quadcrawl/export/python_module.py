"""A generated, dependency-free NumPy module of the exported functions.

CasADi generates C, not NumPy. This module walks the SX algorithm of each exported
function (the instruction list the C is printed from: one elementary operation per
instruction, in the same order) and prints it as NumPy statements, so the generated
module computes the same operations as the generated C and needs only NumPy. Every
function is vectorised: arguments of shape ``(..., n)`` give results of shape
``(..., m)``.
"""

from __future__ import annotations

import importlib.util
import math
import re
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

import casadi

from quadcrawl.control.fpfc import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, FpfcSettings
from quadcrawl.design.design import Design
from quadcrawl.errors import ExportError
from quadcrawl.export.codegen import (
    ExportedGeometry,
    Provenance,
    exported_functions,
    exported_geometries,
    hash_comment,
    model_of,
)
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics.equations import INVERSE_CONDITIONS

#: File name of the generated module.
MODULE_NAME = "quadcrawl_generated.py"

_UNARY: dict[int, str] = {
    casadi.OP_ASSIGN: "{0}",
    casadi.OP_NEG: "-{0}",
    casadi.OP_EXP: "np.exp({0})",
    casadi.OP_LOG: "np.log({0})",
    casadi.OP_SQRT: "np.sqrt({0})",
    casadi.OP_SQ: "{0} * {0}",
    casadi.OP_TWICE: "2.0 * {0}",
    casadi.OP_INV: "1.0 / {0}",
    casadi.OP_SIN: "np.sin({0})",
    casadi.OP_COS: "np.cos({0})",
    casadi.OP_TAN: "np.tan({0})",
    casadi.OP_ASIN: "np.arcsin({0})",
    casadi.OP_ACOS: "np.arccos({0})",
    casadi.OP_ATAN: "np.arctan({0})",
    casadi.OP_SINH: "np.sinh({0})",
    casadi.OP_COSH: "np.cosh({0})",
    casadi.OP_TANH: "np.tanh({0})",
    casadi.OP_FLOOR: "np.floor({0})",
    casadi.OP_CEIL: "np.ceil({0})",
    casadi.OP_FABS: "np.fabs({0})",
    casadi.OP_SIGN: "np.sign({0})",
    casadi.OP_NOT: "({0} == 0) * 1.0",
    casadi.OP_LOG1P: "np.log1p({0})",
    casadi.OP_EXPM1: "np.expm1({0})",
}
_BINARY: dict[int, str] = {
    casadi.OP_ADD: "{0} + {1}",
    casadi.OP_SUB: "{0} - {1}",
    casadi.OP_MUL: "{0} * {1}",
    casadi.OP_DIV: "{0} / {1}",
    casadi.OP_POW: "np.power({0}, {1})",
    casadi.OP_CONSTPOW: "np.power({0}, {1})",
    casadi.OP_LT: "({0} < {1}) * 1.0",
    casadi.OP_LE: "({0} <= {1}) * 1.0",
    casadi.OP_EQ: "({0} == {1}) * 1.0",
    casadi.OP_NE: "({0} != {1}) * 1.0",
    casadi.OP_AND: "(({0} != 0) & ({1} != 0)) * 1.0",
    casadi.OP_OR: "(({0} != 0) | ({1} != 0)) * 1.0",
    casadi.OP_IF_ELSE_ZERO: "np.where({0} != 0, {1}, 0.0)",
    casadi.OP_FMIN: "np.fmin({0}, {1})",
    casadi.OP_FMAX: "np.fmax({0}, {1})",
    casadi.OP_FMOD: "np.fmod({0}, {1})",
    casadi.OP_ATAN2: "np.arctan2({0}, {1})",
    casadi.OP_COPYSIGN: "np.copysign({0}, {1})",
    casadi.OP_HYPOT: "np.hypot({0}, {1})",
}
_OP_NAMES = {getattr(casadi, n): n for n in dir(casadi) if n.startswith("OP_")}


def _constant(value: float) -> str:
    if math.isnan(value):
        return "np.float64(np.nan)"
    if math.isinf(value):
        return "np.float64(np.inf)" if value > 0 else "np.float64(-np.inf)"
    return f"np.float64({value!r})"


def function_body(function: casadi.Function) -> list[str]:
    """NumPy statements of an SX function's algorithm, one per instruction.

    Inputs are read from ``arg<i>[..., nz]`` and outputs written to ``res<i>[..., nz]``;
    work variables are ``w<k>`` (CasADi's work slots).

    Raises:
        ExportError: The function is not an SX function or uses an operation with no
            NumPy counterpart here.
    """
    if not function.is_a("SXFunction"):
        raise ExportError(f"{function.name()}: only SX functions can be printed as NumPy")
    lines = []
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        inputs = function.instruction_input(k)
        outputs = function.instruction_output(k)
        if op == casadi.OP_CONST:
            lines.append(f"w{outputs[0]} = {_constant(function.instruction_constant(k))}")
        elif op == casadi.OP_INPUT:
            lines.append(f"w{outputs[0]} = arg{inputs[0]}[..., {inputs[1]}]")
        elif op == casadi.OP_OUTPUT:
            lines.append(f"res{outputs[0]}[..., {outputs[1]}] = w{inputs[0]}")
        elif op in _UNARY:
            lines.append(f"w{outputs[0]} = " + _UNARY[op].format(f"w{inputs[0]}"))
        elif op in _BINARY:
            lines.append(f"w{outputs[0]} = " + _BINARY[op].format(f"w{inputs[0]}",
                                                                  f"w{inputs[1]}"))
        else:
            raise ExportError(f"{function.name()}: CasADi operation "
                              f"{_OP_NAMES.get(op, op)} has no NumPy form in quadcrawl")
    return lines


def function_source(function: casadi.Function, name: str, doc: str) -> str:
    """Print a private vectorised Python function ``_<name>(*args) -> tuple of arrays``."""
    sizes_in = [function.nnz_in(i) for i in range(function.n_in())]
    sizes_out = [function.nnz_out(i) for i in range(function.n_out())]
    for i in range(function.n_out()):
        if function.nnz_out(i) != function.numel_out(i):
            raise ExportError(f"{function.name()}: output {i} is sparse; densify it first")
    args = ", ".join(f"x{i}" for i in range(len(sizes_in)))
    lines = [f"def _{name}({args}):", f'    """{doc}"""']
    for i, size in enumerate(sizes_in):
        lines.append(f"    arg{i} = _vector(x{i}, {size}, {function.name_in(i)!r})")
    batch = ", ".join(f"arg{i}.shape[:-1]" for i in range(len(sizes_in)))
    lines.append(f"    shape = np.broadcast_shapes({batch})")
    for i, size in enumerate(sizes_out):
        lines.append(f"    res{i} = np.empty(shape + ({size},))")
    lines.append("    with np.errstate(all='ignore'):")
    lines += [f"        {line}" for line in function_body(function)]
    results = ", ".join(f"res{i}" for i in range(len(sizes_out)))
    lines.append(f"    return ({results},)")
    return "\n".join(lines) + "\n"


_PRELUDE = '''\
import numpy as np


def _vector(value, size, name):
    array = np.asarray(value, dtype=np.float64)
    if array.shape[-1:] != (size,):
        raise ValueError(f"{name}: expected shape (..., {size}), got {array.shape}")
    return array
'''


def module_source(header: str, docstring: str, functions: Sequence[tuple[str, casadi.Function,
                                                                          str]],
                  extra: str = "") -> str:
    """Print a whole module: header comment, docstring, prelude, functions, ``extra`` code.

    Args:
        header: Comment lines (``# ...``) placed first (they carry the marker).
        docstring: The module docstring.
        functions: ``(name, CasADi function, one-line doc)`` for each private ``_name``.
        extra: Public wrappers and constants appended at the end.
    """
    parts = [header, f'"""{docstring}"""', "", _PRELUDE]
    for name, function, doc in functions:
        parts += ["", function_source(function, name, doc)]
    if extra:
        parts += ["", extra]
    return "\n".join(parts).rstrip() + "\n"


def load_module(path: str | Path, name: str = "quadcrawl_generated") -> ModuleType:
    """Import a generated module from its file (without touching ``sys.path``).

    Raises:
        ExportError: The file cannot be imported.
    """
    spec = importlib.util.spec_from_file_location(name, str(path))
    if spec is None or spec.loader is None:
        raise ExportError(f"{path}: cannot be imported as a Python module")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as error:  # a generated module that does not import is our bug
        raise ExportError(f"{path}: importing the generated module failed: {error}") from error
    return module


_DOCS: dict[str, str] = {
    "leg_ik": "Leg IK (eqs 1-14): foot tip p [m] (leg frame) -> cylinders (up, dn, sw) [m], "
              "code.",
    "leg_fk": "Leg FK (eqs 15-25): cylinders (up, dn, sw) [m] -> foot tip p [m] (leg frame).",
    "leg_ik_jacobian": "d cy / d p [m/m], 9 entries row-major.",
    "leg_fk_jacobian": "d p / d cy [m/m], 9 entries row-major.",
    "foot_plan": "Nominal feet at t [s]: p [m], v [m/s], a [m/s^2], body frame, 12 each.",
    "fpfc_initial_state": "FPFC state at t [s], standing on nominal ground.",
    "fpfc_step": "One FPFC tick: (state, inputs) -> (new_state, outputs).",
}

_PUBLIC = '''\
STATE_NAMES = {state!r}
INPUT_NAMES = {inputs!r}
OUTPUT_NAMES = {outputs!r}
DESIGN_HASH = {digest!r}
IK_CONDITIONS = {conditions!r}


def leg_ik(p):
    """Cylinder lengths (up, dn, sw) [m], shape (..., 3), of foot tips p [m], shape (..., 3).

    p is in the paper's leg frame (origin at the hip, x forward, y right, z toward the
    ground). Outside the workspace the result is NaN (leg_ik_checked gives the codes).
    """
    return _leg_ik(p)[0]


def leg_ik_checked(p):
    """(cy, code): leg_ik and its code, shape (..., 1): 0 inside the workspace, else the
    1-based index of the first failed condition of IK_CONDITIONS (cy is then NaN)."""
    return _leg_ik(p)


def leg_fk(cy):
    """Foot tips [m] (leg frame), shape (..., 3), of cylinder lengths cy [m], (..., 3)."""
    return _leg_fk(cy)[0]


def leg_ik_jacobian(p):
    """d cy / d p [m/m], shape (..., 3, 3), at foot tips p [m], shape (..., 3)."""
    jac = _leg_ik_jacobian(p)[0]
    return jac.reshape(jac.shape[:-1] + (3, 3))


def leg_fk_jacobian(cy):
    """d p / d cy [m/m], shape (..., 3, 3), at cylinder lengths cy [m], shape (..., 3)."""
    jac = _leg_fk_jacobian(cy)[0]
    return jac.reshape(jac.shape[:-1] + (3, 3))


def foot_plan(t):
    """Nominal foot tips at times t [s]: p [m], v [m/s], a [m/s^2], each (..., 4, 3).

    Body frame (REP-103: x forward, y left, z up), legs LF, RF, LB, RB.
    """
    p, v, a = _foot_plan(np.asarray(t, dtype=np.float64)[..., None])
    return tuple(x.reshape(x.shape[:-1] + (4, 3)) for x in (p, v, a))


def fpfc_initial_state(t):
    """FPFC state at times t [s] (standing on nominal ground), shape (..., N_STATE)."""
    return _fpfc_initial_state(np.asarray(t, dtype=np.float64)[..., None])[0]


def fpfc_step(state, inputs):
    """One FPFC tick: state (..., N_STATE), inputs (..., N_INPUT) -> (new_state, outputs).

    Entries and units: STATE_NAMES, INPUT_NAMES, OUTPUT_NAMES (see quadcrawl.h).
    """
    return _fpfc_step(state, inputs)
'''


def generated_module(design: Design, settings: FpfcSettings | None = None,
                     gait: CrawlGait | None = None) -> str:
    """Print the NumPy module of the exported functions of ``design`` (see ``c_sources``).

    ``gait`` defaults to the gait the design walks (:func:`~quadcrawl.export.codegen.walked_gait`).
    """
    model = model_of(design, settings, gait)
    functions = exported_functions(model)
    provenance = Provenance.of(design, model)
    header = hash_comment(provenance.lines(
        "Dependency-free NumPy module of the exported functions (needs only numpy)."))
    doc = ("The quadcrawl controller and leg kinematics in plain NumPy.\n\n"
           "Printed from the same CasADi SX algorithms as the generated C, operation by "
           "operation.\nEvery function is vectorised over leading axes.\n")
    extra = _PUBLIC.format(state=STATE_NAMES, inputs=INPUT_NAMES, outputs=OUTPUT_NAMES,
                           digest=provenance.digest,
                           conditions=tuple(c.name for c in INVERSE_CONDITIONS))
    geometries = exported_geometries(model)
    for geometry in geometries[1:]:
        extra += "\n\n" + _suffixed_kinematics(geometry.suffix, geometry.legs)
    return module_source(header, doc, [(n, f, _doc(n, geometries))
                                       for n, f in functions.items()], extra)


#: The public kinematics wrappers of ``_PUBLIC`` (from ``def leg_ik`` to ``def foot_plan``).
_KINEMATICS_PUBLIC = _PUBLIC[_PUBLIC.index("def leg_ik(p):"):_PUBLIC.index("def foot_plan(t):")]


def _suffixed_kinematics(suffix: str, legs: tuple[str, ...]) -> str:
    """The public kinematics wrappers again, for the geometry of ``legs`` (``suffix``)."""
    text = re.sub(r"\b(_?leg_(?:ik|fk)(?:_jacobian|_checked)?)\(", rf"\1{suffix}(",
                  _KINEMATICS_PUBLIC)
    return f"# The kinematics of the geometry of {', '.join(legs)}.\n\n" + text.rstrip()


def _doc(name: str, geometries: Sequence[ExportedGeometry]) -> str:
    """The one-line doc of an exported function, its geometry named for a suffixed one."""
    for geometry in geometries[1:]:
        if geometry.suffix and name.endswith(geometry.suffix):
            return (f"{_DOCS[name[:-len(geometry.suffix)]]} Geometry of "
                    f"{', '.join(geometry.legs)}.")
    return _DOCS[name]
