"""The report of a sweep: Markdown, PNG figures and a JSON summary of ``results.csv``.

:func:`sweep_report` reads the results of a study's runs and returns the files as bytes:

* ``report.md``: runs and failures per controller, the pass count (no fall and peak tilt
  below the study's ``tilt_limit_deg``), the best parameter values found, the worst cases
  with the exact ``quadcrawl simulate`` command that replays each, and the errors;
* ``metrics_by_controller.png``: the distribution of every kept metric per controller;
* ``effect_<parameter>.png``: peak tilt and fall rate against each varied parameter (a
  parameter with a single value, such as the top-level ``servo``, is a setting of the
  study: listed as such, with no figure and no column among the best parameters);
* ``terrains.png``: peak tilt on each terrain, per controller (several terrains only);
* ``pump_curve.png`` and a section *The pump the design needs* (a study that varies
  ``hydraulics.pump_flow_l_min``): the supply, tracking, walked distance and falls against
  the pump flow, one line per accumulator size, and the smallest pump within bounds
  (:mod:`quadcrawl.reports.pump_curve` states the rule);
* ``summary.json``: the same numbers for machines;
* ``replay/<run_id>.toml``: the design of each worst case whose design differs from the
  base (base design plus the run's overrides), for ``quadcrawl simulate --design``.

*Peak tilt* is the larger of a run's ``peak_pitch_deg`` and ``peak_roll_deg`` (whichever
of the two the study keeps). :func:`write_sweep_report` writes the files with
:func:`quadcrawl.output.write_generated`; every target is checked before the first one is
written, and a file quadcrawl did not generate is never replaced.
"""

from __future__ import annotations

import json
import math
import re
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadcrawl.design.loader import expand_dotted, read_toml
from quadcrawl.errors import QuadcrawlError
from quadcrawl.output import MARKER, check_writable, write_files
from quadcrawl.reports.page import Table, markdown_table
from quadcrawl.reports.plotting import png_bytes, pyplot
from quadcrawl.reports.pump_curve import (
    PUMP_FIGURE,
    is_pump_study,
    pump_figure,
    pump_lines,
    pump_summary,
)
from quadcrawl.schema import describe, toml_text
from quadcrawl.studies.spec import Parameter, RunSpec, Study
from quadcrawl.studies.sweep import MEASURED_RUNNERS, RESULTS, read_results

REPORT = "report.md"
SUMMARY = "summary.json"
METRICS_FIGURE = "metrics_by_controller.png"
TERRAIN_FIGURE = "terrains.png"
REPLAY = "replay"
#: How many best variants and worst runs the report lists.
TOP = 5
_COLOURS = {"none": "tab:blue", "fpfc": "tab:red", "contact": "tab:green",
            "attitude": "tab:purple"}
_UNITS = {"deg": "deg", "m": "m", "n": "N"}


@dataclass(frozen=True)
class Run:
    """One recorded run joined with its spec.

    Attributes:
        spec: The run's spec.
        status: ``"ok"``, ``"fell"`` or ``"error"``.
        message: The error message (``"error"`` only).
        runner: The runner that made it (``"synthetic"`` numbers are not simulated).
        metrics: Kept metrics, parsed (empty on error).
    """

    spec: RunSpec
    status: str
    message: str
    metrics: dict[str, Any]
    runner: str = "simulation"

    @property
    def tilt(self) -> float | None:
        """Peak tilt [deg]: the larger kept peak of pitch and roll, ``None`` if none."""
        peaks = [self.metrics[k] for k in ("peak_pitch_deg", "peak_roll_deg")
                 if self.metrics.get(k) is not None]
        return max(peaks) if peaks else None


@dataclass(frozen=True)
class SweepReport:
    """A computed report.

    Attributes:
        summary: The JSON summary.
        files: File name (relative to the output folder) -> content, in writing order.
    """

    summary: dict[str, Any]
    files: dict[str, bytes]


def load_runs(study: Study, out: str | Path) -> list[Run]:
    """The study's recorded runs in ``out/results.csv``, in study order.

    Rows of runs the study no longer has (it was edited) are left out.

    Raises:
        QuadcrawlError: There is no ``results.csv`` in ``out``.
    """
    path = Path(out) / RESULTS
    if not path.exists():
        raise QuadcrawlError(f"{path}: not found; run the sweep first")
    specs = {spec.run_id: spec for spec in study.runs}
    rows = {row["run_id"]: row for row in read_results(path) if row["run_id"] in specs}
    runs = []
    for run_id, row in rows.items():
        metrics = {} if row["status"] == "error" else {
            name: _parse(name, row[name]) for name in study.metrics}
        runs.append(Run(specs[run_id], row["status"], row["message"], metrics,
                        row["runner"]))
    return sorted(runs, key=lambda r: r.spec.index)


def _parse(name: str, text: str) -> Any:
    """A metric's cell: ``None`` when empty (no support, a fall) or not a number."""
    if name == "fell":
        return text == "true"
    try:
        return float(text) if text else None
    except ValueError:
        return None


def sweep_report(study: Study, out: str | Path) -> SweepReport:
    """Compute the report of a study's results in ``out`` (nothing is written).

    Raises:
        QuadcrawlError: There is no ``results.csv`` in ``out``.
    """
    out = Path(out).resolve()
    runs = load_runs(study, out)
    files: dict[str, bytes] = {}
    figures: list[tuple[str, str]] = []
    note = "" if simulated(runs) else _not_simulated(sorted({run.runner for run in runs}))
    if any(r.metrics for r in runs):
        files[METRICS_FIGURE] = metrics_figure(study, runs, note)
        figures.append((METRICS_FIGURE, "metric distributions per controller"))
    if len(study.terrains) > 1 and any(r.tilt is not None for r in runs):
        files[TERRAIN_FIGURE] = terrain_figure(study, runs, note)
        figures.append((TERRAIN_FIGURE, "peak tilt per terrain"))
    for parameter in varied(study):
        name = effect_name(parameter.path)
        files[name] = effect_figure(study, runs, parameter.path, note)
        figures.append((name, f"effect of {parameter.path}"))
    worst = worst_runs(runs)
    replays = {run.spec.run_id: _replay(study, run.spec, out) for run in worst}
    for _, design_file, text in replays.values():
        if design_file is not None:
            files[design_file] = text.encode()
    summary = _summary(study, runs, worst, {k: v[0] for k, v in replays.items()})
    if is_pump_study(study) and runs:
        summary["pump"] = pump_summary(study, runs)
        files[PUMP_FIGURE] = pump_figure(study, summary["pump"], note)
    text = _markdown(study, runs, summary, figures)
    body = {"generated_by": f"{MARKER} (quadcrawl sweep)", **summary}
    ordered = {REPORT: text.encode(),
               SUMMARY: (json.dumps(body, indent=2, allow_nan=False) + "\n").encode(),
               **files}
    return SweepReport(summary, ordered)


def write_sweep_report(report: SweepReport, out: str | Path) -> list[Path]:
    """Write the report's files into ``out``; nothing is written if a target is foreign.

    Raises:
        QuadcrawlError: A target exists and was not generated by quadcrawl.
    """
    folder = Path(out)
    check_writable(folder / name for name in report.files)
    return write_files(folder, report.files, "sweep report")


def report_targets(study: Study) -> list[str]:
    """Every file (relative to the output folder) the report of ``study`` may write.

    The figures and replay designs actually written depend on the results; this is all
    of them that could be, so that they can be checked before the first run.
    """
    names = [REPORT, SUMMARY, METRICS_FIGURE, TERRAIN_FIGURE,
             *(effect_name(p.path) for p in varied(study)),
             *([PUMP_FIGURE] if is_pump_study(study) else [])]
    return names + [f"{REPLAY}/{spec.run_id}.toml" for spec in study.runs if spec.overrides]


def check_report_targets(study: Study, out: str | Path) -> None:
    """Refuse, before anything runs, a report target in ``out`` quadcrawl did not generate.

    Raises:
        QuadcrawlError: Such a file exists (or a directory stands where a file would go).
    """
    check_writable(Path(out) / name for name in report_targets(study))


def varied(study: Study) -> list[Parameter]:
    """The parameters that take more than one value (each gets an effect figure and a column)."""
    return [p for p in study.parameters if len(set(map(repr, p.values))) > 1]


def settings(study: Study) -> list[Parameter]:
    """The parameters with a single value: settings of the study, not axes of it."""
    return [p for p in study.parameters if len(set(map(repr, p.values))) <= 1]


def effect_name(path: str) -> str:
    """File name of a parameter's effect figure, e.g. ``effect_fpfc_delta1.png``."""
    return "effect_" + re.sub(r"[^A-Za-z0-9]+", "_", path).strip("_") + ".png"


# ----------------------------------------------------------------------------- numbers


def _stats(runs: list[Run], limit: float) -> dict[str, Any]:
    tilts = np.array([r.tilt for r in runs if r.tilt is not None])
    finished = [r for r in runs if r.status != "error"]
    passed = [r for r in finished if r.status == "ok" and r.tilt is not None
              and r.tilt < limit]
    out: dict[str, Any] = {
        "runs": len(runs),
        "ok": sum(r.status == "ok" for r in runs),
        "fell": sum(r.status == "fell" for r in runs),
        "error": sum(r.status == "error" for r in runs),
        "passed": len(passed) if tilts.size else None,
        "fall_rate": (sum(r.status == "fell" for r in finished) / len(finished)
                      if finished else None),
    }
    for name, value in (("median", 50), ("p90", 90), ("max", 100)):
        out[f"tilt_{name}_deg"] = float(np.percentile(tilts, value)) if tilts.size else None
    out["tilt_mean_deg"] = float(tilts.mean()) if tilts.size else None
    return out


def _variants(runs: list[Run], limit: float) -> list[dict[str, Any]]:
    """Per (design variant, controller): falls, errors and peak tilt over its runs."""
    groups: dict[tuple[Any, ...], list[Run]] = {}
    for run in runs:
        groups.setdefault((run.spec.overrides, run.spec.controller), []).append(run)
    rows = []
    for (overrides, controller), members in groups.items():
        stats = _stats(members, limit)
        rows.append({"parameters": {k: _json_value(v) for k, v in overrides},
                     "controller": controller, **stats})
    return rows


def best_variants(runs: list[Run], limit: float, top: int = TOP) -> list[dict[str, Any]]:
    """The best design variants: fewest falls and errors, then the lowest mean peak tilt."""
    rows = [v for v in _variants(runs, limit) if v["tilt_mean_deg"] is not None]
    rows.sort(key=lambda v: (v["fell"] + v["error"], v["tilt_mean_deg"], v["tilt_max_deg"]))
    return rows[:top]


def worst_runs(runs: list[Run], top: int = TOP) -> list[Run]:
    """The worst finished runs: falls first, then the largest peak tilt."""
    finished = [r for r in runs if r.status != "error" and r.tilt is not None]
    finished.sort(key=lambda r: (r.status != "fell", -(r.tilt or 0.0), r.spec.index))
    return finished[:top]


def _json_value(value: Any) -> Any:
    return [_json_value(v) for v in value] if isinstance(value, tuple) else value


def _not_simulated(runners: list[str]) -> str:
    """The titles' label of numbers quadcrawl's simulation did not make (by ``runners``)."""
    if set(runners) == {"synthetic"}:
        return " (SYNTHETIC numbers, not simulated)"
    return f" (numbers from runner(s) {', '.join(runners)}, not quadcrawl's simulation)"


def simulated(runs: list[Run]) -> bool:
    """Whether every recorded run's numbers come from the simulation (not a stand-in)."""
    return all(run.runner in MEASURED_RUNNERS for run in runs)


def _summary(study: Study, runs: list[Run], worst: list[Run],
             commands: dict[str, str]) -> dict[str, Any]:
    limit = study.tilt_limit_deg
    return {
        "study": study.name,
        "source": study.source,
        "runners": sorted({run.runner for run in runs}),
        "simulated": simulated(runs),
        "runs_total": len(study.runs),
        "runs_recorded": len(runs),
        "tilt_limit_deg": limit,
        "settings": {p.path: _json_value(p.values[0]) for p in settings(study)},
        "controllers": {c: _stats([r for r in runs if r.spec.controller == c], limit)
                        for c in study.controllers},
        "best": best_variants(runs, limit) if study.parameters else [],
        "worst": [{"run_id": r.spec.run_id, "controller": r.spec.controller,
                   "terrain": r.spec.terrain_label, "seed": r.spec.seed,
                   "status": r.status, "tilt_deg": r.tilt,
                   "parameters": r.spec.overrides_dict(), "metrics": r.metrics,
                   "replay": commands[r.spec.run_id]} for r in worst],
        "errors": [{"run_id": r.spec.run_id, "message": r.message} for r in runs
                   if r.status == "error"],
    }


# ----------------------------------------------------------------------------- replay


def _seeded(terrain: str) -> bool:
    """Whether ``terrain`` takes a seed (a file that cannot be read now: say it does)."""
    from quadcrawl.simulation.terrain import uses_seed

    try:
        return uses_seed(terrain)
    except QuadcrawlError:
        return True


def _replay(study: Study, spec: RunSpec, out: Path) -> tuple[str, str | None, str]:
    """The ``quadcrawl simulate`` command of a run, and the design file it needs."""
    argv = ["quadcrawl", "simulate"]
    design_file = None
    text = ""
    if spec.overrides:
        design_file = f"{REPLAY}/{spec.run_id}.toml"
        text = replay_design(study, spec)
        argv += ["--design", str(out / design_file)]
    elif study.design is not None:
        argv += ["--design", study.design]
    argv += ["--terrain", spec.terrain]
    if _seeded(spec.terrain):  # simulate refuses --seed where the terrain takes none
        argv += ["--seed", str(spec.seed)]
    argv += ["--controller", spec.controller, "--duration", repr(spec.duration),
             "--out", str(out / REPLAY / spec.run_id)]
    return shlex.join(argv), design_file, text


def replay_design(study: Study, spec: RunSpec) -> str:
    """A design TOML equal to the base design with the run's overrides applied."""
    data = read_toml(Path(study.design)) if study.design is not None else {}
    _merge(data, expand_dotted(spec.overrides_dict(), study.source))
    head = (f"# {MARKER} (quadcrawl sweep): the design of run {spec.run_id} of study "
            f"{study.name!r}\n# base: {study.design or 'the reference robot'}; overrides: "
            f"{json.dumps(spec.overrides_dict())}\n")
    return head + toml_text(data)


def _merge(base: dict[str, Any], update: dict[str, Any]) -> None:
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value


# ----------------------------------------------------------------------------- figures


def effect_label(path: str, values: str, categories: bool = False) -> str:
    """The x axis of an effect plot: the key, its unit and its values.

    E.g. ``"payload.mass [kg] (uniform [50.0, 200.0])"``.
    """
    from quadcrawl.design.writer import key_unit

    unit = key_unit(path)
    return (f"{path}{f' [{unit}]' if unit else ''} ({values})"
            + ("; categories" if categories else ""))


def _label(metric: str) -> str:
    unit = _UNITS.get(metric.rsplit("_", 1)[-1], "")
    name = metric.rsplit("_", 1)[0] if unit else metric
    return f"{name.replace('_', ' ')} [{unit}]" if unit else name.replace("_", " ")


def metrics_figure(study: Study, runs: list[Run], note: str = "") -> bytes:
    """Box plots of every kept numeric metric, one box per controller; falls marked x.

    ``note`` follows the study's name in the title (numbers that were not simulated).
    """
    plt = pyplot()
    names = [m for m in study.metrics if m != "fell"]
    columns = min(3, max(len(names), 1))
    rows = max(1, math.ceil(len(names) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.3 * rows + 0.6),
                             squeeze=False)
    rng = np.random.default_rng(0)
    for ax, name in zip(axes.flat, names, strict=False):
        for i, controller in enumerate(study.controllers):
            members = [r for r in runs if r.spec.controller == controller and r.metrics
                       and r.metrics.get(name) is not None]  # None: no support
            values = np.array([r.metrics[name] for r in members])
            if not values.size:
                continue
            ax.boxplot(values, positions=[i], widths=0.5, showfliers=False,
                       medianprops={"color": "k"})
            fell = np.array([r.status == "fell" for r in members])
            jitter = i + rng.uniform(-0.15, 0.15, values.size)
            colour = _COLOURS.get(controller, "tab:gray")
            ax.plot(jitter[~fell], values[~fell], "o", ms=3, alpha=0.6, color=colour)
            ax.plot(jitter[fell], values[fell], "x", ms=6, color="crimson")
        ax.set_xticks(range(len(study.controllers)), study.controllers)
        ax.set_title(_label(name), fontsize=9)
        if name in ("peak_pitch_deg", "peak_roll_deg"):
            ax.axhline(study.tilt_limit_deg, color="crimson", lw=0.8, ls=":")
        ax.grid(alpha=0.3, axis="y")
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    failed = sum(r.status == "error" for r in runs)
    fig.suptitle(f"{study.name}{note}:\nmetrics per controller ({len(runs) - failed} runs"
                 + (f", {failed} failed not shown" if failed else "")
                 + f"; x = fell; dotted = {study.tilt_limit_deg:g} deg)", fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.55 / fig.get_figheight()))  # the title
    return png_bytes(fig, f"metric distributions per controller{note}")


def terrain_figure(study: Study, runs: list[Run], note: str = "") -> bytes:
    """Peak tilt on every terrain, one marker series per controller.

    ``note``: as :func:`metrics_figure`.
    """
    plt = pyplot()
    labels = [case.label for case in study.terrains]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.35 * len(labels) + 2.0), 3.8))
    width = 0.6 / max(len(study.controllers), 1)
    for k, controller in enumerate(study.controllers):
        offset = (k - (len(study.controllers) - 1) / 2) * width
        for fell, marker in ((False, "o"), (True, "x")):
            members = [r for r in runs if r.spec.controller == controller and r.tilt is not None
                       and (r.status == "fell") == fell]
            x = [labels.index(r.spec.terrain_label) + offset for r in members]
            ax.plot(x, [r.tilt for r in members], marker, ls="none", ms=5 if fell else 4,
                    color=_COLOURS.get(controller, "tab:gray"), alpha=0.8,
                    label=f"{controller}{' (fell)' if fell else ''}" if members else None)
    ax.axhline(study.tilt_limit_deg, color="crimson", lw=0.8, ls=":",
               label=f"{study.tilt_limit_deg:g} deg")
    ax.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("peak tilt [deg]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3, axis="y")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    failed = sum(r.status == "error" for r in runs)
    ax.set_title(f"{study.name}{note}:\npeak tilt per terrain (max of |pitch|, |roll| peaks)"
                 + (f"; {failed} failed run(s) not shown" if failed else ""), fontsize=10)
    fig.tight_layout()
    return png_bytes(fig, f"peak tilt per terrain{note}")


def _positions(values: list[Any]) -> tuple[np.ndarray, list[str] | None]:
    """Numeric x positions, and tick labels for categorical values (else ``None``)."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float), None
    categories: list[Any] = []
    for value in values:
        if value not in categories:
            categories.append(value)
    labels = [json.dumps(_json_value(c)) for c in categories]
    return np.array([categories.index(v) for v in values], dtype=float), labels


def _bins(x: np.ndarray, discrete: bool) -> list[tuple[float, np.ndarray]]:
    """(centre, mask) per grid value, or per quantile bin of a continuous parameter."""
    levels = np.unique(x)
    if discrete or levels.size <= 6:
        return [(float(v), x == v) for v in levels]
    edges = np.quantile(x, np.linspace(0.0, 1.0, 6))
    out = []
    for k in range(5):
        mask = (x >= edges[k]) & ((x <= edges[k + 1]) if k == 4 else (x < edges[k + 1]))
        if mask.any():
            out.append((float(x[mask].mean()), mask))
    return out


def effect_figure(study: Study, runs: list[Run], path: str, note: str = "") -> bytes:
    """Peak tilt (points, mean line) and fall rate against one parameter, per controller.

    ``note``: as :func:`metrics_figure`.
    """
    plt = pyplot()
    parameter = next(p for p in study.parameters if p.path == path)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    labels = None
    for controller in study.controllers:
        members = [r for r in runs if r.spec.controller == controller and r.status != "error"]
        if not members:
            continue
        colour = _COLOURS.get(controller, "tab:gray")
        x, labels = _positions([dict(r.spec.overrides)[path] for r in members])
        tilt = np.array([np.nan if r.tilt is None else r.tilt for r in members])
        fell = np.array([r.status == "fell" for r in members])
        top.plot(x[~fell], tilt[~fell], "o", ms=3, alpha=0.5, color=colour)
        top.plot(x[fell], tilt[fell], "x", ms=6, color=colour)
        bins = _bins(x, labels is not None or not parameter.random)
        centres = [c for c, _ in bins]
        means = [np.nanmean(tilt[m]) if np.isfinite(tilt[m]).any() else np.nan
                 for _, m in bins]
        top.plot(centres, means, "-", color=colour, lw=1.5, label=f"{controller} (mean)")
        bottom.plot(centres, [100.0 * fell[m].mean() for _, m in bins], "o-", color=colour,
                    label=controller)
    top.axhline(study.tilt_limit_deg, color="crimson", lw=0.8, ls=":")
    top.set_ylabel("peak tilt [deg]")
    top.grid(alpha=0.3)
    if top.get_legend_handles_labels()[0]:  # no line when every run failed
        top.legend(fontsize=8)
    bottom.set_ylabel("fall rate [%]")
    bottom.set_ylim(-5, 105)
    bottom.grid(alpha=0.3)
    bottom.set_xlabel(effect_label(path, parameter.describe(), labels is not None))
    if labels is not None:
        bottom.set_xticks(range(len(labels)), labels, fontsize=7, rotation=20)
    binned = "; random draws binned by quantile" if parameter.random else ""
    top.set_title(f"{study.name}{note}:\neffect of {path} (x = fell{binned})", fontsize=10)
    fig.tight_layout()
    return png_bytes(fig, f"effect of {path}{note}")


# ----------------------------------------------------------------------------- markdown


def _number(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _format(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(_json_value(value)) if isinstance(value, (list, tuple)) else str(value)


def _markdown(study: Study, runs: list[Run], summary: dict[str, Any],
              figures: list[tuple[str, str]]) -> str:
    limit = study.tilt_limit_deg
    lines = [
        f"<!-- {MARKER} (quadcrawl sweep) -->",
        f"# Sweep report: {study.name}"
        + ("" if simulated(runs) else _not_simulated(summary["runners"])),
        "",
        *([] if simulated(runs) else [
            f"**The runs were made by the runner(s) {', '.join(summary['runners'])}, not by "
            "quadcrawl's simulation: no number below is quadcrawl's measurement of the "
            "robot.**", ""]),
        f"Study `{study.source}`: base design `{study.design or 'reference robot'}`, "
        f"{study.duration:g} s of simulated time per run, controllers "
        f"{', '.join(study.controllers)}, {len(study.terrains)} terrain(s), seed "
        f"{study.seed}. Runs recorded: {len(runs)} of {len(study.runs)}"
        + ("" if len(runs) == len(study.runs) else " (resume the sweep for the rest)") + ".",
        "",
    ]
    if varied(study):
        lines += ["Parameters:", ""]
        lines += [f"- `{p.path}`: {p.describe()}" for p in varied(study)]
        if study.samples > 1:
            lines.append(f"- {study.samples} joint draws of the random parameters")
        lines.append("")
    if settings(study):
        lines += ["Settings of the study (one value, every run):", ""]
        lines += [f"- `{p.path}` = {describe(p.values[0])}" for p in settings(study)]
        lines.append("")
    lines += [
        "## Per controller",
        "",
        f"Peak tilt: the larger of the peak |pitch| and |roll| of a run. Passed: the robot "
        f"did not fall and its peak tilt stayed below {limit:g} deg.",
        "",
    ]
    rows = []
    for controller, s in summary["controllers"].items():
        passed = "-" if s["passed"] is None else f"{s['passed']}/{s['runs'] - s['error']}"
        rows.append((controller, str(s["runs"]), str(s["ok"]), str(s["fell"]), str(s["error"]),
                     passed, f"{_number(s['tilt_median_deg'])} / {_number(s['tilt_p90_deg'])} "
                             f"/ {_number(s['tilt_max_deg'])}"))
    lines += markdown_table(Table(
        ("controller", "runs", "ok", "fell", "error", "passed",
         "peak tilt median / p90 / max [deg]"), tuple(rows), numeric=(1, 2, 3, 4, 5)))
    lines.append("")
    if "pump" in summary:
        lines += pump_lines(study, summary["pump"], PUMP_FIGURE)
    for name, title in figures:
        lines += [f"![{title}]({name})", ""]
    if summary["best"]:
        lines += _best_lines(study, summary["best"])
    lines += _worst_lines(summary["worst"])
    if summary["errors"]:
        lines += ["## Errors", "", f"{len(summary['errors'])} run(s) raised or crashed "
                  "(full tracebacks in `runs/<run_id>.json`):", ""]
        lines += [f"- `{e['run_id']}`: {e['message']}" for e in summary["errors"][:20]]
        lines.append("")
    return "\n".join(lines)


def _best_lines(study: Study, best: list[dict[str, Any]]) -> list[str]:
    paths = [p.path for p in varied(study)]
    lines = ["## Best parameters found", "",
             "Design variants ranked by falls and errors, then by the mean peak tilt over "
             "their runs (terrains, controllers apart).", ""]
    rows = tuple((*(_format(row["parameters"][p]) for p in paths), row["controller"],
                  str(row["runs"]), str(row["fell"]),
                  f"{_number(row['tilt_mean_deg'])} / {_number(row['tilt_max_deg'])}")
                 for row in best)
    header = (*(f"`{p}`" for p in paths), "controller", "runs", "fell",
              "mean / max peak tilt [deg]")
    return [*lines, *markdown_table(Table(header, rows)), ""]


def _worst_lines(worst: list[dict[str, Any]]) -> list[str]:
    if not worst:
        return []
    lines = ["## Worst cases", "",
             "Falls first, then the largest peak tilt. Each command replays the run "
             "(same design, terrain, seed, controller and duration).", ""]
    for k, row in enumerate(worst, 1):
        parameters = ", ".join(f"`{key}` = {_format(v)}" for key, v in
                               row["parameters"].items()) or "base design"
        lines += [f"{k}. run `{row['run_id']}`: {row['controller']} on {row['terrain']} "
                  f"(seed {row['seed']}), {parameters}: **{row['status']}**, peak tilt "
                  f"{_number(row['tilt_deg'])} deg",
                  "",
                  "   ```sh",
                  f"   {row['replay']}",
                  "   ```",
                  ""]
    return lines
