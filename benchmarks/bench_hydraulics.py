"""Benchmark of the hydraulic circuit's tick (run by hand: python benchmarks/bench_hydraulics.py).

Measures one 1 ms tick of the reference robot's twelve valve-controlled cylinders and the
supply (quadcrawl.export.hydraulics), for several sub-step counts: the generated C in a C
loop (the issue's number, goal <= 2 us a tick; the best wall and CPU time of ``--repeats``
blocks, the CPU time robust to a loaded machine), the same C through ctypes, and the NumPy
reference. The generated C is compiled with the export's flags (-O2); ``--native`` adds
``-O3 -march=native`` for the C loop. ``--json`` prints the table as JSON.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from quadcrawl.design import load_design
from quadcrawl.export.compiler import compile_executable
from quadcrawl.export.hydraulics import TICK, c_source, hydraulic_functions, io_sizes
from quadcrawl.hydraulics.circuit import Circuit, circuit_step
from quadcrawl.mathbackend.backend import NUMPY
from quadcrawl.output import MARKER

BENCH_MAIN = r"""/* {marker}: benchmark main of bench_hydraulics.py */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

int hydraulic_step(const double** arg, double** res, long long int* iw, double* w, int mem);

static double now(clockid_t clock) {{
  struct timespec ts;
  clock_gettime(clock, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}}

int main(int argc, char** argv) {{
  long n = argc > 1 ? atol(argv[1]) : 100000;
  int repeats = argc > 2 ? atoi(argv[2]) : 5;
  static double state[{state}], next[{state}], u[{n}], y[{n}], v[{n}], f[{n}], means[{means}];
  static const double start[{state}] = {{{start}}};
  const double* arg[4] = {{state, u, y, v}};
  double* res[3] = {{next, f, means}};
  double sink = 0.0, wall = 1e30, cpu = 1e30, w0, c0;
  long i;
  int k, r;
  for (k = 0; k < {state}; ++k) state[k] = start[k];
  for (k = 0; k < {n}; ++k) {{
    u[k] = 0.3 * ((k % 3) - 1); y[k] = 0.01 * k; v[k] = 0.02 * ((k % 5) - 2);
  }}
  for (r = 0; r < repeats; ++r) {{
    w0 = now(CLOCK_MONOTONIC);
    c0 = now(CLOCK_PROCESS_CPUTIME_ID);
    for (i = 0; i < n; ++i) {{
      hydraulic_step(arg, res, 0, 0, 0);
      for (k = 0; k < {state}; ++k) state[k] = next[k];
      u[i % {n}] = -u[i % {n}];
      sink += f[0];
    }}
    c0 = now(CLOCK_PROCESS_CPUTIME_ID) - c0;
    w0 = now(CLOCK_MONOTONIC) - w0;
    if (w0 < wall) wall = w0;
    if (c0 < cpu) cpu = c0;
  }}
  printf("%.6f %.6f %g\n", wall / (double)n * 1e6, cpu / (double)n * 1e6, sink);
  return 0;
}}
"""


def c_loop(circuit: Circuit, substeps: int, ticks: int, native: bool,
           repeats: int = 5) -> tuple[float, float]:
    """Microseconds per tick of the generated C in a C loop: best wall and CPU time of
    ``repeats`` blocks of ``ticks`` (the CPU time leaves out the time a loaded machine
    gives to other processes)."""
    _, outputs = io_sizes(circuit)
    start = circuit.initial_state(np.full(circuit.size, 3000.0))
    main = BENCH_MAIN.format(marker=MARKER, state=circuit.state_size, n=circuit.size,
                             means=dict(outputs)["means"],
                             start=", ".join(repr(float(s)) for s in start))
    with tempfile.TemporaryDirectory() as folder:
        code = Path(folder, "quadcrawl_hydraulics.c")
        code.write_text(c_source(circuit, TICK, substeps), encoding="utf-8")
        bench = Path(folder, "bench.c")
        bench.write_text(main, encoding="utf-8")
        program = compile_executable([code, bench], Path(folder, "bench"),
                                     flags=("-O3", "-march=native") if native else ())
        out = subprocess.run([str(program), str(ticks), str(repeats)], capture_output=True,
                             text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def through_ctypes(circuit: Circuit, substeps: int, ticks: int) -> float:
    """Microseconds per tick of the compiled C called from Python."""
    functions = hydraulic_functions(circuit, substeps=substeps)
    functions.inputs["state"][:] = circuit.initial_state(np.full(circuit.size, 3000.0))
    start = time.perf_counter()
    for _ in range(ticks):
        functions.step()
    return (time.perf_counter() - start) / ticks * 1e6


def numpy_reference(circuit: Circuit, substeps: int, ticks: int) -> float:
    """Microseconds per tick of the NumPy reference (scalars)."""
    state = circuit.initial_state(np.full(circuit.size, 3000.0))
    zeros = [0.0] * circuit.size
    start = time.perf_counter()
    for _ in range(ticks):
        state = circuit_step(NUMPY, circuit, state, zeros, zeros, zeros, TICK, substeps)["state"]
    return (time.perf_counter() - start) / ticks * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--substeps", default="1,2,4,8", help="sub-step counts, comma separated")
    parser.add_argument("--ticks", type=int, default=100000)
    parser.add_argument("--repeats", type=int, default=5, help="blocks of --ticks; the best")
    parser.add_argument("--native", action="store_true")
    parser.add_argument("--ctypes", action="store_true", help="also time the ctypes call")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    circuit = Circuit.from_design(load_design())
    rows = []
    for substeps in (int(s) for s in args.substeps.split(",")):
        wall, cpu = c_loop(circuit, substeps, args.ticks, False, args.repeats)
        row = {"substeps": substeps, "c_loop_us": wall, "c_loop_cpu_us": cpu}
        if args.native:
            wall, cpu = c_loop(circuit, substeps, args.ticks, True, args.repeats)
            row["c_loop_native_us"], row["c_loop_native_cpu_us"] = wall, cpu
        if args.ctypes:
            row["ctypes_us"] = through_ctypes(circuit, substeps, args.ticks // 10)
        row["numpy_us"] = numpy_reference(circuit, substeps, 20)
        rows.append(row)
        if not args.json:
            print(", ".join(f"{k} {v:.3g}" for k, v in row.items()), flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
