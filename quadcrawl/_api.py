"""The calls behind ``import quadcrawl``: one per command, each a few lines over the library.

Re-exported lazily by :mod:`quadcrawl` (its ``__getattr__``), so that ``import quadcrawl``
loads neither PyBullet nor Pinocchio; each call imports what it needs. Every docstring
names the command it matches. SI units and radians throughout, as inside the library.

Arguments are checked at this boundary: a wrong type raises ``TypeError`` naming the
parameter (NumPy scalars and 0-d arrays are numbers; ``bool`` is not), a value outside the
command line's bounds raises :class:`~quadcrawl.errors.ArgumentError` (a ``ValueError``
and a QuadcrawlError).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.schema import MAX_WORKERS, SCALES, clip

if TYPE_CHECKING:
    from quadcrawl.design import Design
    from quadcrawl.gait import CrawlGait, GaitPlan
    from quadcrawl.gait.bezier import PiecewiseBezier
    from quadcrawl.hydraulics import HydraulicSizing, Optimisation
    from quadcrawl.reports.pipeline import Report
    from quadcrawl.simulation.loop import SimulationResult
    from quadcrawl.stability.feasibility import FeasibilityReport
    from quadcrawl.stability.margins import MarginTrace
    from quadcrawl.studies.sweep import SweepSummary


# ----------------------------------------------------------------------------- checks

#: Largest number of frames a simulation renders (the command's ``--frames``).
MAX_FRAMES = 10_000
#: Largest length [m] a coordinate, a stride or a cylinder may have (the files' scale).
MAX_LENGTH = SCALES["m"][1]
#: Bounds of the numbers taken, as the command line's (cli.common): name -> (low, high).
BOUNDS: dict[str, tuple[float, float]] = {
    "rate": (1.0, 10_000.0), "margins rate": (1.0, 1000.0), "cycles": (1e-3, 100.0),
    "duration": (1e-3, 3600.0), "period": (0.01, 60.0), "length": (-MAX_LENGTH, MAX_LENGTH),
    "height": SCALES["m"], "step": SCALES["m"],
    "seed": (0, 2**32 - 1), "frames": (0, MAX_FRAMES), "workers": (1, MAX_WORKERS),
}
#: Units of :data:`BOUNDS`, said in the messages.
UNITS: dict[str, str] = {"rate": " Hz", "margins rate": " Hz", "duration": " s",
                         "period": " s", "length": " m", "height": " m",
                         "step": " m"}
#: The gait fields :func:`crawl_gait` changes -> their bounds in :data:`BOUNDS` (``None``:
#: finite, the gait checks the rest, e.g. a duty factor in (0, 1)).
GAIT_CHANGES: dict[str, str | None] = {"period": "period", "duty_factor": None,
                                       "step_length": "step", "step_height": "height"}


def _type_name(value: Any) -> str:
    return type(value).__name__


def _number(name: str, value: Any, bounds: str | None = None, integer: bool = False) -> Any:
    """``value`` as a Python int or float, checked; NumPy scalars and 0-d arrays taken.

    Raises:
        TypeError: Not a number (a string, a bool, None, a sequence), or not an integer
            where one is expected.
        ArgumentError: Not finite, or outside :data:`BOUNDS` of ``bounds``.
    """
    from quadcrawl.errors import ArgumentError

    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}`: expected {'an integer' if integer else 'a number'}, "
                        f"got {_type_name(value)} {value!r:.60}")
    if integer and not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}`: expected an integer, got {_type_name(value)} {value!r}")
    number = int(value) if integer else float(value)
    if not math.isfinite(number):
        raise ArgumentError(f"`{name}={number}`: expected a finite number")
    if bounds is not None:
        low, high = BOUNDS[bounds]
        if not low <= number <= high:
            raise ArgumentError(f"`{name}={number:g}`: expected a value in [{low:g}, "
                                f"{high:g}]{UNITS.get(bounds, '')}")
    return number


def _flag(name: str, value: Any, optional: bool = False) -> bool | None:
    """A bool (or ``np.bool_``); ``None`` only when ``optional``.

    Raises:
        TypeError: Anything else, e.g. the string ``'no'`` (which would read as true).
    """
    if value is None and optional:
        return None
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"`{name}`: expected True or False, got {_type_name(value)} "
                        f"{value!r:.60}")
    return bool(value)


def _text(name: str, value: Any, optional: bool = False) -> str | None:
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise TypeError(f"`{name}`: expected a string, got {_type_name(value)} {value!r:.60}")
    return value


def _leg(value: Any) -> str:
    """The ``leg`` parameter, one of :data:`~quadcrawl.design.LEGS` (as ``--leg`` takes it).

    Raises:
        TypeError: Not a string.
        ArgumentError: Not a leg name.
    """
    from quadcrawl.design import LEGS
    from quadcrawl.errors import ArgumentError

    leg = _text("leg", value)
    if leg not in LEGS:
        raise ArgumentError(f"`leg`: unknown leg {clip(leg)!r}: expected one of "
                            f"{', '.join(LEGS)}")
    return leg


def _folder(name: str, value: Any) -> Path:
    """An output folder: a non-empty str or path.

    Raises:
        TypeError: Not a str or os.PathLike.
        ArgumentError: Empty (it would mean the current folder).
    """
    from quadcrawl.errors import ArgumentError

    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"`{name}`: expected a folder (str or Path), got {_type_name(value)}")
    if os.fspath(value) in ("", b""):
        raise ArgumentError(f"`{name}` is empty: give an output folder (\".\" for the "
                            "current one)")
    return Path(value)


def _design(value: Any) -> Design:
    from quadcrawl.design import Design

    if not isinstance(value, Design):
        raise TypeError(f"`design`: expected a Design (quadcrawl.load_design()), got "
                        f"{_type_name(value)}")
    return value


def _gait(value: Any) -> CrawlGait | None:
    from quadcrawl.gait import CrawlGait

    if value is not None and not isinstance(value, CrawlGait):
        raise TypeError(f"`walk`: expected a CrawlGait (quadcrawl.crawl_gait()) or None, got "
                        f"{_type_name(value)}")
    return value


def _points(name: str, value: Any) -> NDArray[np.float64]:
    """Numbers of shape (3,) or (..., 3) as a float array.

    Raises:
        TypeError: Not numbers (strings, None) or ragged.
        ArgumentError: The last axis is not 3.
    """
    from quadcrawl.errors import ArgumentError

    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"`{name}`: expected 3 numbers or an (..., 3) array, got "
                        f"{_type_name(value)}")
    try:
        array = np.asarray(value)
    except ValueError as error:  # ragged
        raise TypeError(f"`{name}`: expected 3 numbers or an (..., 3) array "
                        f"({error})") from error
    if array.dtype == object or not (np.issubdtype(array.dtype, np.number)
                                     and not np.issubdtype(array.dtype, np.complexfloating)):
        raise TypeError(f"`{name}`: expected numbers, got an array of {array.dtype}")
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ArgumentError(f"`{name}`: expected shape (3,) or (..., 3), got {array.shape}")
    array = array.astype(float)
    outside = ~(np.abs(array) <= MAX_LENGTH)  # NaN too
    if outside.any():
        bad = float(array[outside][0])
        raise ArgumentError(f"`{name}`: expected finite lengths in [{-MAX_LENGTH:g}, "
                            f"{MAX_LENGTH:g}] m, got {bad:g}")
    return array


def load_design(path: str | Path | None = None,
                overrides: dict[str, Any] | None = None) -> Design:
    """The robot of a design TOML on top of the reference robot (``None``: the reference).

    The ``--design FILE`` of every command: the file is read, validated, and checked to
    stand and take its own gait's steps. ``overrides`` are dotted keys applied last,
    e.g. ``{"payload.mass": 150.0}`` (as in a sweep's study file).

    Raises:
        DesignError: The file cannot be read, a value is invalid, or the robot cannot stand.
    """
    from quadcrawl.design import load_design as load
    from quadcrawl.kinematics.workspace import check_design

    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path`: expected a file (str or Path) or None, got {_type_name(path)}")
    if overrides is not None and not isinstance(overrides, dict):
        raise TypeError(f"`overrides`: expected a dict of dotted keys, got "
                        f"{_type_name(overrides)}")
    for key in overrides or {}:
        if not isinstance(key, str):
            raise TypeError(f"`overrides`: key {key!r}: expected a dotted key (str), got "
                            f"{_type_name(key)}")
    design = load(path, overrides)
    check_design(design)
    return design


def crawl_gait(design: Design, *, sway: bool | None = None, **changes: Any) -> CrawlGait:
    """The gait the design walks, as ``quadcrawl trajectory`` plans it.

    Args:
        design: The robot.
        sway: Plan the body sway keeping ``stability.required_margin``; ``None``: as the
            design says (``stability.sway``); ``False`` is ``trajectory --no-sway``.
        **changes: Gait fields to change first (``period``, ``duty_factor``,
            ``step_length``, ``step_height``, ``sequence``), like the command's options;
            the ``sequence``'s leg names in any case (``"lf"`` is ``"LF"``), as
            ``--sequence`` takes them.

    Raises:
        TrajectoryError: A change is invalid, or no sway keeps the required margin.
        WorkspaceError: The sway cannot be planned: the feet leave the workspace.
    """
    from quadcrawl.gait import CrawlGait
    from quadcrawl.stability.design_gait import plan_sway

    design = _design(design)
    sway = _flag("sway", sway, optional=True)
    for name, value in changes.items():
        if name == "sequence":
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
                raise TypeError(f"`sequence`: expected a sequence of leg names, got "
                                f"{_type_name(value)}")
            # leg names in any case, as the command line's --sequence takes them
            changes[name] = tuple(v.upper() if isinstance(v, str) else v for v in value)
        elif name in GAIT_CHANGES:
            changes[name] = _number(name, value, GAIT_CHANGES[name])
        else:
            raise TypeError(f"crawl_gait() got an unexpected keyword argument {name!r} "
                            "(expected period, duty_factor, step_length, step_height, "
                            "sequence)")
    planned = CrawlGait.from_design(design, **changes)
    if design.stability.sway if sway is None else sway:
        planned = plan_sway(design, planned).gait
    return planned


def trajectory(design: Design, *, rate: float = 1000.0, cycles: float = 1.0,
               sway: bool | None = None, **changes: Any) -> tuple[GaitPlan, FeasibilityReport]:
    """The plan and its feasibility verdict: ``quadcrawl trajectory`` without the files.

    :func:`crawl_gait` (``sway``, ``**changes``), then :func:`plan_gait` over ``cycles``
    gait cycles at ``rate`` [Hz], then :func:`check_plan`.

    Raises:
        TrajectoryError: A change is invalid, or no sway keeps the required margin.
        WorkspaceError: The feet leave the workspace.
    """
    design = _design(design)
    rate, cycles = _number("rate", rate, "rate"), _number("cycles", cycles, "cycles")
    walk = crawl_gait(design, sway=_flag("sway", sway, optional=True), **changes)
    plan = plan_gait(design, walk, rate=rate, cycles=cycles)
    return plan, check_plan(design, plan)


def plan_gait(design: Design, walk: CrawlGait | None = None, *, rate: float = 1000.0,
              cycles: float = 1.0) -> GaitPlan:
    """The sampled plan of body, feet and cylinders, as ``quadcrawl trajectory`` writes it.

    ``feet.csv`` and ``cylinders.csv`` of the command are ``.feet_csv()`` and
    ``.cylinders_csv()`` of the result.

    Args:
        design: The robot.
        walk: The gait; ``None``: :func:`crawl_gait` of the design (with its sway).
        rate: Sampling rate [Hz].
        cycles: Duration in gait periods.

    Raises:
        WorkspaceError: A foot tip leaves the workspace (no cylinder plan exists).
    """
    from quadcrawl.gait.plan import plan_gait as plan

    design, walk = _design(design), _gait(walk)
    rate, cycles = _number("rate", rate, "rate"), _number("cycles", cycles, "cycles")
    walk = crawl_gait(design) if walk is None else walk
    return plan(design, walk, rate=rate, duration=cycles * walk.period)


def check_plan(design: Design, plan: GaitPlan) -> FeasibilityReport:
    """The feasibility verdict that ``quadcrawl trajectory`` prints.

    Every stroke, speed and acceleration limit the plan exceeds: ``.feasible``,
    ``.findings``, ``.text()``.
    """
    from quadcrawl.stability.feasibility import check_plan as check

    return check(_design(design), plan)


def derive(design: Design, out: str | Path) -> list[Path]:
    """Write the derived equations and the workspace summary into ``out``: ``quadcrawl derive``.

    ``equations.md``, ``equations.tex``, ``equations.json`` (eqs 1-36 as quadcrawl derives
    them, beside the paper's) and ``workspace.json`` (stroke use and joint ranges).

    Raises:
        QuadcrawlError: A file in ``out`` was not written by quadcrawl (nothing written).
    """
    from quadcrawl.output import write_files
    from quadcrawl.reports.equations import derive_files

    design, out = _design(design), _folder("out", out)
    return write_files(out, derive_files(design), "derive")


def bezier(start: float, duration: float, *, delta: float | None = None,
           height: float | None = None) -> PiecewiseBezier:
    """A swing trajectory of the paper: ``quadcrawl bezier --delta`` or ``--height``.

    Args:
        start: Lift-off position X0 or Z0 [m].
        duration: Swing duration tau [s].
        delta: Step length [m]: one quintic at rest at both ends (eq 31).
        height: Step height [m]: two quintics joined at the apex (eq 36).

    Returns:
        The curve; call it with times [s], ``.pieces`` give the control points.

    Raises:
        TrajectoryError: Neither or both of ``delta`` and ``height``, or a bad value.
    """
    from quadcrawl.errors import TrajectoryError
    from quadcrawl.gait import piecewise, swing_x, swing_z

    if (delta is None) == (height is None):
        raise TrajectoryError("bezier: give exactly one of `delta` (eq 31) and `height` "
                              "(eq 36)")
    start = _number("start", start, "length")
    duration = _number("duration", duration, "duration")
    delta = None if delta is None else _number("delta", delta, "length")
    height = None if height is None else _number("height", height, "length")
    if delta is not None:
        return piecewise(swing_x(start, delta, duration))
    return swing_z(start, height, duration)


def sweep(study: str | Path, out: str | Path, *, workers: int | None = None,
          resume: bool = False, runner: str = "simulation", report: bool = True
          ) -> SweepSummary:
    """Run a study file's sweep into ``out`` and write its report: ``quadcrawl sweep``.

    The local workers are spawned processes, which import the calling script again: in a
    script, call ``sweep`` under ``if __name__ == "__main__":``, or every worker runs the
    script (and its sweep) anew. A notebook or ``python -c`` needs no guard.

    Args:
        study: The study TOML file.
        out: Output folder (``results.csv``, ``runs/``, ``report.md``, figures).
        workers: Local worker processes (default: the usable cores).
        resume: Continue a sweep in ``out``: run only the missing runs.
        runner: ``"simulation"``, ``"synthetic"`` or ``"module:function"``.
        report: Write the report after the runs.

    Returns:
        The counts (``total``, ``ok``, ``fell``, ``errors``) and timings.

    Raises:
        StudyError: The study is invalid (nothing runs).
    """
    from quadcrawl.studies.spec import load_study
    from quadcrawl.studies.sweep import run_sweep

    if not isinstance(study, (str, os.PathLike)):
        raise TypeError(f"`study`: expected a study file (str or Path), got {_type_name(study)}")
    out = _folder("out", out)
    workers = None if workers is None else _number("workers", workers, "workers", integer=True)
    resume, report = _flag("resume", resume), _flag("report", report)
    runner = _text("runner", runner)
    spec = load_study(study)
    if report:
        from quadcrawl.reports.sweep import check_report_targets

        check_report_targets(spec, out)
    summary = run_sweep(spec, out, workers=workers, resume=resume, runner=runner)
    if report:
        from quadcrawl.reports.sweep import sweep_report, write_sweep_report

        write_sweep_report(sweep_report(spec, out), out)
    return summary


def inverse_kinematics(design: Design, foot: ArrayLike,
                       leg: str = "RF") -> NDArray[np.float64]:
    """Cylinder lengths (up, dn, sw) [m] of foot tips of ``leg``: ``quadcrawl ik --foot X Y Z``.

    ``foot`` is in the paper's leg frame [m] (z toward the ground), shape (3,) or
    (..., 3); eqs 1-14.

    Raises:
        WorkspaceError: A tip is outside the workspace or the strokes.
    """
    from quadcrawl.kinematics.mirror import LegKinematics

    design = _design(design)
    return LegKinematics.of(design, _leg(leg)).ik(_points("foot", foot))


def forward_kinematics(design: Design, lengths: ArrayLike,
                       leg: str = "RF") -> NDArray[np.float64]:
    """Foot tips [m] of cylinder lengths (up, dn, sw) [m] of ``leg``: ``quadcrawl fk``.

    The tips are in the paper's leg frame (z toward the ground); eqs 15-25.

    Raises:
        WorkspaceError: The lengths are outside the workspace or the strokes.
    """
    from quadcrawl.kinematics.mirror import LegKinematics

    design = _design(design)
    return LegKinematics.of(design, _leg(leg)).fk(_points("lengths", lengths))


def margins(design: Design, walk: CrawlGait | None = None, *,
            rate: float = 100.0) -> MarginTrace:
    """The stability margins [m] over one cycle that ``quadcrawl margins`` summarises.

    Static, longitudinal, energy and ZMP margins with the Pinocchio centre of mass;
    ``.static.min()`` is the command's "smallest static margin".

    Args:
        design: The robot.
        walk: The gait; ``None``: :func:`crawl_gait` of the design (with its sway).
        rate: Sampling rate [Hz] (the command's ``--rate``).
    """
    from quadcrawl.stability.design_gait import gait_margins

    design, walk = _design(design), _gait(walk)
    rate = _number("rate", rate, "margins rate")
    return gait_margins(design, crawl_gait(design) if walk is None else walk, rate)


def simulate(design: Design, terrain: str = "paper-humps", controller: str = "fpfc",
             duration: float = 38.0, *, seed: int | None = None,
             frames: int = 0) -> SimulationResult:
    """One PyBullet run of the design's gait: one ``--controller`` of ``quadcrawl simulate``.

    Args:
        design: The robot.
        terrain: ``flat``, ``paper-humps``, ``paper-bumps``, ``holes``, ``rough``,
            ``random``, ``ramp``, ``stairs``, ``mixed`` or a terrain TOML file.
        controller: ``"none"``, ``"fpfc"``, ``"contact"`` or ``"attitude"``.
        duration: Simulated time [s] (the command's default: long enough for both humps).
        seed: Seed of the ``rough`` and ``random`` terrains (refused on a terrain
            without one, as ``--seed`` is).
        frames: Frames to render (0: none; at most :data:`MAX_FRAMES`).

    Returns:
        Its ``.metrics`` (peak pitch and roll [deg], distance [m], fell, ...) and series.

    Raises:
        SimulationError: Bad terrain, controller or duration.
        ArgumentError: A ``seed`` for a terrain that uses none.
    """
    from quadcrawl.simulation.loop import simulate as run

    design = _design(design)
    terrain = os.fspath(terrain) if isinstance(terrain, os.PathLike) else terrain
    terrain, controller = _text("terrain", terrain), _text("controller", controller)
    duration = _number("duration", duration, "duration")
    seed = None if seed is None else _number("seed", seed, "seed", integer=True)
    frames = _number("frames", frames, "frames", integer=True)
    if seed is not None:
        from quadcrawl.errors import ArgumentError
        from quadcrawl.simulation.terrain import uses_seed

        if not uses_seed(terrain):
            raise ArgumentError(f"`seed`: terrain {terrain!r} does not use a seed (choose "
                                "rough, random or a terrain file whose [rough] has no "
                                "seed, or leave `seed` None)")
    return run(design, terrain, controller, duration, seed=seed, frames=frames)


def export_controller(design: Design, out: str | Path, *,
                      compile: bool = False) -> list[Path]:
    """Write the controller's C99 and NumPy code into ``out``: ``quadcrawl export``.

    The leg kinematics, foot plan and FPFC step of the design's gait (with its sway);
    ``compile`` is the command's ``--compile``.

    Returns:
        The files written (and ``libquadcrawl.so`` with ``compile``).

    Raises:
        QuadcrawlError: A file in ``out`` was not written by quadcrawl (nothing written).
        ExportError: Compiling failed or no C compiler was found (nothing written: the
            C is compiled before the files are).
    """
    from quadcrawl.export.library import export_files, write_compiled, write_files
    from quadcrawl.stability.design_gait import design_gait

    design, out = _design(design), _folder("out", out)
    compile = bool(_flag("compile", compile))
    files = export_files(design, gait=design_gait(design))
    return write_compiled(files, out) if compile else write_files(files, out)


def write_urdf(design: Design, out: str | Path) -> list[Path]:
    """Write ``quadcrawl.urdf`` and ``standing_pose.json`` into ``out``: ``quadcrawl urdf``.

    Raises:
        QuadcrawlError: A file in ``out`` was not written by quadcrawl (nothing written).
    """
    from quadcrawl.export.robot_description import write_urdf as write

    return write(_design(design), _folder("out", out))


def size_hydraulics(design: Design, walk: CrawlGait | None = None) -> HydraulicSizing:
    """Rod forces, oil flow and pump power along the gait: ``quadcrawl hydraulics``.

    Args:
        design: The robot (its cylinders' bores and rods, ``hydraulics.supply_pressure``).
        walk: The gait; ``None``: the one the design walks, with its sway.

    Returns:
        The sizing: per-cylinder peaks, flow [m^3/s], power [W], energy per metre [J/m];
        ``.summary()`` is the command's JSON.
    """
    from quadcrawl.hydraulics import size_hydraulics as size

    return size(_design(design), _gait(walk))


def optimize(design: Design, objective: str = "peak_force",
             vary: Sequence[str] | None = None, *, catalogue: str = "iso3320",
             pairs: str = "shared") -> Optimisation:
    """Cylinder mounts, strokes and bores by IPOPT: ``quadcrawl optimize --objective``.

    Args:
        design: The starting design.
        objective: ``"peak_force"``, ``"peak_flow"`` or ``"energy"``.
        vary: Design keys or groups to vary (``None``: every mount, stroke and bore the
            objective uses).
        catalogue: ``"iso3320"``: bores and rods snapped to ISO 3320 sizes (the
            command's ``--catalogue``); ``"none"``: the continuous optimum.
        pairs: ``"shared"``: one geometry for all four legs; ``"separate"``: the front
            and hind pairs apart, the hind pair written as ``[legs.LB]``/``[legs.RB]``
            (the command's ``--pairs``).

    Returns:
        The result: ``.after`` is the optimised (catalogue) design, rechecked on a dense
        grid; ``.continuous`` the continuous optimum it was snapped from.

    Raises:
        OptimisationError: No start converged; the message names the binding constraint.
    """
    from quadcrawl.errors import ArgumentError
    from quadcrawl.hydraulics import optimise_design

    design, objective = _design(design), _text("objective", objective)
    if vary is not None:
        if isinstance(vary, (str, bytes)) or not isinstance(vary, Sequence) or not all(
                isinstance(v, str) for v in vary):
            raise TypeError(f"`vary`: expected a list of design keys, got {_type_name(vary)}")
        if not vary:
            raise ArgumentError("`vary` is empty: name the keys to vary, or None for all")
    catalogue, pairs = _text("catalogue", catalogue), _text("pairs", pairs)
    return optimise_design(design, objective, None if vary is None else list(vary),
                           catalogue=catalogue, pairs=pairs)


def report(design: Design, out: str | Path, *,
           stages: Sequence[str] | None = None) -> Report:
    """Run the pipeline and write the page into ``out``: ``quadcrawl report --out DIR``.

    Args:
        design: The robot.
        out: Output folder (``index.html``, ``report.md``, ``report.json``, ...).
        stages: A subset of ``derive``, ``gait``, ``margins``, ``export``,
            ``simulation`` (``None``: all).

    Returns:
        The report; ``.stages`` holds each stage's verdict, ``.exit_code`` the command's.

    Raises:
        QuadcrawlError: A file in ``out`` was not written by quadcrawl (nothing written).
    """
    from quadcrawl.reports.pipeline import check_targets, report_targets, run_report
    from quadcrawl.reports.pipeline import write_report as write

    design, folder = _design(design), _folder("out", out)
    if stages is not None and (isinstance(stages, (str, bytes)) or not all(
            isinstance(stage, str) for stage in stages)):
        raise TypeError(f"`stages`: expected a list of stage names, got {_type_name(stages)}")
    folder.mkdir(parents=True, exist_ok=True)
    check_targets(folder, report_targets(design))
    result = run_report(design, stages=None if stages is None else tuple(stages))
    write(result, folder)
    return result
