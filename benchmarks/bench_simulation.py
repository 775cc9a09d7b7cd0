"""Benchmark and validation runs of ``quadcrawl simulate`` (run by hand; minutes, not seconds).

    python benchmarks/bench_simulation.py rtf [--repeat 3] [--duration 10] [--servo valve]
    python benchmarks/bench_simulation.py paper [--fixed-body] [--paper-law] [--iterations N]
    python benchmarks/bench_simulation.py ablation [--fixed-body] [--paper-law]
    python benchmarks/bench_simulation.py unstable
    python benchmarks/bench_simulation.py random [--count 20] [--workers 2] [--fixed-body]
    python benchmarks/bench_simulation.py terrains [--workers 2] [--json FILE]
    python benchmarks/bench_simulation.py random --count 40 --tilt 3 [--json FILE]
    python benchmarks/bench_simulation.py contacts [--terrains paper-humps,paper-bumps]
    python benchmarks/bench_simulation.py soft [--terrains soft-left]
    python benchmarks/bench_simulation.py all

* ``rtf``: the real-time factor of the full loop at 1 kHz (compiled FPFC and servo model,
  the ideal servo or ``--servo valve``) and of the physics step alone, best of
  ``--repeat`` runs of 10 s on ``paper-humps``, and where a tick's time goes (the loop's
  own phase timers, ``info["tick_us"]``; wall-clock, so on a shared machine compare the
  shares within one run, not runs).
* ``paper``: ``none`` and ``fpfc`` on ``paper-humps`` (box) and ``paper-bumps`` (smooth).
* ``ablation``: ``none``, ``contact``, ``attitude``, ``fpfc`` on both paper terrains.
* ``unstable``: the paper's crawl order (LF, LB, RF, RB) without sway, every controller.
* ``random``: ``fpfc`` (and ``none``) on ``--count`` seeded random terrains (humps 2-8 cm,
  holes up to 5 cm, on a ramp of 2-6 deg or 1-3 steps of 2-6 cm); counts the runs with a
  peak tilt below ``--tilt`` deg (default 5; issue 13: 3), no fall and at most 0.1 s of
  lost support.
* ``terrains``: the ablation of issue 13 on ``ramp``, ``stairs`` and ``mixed``: ``none``,
  ``contact``, ``attitude``, ``fpfc`` and ``fpfc-clock`` (each run long enough for the hind
  feet to cross the last feature, :data:`DURATIONS`).

* ``contacts``: ``fpfc`` with rigid and with compliant feet side by side on ``--terrains``
  (default the paper's two), the support metrics of issue 21 in each row.
* ``soft``: ``none``, ``contact``, ``attitude`` and ``fpfc`` on soft ground (``soft-left``:
  a foot carrying a third of the weight sinks 3 cm); prints whether the attitude law acts
  and how ``contact`` alone compares with ``fpfc`` (issue 21.6: FPFC roll <= 1.5 deg,
  ``contact`` above twice FPFC's).

``--contact compliant|rigid`` chooses the feet of every other case (default: the
library's, ``quadcrawl.simulation.settings.DEFAULT_CONTACT``).
``--json FILE`` appends every run's metrics (one JSON object a line) to ``FILE``.

The reference robot sways (``stability.sway = true``); ``--fixed-body`` runs it without
the sway (its static margin is then 4 mm), ``--paper-law`` with the paper's attitude law
alone (5 deg thresholds, no levelling integral). ``--iterations`` changes PyBullet's solver
iterations, to check that a result does not hinge on the solver.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

from quadcrawl.design import PAPER_ATTITUDE_LAW, PAPER_SEQUENCE, load_design
from quadcrawl.simulation.controllers import with_sequence
from quadcrawl.simulation.loop import simulate
from quadcrawl.simulation.settings import CONTACTS, DEFAULT_CONTACT, DEFAULT_SETTINGS, SimSettings

#: Simulated time of a paper or random run [s]: the hind feet cross every feature.
DURATION = 38.0


#: Simulated time [s] per terrain where :data:`DURATION` is not enough or too much.
DURATIONS = {"ramp": 42.0, "stairs": 36.0, "mixed": 40.0}
#: Issue 13's bound of the lost support of a run [s].
SUPPORT_LOST_LIMIT = 0.1


#: Design change of --fixed-body (--paper-law: PAPER_ATTITUDE_LAW).
FIXED_BODY = {"stability.sway": False}


def _design(overrides: dict, sequence: tuple[str, ...] | None = None):
    design = load_design(overrides=overrides or None)
    return with_sequence(design, sequence) if sequence else design


def _row(label: str, result) -> str:
    m, info = result.metrics, result.info
    fell = f"fell at {info['fall_time_s']:.1f} s" if m["fell"] else "no fall"
    return (f"{label:34s} peak |pitch| {m['peak_pitch_deg']:6.2f} deg  |roll| "
            f"{m['peak_roll_deg']:6.2f} deg  rms {m['rms_pitch_deg']:.2f}/{m['rms_roll_deg']:.2f}"
            f"  {fell:15s} dist {m['distance_m']:5.2f} m  margin min "
            f"{_margin(m['min_static_margin_m'])} p1 {info['p1_static_margin_m']:6.3f} m  "
            f"lost {m.get('support_lost_s', 0.0):5.2f} s  stall {m.get('stall_s', 0.0):5.2f} s"
            f"  attitude {100 * m.get('attitude_active_fraction', 0.0):4.1f} %  force peak "
            f"{m['peak_cylinder_force_n'] / 1e3:5.1f} p99 {m['p99_cylinder_force_n'] / 1e3:5.1f} kN"
            f"  saturated {100 * info['force_saturation_fraction']:.2f} %  rtf "
            f"{result.real_time_factor:.1f}\n{'':34s} {_support(m)}")


def _support(m: dict) -> str:
    """The support metrics of issue 21.3."""
    cop = m.get("min_cop_margin_m")
    return (f"tipping {m.get('tipping_s', 0.0):5.2f} s  lost (period means) "
            f"{m.get('averaged_support_lost_s', 0.0):5.2f} s  cop margin min "
            f"{_margin(cop)} m  stance slip {m.get('max_stance_slip_m', 0.0):.3f} m  "
            f"swing push {m.get('peak_swing_push_n', 0.0) / 1e3:4.2f} kN")


def _margin(value: float | None) -> str:
    return "no support" if value is None else f"{value:6.3f}"


def _one(job: tuple) -> tuple[str, dict, dict, float]:
    label, overrides, sequence, terrain, controller, seed, iterations = job[:7]
    contact = job[7] if len(job) > 7 else CONTACT
    settings = SimSettings(solver_iterations=iterations) if iterations else DEFAULT_SETTINGS
    duration = DURATIONS.get(terrain, DURATION)
    result = simulate(_design(overrides, sequence), terrain, controller, duration, seed=seed,
                      settings=settings, contact=contact)
    info = {k: v for k, v in result.info.items() if k != "terrain"}
    if JSON_FILE:
        with open(JSON_FILE, "a", encoding="utf-8") as handle:
            handle.write(json.dumps({"label": label, "terrain": terrain, "seed": seed,
                                     "controller": controller, "duration_s": duration,
                                     "contact": contact,
                                     "metrics": result.metrics,
                                     "rtf": result.real_time_factor,
                                     "peak_tilt_deg": info["peak_tilt_deg"],
                                     "stall_timeouts": info.get("stall_timeouts", 0)}) + "\n")
    return label, result.metrics, info, result.real_time_factor


#: File that --json appends to ("" : none).
JSON_FILE = ""
#: The feet of every case but ``contacts`` (--contact).
CONTACT = DEFAULT_CONTACT


class _Result:
    def __init__(self, metrics, info, rtf):
        self.metrics, self.info, self.real_time_factor = metrics, info, rtf


def _run_all(jobs: list[tuple], workers: int) -> list[tuple[str, _Result]]:
    if workers <= 1:
        outcomes = [_one(job) for job in jobs]
    else:
        with ProcessPoolExecutor(workers) as pool:
            outcomes = list(pool.map(_one, jobs))
    return [(label, _Result(m, i, r)) for label, m, i, r in outcomes]


def rtf(repeat: int, duration: float = 10.0, servo: str = "ideal") -> None:
    design = load_design(overrides={"hydraulics.servo": servo})
    best = None
    for _ in range(repeat):
        result = simulate(design, "paper-humps", "fpfc", duration)
        if best is None or result.real_time_factor > best.real_time_factor:
            best = result
    info = best.info
    physics_rtf = info["simulated_s"] / info["physics_wall_s"]
    print(f"full loop at 1 kHz (compiled FPFC {info['controller_backend']}, servo "
          f"{info['servo_backend']}): real-time factor {best.real_time_factor:.2f} "
          f"(best of {repeat}); physics step alone {physics_rtf:.2f}")
    total = sum(info["tick_us"].values())
    for phase, micro in info["tick_us"].items():
        print(f"  {phase:10s} {micro:7.1f} us/tick  {100 * micro / total:5.1f} %")
    print(f"  {'total':10s} {total:7.1f} us/tick; setup {info['setup_s']:.2f} s (URDF, terrain, "
          "settling; the C is compiled once per process)")


def paper(overrides: dict, iterations: int, workers: int, controllers: tuple[str, ...]
          ) -> None:
    jobs = [(f"{terrain} {controller}", overrides, None, terrain, controller, None, iterations)
            for terrain in ("paper-humps", "paper-bumps") for controller in controllers]
    for label, result in _run_all(jobs, workers):
        print(_row(label, result), flush=True)


def unstable(workers: int) -> None:
    jobs = [(f"paper order, no sway, {controller}", FIXED_BODY, PAPER_SEQUENCE, terrain,
             controller, None, 0)
            for terrain in ("flat", "paper-humps")
            for controller in ("none", "contact", "attitude", "fpfc")]
    for label, result in _run_all(jobs, workers):
        print(_row(label + " " + result.info["terrain"]["name"], result), flush=True)


def terrains(workers: int, controllers: tuple[str, ...]) -> None:
    jobs = [(f"{terrain} {controller}", {}, None, terrain, controller, None, 0)
            for terrain in ("ramp", "stairs", "mixed") for controller in controllers]
    for label, result in _run_all(jobs, workers):
        print(_row(label, result), flush=True)


def random(count: int, workers: int, overrides: dict, controllers: tuple[str, ...],
           tilt_limit: float = 5.0, first: int = 0) -> None:
    jobs = [(f"random-{seed} {controller}", overrides, None, "random", controller, seed, 0)
            for controller in controllers for seed in range(first, first + count)]
    started = time.perf_counter()
    results = _run_all(jobs, workers)
    for controller in controllers:
        rows = [(label, r) for label, r in results if label.endswith(" " + controller)]
        good = 0
        for label, result in rows:
            print(_row(label, result), flush=True)
            tilt = max(result.metrics["peak_pitch_deg"], result.metrics["peak_roll_deg"])
            lost = result.metrics.get("support_lost_s", 0.0)
            good += int(tilt < tilt_limit and not result.metrics["fell"]
                        and lost <= SUPPORT_LOST_LIMIT)
        tilts = sorted(max(r.metrics["peak_pitch_deg"], r.metrics["peak_roll_deg"])
                       for _, r in rows)
        print(f"{controller}: {good} of {len(rows)} random terrains with peak tilt < "
              f"{tilt_limit:g} deg, no fall and at most {SUPPORT_LOST_LIMIT:g} s of lost "
              f"support; peak tilts {json.dumps([round(t, 2) for t in tilts])}")
    print(f"{len(jobs)} runs in {time.perf_counter() - started:.0f} s with {workers} workers")


def contacts(workers: int, terrains_: tuple[str, ...], controllers: tuple[str, ...]) -> None:
    jobs = [(f"{terrain} {controller} {contact}", {}, None, terrain, controller, None, 0,
             contact)
            for terrain in terrains_ for controller in controllers
            for contact in ("rigid", "compliant")]
    for label, result in _run_all(jobs, workers):
        print(_row(label, result), flush=True)


def soft(workers: int, terrains_: tuple[str, ...], controllers: tuple[str, ...]) -> None:
    jobs = [(f"{terrain} {controller}", {}, None, terrain, controller, None, 0)
            for terrain in terrains_ for controller in controllers]
    results = _run_all(jobs, workers)
    for label, result in results:
        print(_row(label, result), flush=True)
    for terrain in terrains_:
        roll = {label.split()[-1]: r.metrics["peak_roll_deg"] for label, r in results
                if label.startswith(terrain + " ")}
        active = {label.split()[-1]: r.metrics["attitude_active_fraction"]
                  for label, r in results if label.startswith(terrain + " ")}
        if "fpfc" in roll and "contact" in roll:
            print(f"{terrain}: fpfc roll {roll['fpfc']:.2f} deg (goal <= 1.5), contact "
                  f"{roll['contact']:.2f} deg = {roll['contact'] / max(roll['fpfc'], 1e-9):.1f} "
                  f"x fpfc's (goal > 2); attitude law active "
                  f"{100 * active['fpfc']:.1f} % of the fpfc run", flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("rtf", "paper", "ablation", "unstable", "random",
                                         "terrains", "contacts", "soft", "all"))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated time of an rtf run [s]")
    parser.add_argument("--servo", choices=("ideal", "valve"), default="ideal",
                        help="servo model of an rtf run")
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fixed-body", action="store_true")
    parser.add_argument("--paper-law", action="store_true")
    parser.add_argument("--iterations", type=int, default=0)
    parser.add_argument("--tilt", type=float, default=5.0)
    parser.add_argument("--first", type=int, default=0, help="first random seed")
    parser.add_argument("--controllers", default="", help="comma-separated, to override")
    parser.add_argument("--json", default="")
    parser.add_argument("--contact", choices=CONTACTS, default=DEFAULT_CONTACT)
    parser.add_argument("--terrains", default="", help="comma-separated, for contacts/soft")
    args = parser.parse_args(argv)
    global JSON_FILE, CONTACT
    JSON_FILE = args.json
    CONTACT = args.contact
    named = tuple(t for t in args.terrains.split(",") if t)
    chosen = tuple(c for c in args.controllers.split(",") if c)
    overrides = {**(FIXED_BODY if args.fixed_body else {}),
                 **(dict(PAPER_ATTITUDE_LAW) if args.paper_law else {})}
    if args.what in ("rtf", "all"):
        rtf(args.repeat, args.duration, args.servo)
    if args.what in ("paper", "all"):
        paper(overrides, args.iterations, args.workers, chosen or ("none", "fpfc"))
    if args.what in ("ablation", "all"):
        paper(overrides, args.iterations, args.workers,
              ("none", "contact", "attitude", "fpfc"))
    if args.what in ("unstable", "all"):
        unstable(args.workers)
    if args.what in ("random", "all"):
        random(args.count, args.workers, overrides, chosen or ("fpfc", "none"), args.tilt,
               args.first)
    if args.what in ("terrains", "all"):
        terrains(args.workers, chosen or ("none", "contact", "attitude", "fpfc", "fpfc-clock"))
    if args.what in ("contacts", "all"):
        contacts(args.workers, named or ("paper-humps", "paper-bumps"), chosen or ("fpfc",))
    if args.what in ("soft", "all"):
        soft(args.workers, named or ("soft-left",),
             chosen or ("none", "contact", "attitude", "fpfc"))


if __name__ == "__main__":
    main()
