"""Stages 4-5 of ``quadcrawl report``: stability margins and the two-hump simulation."""

from __future__ import annotations

import time
from typing import Any

from quadcrawl.design.design import MCGHEE_FRANK_SEQUENCE, PAPER_SEQUENCE, Design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.reports.page import Block, Figure, Paragraph, Table
from quadcrawl.reports.stage import (
    COMPARED_CONTROLLERS,
    Progress,
    StageResult,
    Status,
    json_ready,
    mm,
)

#: Terrain of the paper's validation (section 5, Figs 9-10), walked by COMPARED_CONTROLLERS.
TERRAIN = "paper-humps"
#: The paper's payload requirement (section 1): roll and pitch below 5 deg.
TILT_LIMIT_DEG = 5.0
#: The paper's reported peaks (section 5) [deg], for comparison.
PAPER_PEAKS_DEG = {"none": {"pitch": 4.8, "roll": 9.5}, "fpfc": {"pitch": 2.3, "roll": 5.7}}
#: Frames rendered of the FPFC run (the paper's Fig 8).
FRAMES = 6


# --- Stage 4: margins -----------------------------------------------------------------


def _orders(design: Design) -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """``(key, label, order)`` of the paper's order and the recommended one.

    The recommended order is the design's own, or McGhee-Frank's when the design walks
    the paper's.
    """
    own = tuple(design.gait.sequence)
    if own == PAPER_SEQUENCE:
        recommended = ("McGhee-Frank", MCGHEE_FRANK_SEQUENCE)
    else:
        recommended = ("design's (McGhee-Frank)" if own == MCGHEE_FRANK_SEQUENCE
                       else "design's", own)
    return (("paper", "paper", PAPER_SEQUENCE), ("recommended", *recommended))


def _order_margins(design: Design, sequence: tuple[str, ...], compare: bool = False
                   ) -> dict[str, Any]:
    """Margins of one order without and (when one exists) with a body sway, and its figures.

    With ``compare`` the sway of the other ``stability.stoppable`` too (the summary's
    ``stop_constraint``: what the stop constraint costs).

    Returns:
        ``no_sway`` and ``with_sway`` (``None`` if no sway exists) summaries, the
        ``sway_error`` that says why none exists, and the ``figures`` drawn here:
        ``cycle``, ``top`` and, with a sway, ``sway`` (PNG bytes).
    """
    from quadcrawl.reports.margins_figures import case_title, cycle_figure, sway_figure, top_figure
    from quadcrawl.stability.margins_case import margins_case

    try:
        case, error = margins_case(design, sequence, sway=True, compare=compare), None
    except QuadcrawlError as failure:  # no sway exists: say why, keep the fixed body
        case, error = margins_case(design, sequence, sway=False), str(failure)
    title = case_title(case)
    figures = {"cycle": cycle_figure(case.trace, case.required, case.reference, title),
               "top": top_figure(case.trace, case.required, case.reference, title)}
    with_sway = None
    if case.sway is not None:
        figures["sway"] = sway_figure(case.sway)
        with_sway = {k: v for k, v in case.summary().items() if k != "no_sway"}
    return {"no_sway": case.base.summary(), "with_sway": with_sway, "sway_error": error,
            "figures": figures}


def _margin_row(label: str, case: str, s: dict[str, Any] | None, error: str | None) -> tuple:
    if s is None:
        return (label, case, "no sway exists", "", "", "", error or "")
    event = s["critical_event"] or "between events"
    stop = s.get("min_stop_margin_m")
    return (label, case, mm(s["min_static_margin_m"]), mm(s["min_longitudinal_margin_m"]),
            f"{1e3 * s['min_energy_margin_m']:.2f} mm", "" if stop is None else mm(stop),
            f"{s['critical_time_s']:.2f} s ({event})")


def _stop_keys(design: Design) -> dict[str, Any]:
    """The keys a fixed body's summary lacks for :func:`_stop_blocks`."""
    return {"required_margin_m": design.stability.required_margin,
            "braking_time_s": design.stability.braking_time,
            "stoppable": design.stability.stoppable}


def _stop_blocks(summary: dict[str, Any]) -> list[Block]:
    """The walked gait's stop margin and what the stop constraint costs (issue 21.4)."""
    from quadcrawl.reports.stop_margin import stop_cost_table, stop_sentence

    sentence = stop_sentence(summary)
    blocks: list[Block] = [] if sentence is None else [Paragraph(sentence)]
    table = stop_cost_table(summary)
    if table is not None:
        blocks += [Paragraph(table[0]), table[1]]
    return blocks


def margins_stage(design: Design) -> StageResult:
    """Margins of the paper's and the recommended order, with and without sway; the study."""
    from quadcrawl.reports.margins_figures import study_figure
    from quadcrawl.stability.sequence_study import sequence_study

    start = time.perf_counter()
    required = design.stability.required_margin
    orders = _orders(design)
    walked_key = "paper" if tuple(design.gait.sequence) == PAPER_SEQUENCE else "recommended"
    results = {key: _order_margins(design, seq, compare=key == walked_key
                                   and design.stability.stoppable)
               for key, _, seq in orders}
    study = sequence_study(design, rate=50.0)
    rows = []
    for key, label, seq in orders:
        r = results[key]
        rows.append(_margin_row(f"{label} {','.join(seq)}", "fixed body", r["no_sway"], None))
        rows.append(_margin_row(f"{label} {','.join(seq)}", "body sway", r["with_sway"],
                                r["sway_error"]))
    walked = results[walked_key]
    configured = walked["with_sway"] if design.stability.sway else walked["no_sway"]
    threshold = required if design.stability.sway else 0.0
    worst = None if configured is None else configured["min_static_margin_m"]
    ok = worst is not None and worst >= threshold - 1e-9
    mode = "with body sway" if design.stability.sway else "fixed body"
    if ok:
        verdict = (f"the design's gait ({mode}) is statically stable: smallest static margin "
                   f"{mm(worst)}")
    elif worst is None:
        verdict = f"the design asks for a body sway and none exists: {walked['sway_error']}"
    else:
        verdict = (f"the design's gait ({mode}) is not statically stable enough: smallest "
                   f"static margin {mm(worst)}, needs at least {mm(threshold)}")
    paper_fixed = results["paper"]["no_sway"]["min_static_margin_m"]
    blocks: list[Block] = [
        Paragraph(f"Whole-robot centre of mass from Pinocchio (legs moving, payload "
                  f"included) over one cycle at 100 Hz plus every lift-off and touch-down; "
                  f"margins to the stance feet's support polygon. Required static margin "
                  f"of a body sway (`stability.required_margin`): {mm(required)}. The "
                  f"design walks {'with' if design.stability.sway else 'without'} a body "
                  "sway, so the verdict asks for "
                  + (f"at least {mm(required)}." if design.stability.sway else
                     "a positive margin (the centre of mass inside the support polygon at "
                     "every instant).")),
        Table(("order", "body", "static", "longitudinal", "energy (NESM)", "stop",
               "critical"), tuple(rows), numeric=(2, 3, 4, 5)),
        *_stop_blocks(walked["with_sway"] or {**walked["no_sway"], **_stop_keys(design)}),
        Paragraph(f"The paper's order with a fixed body: smallest static margin "
                  f"{mm(paper_fixed)}"
                  + (": the centre of mass leaves the support triangle, so the paper's "
                     "crawl is not statically stable on this robot without a body sway (a "
                     "finding about the paper)." if paper_fixed < 0 else ".")),
    ]
    for key, label, seq in orders:
        r = results[key]
        what = ("with body sway (fixed body dashed)" if r["with_sway"] is not None
                else "fixed body")
        blocks.append(Figure(f"margins_{key}_cycle.png", r["figures"]["cycle"],
                             f"{label} order {','.join(seq)}, {what}: static, longitudinal "
                             "and energy margins over the cycle, swings shaded, minima "
                             "circled."))
        blocks.append(Figure(f"margins_{key}_top.png", r["figures"]["top"],
                             f"{label} order {','.join(seq)}, {what}: support triangle of "
                             "each swing and the centre-of-mass path, top view."))
    own = results["recommended"]
    if own["with_sway"] is not None:
        blocks.append(Figure("margins_sway.png", own["figures"]["sway"],
                             f"Body sway of the {orders[1][1]} order that keeps "
                             f"{mm(required)}."))
    duty = design.gait.duty_factor
    study_rows = tuple((",".join(r.sequence), ",".join(r.mirror), mm(r.min_static),
                        mm(r.min_longitudinal), mm(r.sway_bound))
                       for r in study.rows if abs(r.duty_factor - duty) < 1e-9)
    blocks += [
        Paragraph(f"Sequence study, fixed body: every distinct crawl order at duty factor "
                  f"{duty:g} (all duty factors in `margins/sequence_study.csv` and the "
                  "figure); `sway bound` is the largest margin a body sway could reach."),
        Table(("order", "mirror", "static", "longitudinal", "sway bound"), study_rows,
              numeric=(2, 3, 4)),
        Figure("margins_sequence_study.png", study_figure(study, required),
               "Smallest static margin of every crawl order against the duty factor."),
    ]
    summary = {key: {"label": label, "sequence": list(seq), "no_sway": results[key]["no_sway"],
                     "with_sway": results[key]["with_sway"],
                     "sway_error": results[key]["sway_error"]}
               for key, label, seq in orders}
    return StageResult("margins", "Static stability margins",
                       Status.PASSED if ok else Status.FAILED, verdict,
                       time.perf_counter() - start,
                       json_ready({"required_margin_m": required, "orders": summary}),
                       tuple(blocks), {"margins/sequence_study.csv": study.csv().encode()})


# --- Stage 5: simulation --------------------------------------------------------------


def _simulation_rows(results: dict[str, Any]) -> tuple[tuple[str, ...], ...]:
    from quadcrawl.reports.wording import margin_cell

    rows = []
    for name, r in results.items():
        m = r.metrics
        rows.append((name, f"{m['peak_pitch_deg']:.2f}", f"{m['peak_roll_deg']:.2f}",
                     f"{m['rms_pitch_deg']:.2f}", f"{m['rms_roll_deg']:.2f}",
                     "**yes**" if m["fell"] else "no", f"{m['distance_m']:.2f}",
                     margin_cell(r),
                     f"{m['peak_cylinder_force_n'] / 1e3:.1f}",
                     f"{m['p99_cylinder_force_n'] / 1e3:.1f}", f"{m['support_lost_s']:.2f}",
                     f"{100 * m['attitude_active_fraction']:.0f}", f"{m['stall_s']:.1f}",
                     f"{100 * m['saturated_fraction']:.1f}", f"{r.real_time_factor:.1f}"))
    for name, peaks in PAPER_PEAKS_DEG.items():
        rows.append((f"paper, {name}", f"{peaks['pitch']:.1f}", f"{peaks['roll']:.1f}",
                     *([""] * 12)))
    return tuple(rows)


def simulation_stage(design: Design, duration: float | None = None,
                     progress: Progress | None = None) -> StageResult:
    """Run the paper's two-hump validation without and with FPFC (skipped if absent)."""
    start = time.perf_counter()
    title = "Two-hump validation (paper section 5)"
    try:
        from quadcrawl.reports.simulation import attitude_figure, frame_strip
        from quadcrawl.reports.wording import attitude_fraction, fpfc_parts
        from quadcrawl.simulation.loop import simulate
        from quadcrawl.simulation.terrain import crossing_duration, load_terrain
    except ImportError as error:
        return StageResult("simulation", title, Status.SKIPPED,
                           f"the simulation is not installed ({error})",
                           time.perf_counter() - start)
    terrain = load_terrain(TERRAIN)
    seconds = crossing_duration(design, terrain) if duration is None else duration
    results = {}
    for name in COMPARED_CONTROLLERS:
        marks = iter((0.25, 0.5, 0.75, 2.0))
        mark = [next(marks)]

        def report(fraction: float, name: str = name, mark: list = mark, marks=marks) -> None:
            if progress is not None and fraction >= mark[0]:
                progress(f"    simulation {name}: {100 * mark[0]:.0f} % of {seconds:.0f} s")
                mark[0] = next(marks)

        results[name] = simulate(design, terrain, name, seconds, progress=report,
                                 frames=FRAMES if name == "fpfc" else 0)
        if progress is not None:
            m, info = results[name].metrics, results[name].info
            fell = (f"fell at t = {info['fall_time_s']:.1f} s" if m["fell"] else "no fall")
            progress(f"    simulation {name}: done, peak pitch {m['peak_pitch_deg']:.2f} deg, "
                     f"roll {m['peak_roll_deg']:.2f} deg, {fell}")
    runs = list(results.values())
    contact = None  # the contact handling alone, needed only if the attitude law acted
    if attitude_fraction(results["fpfc"]) > 0.0:
        if progress is not None:
            progress("    simulation contact (FPFC's contact handling alone)")
        contact = simulate(design, terrain, "contact", seconds)
    parts, parts_data = fpfc_parts(terrain.name, results["none"], results["fpfc"], contact)
    fpfc = results["fpfc"].metrics
    worst = max(fpfc["peak_pitch_deg"], fpfc["peak_roll_deg"])
    ok = not fpfc["fell"] and worst <= TILT_LIMIT_DEG
    verdict = (f"with FPFC: peak pitch {fpfc['peak_pitch_deg']:.2f} deg, roll "
               f"{fpfc['peak_roll_deg']:.2f} deg"
               + (", fell" if fpfc["fell"] else ", no fall")
               + (f" (within the paper's {TILT_LIMIT_DEG:g} deg)" if ok else
                  f" (the paper's requirement is {TILT_LIMIT_DEG:g} deg and no fall)"))
    none = results["none"].metrics
    humps = ", ".join(f"{100 * h.height:.0f} cm at x = {h.x:.2f} m" for h in terrain.humps)
    blocks = (
        Paragraph(f"Terrain `{terrain.name}`: box humps under the left feet ({humps}). "
                  f"Each run simulates {seconds:.1f} s at 1 kHz in PyBullet, long enough for "
                  "the hind feet to step past the last hump. `none` plays the planned "
                  "cylinder trajectories open loop (the paper's baseline); `fpfc` runs the "
                  "generated, compiled FPFC step every tick."),
        Table(("controller", "peak pitch [deg]", "peak roll [deg]", "rms pitch [deg]",
               "rms roll [deg]", "fell", "distance [m]", "min margin [mm]",
               "peak force [kN]", "p99 force [kN]", "support lost [s]",
               "attitude active [%]", "stall [s]", "saturated [%]", "real time x"),
              _simulation_rows(results), numeric=tuple(range(1, 15))),
        Paragraph(f"Without FPFC the body tilts to {none['peak_pitch_deg']:.1f} deg pitch and "
                  f"{none['peak_roll_deg']:.1f} deg roll; with FPFC to "
                  f"{fpfc['peak_pitch_deg']:.1f} and {fpfc['peak_roll_deg']:.1f} deg. The "
                  "paper reports 4.8 and 9.5 deg without and 2.3 and 5.7 deg with its FPFC. "
                  "`min margin` is the static margin of the measured centre of mass over the "
                  "loaded feet (negative while a foot is unloaded at the start of its "
                  "swing); \"no foot loaded\" marks an instant without any foot on the "
                  "ground, where no margin exists, and the number before it is the smallest "
                  "margin while feet were loaded."),
        Paragraph(parts),
        Figure("simulation_pitch.png", attitude_figure(runs, "pitch"),
               "Body pitch over time without and with FPFC (the paper's Fig 9)."),
        Figure("simulation_roll.png", attitude_figure(runs, "roll"),
               "Body roll over time without and with FPFC (the paper's Fig 10)."),
    )
    if results["fpfc"].frames:
        blocks += (Figure("simulation_frames.png", frame_strip(results["fpfc"]),
                          "The run with FPFC, rendered at evenly spaced times (the paper's "
                          "Fig 8)."),)
    from quadcrawl.reports.terrain_runs import terrain_blocks

    more, terrains = terrain_blocks(design, duration, progress)
    blocks += more
    summary = {"terrain": terrain.summary(), "duration_s": seconds,
               "runs": {name: {**r.metrics, "real_time_factor": r.real_time_factor}
                        for name, r in results.items()},
               "paper_peaks_deg": PAPER_PEAKS_DEG, "fpfc_parts": parts_data,
               "terrains": terrains}
    return StageResult("simulation", title, Status.PASSED if ok else Status.FAILED, verdict,
                       time.perf_counter() - start, json_ready(summary), blocks)
