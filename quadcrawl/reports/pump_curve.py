r"""The pump a design needs, read from a study over ``hydraulics.pump_flow_l_min``.

Any study whose parameters include ``hydraulics.pump_flow_l_min`` (and optionally
``hydraulics.accumulator_volume_l``) gets, in its sweep report, the curve of the supply
against the pump flow and the smallest pump that still crosses the course within its bounds.

**Within bounds.** A run is within bounds when every check below that the study's metrics
allow holds (a check whose metric the study does not keep is listed as *not checked*):

1. *no fall*: the run finished (status ``ok``) and ``fell`` is false;
2. *walked*: ``distance_m`` is at least :data:`WALKED_FRACTION` of the planned distance, the
   gait's body speed times the study's ``duration_s`` (the FPFC's stalls on the paper's
   humps cost some 10 %; a robot stuck on a sinking supply walks a fraction of it);
3. *supply*: ``min_supply_pressure_pa`` stays at or above the pressure the run's design
   needs to hold its quasi-static load (:func:`~quadcrawl.hydraulics.recommend.static_pressure`,
   the most loaded cylinder, the other chamber at tank);
4. *tracking*: ``tracking_rms_m`` is at most :data:`TRACKING_RMS_LIMIT`;
5. *tilt*: the peak tilt stays below the study's ``tilt_limit_deg``.

A *point* is one (controller, accumulator volume, pump flow); it is within bounds when every
run at it is (over terrains, seeds and the other parameters). Per controller and accumulator
the smallest pump is the smallest pump flow whose point is within bounds; the smallest pump
of the study is the least of these (the accumulator that allows it named beside it). A
larger pump of the same line that fails is reported as a warning (the curve is not monotone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from quadcrawl.design import load_design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.reports.page import Table, markdown_table
from quadcrawl.reports.plotting import png_bytes, pyplot
from quadcrawl.studies.spec import RunSpec, Study


class Run(Protocol):
    """A recorded run as :class:`quadcrawl.reports.sweep.Run` has it (what is read here)."""

    @property
    def spec(self) -> RunSpec:
        """The run's spec."""

    @property
    def status(self) -> str:
        """``"ok"``, ``"fell"`` or ``"error"``."""

    @property
    def metrics(self) -> dict[str, Any]:
        """Kept metrics, parsed."""

    @property
    def tilt(self) -> float | None:
        """Peak tilt [deg], ``None`` if not kept."""

PUMP_KEY = "hydraulics.pump_flow_l_min"
ACCUMULATOR_KEY = "hydraulics.accumulator_volume_l"
#: File name of the curve.
PUMP_FIGURE = "pump_curve.png"
#: Share of the planned distance a run must walk to have crossed the course.
WALKED_FRACTION = 0.8
#: Largest RMS tracking error of the cylinders a run may have [m] (5 mm: the valve servo
#: tracks the reference gait within about 0.5 mm on a sufficient supply, 31 mm when it runs dry).
TRACKING_RMS_LIMIT = 0.005
#: Keys that change the supply only, not the loads or the gait: left out when the static
#: pressure and the planned distance of a run's design are computed (one sizing per variant).
SUPPLY_KEYS = ("hydraulics.servo", PUMP_KEY, ACCUMULATOR_KEY, "hydraulics.accumulator_precharge_pa",
               "hydraulics.relief_pressure", "hydraulics.bulk_modulus",
               "hydraulics.valve_rated_flow_l_min", "hydraulics.valve_rated_drop_pa",
               "hydraulics.valve_bandwidth_hz")
#: The checks, in the order of the rule.
CHECKS = ("no fall", "walked", "supply", "tracking", "tilt")


@dataclass(frozen=True)
class Needs:
    """What the design of a run needs: its static pressure [Pa] and planned distance [m]."""

    static_pressure_pa: float | None
    static_cylinder: str
    planned_distance_m: float | None


def is_pump_study(study: Study) -> bool:
    """Whether the study varies ``hydraulics.pump_flow_l_min``."""
    return any(p.path == PUMP_KEY for p in study.parameters)


def rule_text(study: Study) -> str:
    """The rule of *within bounds*, in words (the report and the docs say the same)."""
    return (f"A run is within bounds when it does not fall, walks at least "
            f"{100 * WALKED_FRACTION:g} % of the planned distance (the gait's body speed x "
            f"{study.duration:g} s), its lowest supply pressure stays at or above the pressure "
            "its design needs to hold the quasi-static load (the most loaded cylinder, the "
            f"other chamber at tank), its RMS tracking error is at most "
            f"{1e3 * TRACKING_RMS_LIMIT:g} mm and its peak tilt stays below "
            f"{study.tilt_limit_deg:g} deg. A point (controller, accumulator, pump) is within "
            "bounds when all its runs are; the smallest pump is the smallest pump flow of such "
            "a point.")


# ----------------------------------------------------------------------------- numbers


def _value(run: Run, key: str, default: float) -> float:
    value = dict(run.spec.overrides).get(key, default)
    return float(value)


def _needs(study: Study, runs: list[Run]) -> dict[tuple[Any, ...], Needs]:
    """The needs of each design variant (overrides without :data:`SUPPLY_KEYS`)."""
    from quadcrawl.hydraulics.recommend import static_pressure
    from quadcrawl.hydraulics.sizing import size_hydraulics

    out: dict[tuple[Any, ...], Needs] = {}
    for run in runs:
        key = _variant(run)
        if key in out:
            continue
        try:
            sizing = size_hydraulics(load_design(study.design, dict(_thawed(key))))
        except QuadcrawlError:
            out[key] = Needs(None, "", None)
            continue
        pressure, cylinder = static_pressure(sizing)
        speed = float(sizing.summary()["body_speed_m_s"])
        out[key] = Needs(pressure, cylinder, speed * study.duration)
    return out


def _variant(run: Run) -> tuple[Any, ...]:
    return tuple((k, v) for k, v in run.spec.overrides if k not in SUPPLY_KEYS)


def _thawed(key: tuple[Any, ...]) -> list[tuple[str, Any]]:
    return [(k, list(v) if isinstance(v, tuple) else v) for k, v in key]


def run_checks(run: Run, needs: Needs, study: Study) -> dict[str, bool | None]:
    """Each check of the rule for one run: True passed, False failed, None not checked."""
    m = run.metrics
    fell = run.status != "ok" or bool(m.get("fell"))
    distance, supply = m.get("distance_m"), m.get("min_supply_pressure_pa")
    tracking = m.get("tracking_rms_m")
    out: dict[str, bool | None] = {"no fall": not fell}
    out["walked"] = (None if distance is None or not needs.planned_distance_m
                     else distance >= WALKED_FRACTION * needs.planned_distance_m)
    out["supply"] = (None if supply is None or needs.static_pressure_pa is None
                     else supply >= needs.static_pressure_pa)
    out["tracking"] = None if tracking is None else tracking <= TRACKING_RMS_LIMIT
    out["tilt"] = None if run.tilt is None else run.tilt < study.tilt_limit_deg
    if run.status == "error":  # nothing measured: only the fall check speaks
        out = {name: (False if name == "no fall" else None) for name in CHECKS}
    return out


def _worst(values: list[float | None], low: bool) -> float | None:
    known = [v for v in values if v is not None]
    if not known:
        return None
    return min(known) if low else max(known)


def pump_points(study: Study, runs: list[Run]) -> list[dict[str, Any]]:
    """One row per (controller, accumulator, pump), in that order: its runs' worst numbers."""
    base = load_design(study.design).hydraulics
    needs = _needs(study, runs)
    groups: dict[tuple[str, float, float], list[Run]] = {}
    for run in runs:
        key = (run.spec.controller, _value(run, ACCUMULATOR_KEY, base.accumulator_volume_l),
               _value(run, PUMP_KEY, base.pump_flow_l_min))
        groups.setdefault(key, []).append(run)
    rows = []
    for (controller, accumulator, pump), members in sorted(
            groups.items(), key=lambda item: (study.controllers.index(item[0][0]),
                                              item[0][1], item[0][2])):
        checks = [run_checks(r, needs[_variant(r)], study) for r in members]
        failed = [name for name in CHECKS if any(c[name] is False for c in checks)]
        unchecked = [name for name in CHECKS if all(c[name] is None for c in checks)]
        walked = [None if r.metrics.get("distance_m") is None
                  or not needs[_variant(r)].planned_distance_m
                  else r.metrics["distance_m"] / needs[_variant(r)].planned_distance_m
                  for r in members]
        static = [needs[_variant(r)].static_pressure_pa for r in members]
        rows.append({
            "controller": controller, "accumulator_volume_l": accumulator,
            "pump_flow_l_min": pump, "runs": len(members),
            "fell": sum(r.status != "ok" or bool(r.metrics.get("fell")) for r in members),
            "within_bounds": not failed, "failed_checks": failed,
            "not_checked": unchecked,
            "min_supply_pressure_pa": _worst([r.metrics.get("min_supply_pressure_pa")
                                              for r in members], low=True),
            "static_pressure_pa": _worst(static, low=False),
            "tracking_rms_m": _worst([r.metrics.get("tracking_rms_m") for r in members],
                                     low=False),
            "walked_fraction": _worst(walked, low=True),
            "mean_pump_flow_l_min": _worst([r.metrics.get("mean_pump_flow_l_min")
                                            for r in members], low=False),
            "tilt_deg": _worst([r.tilt for r in members], low=False),
        })
    return rows


def smallest_pumps(points: list[dict[str, Any]]) -> dict[str, Any]:
    """The smallest pump within bounds, per controller and accumulator, and over the study."""
    lines: list[dict[str, Any]] = []
    keys = sorted({(p["controller"], p["accumulator_volume_l"]) for p in points},
                  key=lambda k: (next(i for i, p in enumerate(points) if p["controller"] == k[0]),
                                 k[1]))
    for controller, accumulator in keys:
        line = [p for p in points if p["controller"] == controller
                and p["accumulator_volume_l"] == accumulator]
        passing = [p["pump_flow_l_min"] for p in line if p["within_bounds"]]
        smallest = min(passing) if passing else None
        larger_failing = ([] if smallest is None else
                          [p["pump_flow_l_min"] for p in line
                           if p["pump_flow_l_min"] > smallest and not p["within_bounds"]])
        lines.append({"controller": controller, "accumulator_volume_l": accumulator,
                      "smallest_pump_l_min": smallest, "larger_failing_l_min": larger_failing})
    found = [x for x in lines if x["smallest_pump_l_min"] is not None]
    best = min(found, key=lambda x: (x["smallest_pump_l_min"], x["accumulator_volume_l"]),
               default=None)
    return {"lines": lines,
            "smallest_pump_l_min": None if best is None else best["smallest_pump_l_min"],
            "with_accumulator_l": None if best is None else best["accumulator_volume_l"],
            "controller": None if best is None else best["controller"]}


def pump_summary(study: Study, runs: list[Run]) -> dict[str, Any]:
    """The ``pump`` section of the sweep summary: rule, bounds, points, smallest pumps."""
    points = pump_points(study, runs)
    return {"rule": rule_text(study), "walked_fraction": WALKED_FRACTION,
            "tracking_rms_limit_m": TRACKING_RMS_LIMIT, "tilt_limit_deg": study.tilt_limit_deg,
            "points": points, **smallest_pumps(points)}


# ----------------------------------------------------------------------------- figure


_PANELS = (("min_supply_pressure_pa", "lowest supply pressure [MPa]", 1e-6),
           ("tracking_rms_m", "RMS tracking error [mm]", 1e3),
           ("walked_fraction", "walked / planned distance [%]", 100.0),
           ("fall_rate", "fall rate [%]", 100.0))


def pump_figure(study: Study, pump: dict[str, Any], note: str = "") -> bytes:
    """The curve: supply, tracking, walked distance and falls against the pump flow.

    One line per accumulator size (line style per controller); points outside the bounds
    are marked x; the bounds are dotted; the smallest pump within bounds is a vertical line.
    ``note`` ends the title (the report's label of numbers that were not simulated), so the
    figure says so on its own.
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    points = pump["points"]
    volumes = sorted({p["accumulator_volume_l"] for p in points})
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, max(len(volumes), 1)))
    styles = ("-", "--", ":", "-.")
    for ax, (name, label, scale) in zip(axes.flat, _PANELS, strict=True):
        for c, controller in enumerate(study.controllers):
            for v, volume in enumerate(volumes):
                line = [p for p in points if p["controller"] == controller
                        and p["accumulator_volume_l"] == volume]
                if not line:
                    continue
                x = np.array([p["pump_flow_l_min"] for p in line])
                y = np.array([_panel_value(p, name) for p in line], dtype=float) * scale
                ok = np.array([p["within_bounds"] for p in line])
                label_text = (f"accumulator {volume:g} l"
                              + (f", {controller}" if len(study.controllers) > 1 else ""))
                ax.plot(x, y, styles[c % len(styles)], color=colours[v], lw=1.4,
                        label=label_text if ax is axes.flat[0] else None)
                ax.plot(x[ok], y[ok], "o", color=colours[v], ms=5)
                ax.plot(x[~ok], y[~ok], "x", color="crimson", ms=7)
        if not any(math.isfinite(_panel_value(p, name)) for p in points):
            ax.text(0.5, 0.5, "not kept by the study", transform=ax.transAxes, ha="center",
                    color="gray")
        _bound(ax, name, points)
        if name == "fall_rate":
            ax.set_ylim(-5, 105)
        if pump["smallest_pump_l_min"] is not None:
            ax.axvline(pump["smallest_pump_l_min"], color="k", lw=0.8, ls="--")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(f"{PUMP_KEY} [l/min]")
    if axes.flat[0].get_legend_handles_labels()[0]:
        axes.flat[0].legend(fontsize=8)
    smallest = pump["smallest_pump_l_min"]
    fig.suptitle(f"{study.name}{note}: the supply against the pump flow\n(x = outside the bounds; "
                 + (f"dashed: smallest pump within bounds, {smallest:g} l/min)"
                    if smallest is not None else "no pump within bounds)"), fontsize=10)
    fig.tight_layout()
    return png_bytes(fig, f"pump curve{note}")


def _panel_value(point: dict[str, Any], name: str) -> float:
    if name == "fall_rate":
        return point["fell"] / point["runs"]
    value = point[name]
    return math.nan if value is None else float(value)


def _bound(ax: Any, name: str, points: list[dict[str, Any]]) -> None:
    """The bound of a panel, dotted."""
    static = [p["static_pressure_pa"] for p in points if p["static_pressure_pa"] is not None]
    bound = {"min_supply_pressure_pa": 1e-6 * max(static) if static else None,
             "tracking_rms_m": 1e3 * TRACKING_RMS_LIMIT,
             "walked_fraction": 100.0 * WALKED_FRACTION}.get(name)
    if bound is not None:
        ax.axhline(bound, color="crimson", lw=0.8, ls=":")


# ----------------------------------------------------------------------------- markdown


def _cell(value: float | None, scale: float, digits: int) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}"


def pump_lines(study: Study, pump: dict[str, Any], figure: str | None) -> list[str]:
    """The report's section on the pump the design needs."""
    smallest = pump["smallest_pump_l_min"]
    if smallest is None:
        verdict = ("**No pump of the study stays within bounds**: every point fails a check "
                   "(see the table); try a larger pump or accumulator.")
    else:
        several = len(study.controllers) > 1
        verdict = (f"**Smallest pump within bounds: {smallest:g} l/min** (`{PUMP_KEY}`), with "
                   f"an accumulator of {pump['with_accumulator_l']:g} l"
                   + (f" and the {pump['controller']} controller" if several else "") + ".")
    lines = ["## The pump the design needs", "", rule_text(study), "", verdict, ""]
    for line in pump["lines"]:
        head = (f"- accumulator {line['accumulator_volume_l']:g} l"
                + (f", {line['controller']}" if len(study.controllers) > 1 else "") + ": ")
        if line["smallest_pump_l_min"] is None:
            lines.append(head + "no pump within bounds")
        else:
            failing = line["larger_failing_l_min"]
            listed = ", ".join(f"{x:g}" for x in failing[:5]) + (", ..." if len(failing) > 5
                                                                 else "")
            lines.append(head + f"smallest pump {line['smallest_pump_l_min']:g} l/min"
                         + (f" (but {listed} l/min fail: not monotone)" if failing else ""))
    lines.append("")
    unchecked = sorted({n for p in pump["points"] for n in p["not_checked"]},
                       key=CHECKS.index)
    if unchecked:
        lines += [f"Not checked (the study does not keep their metric, or the design could not "
                  f"be sized): {', '.join(unchecked)}.", ""]
    if figure is not None:
        lines += [f"![pump curve]({figure})", ""]
    rows = tuple((p["controller"], f"{p['accumulator_volume_l']:g}", f"{p['pump_flow_l_min']:g}",
                  str(p["runs"]), str(p["fell"]),
                  _cell(p["min_supply_pressure_pa"], 1e-6, 2),
                  _cell(p["static_pressure_pa"], 1e-6, 2),
                  _cell(p["tracking_rms_m"], 1e3, 2), _cell(p["walked_fraction"], 100.0, 0),
                  _cell(p["tilt_deg"], 1.0, 2),
                  "yes" if p["within_bounds"] else "no: " + ", ".join(p["failed_checks"]))
                 for p in pump["points"])
    header = ("controller", "accumulator [l]", "pump [l/min]", "runs", "fell",
              "lowest supply [MPa]", "static need [MPa]", "tracking RMS [mm]", "walked [%]",
              "peak tilt [deg]", "within bounds")
    lines += markdown_table(Table(header, rows, numeric=(1, 2, 3, 4, 5, 6, 7, 8, 9)))
    return [*lines, ""]
