"""The margins report: Markdown, figures and a JSON summary of a design's crawl stability.

:func:`margins_report` computes everything (:func:`~quadcrawl.stability.margins_case.margins_case`:
margins along one cycle with the Pinocchio centre of mass, optionally a body sway; the
sequence study), draws it (:mod:`quadcrawl.reports.margins_figures`) and returns the
files as bytes; :func:`write_margins_report` writes them with
:func:`quadcrawl.output.write_generated`, refusing to replace a file quadcrawl did not
generate (every target is checked before the first is written).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadcrawl.design.design import Design
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.output import MARKER, check_writable, write_files
from quadcrawl.reports.margins_figures import (
    case_title,
    cycle_figure,
    study_figure,
    sway_figure,
    top_figure,
)
from quadcrawl.reports.page import Table, markdown_table
from quadcrawl.reports.stop_margin import stop_cost_table, stop_sentence
from quadcrawl.schema import quantity
from quadcrawl.stability.design_gait import SwayResult
from quadcrawl.stability.margins import DEFAULT_RATE, MarginTrace
from quadcrawl.stability.margins_case import margins_case
from quadcrawl.stability.sequence_study import STUDY_RATE, SequenceStudy, sequence_study

#: Names of the files of a report.
REPORT = "margins.md"
SUMMARY = "margins.json"
CYCLE_FIGURE = "margins_cycle.png"
TOP_FIGURE = "support_top.png"
SWAY_FIGURE = "sway.png"
STUDY_FIGURE = "sequence_study.png"
STUDY_TABLE = "sequence_study.csv"
#: Steps the progress of :func:`margins_report` counts: the margins, the study, the figures.
MARGINS_STEPS = 3


@dataclass(frozen=True)
class MarginsReport:
    """A computed report.

    Attributes:
        summary: The JSON summary (what ``quadcrawl margins --json`` prints).
        files: File name -> content, in writing order.
    """

    summary: dict[str, Any]
    files: dict[str, bytes]


def _mm(value: float) -> str:
    return quantity(value, "mm", ".1f", 1e3)


def _summary_row(name: str, trace: MarginTrace) -> tuple[str, ...]:
    s = trace.summary()
    event = s["critical_event"] or "between events"
    stop = s["min_stop_margin_m"]
    return (name, _mm(s["min_static_margin_m"]), _mm(s["min_longitudinal_margin_m"]),
            f"{1e3 * s['min_energy_margin_m']:.2f} mm", _mm(s["min_zmp_margin_m"]),
            "" if stop is None else _mm(stop),
            f"{s['critical_time_s']:.3f} s ({event}; on {', '.join(s['critical_stance'])})")


def _summary_table(rows: tuple[tuple[str, ...], ...]) -> list[str]:
    return markdown_table(Table(
        ("case", "static", "longitudinal", "energy (NESM)", "ZMP", "stop",
         "critical instant (static)"), rows, numeric=(1, 2, 3, 4, 5)))


def stop_lines(summary: dict[str, Any]) -> list[str]:
    """The stop margin's paragraph and, with a comparison, the two sways side by side."""
    sentence = stop_sentence(summary)
    if sentence is None:
        return []
    lines = [sentence]
    table = stop_cost_table(summary)
    if table is not None:
        lines += ["", table[0], "", *markdown_table(table[1])]
    return lines


def _events_table(trace: MarginTrace) -> str:
    rows = tuple((f"{e['time_s']:.3f}", f"{e['leg']} {e['kind']}",
                  f"{1e3 * e['static_margin_m']:.1f}", f"{1e3 * e['longitudinal_margin_m']:.1f}",
                  f"{1e3 * e['energy_margin_m']:.2f}") for e in trace.event_margins())
    return "\n".join(markdown_table(Table(
        ("t [s]", "event", "static [mm]", "longitudinal [mm]", "energy [mm]"), rows,
        numeric=(0, 2, 3, 4))))


def _markdown(design: Design, gait: CrawlGait, trace: MarginTrace, base: MarginTrace,
              sway: SwayResult | None, study: SequenceStudy | None, required: float,
              elapsed: float, files: list[str], zmp: bool, summary: dict[str, Any]) -> str:
    com = base.com.mean(axis=0) - base.schedule.body.mean(axis=0)
    lines = [
        f"<!-- {MARKER} (quadcrawl margins) -->",
        f"# Static stability margins: {design.name}",
        "",
        f"Design `{design.source}`, total mass {design.total_mass:.1f} kg (payload "
        f"{design.payload.mass:.1f} kg at {list(design.payload.com)} m in the body frame); "
        f"mean centre of mass relative to the body origin over the cycle "
        f"({com[0]:+.4f}, {com[1]:+.4f}, {com[2]:+.4f}) m (Pinocchio, legs moving).",
        "",
        f"Gait: order {', '.join(gait.sequence)}, duty factor {gait.duty_factor:.3g}, period "
        f"{gait.period:.3g} s, stride {gait.step_length:.3g} m, body speed "
        f"{gait.body_speed:.3g} m/s. Required static margin (design "
        f"`stability.required_margin`): {_mm(required)}.",
        "",
        "## Smallest margins over one cycle",
        "",
    ]
    rows = [_summary_row("fixed body (no sway)", base)]
    if sway is not None:
        rows.append(_summary_row("with body sway", trace))
    lines += _summary_table(tuple(rows))
    if sway is not None:
        ax, ay = sway.sway.amplitude
        lines += [
            "",
            f"Body sway: largest offset {1e3 * ax:.1f} mm along x and {1e3 * ay:.1f} mm along y"
            f" (workspace box +-{1e3 * sway.sway.bounds[0]:.0f} mm, "
            f"+-{1e3 * sway.sway.bounds[1]:.0f} mm); {sway.iterations} optimisations with the "
            "legs' centre-of-mass share updated from Pinocchio; every sample's Pinocchio "
            f"{'ZMP' if zmp else 'static'}"
            f"{' and stop' if design.stability.stoppable else ''} margin meets the requirement"
            + (" (the sway keeps the cart-table ZMP, not the projected centre of mass, "
               "inside: a dynamic, not a static, criterion)." if zmp else "."),
        ]
    stop = stop_lines(summary)
    lines += ["", *stop] if stop else []
    judged = zmp and sway is not None  # the verdict judges what the sway was asked to keep
    worst = float((trace.zmp_static if judged else trace.static).min())
    name, point = ("ZMP", "cart-table ZMP") if judged else ("static", "projected centre of mass")
    if worst >= required - 1e-9:
        verdict = f"The {name} margin stays at or above the required {_mm(required)}."
    elif worst > 0:
        verdict = (f"The {name} margin stays positive but falls below the required "
                   f"{_mm(required)}.")
    else:
        verdict = (f"The {name} margin goes negative: the {point} leaves the support "
                   "polygon.")
    if judged:
        verdict += (f" The static margin of the projected centre of mass, which this sway "
                    f"does not keep, is at least {_mm(float(trace.static.min()))}.")
    lines += [
        "",
        verdict,
        "",
        f"![margins over the cycle]({CYCLE_FIGURE})",
        "",
        "Shaded: the swing of each leg. The three-foot support is evaluated at both ends of",
        "each swing (at a lift-off the foot has left; just before touch-down it has not",
        "landed yet), so the minima at those instants are part of the curves.",
        "",
        f"![support polygons and centre-of-mass path]({TOP_FIGURE})",
        "",
    ]
    if sway is not None:
        lines += [f"![body sway]({SWAY_FIGURE})", ""]
    lines += ["## Margins at the support events", "", _events_table(trace), ""]
    if study is not None:
        lines += [
            "## Sequence study (fixed body)",
            "",
            "Every distinct crawl order (cyclic rotations are the same gait; all start with",
            "LF) at several duty factors; `sway bound` is the smallest inscribed radius of",
            "the three-foot triangles, the largest margin a body sway could reach. Table:",
            f"[{STUDY_TABLE}]({STUDY_TABLE}).",
            "",
            study.markdown(),
            f"![sequence study]({STUDY_FIGURE})",
            "",
        ]
    lines += [
        "## Definitions",
        "",
        "- Centre of mass: Pinocchio `centerOfMass` of the URDF model (body, payload, four",
        "  legs at the gait's joint angles), projected on the ground.",
        "- Static margin: signed distance to the nearest edge of the stance feet's convex",
        "  hull (negative outside). Longitudinal margin: distance to the hull's boundary",
        "  along the walking direction (+x), the smaller of front and rear.",
        "- Energy margin: Messuri-Klein energy stability margin divided by the weight",
        "  (Hirose's NESM): the smallest rise of the centre of mass when tipping about an",
        "  edge; it grows with the square of the static margin on flat ground.",
        "- ZMP: the static margin of the cart-table zero-moment point",
        "  `c - c_z / (g + a_z) a` (centre-of-mass acceleration `a` by central differences),",
        "  a dynamic criterion shown for comparison: the body's accelerations move it.",
        "- Stop: the static margin of the zero-moment point of a braking stop begun at",
        "  the sample, `c + (c_z / g) / T_b * v` (velocity `v` by central differences,",
        "  braking time `T_b`), on the sample's support polygon: a held gait lifts no foot.",
        "",
        f"Computed in {elapsed:.2f} s. Files: {', '.join(files)}.",
        "",
    ]
    return "\n".join(lines)


def report_names(sway: bool, study: bool) -> list[str]:
    """Names of the files a report writes."""
    names = [REPORT, SUMMARY, CYCLE_FIGURE, TOP_FIGURE]
    names += [SWAY_FIGURE] if sway else []
    return names + ([STUDY_FIGURE, STUDY_TABLE] if study else [])


def check_targets(out: str | Path, names: list[str]) -> None:
    """Refuse (before any work) if a target exists and was not generated by quadcrawl.

    Raises:
        QuadcrawlError: Naming the first foreign file.
    """
    check_writable(Path(out) / name for name in names)


def margins_report(design: Design, sequence: tuple[str, ...] | None = None,
                   sway: bool | None = None, rate: float = DEFAULT_RATE,
                   study: bool = True, zmp: bool = False,
                   progress: Callable[[int, int, str], None] | None = None) -> MarginsReport:
    """Compute the margins report of ``design`` (files as bytes, and the JSON summary).

    Args:
        design: The robot.
        sequence: Crawl order; ``None``: the design's ``gait.sequence``.
        sway: Optimise a body sway; ``None``: the design's ``stability.sway``.
        rate: Sampling rate of the margins [Hz].
        study: Include the sequence study (sampled at ``min(rate, 50 Hz)``).
        zmp: Let the sway keep the margin for the cart-table ZMP instead of the COM.
        progress: Called as ``progress(done, total, step)`` before each step.

    Raises:
        NoSwayError: A sway was asked for and none can keep the margin (a verdict).
        TrajectoryError: A sway was asked for and none exists (the reason is given).
    """
    start = time.perf_counter()
    say = progress or (lambda _done, _total, _step: None)
    use_sway = design.stability.sway if sway is None else sway
    steps = MARGINS_STEPS
    say(0, steps, "margins of the fixed body" + (" and the body sway" if use_sway else ""))
    case = margins_case(design, sequence, sway, rate, zmp)
    say(1, steps, "sequence study" if study else "no sequence study")
    table = sequence_study(design, rate=min(rate, STUDY_RATE)) if study else None
    say(2, steps, "figures")
    title = case_title(case)
    trace, reference, required = case.trace, case.reference, case.required
    files: dict[str, bytes] = {
        CYCLE_FIGURE: cycle_figure(trace, required, reference, title),
        TOP_FIGURE: top_figure(trace, required, reference, title),
    }
    if case.sway is not None:
        files[SWAY_FIGURE] = sway_figure(case.sway)
    if table is not None:
        files[STUDY_FIGURE] = study_figure(table)
        files[STUDY_TABLE] = table.csv().encode()
    summary = case.summary()
    elapsed = time.perf_counter() - start
    summary["elapsed_s"] = elapsed
    names = [REPORT, SUMMARY, *files]
    summary["files"] = names
    text = _markdown(design, case.gait, trace, case.base, case.sway, table, required, elapsed,
                     names, zmp, summary)
    body = {"generated_by": f"{MARKER} (quadcrawl margins)", **summary}
    ordered = {REPORT: text.encode(),
               SUMMARY: (json.dumps(body, indent=2, allow_nan=False) + "\n").encode(), **files}
    say(steps, steps, "done")
    return MarginsReport(summary, ordered)


def write_margins_report(report: MarginsReport, out: str | Path) -> list[Path]:
    """Write the report's files into ``out``; nothing is written if a target is foreign.

    Raises:
        QuadcrawlError: A target exists and was not generated by quadcrawl.
    """
    folder = Path(out)
    check_targets(folder, list(report.files))
    return write_files(folder, report.files, "margins")
