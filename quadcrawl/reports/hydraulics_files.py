"""The files of ``quadcrawl hydraulics`` and ``quadcrawl optimize``: Markdown, CSV, JSON.

:func:`sizing_files` and :func:`optimisation_files` return ``{file name: content}``
(text or PNG bytes, each carrying :data:`quadcrawl.output.MARKER`), so a command checks
every target first and then writes a complete folder.
"""

from __future__ import annotations

import io
import json
from typing import Any

import numpy as np

from quadcrawl.design.design import LEGS
from quadcrawl.hydraulics.flow import L_MIN_PER_M3_S
from quadcrawl.hydraulics.optimisation import Optimisation, figures_of_merit
from quadcrawl.hydraulics.sizing import NAMES, HydraulicSizing
from quadcrawl.output import MARKER

#: Rows of the before/after table: key, label, scale, format.
MERIT_ROWS: tuple[tuple[str, str, float, str], ...] = (
    ("peak_cylinder_force_n", "peak rod force [kN]", 1e-3, ".3f"),
    ("up_peak_force_n", "up peak force [kN]", 1e-3, ".3f"),
    ("dn_peak_force_n", "dn peak force [kN]", 1e-3, ".3f"),
    ("sw_peak_force_n", "sw peak force [kN]", 1e-3, ".3f"),
    ("peak_flow_l_min", "peak flow [l/min]", 1.0, ".2f"),
    ("mean_flow_l_min", "mean flow [l/min]", 1.0, ".2f"),
    ("peak_power_w", "peak hydraulic power [kW]", 1e-3, ".2f"),
    ("mean_power_w", "mean hydraulic power [kW]", 1e-3, ".2f"),
    ("energy_per_metre_j", "energy per metre [kJ/m]", 1e-3, ".1f"),
    ("cost_of_transport", "cost of transport [-]", 1.0, ".2f"),
    ("up_peak_speed_m_s", "up peak speed [m/s]", 1.0, ".3f"),
    ("sw_peak_speed_m_s", "sw peak speed [m/s]", 1.0, ".3f"),
)


def cylinder_table(sizing: HydraulicSizing) -> str:
    """Markdown table of the cylinders and their limits.

    One row per cylinder (peaks over the four legs) when the legs share their cylinders,
    else one per leg and cylinder, each against that leg's own limits.
    """
    s = sizing.summary()
    if sizing.uniform_cylinders:
        rows = [(name, s["cylinders"][name]) for name in NAMES]
    else:
        rows = [(f"{leg} {name}", s["legs"][leg][name]) for leg in LEGS for name in NAMES]
    lines = ["| cylinder | bore / rod [mm] | peak force [kN] | limit [kN] | peak speed [m/s] "
             "| limit [m/s] | envelope | stroke used [m] | stroke [m] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, c in rows:
        lines.append(
            f"| {label} | {1e3 * c['bore_m']:.1f} / {1e3 * c['rod_m']:.1f} | "
            f"{c['peak_force_n'] / 1e3:.2f} | {c['max_force_n'] / 1e3:.2f} | "
            f"{c['peak_speed_m_s']:.3f} | {c['max_speed_m_s']:.2f} | {c['envelope_ratio']:.2f} | "
            f"{c['stroke_used_m'][0]:.3f}-{c['stroke_used_m'][1]:.3f} | "
            f"{c['stroke_m'][0]:.3f}-{c['stroke_m'][1]:.3f} |")
    return "\n".join(lines)


def totals_table(sizing: HydraulicSizing) -> str:
    """Markdown table of the pump figures."""
    s = sizing.summary()
    rows = (("peak flow", f"{s['peak_flow_l_min']:.2f} l/min"),
            ("mean flow", f"{s['mean_flow_l_min']:.2f} l/min"),
            ("supply pressure", f"{s['supply_pressure_pa'] / 1e6:g} MPa"),
            ("peak hydraulic power", f"{s['peak_power_w'] / 1e3:.2f} kW"),
            ("mean hydraulic power", f"{s['mean_power_w'] / 1e3:.2f} kW"),
            ("energy per metre", f"{s['energy_per_metre_j'] / 1e3:.1f} kJ/m"),
            ("cost of transport", f"{s['cost_of_transport']:.2f}"),
            ("peak rod force", f"{s['peak_cylinder_force_n'] / 1e3:.2f} kN"))
    return "\n".join(["| quantity | value |", "|---|---|"]
                     + [f"| {a} | {b} |" for a, b in rows])


def supply_lines(sizing: HydraulicSizing) -> list[str]:
    """The section on the supply: the recommendation and the design's own pump, judged."""
    from quadcrawl.hydraulics.recommend import accumulator_words, advise_supply, check_supply

    advice = advise_supply(sizing)
    check = check_supply(sizing, advice)
    h = sizing.design.hydraulics
    return ["## Supply", "",
            f"The design's supply: pump `hydraulics.pump_flow_l_min` = {h.pump_flow_l_min:g} "
            f"l/min, accumulator `hydraulics.accumulator_volume_l` = "
            f"{h.accumulator_volume_l:g} l precharged to "
            f"{h.accumulator_precharge_pa / 1e6:.3g} MPa (0: none).", "",
            f"**{'It carries the gait' if check.ok else 'It does NOT carry the gait'}**: "
            f"{check.verdict}.", "",
            f"Recommended: a pump of {advice.pump_flow_l_min:g} l/min and "
            f"{accumulator_words(advice)} (largest deficit "
            f"{advice.deficit_l:.3f} l); the static load needs "
            f"{advice.static_pressure_pa / 1e6:.3g} MPa ({advice.static_cylinder}). "
            "`quadcrawl simulate --servo valve` checks it in closed loop.", ""]


def dynamic_lines(sizing: HydraulicSizing, dynamic: dict[str, Any] | None,
                  run: dict[str, Any] | None) -> list[str]:
    """The section on the ``--dynamic`` run: p99 and peak rod force per cylinder, the fall.

    One row per cylinder when the four legs share their cylinders, else one per leg and
    cylinder, each against that leg's own ``max_force``.
    """
    if dynamic is None or run is None:
        return ["## Dynamic check", "", "Not run (`--dynamic` adds a short FPFC simulation).",
                ""]
    design = sizing.design
    uniform = all(design.cylinders_of(leg) == design.cylinders for leg in LEGS)
    lines = ["| cylinder | p99 [kN] | peak [kN] | limit [kN] | within |", "|---|---|---|---|---|"]
    for name, c in dynamic.items():
        rows = [(name, c)] if uniform else [(f"{leg} {name}", o) for leg, o in c["legs"].items()]
        lines += [f"| {label} | {o['p99_n'] / 1e3:.2f} | {o['peak_n'] / 1e3:.2f} | "
                  f"{o['max_force_n'] / 1e3:.2f} | {'no' if o['over'] else 'yes'} |"
                  for label, o in rows]
    fall = (f"**The robot fell** ({run['fall_reason'] or 'fell'}, at {run['fall_time_s']:.2f} s)"
            if run["fell"] else "The robot did not fall")
    return ["## Dynamic check", "",
            f"FPFC simulation, {run['duration_s']:g} s on `{run['terrain']}`: {fall}; the body "
            f"travelled {run['distance_m']:.3f} m. A peak must stay below 99 % of its "
            "cylinder's `max_force`" + ("" if uniform else " (each leg's own)") + ".", "",
            "\n".join(lines), ""]


def sizing_markdown(sizing: HydraulicSizing, figures: bool = True,
                    dynamic: dict[str, Any] | None = None,
                    dynamic_run: dict[str, Any] | None = None) -> str:
    """The report of ``quadcrawl hydraulics``; it links the figures only when drawn."""
    s = sizing.summary()
    return "\n".join([
        f"<!-- {MARKER} (quadcrawl hydraulics) -->",
        f"# Hydraulic sizing: {s['design']}", "",
        f"One period ({s['period_s']:g} s, body speed {s['body_speed_m_s']:.4g} m/s) of the "
        f"design's gait with its body sway, sampled at {s['rate_hz']:g} Hz; "
        f"{s['mass_kg']:.1f} kg. Loads: {s['distribution']}; rod forces through the leg "
        "Jacobian's transpose. Envelope: |f| / max_force + (v / max_speed)^2 (at most 1 "
        "inside the valve's load parabola).", "",
        "## Pump", "", totals_table(sizing), "", *supply_lines(sizing),
        "## Cylinders (peaks over the four legs)" if sizing.uniform_cylinders else
        "## Cylinders (per leg, each against its own limits)", "", cylinder_table(sizing), "",
        *dynamic_lines(sizing, dynamic, dynamic_run),
        *(["![flow](flow.png)", "", "![force against stroke](force_stroke.png)", ""]
          if figures else ["Figures left out (`--no-figures`).", ""])])


def sizing_csv(sizing: HydraulicSizing) -> str:
    """Time series: t, flow [l/min], power [W], per leg and cylinder force [N] and speed."""
    names, columns = ["t", "flow_l_min", "power_w"], [sizing.times,
                                                       sizing.flow * L_MIN_PER_M3_S, sizing.power]
    for i, leg in enumerate(LEGS):
        names.append(f"{leg}_reaction")
        columns.append(sizing.reactions[:, i])
        for j, name in enumerate(NAMES):
            names += [f"{leg}_cy_{name}_force", f"{leg}_cy_{name}_speed"]
            columns += [sizing.forces[:, i, j], sizing.speeds[:, i, j]]
    buffer = io.StringIO()
    buffer.write(f"# {MARKER} (quadcrawl hydraulics; SI units, flow in l/min)\n")
    np.savetxt(buffer, np.column_stack(columns), fmt="%.10g", delimiter=",",
               header=",".join(names), comments="")
    return buffer.getvalue()


def _json(data: dict[str, Any], command: str) -> str:
    body = {"generated_by": f"{MARKER} ({command})", **data}
    return json.dumps(body, indent=2, allow_nan=False) + "\n"


def sizing_files(sizing: HydraulicSizing, figures: bool = True,
                 dynamic: dict[str, Any] | None = None,
                 dynamic_run: dict[str, Any] | None = None) -> dict[str, str | bytes]:
    """``hydraulics.md``, ``hydraulics.json``, ``hydraulics.csv`` and the two figures.

    ``dynamic`` and ``dynamic_run`` (``hydraulics --dynamic``'s judged peaks and its run)
    add the dynamic section to the report and the JSON (``dynamic``, ``dynamic_run``).
    """
    summary = sizing.summary()
    if dynamic is not None:
        summary = {**summary, "dynamic": dynamic, "dynamic_run": dynamic_run}
    files: dict[str, str | bytes] = {
        "hydraulics.md": sizing_markdown(sizing, figures, dynamic, dynamic_run),
        "hydraulics.json": _json(summary, "quadcrawl hydraulics"),
        "hydraulics.csv": sizing_csv(sizing)}
    if figures:
        from quadcrawl.reports.hydraulics_figures import flow_figure, force_stroke_figure

        files["flow.png"] = flow_figure(sizing)
        files["force_stroke.png"] = force_stroke_figure(sizing)
    return files


def merit_table(before: dict[str, float], after: dict[str, float]) -> str:
    """Markdown before/after table of :func:`figures_of_merit`."""
    lines = ["| quantity | before | after | change |", "|---|---|---|---|"]
    for key, label, scale, fmt in MERIT_ROWS:
        a, b = before[key], after[key]
        change = f"{100 * (b - a) / a:+.1f} %" if a else "-"
        lines.append(f"| {label} | {a * scale:{fmt}} | {b * scale:{fmt}} | {change} |")
    return "\n".join(lines)


def optimisation_markdown(result: Optimisation, figures: bool = True) -> str:
    """The before/after report of ``quadcrawl optimize``; it links the figures only when drawn."""
    before, after = (figures_of_merit(s) for s in (result.before_sizing, result.after_sizing))
    values = "\n".join(f"| `{k}` | {v:.6g} |" for k, v in result.values.items())
    checks = "\n".join(f"| {k} | {'passed' if v is True else v} |"
                       for k, v in result.checks.items())
    starts = ", ".join(f"{s['status']} ({s['objective']:.4g})" for s in result.starts)
    return "\n".join([
        f"<!-- {MARKER} (quadcrawl optimize) -->",
        f"# Optimised for {result.objective}: {result.before.name}", "",
        f"IPOPT (CasADi, exact derivatives of the leg equations) from {len(result.starts)} "
        f"starts: {starts}; {result.elapsed:.1f} s. The optimised design is "
        "`optimized.toml`.", "",
        "## Before and after", "", merit_table(before, after), "",
        "## Values", "", "| key | value (m, deg) |", "|---|---|", values, "",
        *_catalogue_lines(result),
        "## Recheck (dense grid, support events, feasibility, margins)", "",
        "| check | result |", "|---|---|", checks, "",
        "### Before", "", cylinder_table(result.before_sizing), "",
        "### After", "", cylinder_table(result.after_sizing), "",
        *(["![flow before and after](flow_before_after.png)", "",
           "![force against stroke, after](force_stroke_after.png)", ""]
          if figures else ["Figures left out (`--no-figures`).", ""])])


def _catalogue_lines(result: Optimisation) -> list[str]:
    """The continuous optimum beside the catalogue design, when the sizes were snapped."""
    if result.continuous is None:
        return ["The bores and rods are the continuous optimum's (`--catalogue none`).", ""]
    summary = result.summary()
    pairs = [("", summary["cylinders"])]
    if "hind_cylinders" in summary:
        pairs = [("front ", summary["cylinders"]), ("hind ", summary["hind_cylinders"])]
    rows = "\n".join(
        f"| {pair}{name} | {1e3 * c['continuous_bore_m']:.2f} / "
        f"{1e3 * c['continuous_rod_m']:.2f} | {1e3 * c['bore_m']:.0f} / {1e3 * c['rod_m']:.0f} |"
        for pair, sizes in pairs for name, c in sizes.items())
    cont = figures_of_merit(result.continuous.sizing)
    return ["## Catalogue sizes (ISO 3320)", "",
            "Each bore is the smallest ISO 3320 bore at least the optimum's, each rod the "
            "ISO 3320 rod nearest the optimum's rod-to-bore ratio; `max_force` scales with "
            "the piston area. `optimized.toml` is this catalogue design, rechecked below; "
            "the second table compares the continuous optimum with it.", "",
            "| cylinder | continuous bore / rod [mm] | catalogue bore / rod [mm] |",
            "|---|---|---|", rows, "",
            merit_table(cont, figures_of_merit(result.after_sizing)).replace(
                "| quantity | before | after | change |",
                "| quantity | continuous | catalogue | change |"), ""]


def optimisation_files(result: Optimisation, design_file: str,
                       figures: bool = True) -> dict[str, str | bytes]:
    """``optimized.toml``, ``optimize.md``, ``optimize.json`` and the figures."""
    summary = {**result.summary(), "design_file": design_file}
    files: dict[str, str | bytes] = {
        "optimized.toml": result.toml,
        "optimize.md": optimisation_markdown(result, figures),
        "optimize.json": _json(summary, "quadcrawl optimize")}
    if figures:
        from quadcrawl.reports.hydraulics_figures import before_after_figure, force_stroke_figure

        files["flow_before_after.png"] = before_after_figure(result.before_sizing,
                                                             result.after_sizing)
        files["force_stroke_after.png"] = force_stroke_figure(result.after_sizing)
    return files
