"""The generated code's guards: IK workspace codes, FPFC input faults, the attitude bound,
and the compiled C under AddressSanitizer and UndefinedBehaviorSanitizer.

The sanitizer test compiles the generated C with a small driver (written below) that
feeds extreme values (NaN, +-inf, +-1e308, huge tilts) into every input of the FPFC step
and every coordinate of the IK, and checks in C that no output is non-finite, that every
bad sample raises the fault output and holds the state, and that the IK's return code is
nonzero exactly when its result is NaN. It is skipped only when the compiler cannot
build a sanitized program.
"""

from __future__ import annotations

import ctypes
import math
import os
import subprocess

import numpy as np
import pytest

from quadcrawl.control.fpfc import INPUT_NAMES, OUTPUT_NAMES, FpfcController
from quadcrawl.control.guard import MAX_TILT, input_ranges, leg_travel
from quadcrawl.design.design import LEGS
from quadcrawl.errors import ExportError, WorkspaceError
from quadcrawl.export import codegen, library
from quadcrawl.export.compiler import compile_executable, find_compiler
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics import inverse_kinematics
from quadcrawl.kinematics.equations import INVERSE_CONDITIONS

needs_compiler = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
FAULT = OUTPUT_NAMES.index("fault")
RATES = [OUTPUT_NAMES.index(f"{leg}_{cy}_rate") for leg in LEGS
         for cy in ("cy_up", "cy_dn", "cy_sw")]
CHANGES = [OUTPUT_NAMES.index(f"{leg}_dl") for leg in LEGS]
II = {name: i for i, name in enumerate(INPUT_NAMES)}
EXTREMES = (math.nan, math.inf, -math.inf, 1e308, -1e308)
#: Points outside the workspace (leg frame [m]) and the condition each violates first.
OUTSIDE = {
    "the hip itself": ((0.0, 0.0, 0.0), 1),
    "z of the wrong sign (the mirrored point)": ((0.05, 0.02, -0.8), 1),
    "beyond the stretched leg": ((0.0, 0.0, 1.2), 3),
    "NaN": ((math.nan, 0.0, 0.8), 2),
    "infinite depth": ((0.0, 0.0, math.inf), 3),
    "1e308 depth": ((0.0, 0.0, 1e308), 3),
}


# plain, export_dir, compiled and reference: conftest.py (shared with test_export.py).


@pytest.fixture(scope="module")
def function_sets(design, plain, export_dir, compiled):
    return {"c": compiled,
            "casadi": library.CasadiFunctions(codegen.model_of(design, gait=plain)),
            "numpy": library.load_python_module(export_dir / "quadcrawl_generated.py")}


def nominal(design, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The standing state at ``t`` and the inputs of a robot exactly on its plan."""
    gait = CrawlGait.from_design(design)
    controller = FpfcController.from_design(design, gait=gait)
    feet = np.stack([gait.foot(leg, t, "leg")[0] for leg in LEGS])
    lengths = inverse_kinematics(design.leg, feet)
    inputs = np.concatenate([[t, 0.0, 0.0], [600.0] * 4, lengths.ravel(), [1.0, 1.0]])
    return controller.initial_state(t - 0.001), inputs


# --- The IK ---------------------------------------------------------------------------


@needs_compiler
@pytest.mark.parametrize("case", list(OUTSIDE))
def test_c_ik_returns_the_condition_code_and_nan_outside_the_workspace(compiled, case):
    point, code = OUTSIDE[case]
    p = (ctypes.c_double * 3)(*point)
    cy = (ctypes.c_double * 3)()
    assert compiled._lib.quadcrawl_leg_ik(p, cy) == code
    assert all(math.isnan(v) for v in cy)


@needs_compiler
@pytest.mark.parametrize("kind", ["c", "casadi", "numpy"])
def test_every_function_set_raises_the_python_workspace_error(function_sets, design, kind):
    functions = function_sets[kind]
    for point, code in OUTSIDE.values():
        with pytest.raises(WorkspaceError) as caught:
            functions.leg_ik(point)
        assert caught.value.condition == INVERSE_CONDITIONS[code - 1].name
        if all(math.isfinite(v) for v in point):  # the NumPy IK names the same condition
            with pytest.raises(WorkspaceError) as python:
                inverse_kinematics(design.leg, point)
            assert python.value.condition == caught.value.condition
    inside = functions.leg_ik((0.05, 0.02, 0.8))
    np.testing.assert_allclose(inside, inverse_kinematics(design.leg, (0.05, 0.02, 0.8)),
                               atol=1e-12)


def test_ik_codes_agree_with_the_python_conditions_on_random_points(design, plain):
    """Inside the box around the leg, code 0 exactly where the Python IK does not raise."""
    rng = np.random.default_rng(11)
    points = rng.uniform([-1.2, -1.2, -1.2], [1.2, 1.2, 1.2], (3000, 3))
    function = codegen.exported_functions(codegen.model_of(design, gait=plain))["leg_ik"]
    cy, code = (np.asarray(r) for r in function.map(len(points))(points.T))
    for k, point in enumerate(points):
        try:
            inverse_kinematics(design.leg, point)
            raised = 0
        except WorkspaceError as error:
            raised = [c.name for c in INVERSE_CONDITIONS].index(error.condition) + 1
        assert int(code[0, k]) == raised, point
        assert np.isnan(cy[:, k]).all() == (raised != 0)
    assert 0 < np.count_nonzero(code) < len(points)


def test_header_documents_the_codes_the_ranges_and_the_fault(design, plain):
    header = codegen.c_sources(design, gait=plain)[0].text
    for k, condition in enumerate(INVERSE_CONDITIONS, start=1):
        assert f" {k}  /* {condition.name} */" in header
    for name, (low, high) in input_ranges(codegen.model_of(design, gait=plain)).items():
        macro = name.upper()
        assert f"#define QUADCRAWL_INPUT_{macro}_MIN {low!r}" in header
        assert f"#define QUADCRAWL_INPUT_{macro}_MAX {high!r}" in header
    assert "outputs[QUADCRAWL_OUTPUT_FAULT] is 1.0" in header
    assert "#define QUADCRAWL_TRAVEL_LF_LENGTHEN" in header


# --- The FPFC step --------------------------------------------------------------------


def test_a_nan_sample_is_a_fault_that_holds_the_state_and_recovers(design, reference):
    state, inputs = nominal(design, 1.0)
    clean_state, clean_out = reference.step(state, inputs)
    assert clean_out[FAULT] == 0.0
    for name in ("t", "roll", "pitch", "LF_force", "RB_cy_sw", "use_contact"):
        for value in EXTREMES:
            bad = inputs.copy()
            bad[II[name]] = value
            held, out = reference.step(clean_state, bad)
            assert out[FAULT] == 1.0, (name, value)
            np.testing.assert_array_equal(held, clean_state)
            assert np.isfinite(out).all(), (name, value)
            assert np.all(out[RATES] == 0.0)
            later = inputs.copy()
            later[II["t"]] += 0.001
            recovered, out2 = reference.step(held, later)
            expected = reference.step(clean_state, later)
            assert out2[FAULT] == 0.0
            np.testing.assert_array_equal(recovered, expected[0])
            np.testing.assert_array_equal(out2, expected[1])


def test_out_of_range_values_are_faults_and_the_range_ends_are_not(design, reference):
    state, inputs = nominal(design, 2.0)
    ranges = input_ranges(reference.model)
    for name, (low, high) in ranges.items():
        for value, fault in ((low, 0.0), (high, 0.0), (np.nextafter(low, -np.inf), 1.0),
                             (np.nextafter(high, np.inf), 1.0)):
            u = inputs.copy()
            u[II[name]] = value
            assert reference.step(state, u)[1][FAULT] == fault, (name, value)


def test_attitude_changes_are_bounded_by_the_strokes(design, reference):
    travel = leg_travel(reference.model)
    state, inputs = nominal(design, 1.0)
    worst = np.zeros(len(LEGS))
    for roll in np.linspace(-MAX_TILT, MAX_TILT, 13):
        for pitch in np.linspace(-MAX_TILT, MAX_TILT, 13):
            u = inputs.copy()
            u[II["roll"]], u[II["pitch"]] = roll, pitch
            _, out = reference.step(state, u)
            changes = out[CHANGES]
            for k, (shorten, lengthen) in enumerate(travel):
                assert -shorten <= changes[k] <= lengthen
            worst = np.maximum(worst, np.abs(changes))
    assert np.all(worst > 0.1)  # the bound binds: the unbounded law asks for > 1 m
    for shorten, lengthen in travel:
        assert 0.07 < lengthen < 0.5 and 0.07 < shorten < 1.0  # the +-7 cm of the design


@needs_compiler
def test_compiled_c_agrees_with_the_reference_on_extreme_inputs(design, reference, compiled):
    rng = np.random.default_rng(12)
    state, inputs = nominal(design, 1.7)
    values = np.array([*EXTREMES, 1.5, -1.5, 0.0, 1e-308, 7.0])
    for _ in range(400):
        u = inputs.copy()
        picks = rng.integers(0, len(INPUT_NAMES), rng.integers(1, 4))
        u[picks] = rng.choice(values, picks.size)
        want = reference.step(state, u)
        got = compiled.fpfc_step(state, u)
        assert np.isfinite(got[1]).all()
        np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-12)


# --- The C under the sanitizers -------------------------------------------------------

SANITIZE = ("-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer", "-g")


def _array(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def driver_source(state: np.ndarray, inputs: np.ndarray) -> str:
    """A C program: extreme inputs into every entry of the step and the IK; exits 0 if good."""
    return f"""\
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "quadcrawl.h"

static const double STATE0[QUADCRAWL_N_STATE] = {_array(state)};
static const double INPUTS0[QUADCRAWL_N_INPUT] = {_array(inputs)};
static const double EXTREME[] = {{NAN, INFINITY, -INFINITY, 1e308, -1e308, 1.5, -1.5, 0.0,
                                  1e-308, -0.0, 5e-324}};
#define N_EXTREME (sizeof EXTREME / sizeof EXTREME[0])

static int all_finite(const double* x, int n) {{
  for (int k = 0; k < n; ++k) if (!isfinite(x[k])) return 0;
  return 1;
}}

int main(void) {{
  double state[QUADCRAWL_N_STATE], inputs[QUADCRAWL_N_INPUT], out[QUADCRAWL_N_OUTPUT];
  double held[QUADCRAWL_N_STATE];
  int cases = 0, bad = 0, faults = 0, ik_cases = 0, ik_codes = 0;
  for (int k = 0; k < QUADCRAWL_N_INPUT; ++k) {{
    for (unsigned e = 0; e < N_EXTREME; ++e) {{
      memcpy(state, STATE0, sizeof state);
      memcpy(inputs, INPUTS0, sizeof inputs);
      inputs[k] = EXTREME[e];
      memcpy(held, state, sizeof held);
      if (quadcrawl_fpfc_step(state, inputs, state, out) != 0) ++bad;
      ++cases;
      if (!all_finite(out, QUADCRAWL_N_OUTPUT) || !all_finite(state, QUADCRAWL_N_STATE)) {{
        printf("non-finite output for input %d = %g\\n", k, EXTREME[e]);
        ++bad;
      }}
      if (out[QUADCRAWL_OUTPUT_FAULT] == 1.0) {{
        ++faults;
        if (memcmp(held, state, sizeof held) != 0) {{
          printf("fault did not hold the state (input %d = %g)\\n", k, EXTREME[e]);
          ++bad;
        }}
        memcpy(inputs, INPUTS0, sizeof inputs);  /* recovery on the next valid sample */
        inputs[QUADCRAWL_INPUT_T] += 0.001;
        quadcrawl_fpfc_step(state, inputs, state, out);
        if (out[QUADCRAWL_OUTPUT_FAULT] != 0.0 || !all_finite(out, QUADCRAWL_N_OUTPUT)) {{
          printf("no recovery after input %d = %g\\n", k, EXTREME[e]);
          ++bad;
        }}
      }} else if (!isfinite(EXTREME[e])) {{
        printf("non-finite input %d = %g not flagged\\n", k, EXTREME[e]);
        ++bad;
      }}
    }}
  }}
  static const double AXIS[] = {{NAN, INFINITY, -INFINITY, 1e308, -1e308, 0.0, 0.05, -0.05,
                                 0.85, -0.85, 1e-300}};
  const unsigned n = sizeof AXIS / sizeof AXIS[0];
  for (unsigned i = 0; i < n; ++i) for (unsigned j = 0; j < n; ++j)
    for (unsigned l = 0; l < n; ++l) {{
      double p[3] = {{AXIS[i], AXIS[j], AXIS[l]}}, cy[3], jac[9], q[3];
      int code = quadcrawl_leg_ik(p, cy);
      ++ik_cases;
      if (code != 0) {{
        ++ik_codes;
        if (code < 0 || code > QUADCRAWL_IK_N_CODES || !isnan(cy[0]) || !isnan(cy[1])
            || !isnan(cy[2])) {{ printf("IK code %d without NaN\\n", code); ++bad; }}
      }} else if (!all_finite(cy, 3)) {{
        printf("IK code 0 with a non-finite result at %g %g %g\\n", p[0], p[1], p[2]);
        ++bad;
      }} else if (quadcrawl_leg_fk(cy, q) != 0 || !all_finite(q, 3)) {{
        printf("IK code 0 with lengths the FK cannot take at %g %g %g\\n", p[0], p[1], p[2]);
        ++bad;
      }}
      quadcrawl_leg_ik_jacobian(p, jac);
      int fk_code = quadcrawl_leg_fk(p, q);  /* p as lengths: most are no mechanism's */
      if (fk_code == 0 && !all_finite(q, 3)) {{
        printf("FK code 0 with a non-finite foot at %g %g %g\\n", p[0], p[1], p[2]);
        ++bad;
      }} else if (fk_code != 0 && (fk_code != QUADCRAWL_FK_OUTSIDE || !isnan(q[0])
                                   || !isnan(q[1]) || !isnan(q[2]))) {{
        printf("FK code %d without NaN\\n", fk_code);
        ++bad;
      }}
      quadcrawl_leg_fk_jacobian(p, jac);
    }}
  double fp[12], fv[12], fa[12];
  for (unsigned e = 0; e < N_EXTREME; ++e) {{
    quadcrawl_foot_plan(EXTREME[e], fp, fv, fa);
    quadcrawl_fpfc_initial_state(EXTREME[e], state);
  }}
  printf("cases %d faults %d ik_cases %d ik_codes %d bad %d\\n", cases, faults, ik_cases,
         ik_codes, bad);
  return bad != 0;
}}
"""


def _sanitizers_work(tmp_path) -> bool:
    source = tmp_path / "probe.c"
    source.write_text("int main(void) { return 0; }\n")
    try:
        compile_executable([source], tmp_path / "probe", flags=SANITIZE)
    except ExportError:
        return False
    return subprocess.run([str(tmp_path / "probe")], check=False).returncode == 0


@needs_compiler
def test_compiled_c_is_clean_under_address_and_undefined_sanitizers(design, export_dir,
                                                                     tmp_path):
    if not _sanitizers_work(tmp_path):
        pytest.skip(f"{find_compiler()} cannot build with {' '.join(SANITIZE[:1])}")
    state, inputs = nominal(design, 1.0)
    driver = export_dir / "sanitize_driver.c"
    driver.write_text(driver_source(state, inputs))
    sources = [export_dir / name for name in codegen.C_SOURCES] + [driver]
    program = compile_executable(sources, tmp_path / "driver", flags=SANITIZE)
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}
    result = subprocess.run([str(program)], capture_output=True, text=True, env=env,
                            timeout=300, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "runtime error" not in result.stderr and "Sanitizer" not in result.stderr
    counts = dict(zip(result.stdout.split()[-10::2], map(int, result.stdout.split()[-9::2]),
                      strict=True))
    n_extreme = 11
    assert counts["cases"] == len(INPUT_NAMES) * n_extreme
    # every non-finite value and every +-1e308 is a fault; 1.5 rad, 0 and tiny values
    # are faults only where they are out of range (lengths, and 1.5 for the switches)
    assert counts["faults"] >= len(INPUT_NAMES) * 5
    assert counts["ik_cases"] == 11**3 and 0 < counts["ik_codes"] < counts["ik_cases"]
    assert counts["bad"] == 0


@pytest.mark.parametrize("given, why", [
    ("/nonexistent/cc", "no such file"), ("no-such-cc-xyz", "no such program on the PATH"),
])
def test_a_given_compiler_that_cannot_be_used_is_named_with_the_reason(tmp_path, given, why):
    """It said "no C compiler found (tried $CC, cc, gcc, clang)" of ``--compiler X``."""
    from quadcrawl.errors import ExportError
    from quadcrawl.export.compiler import compile_shared

    source = tmp_path / "a.c"
    source.write_text("int f(void) { return 1; }\n")
    with pytest.raises(ExportError) as info:
        compile_shared([source], tmp_path / "liba.so", given)
    assert str(info.value) == f"`compiler={given}`: cannot be used as a C compiler: {why}"
    from quadcrawl.cli.common import flag_message

    assert flag_message(str(info.value)).startswith(f"--compiler {given}: cannot be used")


def test_a_compiler_that_fails_leaves_the_export_folder_as_it_was(tmp_path, files):
    """``export --compile`` wrote the sources, then the compiler failed: a half export."""
    failing = tmp_path / "cc"
    failing.write_text("#!/bin/sh\necho 'cc: internal error' >&2\nexit 1\n")
    failing.chmod(0o755)
    with pytest.raises(ExportError, match="internal error"):
        library.write_compiled(files, tmp_path / "new", str(failing))
    assert not (tmp_path / "new").exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")
    with pytest.raises(ExportError):
        library.write_compiled(files, kept, str(failing))
    assert sorted(p.name for p in kept.iterdir()) == ["notes.txt"]


def test_write_compiled_writes_the_sources_and_a_library_that_loads(tmp_path, files, design):
    if find_compiler() is None:
        pytest.skip("no C compiler")
    paths = library.write_compiled(files, tmp_path / "out")
    assert {p.name for p in paths} == {f.name for f in files} | {library.LIBRARY_NAME}
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]
    loaded = library.load_library(tmp_path / "out" / library.LIBRARY_NAME,
                                  codegen.design_digest(design))
    assert np.all(np.isfinite(loaded.leg_ik([0.0, 0.0, 1.0])))


def test_a_compiler_that_makes_nothing_or_an_empty_name_is_refused(tmp_path, files):
    with pytest.raises(ExportError, match=r"exited 0 but made no libquadcrawl\.so"):
        library.write_compiled(files, tmp_path / "a", "true")
    with pytest.raises(ExportError, match="expected the name or path of a C compiler"):
        library.write_compiled(files, tmp_path / "b", "")
    assert not list(tmp_path.iterdir())


def test_the_api_export_compiles_before_it_writes(tmp_path, monkeypatch):
    import quadcrawl

    failing = tmp_path / "cc"
    failing.write_text("#!/bin/sh\nexit 1\n")
    failing.chmod(0o755)
    monkeypatch.setenv("CC", str(failing))
    with pytest.raises(ExportError):
        quadcrawl.export_controller(quadcrawl.load_design(), tmp_path / "out", compile=True)
    assert not (tmp_path / "out").exists()
