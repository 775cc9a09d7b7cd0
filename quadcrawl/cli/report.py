"""``quadcrawl report``: the whole pipeline on a design, as one self-contained page.

Writes into ``--out``: ``index.html`` (every figure embedded, no other file needed to view
it), ``report.md`` (its Markdown source, figures in ``figures/``), ``report.json`` (every
number behind the page), ``derive/`` (equations and workspace summary), ``export/`` (the
generated C and NumPy code) and ``margins/`` (the sequence study). Every target is checked
before the pipeline starts: nothing is written if one exists that quadcrawl did not
generate. Progress goes to stderr.

Exit codes: 0 every stage passed; 1 a stage failed or could not run (the page is written
and says which and why); 2 an error before the pipeline (bad design or option, a foreign
file in the way).
"""

from __future__ import annotations

import argparse
import sys
import time

from quadcrawl.cli.common import (
    DURATION,
    add_design_argument,
    add_json_argument,
    design_of,
    only_with,
    output_dir,
    print_result,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``quadcrawl report``."""
    add_design_argument(parser)
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder (index.html, report.md, report.json, ...)")
    parser.add_argument("--duration", type=DURATION, metavar="S",
                        default=None,
                        help="simulated time of each two-hump run [s] (default: long enough "
                             "to cross both humps)")
    parser.add_argument("--stages", metavar="LIST", default=None,
                        help="comma-separated subset of derive,gait,margins,export,"
                             "hydraulics,simulation (default: all)")
    add_json_argument(parser)


def _check_stages(stages: tuple[str, ...], text: str) -> None:
    """Refuse an empty or unknown ``--stages`` list before anything runs."""
    from quadcrawl.errors import QuadcrawlError
    from quadcrawl.reports.pipeline import STAGES

    names = [name for name, _ in STAGES]
    shown = text if len(text) <= 80 else text[:77] + "..."
    if not stages:
        raise QuadcrawlError(f"--stages {shown!r}: names no stage; expected a comma-separated "
                             f"list of {','.join(names)}")
    unknown = [s for s in stages if s not in names]
    if unknown:
        raise QuadcrawlError(f"--stages: unknown stage(s) {', '.join(unknown)[:80]}; expected "
                             f"some of {','.join(names)}")


def _progress(line: str) -> None:
    """The report's lines, through the one progress display (kept above any bar)."""
    from quadcrawl.cli.progress import Progress

    Progress("report", 1, stream=sys.stderr).message(f"quadcrawl report: {line}")


def run(args: argparse.Namespace) -> int:
    """Run the pipeline, write the page; exit 0 if every stage passed, else 1."""
    from quadcrawl.reports.pipeline import check_targets, report_targets, run_report, write_report

    start = time.perf_counter()
    design = design_of(args)
    stages = None if args.stages is None else tuple(
        part.strip() for part in args.stages.split(",") if part.strip())
    if stages is not None:
        _check_stages(stages, args.stages)
    only_with("the simulation stage", stages is None or "simulation" in stages,
              add="add simulation to --stages", duration=args.duration is not None)
    out = output_dir(args.out)
    check_targets(out, report_targets(design))
    report = run_report(design, progress=_progress, simulation_duration=args.duration,
                        stages=stages)
    written = write_report(report, out)
    if args.json:
        print_result("report", out, [path.relative_to(out) for path in written],
                     "PASSED" if report.exit_code == 0 else "FAILED",
                     index=str(out / "index.html"),
                     stages=[{"name": s.name, "status": s.status.value, "verdict": s.verdict}
                             for s in report.stages],
                     exit_code=report.exit_code, elapsed_s=time.perf_counter() - start)
        return report.exit_code
    for stage in report.stages:
        print(f"{stage.status.value.upper():8s} {stage.name:10s} {stage.verdict}")
    print(f"wrote {len(written)} files to {out}; open {out / 'index.html'} "
          f"({time.perf_counter() - start:.0f} s)")
    return report.exit_code
