"""The "Hydraulics" stage of ``quadcrawl report``: rod forces, oil flow and pump power.

It sizes the design's hydraulics along its gait (:func:`quadcrawl.hydraulics.size_hydraulics`)
and passes when every cylinder stays within its force and speed limits and inside the
valve's load envelope, and the design's own pump and accumulator carry the gait
(:func:`quadcrawl.hydraulics.recommend.check_supply`, the verdict of ``quadcrawl
hydraulics``); the other pump figures (power, energy per metre, cost of transport) are
reported, not judged.
"""

from __future__ import annotations

import dataclasses
import time

from quadcrawl.design.design import Design
from quadcrawl.reports.page import Block, Figure, Paragraph, Table
from quadcrawl.reports.stage import StageResult, Status, json_ready

TITLE = "Hydraulics"


def _cylinder_rows(summary: dict) -> tuple[tuple[str, ...], ...]:
    rows = []
    for name, c in summary["cylinders"].items():
        rows.append((name, f"{1e3 * c['bore_m']:.1f} / {1e3 * c['rod_m']:.1f}",
                     f"{c['peak_force_n'] / 1e3:.2f}", f"{c['max_force_n'] / 1e3:.2f}",
                     f"{c['peak_speed_m_s']:.3f}", f"{c['max_speed_m_s']:.2f}",
                     f"{c['envelope_ratio']:.2f}"))
    return tuple(rows)


def hydraulics_stage(design: Design) -> StageResult:
    """Size the design's gait; pass if every cylinder is within limits and the supply holds."""
    from quadcrawl.hydraulics.recommend import advise_supply, check_supply
    from quadcrawl.hydraulics.sizing import DYNAMIC_NOTE, size_hydraulics
    from quadcrawl.reports.hydraulics_figures import flow_figure, force_stroke_figure

    start = time.perf_counter()
    sizing = size_hydraulics(design)
    s = sizing.summary()
    over = sizing.over_limits()
    advice = advise_supply(sizing)
    supply = check_supply(sizing, advice)
    s["recommended_supply"] = dataclasses.asdict(advice)
    s["supply_check"] = dataclasses.asdict(supply)
    verdict = (f"every cylinder within its quasi-static force, speed and valve limits; pump "
               f"{s['peak_flow_l_min']:.1f} l/min peak at {s['supply_pressure_pa'] / 1e6:g} MPa"
               if not over else f"cylinder(s) {', '.join(over)} beyond a quasi-static force, "
                                "speed or valve-envelope limit")
    verdict += (f"; the design's supply {'carries' if supply.ok else 'does NOT carry'} the "
                f"gait: {supply.verdict}")
    verdict += "; dynamic forces: see the simulation stage's p99 and peak force"
    blocks: list[Block] = [
        Paragraph(f"Quasi-static rod forces along one period of the design's gait: the "
                  f"weight ({s['mass_kg']:.1f} kg) on the stance feet ({s['distribution']}), "
                  "through the leg Jacobian's transpose; the oil flow Q(t) from the cylinder "
                  "speeds and the piston and annulus areas. Envelope: |f| / max_force + "
                  "(v / max_speed)^2, at most 1 inside the servo valve's load parabola."),
        Table(("cylinder", "bore / rod [mm]", "peak force [kN]", "limit [kN]",
               "peak speed [m/s]", "limit [m/s]", "envelope"), _cylinder_rows(s),
              numeric=(2, 3, 4, 5, 6)),
        Table(("pump", "value"), (
            ("peak / mean flow", f"{s['peak_flow_l_min']:.2f} / {s['mean_flow_l_min']:.2f} l/min"),
            ("peak / mean hydraulic power",
             f"{s['peak_power_w'] / 1e3:.2f} / {s['mean_power_w'] / 1e3:.2f} kW"),
            ("energy per metre", f"{s['energy_per_metre_j'] / 1e3:.1f} kJ/m"),
            ("cost of transport", f"{s['cost_of_transport']:.2f}"),
            ("design's supply", ("carries the gait" if supply.ok else "does NOT carry the "
                                 "gait") + f": {supply.verdict}"))),
        Figure("hydraulics_flow.png", flow_figure(sizing), "Pump flow and hydraulic power over "
               "one period."),
        Figure("hydraulics_force_stroke.png", force_stroke_figure(sizing), "Rod force against "
               "cylinder length, one line per leg; force limits and stroke ends dashed."),
        Paragraph(f"This verdict covers the quasi-static forces only: {DYNAMIC_NOTE}. The "
                  "simulation section's `peak force` and `p99 force` columns are the dynamic "
                  "figures of the same robot."),
        Paragraph("`quadcrawl optimize --objective peak_force|peak_flow|energy` places the "
                  "mounts, strokes and bores by IPOPT over the same equations."),
    ]
    status = Status.FAILED if over or not supply.ok else Status.PASSED
    return StageResult("hydraulics", TITLE, status, verdict, time.perf_counter() - start,
                       json_ready(s), tuple(blocks))
