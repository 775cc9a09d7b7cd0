"""``quadcrawl simulate``: the robot crawls over a terrain in PyBullet, with and without FPFC.

Writes into ``--out``, per controller, ``<controller>.csv`` (time series) and
``frames_<controller>.png`` (rendered frames, cf. the paper's Fig 8), and for all of them
``pitch.png`` and ``roll.png`` (cf. Figs 9-10, every controller on one axis) and
``simulate.json`` (the metrics). A progress bar goes to stderr; ``--json`` prints the
metrics on stdout. Nothing is written over a file quadcrawl did not generate.

Exit codes: 0 the runs finished (a fall is a result, not an error); 2 an error.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from quadcrawl.cli.common import (
    DURATION,
    add_design_argument,
    add_json_argument,
    design_of,
    integer_at_least,
    only_with,
    output_dir,
    print_result,
)
from quadcrawl.cli.progress import Progress
from quadcrawl.simulation.settings import CONTACTS, DEFAULT_CONTACT

#: The controllers ``both`` stands for.
BOTH = ("none", "fpfc")
#: Default simulated time [s]: long enough for the hind feet to cross ``paper-humps``.
DEFAULT_DURATION = 38.0
#: Default number of rendered frames per run.
DEFAULT_FRAMES = 8


def _controllers(text: str) -> tuple[str, ...]:
    from quadcrawl.simulation.controllers import CONTROLLERS

    names: list[str] = []
    for part in text.split(","):
        name = part.strip()
        for one in (BOTH if name == "both" else (name,)):
            if one not in CONTROLLERS:
                raise argparse.ArgumentTypeError(
                    f"unknown controller {one!r}: expected 'both' or a comma-separated list "
                    f"of {', '.join(CONTROLLERS)}")
            if one not in names:
                names.append(one)
    return tuple(names)




def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``quadcrawl simulate``."""
    add_design_argument(parser)
    parser.add_argument("--terrain", default="paper-humps", metavar="NAME|FILE",
                        help="flat, paper-humps, paper-bumps, holes, rough, random, ramp, "
                             "stairs, mixed, soft-left or a "
                             "terrain TOML file (default: paper-humps)")
    parser.add_argument("--controller", type=_controllers, default=BOTH,
                        metavar="LIST", help="comma-separated controllers: none, fpfc, "
                                             "contact, attitude, fpfc-clock, or both (= none,fpfc; "
                                             "default)")
    parser.add_argument("--contact", choices=CONTACTS, default=DEFAULT_CONTACT,
                        help="the feet: rubber pads of the design's [feet] stiffness and "
                             "damping (compliant) or rigid spheres (rigid); default "
                             f"{DEFAULT_CONTACT}")
    parser.add_argument("--duration", type=DURATION,
                        default=DEFAULT_DURATION, metavar="S",
                        help=f"simulated time per run [s] (default {DEFAULT_DURATION:g})")
    parser.add_argument("--seed", type=integer_at_least(0, 2**32 - 1), default=None, metavar="N",
                        help="seed of the rough and random terrains and of a terrain "
                             "file's [rough] without its own (default 0; refused on a terrain "
                             "that takes none)")
    parser.add_argument("--frames", type=integer_at_least(0, 10_000), default=DEFAULT_FRAMES,
                        metavar="N",
                        help=f"rendered frames per run (default {DEFAULT_FRAMES}; 0: none)")
    parser.add_argument("--servo", choices=("ideal", "valve"), default=None,
                        help="servo model: ideal velocity servos, or servo valves with chamber "
                             "pressures and one pump and accumulator (default: the design's "
                             "hydraulics.servo)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_json_argument(parser)
    parser.add_argument("--gui", action="store_true",
                        help="watch in PyBullet's GUI (paced to real time)")


def run(args: argparse.Namespace) -> int:
    """Run ``quadcrawl simulate``; return the exit code."""
    from quadcrawl.reports.simulation import report_files, summary, write_report
    from quadcrawl.simulation.loop import simulate
    from quadcrawl.simulation.terrain import load_terrain, uses_seed

    design = design_of(args)
    if args.servo is not None:
        design = replace(design, hydraulics=replace(design.hydraulics, servo=args.servo))
    terrain = load_terrain(args.terrain, args.seed)
    only_with("a seeded terrain", args.seed is None or uses_seed(args.terrain),
              add="choose rough, random or a terrain file whose [rough] has no seed",
              seed=args.seed is not None)
    out = output_dir(args.out)
    results = []
    started = time.perf_counter()
    for controller in args.controller:
        bar = Progress(controller, 100, "%")
        try:
            results.append(simulate(design, terrain, controller, args.duration, seed=args.seed,
                                    gui=args.gui, progress=bar.fraction, frames=args.frames,
                                    contact=args.contact))
        finally:
            bar.close()
    written = write_report(report_files(results), out)
    data = summary(results)
    fell = [r.controller for r in results if r.metrics["fell"]]
    verdict = f"FELL: {', '.join(fell)}" if fell else "NO FALL"
    if args.json:
        print_result("simulate", out, [path.name for path in written], verdict,
                     fell=fell, runs=data["runs"], real_time_factor=data["real_time_factor"])
    else:
        for result in results:
            m = result.metrics
            fell = f", fell at {result.info['fall_time_s']:.1f} s" if m["fell"] else ""
            print(f"{result.controller:>9s}: peak |pitch| {m['peak_pitch_deg']:.2f} deg, "
                  f"peak |roll| {m['peak_roll_deg']:.2f} deg, distance {m['distance_m']:.2f} m, "
                  f"peak cylinder force {m['peak_cylinder_force_n'] / 1000:.1f} kN, "
                  f"support lost {m['support_lost_s']:.2f} s (tipping {m['tipping_s']:.2f} s)"
                  f"{fell}")
            if "min_supply_pressure_pa" in m:
                print(f"{'':>9s}  supply min {m['min_supply_pressure_pa'] / 1e6:.1f} MPa, pump "
                      f"mean {m['mean_pump_flow_l_min']:.1f} l/min (saturated "
                      f"{100 * m['pump_saturated_fraction']:.0f} %), hydraulic energy "
                      f"{m['hydraulic_energy_j'] / 1000:.1f} kJ, tracking rms "
                      f"{1000 * m['tracking_rms_m']:.2f} mm")
        print(f"{verdict} (a fall is a result: the exit code stays 0)")
        print(f"real-time factor {data['real_time_factor']:.1f} "
              f"({time.perf_counter() - started:.1f} s in all); files in {out}")
    return 0
