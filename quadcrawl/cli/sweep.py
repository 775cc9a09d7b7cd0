"""``quadcrawl sweep``: run a study (gains, payloads, terrains, controllers) and report it.

``quadcrawl sweep STUDY.toml --out DIR [--workers N] [--scheduler ADDRESS] [--resume]``
checks the whole study first (nothing runs if an entry is invalid), then runs it on a
local process pool (``--workers``, default: the usable cores) or on an existing Dask
distributed cluster (``--scheduler tcp://host:8786``; needs ``pip install
'quadcrawl[cluster]'``). Each finished run is appended to ``DIR/results.csv`` and written
to ``DIR/runs/<run_id>.json`` at once; ``--resume`` continues an interrupted sweep and runs
only what is missing (``--retry-errors`` also runs the failed runs again). Progress (runs
done, falls, errors, time left) goes to stderr. At the end the report is written:
``report.md``, ``summary.json``, figures and replay designs (see
:mod:`quadcrawl.reports.sweep`). ``--check`` validates the study and lists its
runs without running anything.

Exit codes: 0 every run was recorded (falls and failed runs are results, counted in the
summary); 1 every run failed (nothing was measured; the messages are in results.csv);
2 the study, the output folder (another sweep writing there, a report file
quadcrawl did not write) or the cluster is unusable (nothing ran); 130 interrupted by
Ctrl-C or SIGTERM (the workers are stopped, every finished run is kept; ``--resume``
continues).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from quadcrawl.cli.common import add_json_argument, integer_at_least, only_with, print_result
from quadcrawl.cli.progress import Progress
from quadcrawl.schema import MAX_WORKERS

#: Exit code of a sweep none of whose runs succeeded.
EXIT_ALL_FAILED = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``quadcrawl sweep``."""
    parser.add_argument("study", metavar="STUDY.toml", help="the study file")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="output folder (results.csv, runs/, report.md, figures); "
                             "required unless --check")
    where = parser.add_mutually_exclusive_group()  # a cluster brings its own workers
    where.add_argument("--workers", type=integer_at_least(1, MAX_WORKERS), metavar="N",
                       default=None,
                       help="local worker processes (default: the usable cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run on this Dask distributed scheduler, e.g. tcp://host:8786, "
                            "instead of local processes")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep in --out: run only the missing runs")
    parser.add_argument("--retry-errors", action="store_true",
                        help="with --resume: also run again the runs that failed (status "
                             "error), e.g. after fixing their cause")
    parser.add_argument("--no-report", action="store_true",
                        help="record the runs only; write no report")
    parser.add_argument("--check", action="store_true",
                        help="validate the study and list its runs; run nothing (the "
                             "options of a run are refused with it)")
    parser.add_argument("--runner", default=None, metavar="NAME",
                        help="what a run does: 'simulation' (default), 'synthetic' (a "
                             "cheap stand-in that exercises the sweep machinery; its made-up "
                             "numbers are labelled so in the results and the report) or "
                             "'module:function'; --resume needs the runner the sweep began "
                             "with")
    add_json_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the sweep, then write its report."""
    from quadcrawl.errors import QuadcrawlError
    from quadcrawl.output import check_folder
    from quadcrawl.reports.sweep import check_report_targets
    from quadcrawl.studies.spec import load_study
    from quadcrawl.studies.sweep import check_scheduler_address, resolve_runner, run_sweep
    from quadcrawl.studies.sweep_lock import FolderLock

    only_with("a run (not --check)", not args.check, add="drop --check",
              out=args.out is not None, resume=args.resume, retry_errors=args.retry_errors,
              workers=args.workers is not None, scheduler=args.scheduler is not None,
              runner=args.runner is not None, no_report=args.no_report)
    study = load_study(args.study)
    if args.check:
        return _check(study, args.json)
    runner = "simulation" if args.runner is None else args.runner
    resolve_runner(runner)
    if args.scheduler is not None:
        try:
            check_scheduler_address(args.scheduler)
        except QuadcrawlError as error:
            raise QuadcrawlError(f"--scheduler: {error}") from error
    if args.out is None:
        raise QuadcrawlError("--out DIR is required to run the sweep (or give --check)")
    check_folder(args.out)
    if not args.no_report:
        check_report_targets(study, args.out)
    printer = _Progress(sys.stderr)
    with _sigterm_as_interrupt():
        try:
            summary = run_sweep(study, args.out, workers=args.workers,
                                scheduler=args.scheduler, resume=args.resume,
                                retry_errors=args.retry_errors, runner=runner,
                                progress=printer)
        finally:
            printer.finish()
        report: dict[str, Any] = {}
        files = ["results.csv", "study.json", "runs/"]
        if not args.no_report:
            from quadcrawl.reports.sweep import sweep_report, write_sweep_report

            with FolderLock(args.out):
                computed = sweep_report(study, args.out)
                write_sweep_report(computed, args.out)
            report = computed.summary
            files += list(computed.files)
    all_failed = bool(summary.total) and summary.errors == summary.total
    data = {"runs_total": summary.total, "runs_skipped": summary.skipped,
            "runs_new": summary.new, "ok": summary.ok, "fell": summary.fell,
            "errors": summary.errors, "elapsed_s": summary.elapsed_s,
            "runs_per_minute": summary.runs_per_minute, "workers": summary.workers,
            "controllers": report.get("controllers", {}), "runner": runner,
            "simulated": report.get("simulated", runner == "simulation")}
    if args.json:
        print_result("sweep", args.out, files, "ALL RUNS FAILED" if all_failed else "RECORDED",
                     **data)
    else:
        where = f"{summary.workers} worker(s)" if summary.workers else args.scheduler
        print(f"{study.name}: {summary.new} run(s) done now ({summary.skipped} before) on "
              f"{where} in {summary.elapsed_s:.1f} s, {summary.runs_per_minute:.1f} runs/min; "
              f"of {summary.total}: {summary.ok} ok, {summary.fell} fell, {summary.errors} "
              f"error(s)")
        if report:
            print(f"report: {args.out}/report.md")
    return EXIT_ALL_FAILED if all_failed else 0


def _raise_interrupt(signum: int, frame: Any) -> None:
    from quadcrawl.errors import Interrupted, note_signal

    note_signal(signum)
    raise Interrupted(signum)


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Handle SIGTERM like Ctrl-C within the block (in the main thread).

    KeyboardInterrupt stops the workers and the command exits 130; the previous handler
    comes back after the block.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _check(study: Any, as_json: bool) -> int:
    if as_json:
        print_result("sweep", None, [], "VALID", runs=[spec.to_json() for spec in study.runs])
        return 0
    print(f"{study.source}: valid; {len(study.runs)} run(s) of {study.duration:g} s: "
          f"{len(study.controllers)} controller(s) x {len(study.terrains)} terrain(s) x "
          f"{len(study.runs) // max(len(study.controllers) * len(study.terrains), 1)} design "
          "variant(s)")
    for spec in study.runs[:20]:
        values = ", ".join(f"{k}={v}" for k, v in spec.overrides_dict().items())
        print(f"  {spec.run_id}  {spec.controller:8s} {spec.terrain_label:14s} seed "
              f"{spec.seed:<5d} {values}")
    if len(study.runs) > 20:
        print(f"  ... and {len(study.runs) - 20} more")
    return 0


class _Progress:
    """The sweep's progress callback: a bar on a terminal, a line every few s in a log."""

    def __init__(self, stream: Any, every: float = 5.0):
        self.stream = stream
        self.every = every
        self.display: Progress | None = None

    def __call__(self, state: Any) -> None:
        if self.display is None:
            self.display = Progress("sweep", state.total, "runs", self.stream, self.every)
        result, spec = state.last, state.last_spec
        if result is not None and result.status == "error":
            self.display.message(f"sweep: run {spec.run_id} ({spec.controller}, "
                                 f"{spec.terrain_label}) failed: {result.message}")
        counts = f"{state.fell} fell, {state.errors} error(s)"
        eta = "" if state.eta_s is None else f", about {_duration(state.eta_s)} left"
        rate = f", {state.runs_per_minute:.1f} runs/min" if state.new else ""
        self.display.update(state.done, counts, log_detail=f" ({counts}){rate}{eta}")

    def finish(self) -> None:
        if self.display is not None:
            self.display.close()


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
