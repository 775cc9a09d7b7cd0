"""Benchmark of the generated controller and leg IK (run by hand: python benchmarks/bench_fpfc.py).

Measures, in one run, for the reference robot:

* one FPFC step: compiled C in a C loop, compiled C called from Python (ctypes), the
  generated NumPy module (one sample, and per sample in a batch), the CasADi function,
  the NumPy reference (batch);
* leg IK per point: compiled C in a C loop and through ctypes, the NumPy batch path
  (``quadcrawl.kinematics.leg.inverse_kinematics``), ``pybullet.calculateInverseKinematics``
  on the design's URDF leg, and a damped least-squares CLIK loop with Pinocchio on the same
  leg (ankle coupled to the knee as on the robot) to 1e-9 m.

Targets (issue 5): the C step below 2 us in a C loop; the generated IK at least 500 times
faster per point than PyBullet's and Pinocchio's iterative IK. Prints a table and the
ratios; ``--json`` prints them as JSON.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from quadcrawl.control.fpfc import FpfcController, pack_inputs
from quadcrawl.design import load_design
from quadcrawl.design.design import LEGS
from quadcrawl.export import codegen, library
from quadcrawl.export.compiler import compile_executable
from quadcrawl.kinematics import inverse_kinematics, leg_to_body
from quadcrawl.output import MARKER

BENCH_MAIN = r"""/* {marker}: benchmark main of bench_fpfc.py */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "quadcrawl.h"

static double now(void) {{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}}

int main(int argc, char** argv) {{
  long n = argc > 1 ? atol(argv[1]) : 200000;
  double state[QUADCRAWL_N_STATE], inputs[QUADCRAWL_N_INPUT], outputs[QUADCRAWL_N_OUTPUT];
  double p[12], v[12], a[12], cy[3], sink = 0.0;
  long i;
  int leg, k;
  quadcrawl_fpfc_initial_state(0.0, state);
  quadcrawl_foot_plan(0.0, p, v, a);
  for (k = 0; k < QUADCRAWL_N_INPUT; ++k) inputs[k] = 0.0;
  quadcrawl_fpfc_step(state, inputs, state, outputs);
  inputs[QUADCRAWL_INPUT_USE_CONTACT] = 1.0;
  inputs[QUADCRAWL_INPUT_USE_ATTITUDE] = 1.0;
  double t0 = now();
  for (i = 0; i < n; ++i) {{
    /* 1 kHz ticks, perfect tracking (measured = last command), a tilt sweeping through
       the thresholds, the swinging foot unloaded */
    inputs[QUADCRAWL_INPUT_T] = 1e-3 * (double)i;
    inputs[QUADCRAWL_INPUT_ROLL] = 1e-3 * (double)(i % 200 - 100);
    inputs[QUADCRAWL_INPUT_PITCH] = -0.7e-3 * (double)(i % 300 - 150);
    for (leg = 0; leg < 4; ++leg) {{
      inputs[QUADCRAWL_INPUT_LF_FORCE + leg] =
          state[QUADCRAWL_STATE_LF_SWING + leg * (QUADCRAWL_STATE_RF_SWING -
                                                  QUADCRAWL_STATE_LF_SWING)]
              > 0.5 ? 0.0 : 800.0;
      for (k = 0; k < 3; ++k)
        inputs[QUADCRAWL_INPUT_LF_CY_UP + 3 * leg + k] =
            outputs[QUADCRAWL_OUTPUT_LF_CY_UP_CMD + 3 * leg + k];
    }}
    quadcrawl_fpfc_step(state, inputs, state, outputs);
    sink += outputs[QUADCRAWL_OUTPUT_LF_CY_UP_CMD];
  }}
  double t1 = now();
  /* leg IK over 1024 foot tips spread over the workspace box (leg frame) */
  static double points[1024][3];
  for (i = 0; i < 1024; ++i) {{
    points[i][0] = -0.2 + 0.4 * (double)((i * 37) % 1024) / 1024.0;
    points[i][1] = -0.1 + 0.2 * (double)((i * 91) % 1024) / 1024.0;
    points[i][2] = 0.62 + 0.3 * (double)((i * 53) % 1024) / 1024.0;
  }}
  double t2a = now();
  for (i = 0; i < n; ++i) {{
    quadcrawl_leg_ik(points[i & 1023], cy);
    sink += cy[0];
  }}
  double t2 = now();
  printf("step_ns %.3f\nik_ns %.3f\nsink %.6g\n", 1e9 * (t1 - t0) / (double)n,
         1e9 * (t2 - t2a) / (double)n, sink);
  return 0;
}}
"""


#: Every timing is the best of this many runs (the machine is shared).
REPEATS = 3


def per_call(function, repeat: int) -> float:
    """Best-of-REPEATS mean time per call [s]."""
    best = float("inf")
    for _ in range(REPEATS):
        start = time.perf_counter()
        for _ in range(repeat):
            function()
        best = min(best, (time.perf_counter() - start) / repeat)
    return best


def random_feet(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.1, 0.1, n),
                            rng.uniform(0.62, 0.92, n)])


def step_inputs(design, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Realistic states and inputs along the plan (one per millisecond)."""
    controller = FpfcController.from_design(design)
    gait = controller.model.gait  # the gait the design walks, as the exported step
    times = 1e-3 * np.arange(n)
    lengths = np.stack([inverse_kinematics(design.leg, gait.foot(leg, times, "leg")[0])
                        for leg in LEGS], axis=1)
    rng = np.random.default_rng(1)
    u = np.stack([pack_inputs(t, r, p, (800.0,) * 4, cy) for t, r, p, cy in
                  zip(times, rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), lengths,
                      strict=True)])
    return controller.initial_state(times - 1e-3), u


def bench_c_loop(folder: Path, n: int) -> dict[str, float]:
    main = folder / "bench_main.c"
    main.write_text(BENCH_MAIN.format(marker=MARKER))
    sources = [main] + [folder / name for name in codegen.C_SOURCES]
    program = compile_executable(sources, folder / "bench_main")
    best = {"step_c_loop_s": float("inf"), "ik_c_loop_s": float("inf")}
    for _ in range(REPEATS):
        result = subprocess.run([str(program), str(n)], capture_output=True, text=True,
                                check=True)
        values = dict(line.split() for line in result.stdout.splitlines())
        best["step_c_loop_s"] = min(best["step_c_loop_s"], float(values["step_ns"]) * 1e-9)
        best["ik_c_loop_s"] = min(best["ik_c_loop_s"], float(values["ik_ns"]) * 1e-9)
    return best


def pybullet_ik(design, feet: np.ndarray, leg: str = "RF", iterations: int = 1000,
                threshold: float = 1e-10) -> tuple[float, float]:
    """Mean time per point [s] and the worst foot error [m] of PyBullet's iterative IK.

    PyBullet solves for every movable joint of the URDF (the ankle is free there, so the
    leg is redundant); ``iterations`` and ``threshold`` are its ``maxNumIterations`` and
    ``residualThreshold`` (its defaults are 20 and 1e-4).
    """
    import pybullet

    from quadcrawl.kinematics.joints import joint_limits
    from quadcrawl.model.urdf import foot_frame, urdf_text

    text = urdf_text(design, joint_limits(design.leg, design.cylinders).rows())
    client = pybullet.connect(pybullet.DIRECT)
    try:
        with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as handle:
            handle.write(text)
        robot = pybullet.loadURDF(handle.name, useFixedBase=True, physicsClientId=client)
        names = {pybullet.getJointInfo(robot, j, physicsClientId=client)[12].decode(): j
                 for j in range(pybullet.getNumJoints(robot, physicsClientId=client))}
        link = names[foot_frame(leg)]
        movable = [j for j in range(pybullet.getNumJoints(robot, physicsClientId=client))
                   if pybullet.getJointInfo(robot, j, physicsClientId=client)[2]
                   != pybullet.JOINT_FIXED]
        targets = [leg_to_body(p, design.hips.of(leg)).tolist() for p in feet]
        elapsed = float("inf")
        for _ in range(REPEATS):
            start = time.perf_counter()
            solutions = [pybullet.calculateInverseKinematics(
                robot, link, target, maxNumIterations=iterations, residualThreshold=threshold,
                physicsClientId=client) for target in targets]
            elapsed = min(elapsed, (time.perf_counter() - start) / len(feet))
        worst = 0.0
        for target, q in zip(targets, solutions, strict=True):
            for j, value in zip(movable, q, strict=True):
                pybullet.resetJointState(robot, j, value, physicsClientId=client)
            state = pybullet.getLinkState(robot, link, computeForwardKinematics=True,
                                          physicsClientId=client)
            worst = max(worst, float(np.linalg.norm(np.subtract(state[4], target))))
        return elapsed, worst
    finally:
        pybullet.disconnect(client)


def pinocchio_ik(design, feet: np.ndarray, leg: str = "RF", tolerance: float = 1e-9
                 ) -> tuple[float, float, float]:
    """Damped least-squares CLIK with Pinocchio: time per point [s], worst error [m], mean
    iterations. The ankle follows -knee/2 (the robot's pantograph) through a 4x3 map."""
    import pinocchio as pin

    from quadcrawl.kinematics.joints import joint_limits, joints_from_foot
    from quadcrawl.model.urdf import JOINTS, foot_frame, joint_name, urdf_text

    model = pin.buildModelFromXML(urdf_text(design, joint_limits(design.leg,
                                                                 design.cylinders).rows()))
    data = model.createData()
    frame = model.getFrameId(foot_frame(leg))
    index = [model.joints[model.getJointId(joint_name(leg, j))].idx_q for j in JOINTS]
    coupling = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0, 0, -0.5]])
    q0 = pin.neutral(model)
    q0[index] = joints_from_foot(design.leg, [design.gait.foot_x, 0.0,
                                              design.gait.stance_height])
    damping = 1e-6 * np.eye(3)
    targets = [leg_to_body(p, design.hips.of(leg)) for p in feet]
    elapsed = float("inf")
    for _ in range(REPEATS):
        worst, iterations = 0.0, 0
        start = time.perf_counter()
        for target in targets:
            q = q0.copy()
            for _ in range(100):
                pin.forwardKinematics(model, data, q)
                pin.updateFramePlacement(model, data, frame)
                error = target - data.oMf[frame].translation
                if np.linalg.norm(error) < tolerance:
                    break
                jac = pin.computeFrameJacobian(model, data, q, frame,
                                               pin.LOCAL_WORLD_ALIGNED)[:3, index] @ coupling
                q[index] += coupling @ (jac.T @ np.linalg.solve(jac @ jac.T + damping, error))
                iterations += 1
            worst = max(worst, float(np.linalg.norm(error)))
        elapsed = min(elapsed, (time.perf_counter() - start) / len(feet))
    return elapsed, worst, iterations / len(feet)


def run(points: int, steps: int, extensions: tuple[str, ...] = ()) -> dict[str, float]:
    design = load_design()
    if extensions:  # the default set and these (e.g. the reflexes of issue 21)
        design = load_design(overrides={"fpfc.extensions": [*design.fpfc.extensions, *(
            name for name in extensions if name not in design.fpfc.extensions)]})
    results: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="quadcrawl-bench-") as name:
        folder = Path(name)
        library.write_files(library.export_files(design), folder)
        compiled = library.load_library(library.build_library(folder))
        results.update(bench_c_loop(folder, 200000))
        module = library.load_python_module(folder / "quadcrawl_generated.py")
        x, u = step_inputs(design, steps)
        state, inputs = x[steps // 2], u[steps // 2]
        results["step_c_ctypes_s"] = per_call(lambda: compiled.fpfc_step(state, inputs), 20000)
        results["step_numpy_module_s"] = per_call(lambda: module.fpfc_step(state, inputs), 30)
        results["step_numpy_module_batch_s"] = per_call(
            lambda: module.module.fpfc_step(x, u), 3) / steps
        casadi = library.CasadiFunctions(FpfcController.from_design(design).model)
        results["step_casadi_s"] = per_call(lambda: casadi.fpfc_step(state, inputs), 2000)
        reference = FpfcController.from_design(design)
        results["step_numpy_reference_batch_s"] = per_call(lambda: reference.step(x, u),
                                                           3) / steps
        feet = random_feet(points)
        results["ik_c_ctypes_s"] = per_call(lambda: compiled.leg_ik(feet[0]), 20000)
        big = random_feet(100000, seed=2)
        results["ik_numpy_batch_s"] = per_call(lambda: inverse_kinematics(design.leg, big),
                                               3) / len(big)
        check = np.array([compiled.leg_ik(p) for p in feet[:200]])
        results["ik_c_vs_numpy_max_error_m"] = float(np.abs(
            check - inverse_kinematics(design.leg, feet[:200])).max())
    results["ik_pybullet_s"], results["ik_pybullet_worst_error_m"] = pybullet_ik(design, feet)
    (results["ik_pybullet_defaults_s"], results["ik_pybullet_defaults_worst_error_m"]) = (
        pybullet_ik(design, feet, iterations=20, threshold=1e-4))
    (results["ik_pinocchio_s"], results["ik_pinocchio_worst_error_m"],
     results["ik_pinocchio_iterations"]) = pinocchio_ik(design, feet)
    results["ratio_pybullet_over_c"] = results["ik_pybullet_s"] / results["ik_c_loop_s"]
    results["ratio_pinocchio_over_c"] = results["ik_pinocchio_s"] / results["ik_c_loop_s"]
    results["ratio_pybullet_defaults_over_c"] = (results["ik_pybullet_defaults_s"]
                                                 / results["ik_c_loop_s"])
    results["ratio_pybullet_over_c_ctypes"] = results["ik_pybullet_s"] / results["ik_c_ctypes_s"]
    results["ratio_pinocchio_over_c_ctypes"] = (results["ik_pinocchio_s"]
                                                / results["ik_c_ctypes_s"])
    return results


def report(results: dict[str, float]) -> str:
    rows = [(k, v) for k, v in results.items()]
    lines = []
    for key, value in rows:
        if key.endswith("_s"):
            lines.append(f"{key:38s} {value * 1e6:12.3f} us")
        else:
            lines.append(f"{key:38s} {value:12.4g}")
    ok_step = results["step_c_loop_s"] < 2e-6
    ok_ik = min(results["ratio_pybullet_over_c"], results["ratio_pinocchio_over_c"]) >= 500
    lines.append(f"target: C step < 2 us in a C loop: {'met' if ok_step else 'MISSED'}")
    lines.append(f"target: generated IK >= 500x faster than PyBullet and Pinocchio: "
                 f"{'met' if ok_ik else 'MISSED'}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=300, help="IK points for the iterative "
                        "solvers")
    parser.add_argument("--steps", type=int, default=4000, help="samples of the batch paths")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--extensions", default="", help="comma-separated FPFC extensions "
                        "run besides the default set (e.g. edge_reflex,slip_reflex)")
    args = parser.parse_args(argv)
    results = run(args.points, args.steps,
                  tuple(name for name in args.extensions.split(",") if name))
    print(json.dumps(results, indent=2) if args.json else report(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
