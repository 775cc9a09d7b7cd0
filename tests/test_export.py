"""Generated code: C, CasADi and NumPy module agree with the NumPy reference; golden files;
the compiler fallback; ``quadcrawl export``.

Golden files of the reference robot live in ``tests/golden/export``. After an intended
change, regenerate them with ``python -m tests.update_golden`` (this test only compares).
"""

from __future__ import annotations

import difflib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from quadcrawl import cli
from quadcrawl.control.fpfc import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    STATE_NAMES,
    FpfcController,
    FpfcModel,
    FpfcSettings,
)
from quadcrawl.design.design import LEGS
from quadcrawl.errors import ExportError, QuadcrawlError
from quadcrawl.export import casadi_c, codegen, library
from quadcrawl.export import compiler as compiler_module
from quadcrawl.export.compiler import CompilerNotFoundWarning, compile_shared, find_compiler
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics import forward_kinematics, ik_jacobian, inverse_kinematics
from quadcrawl.kinematics.leg import fk_jacobian
from quadcrawl.output import MANIFEST, MARKER

GOLDEN = Path(__file__).parent / "golden" / "export"
SI = {name: i for i, name in enumerate(STATE_NAMES)}
II = {name: i for i, name in enumerate(INPUT_NAMES)}
ACTIVE = OUTPUT_NAMES.index("attitude_active")
CHANGES = [OUTPUT_NAMES.index(f"{leg}_dl") for leg in LEGS]
TOLERANCE = 1e-12
needs_compiler = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


# The export fixtures (plain, files, export_dir, compiled, module, reference) are shared
# with test_export_faults.py through conftest.py.


# --- Random inputs that walk through the whole state machine --------------------------


def random_cases(design, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """States and inputs: every phase, latched or not, holes, tilts of all signs, thresholds
    exactly at 5 deg and one ulp either side, forces at, below and above the contact force,
    measured lengths near the plan and anywhere in (and beyond) the strokes."""
    rng = np.random.default_rng(seed)
    gait = CrawlGait.from_design(design)
    f = design.fpfc
    x = np.zeros((n, len(STATE_NAMES)))
    u = np.zeros((n, len(INPUT_NAMES)))
    t = rng.uniform(0.0, 2 * gait.period, n)
    u[:, II["t"]] = t
    dt = rng.choice([0.001, 0.0, 0.2, -0.01], n, p=[0.85, 0.05, 0.05, 0.05])
    x[:, SI["t_prev"]] = t - dt
    special = np.array([f.theta1, -f.theta1, np.nextafter(f.theta1, 0), np.nextafter(f.theta1, 1),
                        -np.nextafter(f.theta1, 1), 0.0])
    for name in ("roll", "pitch"):
        values = rng.uniform(-0.2, 0.2, n)
        pick = rng.random(n) < 0.3
        values[pick] = rng.choice(special, pick.sum())
        u[:, II[name]] = values
    for leg in LEGS:
        swing = np.array([gait.phase_of(leg, ti)[0] for ti in t], dtype=float)
        flip = rng.random(n) < 0.15  # lift-off and touch-down ticks
        x[:, SI[f"{leg}_swing"]] = np.where(flip, 1.0 - swing, swing)
        x[:, SI[f"{leg}_touched"]] = rng.integers(0, 2, n)
        x[:, SI[f"{leg}_ground"]] = rng.uniform(-0.07, 0.07, n)
        x[:, SI[f"{leg}_liftoff_ground"]] = rng.uniform(-0.07, 0.07, n)
        x[:, SI[f"{leg}_hole"]] = rng.uniform(0.0, 1.2 * FpfcSettings().hole_depth, n)
        u[:, II[f"{leg}_force"]] = rng.choice([0.0, f.contact_force, 400.0, 20.0,
                                               np.nextafter(f.contact_force, 1e9)], n,
                                              p=[0.15, 0.1, 0.5, 0.1, 0.15])
        feet = gait.foot(leg, t, "leg")[0] + rng.normal(0.0, 0.01, (n, 3))
        lengths = inverse_kinematics(design.leg, feet)
        wild = rng.random(n) < 0.05
        lengths[wild] = rng.uniform(0.15, 0.55, (wild.sum(), 3))
        for j, cy in enumerate(("cy_up", "cy_dn", "cy_sw")):
            u[:, II[f"{leg}_{cy}"]] = lengths[:, j]
    u[:, II["use_contact"]] = rng.choice([0.0, 1.0, 1.0, 1.0], n)
    u[:, II["use_attitude"]] = rng.choice([0.0, 1.0, 1.0], n)
    # event timing: the gait time just before, at and past every lift-off (braking, held,
    # crossed), rates anywhere in [0, 1], holds below, at and past the stall timeout
    lifts = np.array([gait.lift_off(leg) for leg in LEGS])
    near = (rng.choice(lifts, n) - rng.choice([0.3, 0.1, 0.01, *[0.0005] * 4, 0.0, -0.01], n)
            + gait.period * rng.integers(0, 2, n))
    x[:, SI["gait_t"]] = np.where(rng.random(n) < 0.7, near, t)
    x[:, SI["gait_rate"]] = rng.choice([0.0, 1.0, 0.5, 0.999], n)
    x[:, SI["stall"]] = rng.choice([0.0, 0.5, f.stall_timeout, np.nextafter(f.stall_timeout, 9),
                                    3.0, 3.0], n)
    return x, u


def scenario_cases(design) -> tuple[np.ndarray, np.ndarray]:
    """A grid of named situations: for each leg (so both diagonals) an obstacle in the
    descending swing, a force early in the swing, a hole after the swing, a lift-off; each
    with roll and pitch of every sign combination at 6 deg and exactly at the thresholds."""
    gait = CrawlGait.from_design(design)
    f = design.fpfc
    rows_x, rows_u = [], []
    for leg in LEGS:
        lift = gait.lift_off(leg)
        events = {  # time, touched, previous swing flag, force
            "obstacle": (lift + 0.8 * gait.swing_duration, 0.0, 1.0, 400.0),
            "early force": (lift + 0.2 * gait.swing_duration, 0.0, 1.0, 400.0),
            "hole": (lift + gait.swing_duration + 0.05, 0.0, 0.0, 0.0),
            "lift-off": (lift + 0.0005, 1.0, 0.0, 400.0),
        }
        for t, touched, previous, force in events.values():
            for rs in (-1, 0, 1):
                for ps in (-1, 0, 1):
                    for roll, pitch in ((rs * f.theta2, ps * f.theta1),
                                        (rs * 0.105, ps * 0.105)):
                        x = np.zeros(len(STATE_NAMES))
                        x[SI["t_prev"]] = t - 0.001
                        x[SI["gait_t"]] = t - 0.001  # the gait on time
                        x[SI["gait_rate"]] = 1.0
                        for other in LEGS:
                            swing = float(gait.phase_of(other, t - 0.001)[0])
                            x[SI[f"{other}_swing"]] = swing
                            x[SI[f"{other}_touched"]] = 1.0 - swing
                        x[SI[f"{leg}_touched"]] = touched
                        x[SI[f"{leg}_swing"]] = previous
                        x[SI[f"{leg}_ground"]] = 0.03
                        x[SI[f"{leg}_hole"]] = 0.02
                        feet = np.stack([gait.foot(o, t, "leg")[0] for o in LEGS])
                        lengths = inverse_kinematics(design.leg, feet)
                        forces = [force if o == leg else 600.0 for o in LEGS]
                        u = np.concatenate([[t, roll, pitch], forces, lengths.ravel(),
                                            [1.0, 1.0]])
                        rows_x.append(x)
                        rows_u.append(u)
    return np.array(rows_x), np.array(rows_u)


def all_cases(design, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    x, u = random_cases(design, n, seed)
    sx, su = scenario_cases(design)
    return np.concatenate([x, sx]), np.concatenate([u, su])


def test_scenarios_do_what_they_say(design, reference):
    x, u = scenario_cases(design)
    new, out = reference.step(x, u)
    per_event = 18  # 9 sign combinations, two magnitudes
    for k, leg in enumerate(LEGS):
        block = slice(4 * per_event * k, 4 * per_event * (k + 1))
        touched = new[block, SI[f"{leg}_touched"]].reshape(4, per_event)
        assert np.all(touched[0] == 1.0) and np.all(touched[1] == 0.0)  # obstacle, early
        assert np.all(touched[2] == 0.0)  # hole
        # lift-off: level, a fore leg lifts (the COM is 28 mm inside the other three feet
        # of this gait without sway; a hind leg's 11 mm are below the 20 mm lift-off
        # margin, so it holds); tilted, the feet's level projection moves by ~0.85 m x
        # tilt and the event timing may hold the lift-off, saying so
        held = out[block, OUTPUT_NAMES.index("stalled")].reshape(4, per_event)[3]
        assert np.all(touched[3][8:10] == (0.0 if leg in ("LF", "RF") else 1.0))
        assert np.all((touched[3] == 0.0) | ((touched[3] == 1.0) & (held == 1.0)))
        assert (touched[3] == 0.0).sum() >= 6
        hole = new[block, SI[f"{leg}_hole"]].reshape(4, per_event)
        assert np.all(hole[2] > 0.02)
        lifted = new[block, SI[f"{leg}_liftoff_ground"]].reshape(4, per_event)
        assert np.all(lifted[3][touched[3] == 0.0] == 0.03)
    active = out[:, ACTIVE].reshape(-1, 2)  # at the thresholds / at 6 deg, derived mode
    assert np.all(active[:, 1][np.abs(u[1::2, II["roll"]]) > 0] == 1.0)


def coverage(reference, x, u) -> dict[str, int]:
    """How often each branch of the state machine occurs in the cases."""
    new, out = reference.step(x, u)
    counts = {"attitude": int((out[:, ACTIVE] == 1.0).sum())}
    for key in ("latch", "lift", "search", "hole_limit"):
        counts[key] = 0
    stalled = out[:, OUTPUT_NAMES.index("stalled")] == 1.0
    rate = new[:, SI["gait_rate"]]
    counts["held"] = int((stalled & (rate < x[:, SI["gait_rate"]])).sum())
    counts["free"] = int((~stalled & (rate == 1.0)).sum())
    counts["timeout"] = int((out[:, OUTPUT_NAMES.index("stall_timeout")] == 1.0).sum())
    tau, old_tau = new[:, SI["gait_t"]], x[:, SI["gait_t"]]
    lifts = [reference.model.gait.lift_off(leg) for leg in LEGS]
    period = reference.model.gait.period
    crossed = np.zeros(len(x), dtype=bool)
    for lift in lifts:  # the gait time passed a lift-off
        before = np.mod(lift - old_tau, period)
        crossed |= (before > 0) & (tau - old_tau >= before)
    timed_out = x[:, SI["stall"]] > reference.model.stall_timeout
    counts["crossed"] = int((crossed & ~timed_out).sum())
    counts["crossed_after_timeout"] = int((crossed & timed_out).sum())
    depth = reference.model.settings.hole_depth
    contact = u[:, II["use_contact"]] == 1.0
    for leg in LEGS:
        latched = (x[:, SI[f"{leg}_touched"]] == 0) & (new[:, SI[f"{leg}_touched"]] == 1)
        counts["latch"] += int((latched & contact).sum())
        lifted = (x[:, SI[f"{leg}_swing"]] == 0) & (new[:, SI[f"{leg}_swing"]] == 1)
        counts["lift"] += int((lifted & contact).sum())
        counts["search"] += int((new[:, SI[f"{leg}_hole"]] > 0).sum())
        counts["hole_limit"] += int((new[:, SI[f"{leg}_hole"]] == depth).sum())
    return counts


def assert_agree(expected, actual, what):
    for e, a, name in zip(expected, actual, ("new_state", "outputs"), strict=True):
        error = np.abs(np.asarray(a) - np.asarray(e))
        worst = np.unravel_index(np.argmax(error), error.shape)
        assert error.max() <= TOLERANCE, f"{what} {name} differs by {error.max():.3g} at {worst}"


# --- Agreement ------------------------------------------------------------------------


def test_random_cases_cover_the_state_machine(design, reference):
    x, u = random_cases(design, 4000, seed=1)
    counts = coverage(reference, x, u)
    assert all(v >= 20 for v in counts.values()), counts


def test_casadi_function_agrees_with_the_reference(design, reference):
    x, u = all_cases(design, 4000, seed=2)
    function = codegen.exported_functions(reference.model)["fpfc_step"].map(len(x))
    new, out = function(x.T, u.T)
    assert_agree(reference.step(x, u), (np.asarray(new).T, np.asarray(out).T), "CasADi")


def test_numpy_module_agrees_with_the_reference(design, reference, module):
    x, u = all_cases(design, 4000, seed=3)
    assert_agree(reference.step(x, u), module.module.fpfc_step(x, u), "NumPy module")
    np.testing.assert_array_equal(module.fpfc_initial_state(1.3),
                                  reference.initial_state(1.3))


@needs_compiler
def test_compiled_c_agrees_with_the_reference(design, reference, compiled):
    x, u = all_cases(design, 4000, seed=4)
    results = [compiled.fpfc_step(xi, ui) for xi, ui in zip(x, u, strict=True)]
    actual = tuple(np.array(r) for r in zip(*results, strict=True))
    assert_agree(reference.step(x, u), actual, "compiled C")
    for t in (0.0, 0.3, 1.9, 3.99):
        np.testing.assert_array_equal(compiled.fpfc_initial_state(t), reference.initial_state(t))


@needs_compiler
def test_compiled_step_may_update_the_state_in_place(design, compiled, export_dir):
    import ctypes

    x, u = random_cases(design, 50, seed=5)
    lib = compiled._lib
    for xi, ui in zip(x, u, strict=True):
        expected = compiled.fpfc_step(xi, ui)
        buffer = (ctypes.c_double * len(xi))(*xi)
        outputs = (ctypes.c_double * len(expected[1]))()
        lib.quadcrawl_fpfc_step(buffer, (ctypes.c_double * len(ui))(*ui), buffer, outputs)
        np.testing.assert_array_equal(np.array(buffer), expected[0])
        np.testing.assert_array_equal(np.array(outputs), expected[1])


def kinematics_points(design, n, seed):
    rng = np.random.default_rng(seed)
    feet = np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.1, 0.1, n),
                            rng.uniform(0.62, 0.92, n)])
    return feet, inverse_kinematics(design.leg, feet)


@pytest.mark.parametrize("kind", ["c", "casadi", "numpy"])
def test_kinematics_and_plan_agree_with_the_numpy_paths(design, plain, kind, request):
    if kind == "c":
        if find_compiler() is None:
            pytest.skip("no C compiler")
        functions = request.getfixturevalue("compiled")
    elif kind == "casadi":
        functions = library.CasadiFunctions(FpfcModel.from_design(design, gait=plain))
    else:
        functions = request.getfixturevalue("module")
    feet, lengths = kinematics_points(design, 300, seed=6)
    for p, cy in zip(feet, lengths, strict=True):
        np.testing.assert_allclose(functions.leg_ik(p), cy, rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(functions.leg_fk(cy), forward_kinematics(design.leg, cy),
                                   rtol=0, atol=TOLERANCE)
    for p, cy in zip(feet[:40], lengths[:40], strict=True):
        np.testing.assert_allclose(functions.leg_ik_jacobian(p), ik_jacobian(design.leg, p),
                                   rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(functions.leg_fk_jacobian(cy), fk_jacobian(design.leg, cy),
                                   rtol=0, atol=TOLERANCE)
    gait = CrawlGait.from_design(design)
    for t in np.linspace(0.0, 8.0, 41):
        plan = functions.foot_plan(t)
        for k in range(3):
            want = np.stack([gait.foot(leg, t, "body")[k] for leg in LEGS])
            np.testing.assert_allclose(plan[k], want, rtol=0, atol=TOLERANCE)


def test_numpy_module_is_vectorised(design, module):
    feet, lengths = kinematics_points(design, 500, seed=7)
    np.testing.assert_allclose(module.module.leg_ik(feet), lengths, rtol=0, atol=TOLERANCE)
    assert module.module.leg_ik_jacobian(feet).shape == (500, 3, 3)
    p, v, a = module.module.foot_plan(np.linspace(0, 4, 9))
    assert p.shape == v.shape == a.shape == (9, 4, 3)


def test_numpy_module_needs_only_numpy(files):
    text = next(f.text for f in files if f.name == "quadcrawl_generated.py")
    imports = [line for line in text.splitlines() if line.startswith(("import ", "from "))]
    assert imports == ["import numpy as np"]


def test_paper_mode_design_exports_its_own_law(design, plain, reference, tmp_path):
    paper = replace(design, fpfc=replace(design.fpfc, mode="paper"))
    assert codegen.design_digest(paper) != codegen.design_digest(design)
    controller = FpfcController.from_design(paper, gait=plain)
    x, u = all_cases(paper, 2000, seed=8)
    function = codegen.exported_functions(controller.model)["fpfc_step"].map(len(x))
    new, out = function(x.T, u.T)
    assert_agree(controller.step(x, u), (np.asarray(new).T, np.asarray(out).T), "paper mode")
    derived = reference.step(x, u)[1]
    assert np.any(np.abs(derived[:, CHANGES] - np.asarray(out).T[:, CHANGES]) > 1e-3)


#: The reference's extensions with the two reflexes of issue 21 switched on.
REFLEXES = ("edge_reflex", "slip_reflex")


@pytest.fixture(scope="module")
def reflex_design(design):
    names = (*design.fpfc.extensions, *(n for n in REFLEXES if n not in design.fpfc.extensions))
    return replace(design, fpfc=replace(design.fpfc, extensions=names))


def reflex_cases(design, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`all_cases` with unloaded timers below and past ``fpfc.slip_delay_s``,
    set-down depths in swing, and swing feet pulled back behind their commands."""
    x, u = all_cases(design, n, seed)
    rng = np.random.default_rng(seed + 100)
    gait = CrawlGait.from_design(design)
    for leg in LEGS:
        x[:, SI[f"{leg}_unloaded"]] = rng.choice([0.0, 0.05, 0.0995, 0.5], len(x))
        swing = x[:, SI[f"{leg}_swing"]] == 1.0
        x[swing, SI[f"{leg}_hole"]] = rng.choice([0.0, 0.0, 0.05], swing.sum())
        pulled = rng.random(len(x)) < 0.3
        feet = gait.foot(leg, u[:, II["t"]], "leg")[0] - [0.06, 0.0, 0.0]
        lengths = inverse_kinematics(design.leg, feet)
        for j, cy in enumerate(("cy_up", "cy_dn", "cy_sw")):
            u[pulled, II[f"{leg}_{cy}"]] = lengths[pulled, j]
    return x, u


def test_the_reflexes_export_as_the_reference_step(reflex_design, plain, tmp_path):
    controller = FpfcController.from_design(reflex_design, gait=plain)
    assert set(REFLEXES) <= set(controller.model.extensions)
    x, u = reflex_cases(reflex_design, 3000, seed=9)
    expected = controller.step(x, u)
    new, out = expected
    # the cases reach both reflexes: a set-down with the gait held, an edge's climb
    held = (out[:, OUTPUT_NAMES.index("stalled")] == 1.0) & (new[:, SI["gait_rate"]] == 0.0)
    dropping = np.zeros(len(x), dtype=bool)
    for leg in LEGS:
        dropping |= (new[:, SI[f"{leg}_hole"]] > x[:, SI[f"{leg}_hole"]]) & (
            x[:, SI[f"{leg}_swing"]] == 1.0)
    assert (held & dropping).sum() >= 20
    default = FpfcController.from_design(replace(reflex_design, fpfc=replace(
        reflex_design.fpfc, extensions=tuple(e for e in reflex_design.fpfc.extensions
                                             if e not in REFLEXES))), gait=plain)
    default_new, default_out = default.step(x, u)
    assert (np.abs(default_out - out).max(axis=1) > 1e-6).sum() >= 100
    faces = sum(((default_new[:, SI[f"{leg}_touched"]] == 1.0) & (new[:, SI[f"{leg}_touched"]]
                                                                 == 0.0)).sum() for leg in LEGS)
    assert faces >= 20  # a latch the edge reflex refused
    files = library.export_files(reflex_design, gait=plain)
    library.write_files(files, tmp_path)
    module = library.load_python_module(tmp_path / "quadcrawl_generated.py")
    assert_agree(expected, module.module.fpfc_step(x, u), "NumPy module with the reflexes")
    function = codegen.exported_functions(controller.model)["fpfc_step"].map(len(x))
    c_new, c_out = function(x.T, u.T)
    assert_agree(expected, (np.asarray(c_new).T, np.asarray(c_out).T), "CasADi with the reflexes")
    if find_compiler() is None:
        pytest.skip("no C compiler: the NumPy module and the CasADi function agreed")
    compiled = library.load_library(library.build_library(tmp_path),
                                    codegen.design_digest(reflex_design))
    results = [compiled.fpfc_step(xi, ui) for xi, ui in zip(x, u, strict=True)]
    actual = tuple(np.array(r) for r in zip(*results, strict=True))
    assert_agree(expected, actual, "compiled C with the reflexes")


# --- Golden files ---------------------------------------------------------------------


def test_generated_files_match_the_golden_files(files):
    mismatches = []
    for f in files:
        path = GOLDEN / f.name
        assert path.exists(), (f"missing golden file {path}; create it with "
                               "python -m tests.update_golden")
        golden = path.read_text(encoding="utf-8")
        if golden != f.text:
            diff = difflib.unified_diff(golden.splitlines(), f.text.splitlines(),
                                        f"golden/{f.name}", f"generated/{f.name}", lineterm="")
            mismatches.append("\n".join(list(diff)[:80]))
    assert not mismatches, ("generated code differs from tests/golden/export (run python -m "
                            "tests.update_golden if intended):\n" + "\n".join(mismatches))


def test_every_generated_file_says_it_is_generated_and_from_which_design(files, design):
    digest = codegen.design_digest(design)
    for f in files:
        head = f.text.encode("utf-8")[:512].decode("utf-8", "ignore")
        assert MARKER in head, f.name
        assert digest in f.text and design.name in f.text, f.name


def test_public_header_documents_every_entry_with_its_unit(files):
    header = next(f.text for f in files if f.name == "quadcrawl.h")
    for kind, names in (("STATE", STATE_NAMES), ("INPUT", INPUT_NAMES)):
        for k, name in enumerate(names):
            macro = f"#define QUADCRAWL_{kind}_{name.upper()} {k}  /* ["
            assert macro in header, macro
    for signature in ("int quadcrawl_fpfc_step(const double state[QUADCRAWL_N_STATE]",
                      "int quadcrawl_leg_ik(const double p[3], double cy[3]);",
                      "int quadcrawl_foot_plan(double t, double p[12]"):
        assert signature in header


def test_casadi_sources_are_made_warning_free():
    code = ("static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
            "casadi_real* w, int mem) {\n  return 0;\n}\n"
            "CASADI_SYMBOL_EXPORT void f_release(int mem) {\n}\n")
    out = casadi_c.silence_unused(code)
    assert "(void)iw; (void)w; (void)mem;" in out and "  (void)mem;\n}" in out


# --- Compilation and the fallback -----------------------------------------------------


@needs_compiler
def test_a_compile_error_is_an_export_error_with_the_messages(tmp_path):
    source = tmp_path / "broken.c"
    source.write_text("int f(void) { return undefined_name; }\n")
    with pytest.raises(ExportError, match="undefined_name"):
        compile_shared([source], tmp_path / "libbroken.so")


def test_without_a_compiler_the_casadi_function_is_used_with_a_warning(design, monkeypatch,
                                                                        reference, plain):
    monkeypatch.setattr(compiler_module, "find_compiler", lambda compiler=None: None)
    with pytest.warns(CompilerNotFoundWarning, match="no C compiler"):
        functions = library.load_functions(design, gait=plain)
    assert functions.backend == "casadi"
    x, u = random_cases(design, 30, seed=9)
    for xi, ui in zip(x, u, strict=True):
        assert_agree(reference.step(xi, ui), functions.fpfc_step(xi, ui), "fallback")


@needs_compiler
def test_load_functions_compiles_and_checks_the_design(design, plain, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        functions = library.load_functions(design, tmp_path / "build", gait=plain)
    assert functions.backend == "c"
    assert functions.digest == codegen.design_digest(design)
    with pytest.raises(ExportError, match="expected"):
        library.load_library(tmp_path / "build" / "libquadcrawl.so", "sha256:0000")


def test_settings_are_baked_into_the_generated_code(design, plain):
    settings = FpfcSettings(touchdown_depth=0.02)
    text = "".join(f.text for f in codegen.c_sources(design, settings, plain))
    assert "touchdown_depth 0.02 m" in text


# --- The command ----------------------------------------------------------------------


@needs_compiler
def test_export_command_writes_everything_and_compiles(tmp_path, capsys, design):
    out = tmp_path / "generated"
    assert cli.main(["export", "--out", str(out), "--compile"]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {f.name for f in library.export_files(design)} | {"libquadcrawl.so", MANIFEST}
    functions = library.load_library(out / "libquadcrawl.so", codegen.design_digest(design))
    assert np.isfinite(functions.fpfc_step(functions.fpfc_initial_state(0.0),
                                           np.zeros(len(INPUT_NAMES)) + 0.3)[1]).all()
    assert cli.main(["export", "--out", str(out), "--compile"]) == 0  # its own files: fine


def test_export_command_refuses_to_overwrite_a_foreign_file(tmp_path, capsys):
    out = tmp_path / "generated"
    out.mkdir()
    (out / "README.md").write_text("my notes\n")
    assert cli.main(["export", "--out", str(out)]) == 2
    assert "not generated by quadcrawl" in capsys.readouterr().err
    assert (out / "README.md").read_text() == "my notes\n"
    assert [p.name for p in out.iterdir()] == ["README.md"]  # nothing else written


def test_export_command_never_writes_outside_its_folder(tmp_path, capsys):
    out = tmp_path / "generated"
    out.mkdir()
    outside = tmp_path / "elsewhere.h"
    outside.write_text(f"/* {MARKER} */\n")  # even a generated-looking file outside
    (out / "quadcrawl.h").symlink_to(outside)
    assert cli.main(["export", "--out", str(out)]) == 2
    assert "outside" in capsys.readouterr().err
    assert outside.read_text() == f"/* {MARKER} */\n"


@needs_compiler
def test_build_refuses_to_replace_a_foreign_library(tmp_path, files):
    library.write_files(files, tmp_path)
    (tmp_path / "libquadcrawl.so").write_bytes(b"\x7fELF not ours")
    with pytest.raises(QuadcrawlError, match="not built by quadcrawl"):
        library.build_library(tmp_path)
    assert (tmp_path / "libquadcrawl.so").read_bytes() == b"\x7fELF not ours"


def test_export_command_with_a_design_file(tmp_path, capsys):
    design_file = tmp_path / "robot.toml"
    design_file.write_text('name = "paper-mode robot"\n[fpfc]\nmode = "paper"\n')
    out = tmp_path / "generated"
    assert cli.main(["export", "--design", str(design_file), "--out", str(out), "--json"]) == 0
    header = (out / "quadcrawl.h").read_text()
    assert "paper-mode robot" in header and str(design_file) in header


def swaying_gait(design) -> CrawlGait:
    """The design's gait with a 4 cm lateral body sway (rest-to-rest there and back)."""
    from quadcrawl.gait.bezier import BezierCurve, PiecewiseBezier
    from quadcrawl.gait.swing import swing_x

    period = design.gait.period
    profile = swing_x(0.0, 0.04, period / 2).control_points
    zeros = np.zeros_like(profile)
    there = BezierCurve(np.column_stack([zeros, profile]), 0.0, period / 2)
    back = BezierCurve(np.column_stack([zeros, profile[::-1]]), period / 2, period)
    return replace(CrawlGait.from_design(design), body_offset=PiecewiseBezier((there, back)))


def test_a_custom_gait_with_body_sway_is_exported_and_named(design):
    gait = swaying_gait(design)
    sources = codegen.c_sources(design, gait=gait)
    assert f"Gait: the design's, with a body sway, {codegen.gait_digest(gait)}" in sources[0].text
    assert "Gait: the design's" in codegen.c_sources(design)[0].text
    controller = FpfcController.from_design(design, gait=gait)
    x, u = random_cases(design, 1000, seed=10)
    model = codegen.model_of(design, gait=gait)
    functions = codegen.exported_functions(model)
    new, out = functions["fpfc_step"].map(len(x))(x.T, u.T)
    assert_agree(controller.step(x, u), (np.asarray(new).T, np.asarray(out).T), "sway")
    swayed = np.asarray(functions["foot_plan"](1.0)[0]).ravel().reshape(4, 3)
    np.testing.assert_allclose(swayed, np.stack([gait.foot(leg, 1.0, "body")[0]
                                                 for leg in LEGS]), atol=TOLERANCE)
    assert abs(swayed[0, 1] - CrawlGait.from_design(design).foot("LF", 1.0, "body")[0][1]) > 0.01


def test_generated_c_never_allocates(files):
    import re

    for f in files:
        if f.name.endswith(".c"):
            assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", f.text), f.name


def test_the_golden_update_is_a_separate_command_that_finds_stale_files(tmp_path):
    from update_golden import main, stale, update

    assert len(update(tmp_path)) == len(list(tmp_path.iterdir())) > 0
    assert stale(tmp_path) == []
    (tmp_path / "quadcrawl.h").write_text("/* edited */\n", encoding="utf-8")
    assert stale(tmp_path) == ["quadcrawl.h"]
    assert update(tmp_path) == ["quadcrawl.h"] and stale(tmp_path) == []
    assert main(["--check"]) == 0  # the checked-in goldens are current
