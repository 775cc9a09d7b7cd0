"""Running a study: a local process pool by default, a Dask cluster when one is given.

Every run is independent, so the study is a bag of tasks. :func:`run_sweep` sends the
runs still missing to the workers and writes each result the moment it arrives, from
this process only (one writer, held by the folder's lock file,
:mod:`~quadcrawl.studies.sweep_lock`):

* one row appended to ``results.csv`` (header once; flushed and ``fsync``-ed per row), and
* ``runs/<run_id>.json`` with the full spec, all kept metrics and any traceback.

So an interrupted sweep loses at most the runs in flight, and ``resume=True`` reads the
run ids already in ``results.csv`` and runs only the others (a row cut by the kill is
dropped and its run repeated). A run that raises or whose robot falls is a recorded result
(``status`` ``error`` with the message, or ``fell``), never the end of the sweep.

Workers: a :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` context
(each run opens its own PyBullet ``DIRECT`` client in a fresh interpreter); if a worker
process dies (a crash inside PyBullet, say), the runs it had started are repeated one at a
time, and a run that kills its worker again is recorded as an error. With ``scheduler``
the same task function goes to ``dask.distributed.Client(scheduler)``; Dask is imported
only then. Every run builds its own compiled controller and servo objects (each with its
own buffers, over a library compiled once per design and machine and cached on disk), so
runs in the threads of one Dask worker need no lock and agree with runs in processes.
Processes remain the measured setup (``benchmarks/bench_sweep.py``): start workers with
``--nthreads 1``, one process per core.

Scaling: the runs share nothing and a result is a few hundred bytes, so throughput grows
with the number of workers until the client's cost per run (dispatch, transport and the
fsync-ed row and JSON, a few ms; ``benchmarks/bench_sweep.py``) times the run rate fills
the client's time: with runs of seconds, hundreds of workers.

A *runner* turns a :class:`~quadcrawl.studies.spec.RunSpec` into its metrics:
``"simulation"`` (the default, :func:`simulation_runner`), ``"synthetic"`` (a cheap,
deterministic stand-in that exercises the machinery without physics) or any
``"module:function"`` importable on the workers. A runner returns a dict holding at least
the study's metrics; optional ``fall_time_s`` and ``fall_reason`` become the message of a
run that fell. Each row of ``results.csv`` names its runner, and a sweep resumed with
another runner than the one of its recorded runs is refused: numbers of a stand-in are
never taken for simulated ones (:data:`MEASURED_RUNNERS` says which runners simulate).
"""

from __future__ import annotations

import contextlib
import csv
import importlib
import math
import os
import socket
import stat
import threading
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadcrawl.design import load_design
from quadcrawl.errors import QuadcrawlError, SimulationError
from quadcrawl.output import check_folder, check_writable, write_json
from quadcrawl.schema import MAX_WORKERS
from quadcrawl.studies.spec import RunSpec, Study
from quadcrawl.studies.sweep_lock import FolderLock

#: File names inside the output folder.
RESULTS = "results.csv"
RUNS = "runs"
STUDY = "study.json"
_RUNNING = ".running"

#: Columns every results table has, before the parameters and after them.
LEAD_COLUMNS: tuple[str, ...] = ("run_id", "index", "status", "message", "runner",
                                 "controller", "terrain", "terrain_seed", "seed", "sample")
TAIL_COLUMNS: tuple[str, ...] = ("elapsed_s", "cpu_s")
STATUSES: tuple[str, ...] = ("ok", "fell", "error")
#: How long to wait for a Dask scheduler to answer [s].
CONNECT_TIMEOUT_S = 10.0
_MESSAGE_LENGTH = 300

Runner = Callable[[RunSpec], dict[str, Any]]


# ----------------------------------------------------------------------------- runners

def simulation_runner(spec: RunSpec) -> dict[str, Any]:
    """Simulate one run in PyBullet (``DIRECT``): its metrics, and when and why it fell."""
    from quadcrawl.simulation.loop import simulate
    from quadcrawl.simulation.terrain import load_terrain

    design = load_design(spec.design, spec.overrides_dict())
    terrain = load_terrain(spec.terrain, seed=spec.seed)
    result = simulate(design, terrain, spec.controller, spec.duration, seed=spec.seed,
                      contact=spec.contact)
    return {**result.metrics, "fall_time_s": result.info.get("fall_time_s"),
            "fall_reason": result.info.get("fall_reason")}


#: Typical peak tilt of each controller in the synthetic runner [deg].
_SYNTHETIC_TILT = {"none": 6.0, "contact": 4.0, "attitude": 3.0, "fpfc": 2.0}


def synthetic_runner(spec: RunSpec) -> dict[str, Any]:
    """A deterministic stand-in for the simulation: no physics, microseconds per run.

    The metrics are a smooth function of the numeric overrides plus noise seeded by the
    run id, so that reports have effects to show; they mean nothing about the robot.
    """
    rng = np.random.default_rng(int(spec.run_id, 16))
    numbers = [float(v) for _, v in spec.overrides
               if isinstance(v, (int, float)) and not isinstance(v, bool)]
    shape = sum(math.log1p(abs(v)) for v in numbers) / max(len(numbers), 1)
    tilt = _SYNTHETIC_TILT[spec.controller] * (0.7 + 0.3 * shape) * rng.lognormal(0.0, 0.25)
    pitch, roll = tilt * rng.uniform(0.5, 1.0), tilt
    fell = bool(tilt > 9.0)
    force = 8000.0 * (1.0 + 0.1 * rng.standard_normal()) + 300.0 * tilt
    return {
        "peak_pitch_deg": pitch, "peak_roll_deg": roll,
        "rms_pitch_deg": pitch / 3.0, "rms_roll_deg": roll / 3.0, "fell": fell,
        "distance_m": 0.08 * spec.duration * (0.5 if fell else 1.0),
        "min_static_margin_m": 0.08 - 0.004 * tilt,
        "peak_cylinder_force_n": force, "p99_cylinder_force_n": 0.8 * force,
        "support_lost_s": 0.02 * tilt, "attitude_active_fraction": min(1.0, 0.05 * tilt),
        "stall_s": 0.1 * tilt, "saturated_fraction": min(1.0, 0.01 * tilt),
        "averaged_support_lost_s": 0.015 * tilt, "tipping_s": 0.005 * tilt,
        "min_cop_margin_m": 0.06 - 0.004 * tilt, "max_stance_slip_m": 0.002 * tilt,
        "peak_swing_push_n": 100.0 * tilt,
        **(_synthetic_supply(dict(spec.overrides), spec.duration, rng)  # a valve run only
           if dict(spec.overrides).get("hydraulics.servo") == "valve" else {}),
    }


def _synthetic_supply(overrides: dict[str, Any], duration: float,
                      rng: np.random.Generator) -> dict[str, float]:
    """Made-up valve-servo metrics: a supply that sinks as the pump falls below 16 l/min."""
    pump = float(overrides.get("hydraulics.pump_flow_l_min", 20.0))
    volume = float(overrides.get("hydraulics.accumulator_volume_l", 1.0))
    share = min(1.0, (pump + 4.0 * volume) / 16.0) * rng.uniform(0.97, 1.0)
    return {"min_supply_pressure_pa": 21.0e6 * share ** 4,
            "mean_pump_flow_l_min": min(pump, 16.0 * share),
            "pump_saturated_fraction": min(1.0, 16.0 / max(pump, 1e-3)),
            "hydraulic_energy_j": 21.0e6 * min(pump, 16.0) / 6.0e4 * duration,
            "tracking_rms_m": 0.0008 / max(share, 0.05) ** 2}


#: Built-in runners by name.
RUNNERS: dict[str, Runner] = {"simulation": simulation_runner, "synthetic": synthetic_runner}
#: Runners whose numbers come from the simulation; any other runner's are labelled so.
MEASURED_RUNNERS: frozenset[str] = frozenset({"simulation"})


def resolve_runner(name: str) -> Runner:
    """A runner by name: a key of :data:`RUNNERS` or ``"module:function"``.

    Raises:
        QuadcrawlError: Unknown name, or the module or function cannot be imported.
    """
    if name in RUNNERS:
        return RUNNERS[name]
    module_name, _, function = name.partition(":")
    if not module_name or not function:
        raise QuadcrawlError(f"unknown runner {name!r} (expected one of "
                             f"{', '.join(RUNNERS)} or 'module:function')")
    try:
        module = importlib.import_module(module_name)
        runner = getattr(module, function)
    except (ImportError, AttributeError) as error:
        raise QuadcrawlError(f"runner {name!r} cannot be imported: {error}") from error
    if not callable(runner):
        raise QuadcrawlError(f"runner {name!r} is not a function")
    return runner


# ----------------------------------------------------------------------------- one run


@dataclass(frozen=True)
class RunResult:
    """The outcome of one run.

    Attributes:
        run_id: The run's id.
        status: ``"ok"``, ``"fell"`` or ``"error"``.
        message: One line: the error, or empty.
        metrics: The kept metrics (empty on error); numbers finite, ``fell`` a bool.
        elapsed_s: Wall time of the run on its worker [s].
        cpu_s: CPU time of the run's thread [s] (the wall time minus waiting for a core).
        where: ``host:pid`` of the worker.
        traceback: The worker's traceback on error.
    """

    run_id: str
    status: str
    message: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    elapsed_s: float = 0.0
    cpu_s: float = 0.0
    where: str = ""
    traceback: str = ""


def execute_run(spec: RunSpec, runner: str = "simulation",
                running_dir: str | None = None) -> RunResult:
    """Run one spec on this process; every failure becomes a result, none is raised.

    Args:
        spec: The run.
        runner: Runner name (see :func:`resolve_runner`).
        running_dir: If given, a marker file named by the run id is created there when
            the run starts (so that a crashed worker's runs can be told apart).
    """
    where = f"{socket.gethostname()}:{os.getpid()}"
    if running_dir is not None:
        with contextlib.suppress(OSError):  # never through a link planted there
            os.close(os.open(Path(running_dir, spec.run_id),
                             os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644))
    start, cpu = time.perf_counter(), time.thread_time()
    try:
        raw = resolve_runner(runner)(spec)
        metrics, fell = _kept_metrics(raw, spec.metrics)
    except Exception as error:
        return RunResult(spec.run_id, "error", _one_line(error), {},
                         time.perf_counter() - start, time.thread_time() - cpu, where,
                         traceback.format_exc())
    return RunResult(spec.run_id, "fell" if fell else "ok", _fall(raw) if fell else "",
                     metrics, time.perf_counter() - start, time.thread_time() - cpu, where)


def _fall(raw: dict[str, Any]) -> str:
    """``"fell at 12.34 s (reason)"`` from a runner's optional ``fall_time_s``/``fall_reason``."""
    when, why = raw.get("fall_time_s"), raw.get("fall_reason")
    text = "fell" + (f" at {float(when):.2f} s" if isinstance(when, (int, float)) else "")
    return text + (f" ({why})" if why else "")


def _kept_metrics(raw: Any, kept: tuple[str, ...]) -> tuple[dict[str, Any], bool]:
    if not isinstance(raw, dict):
        raise QuadcrawlError(f"the runner returned {type(raw).__name__}, not a dict of "
                             "metrics")
    out: dict[str, Any] = {}
    for name in kept:
        if name not in raw:
            raise QuadcrawlError(f"the runner returned no metric {name!r}")
        out[name] = _metric(name, raw[name])
    return out, bool(_metric("fell", raw.get("fell", False)))


def _metric(name: str, value: Any) -> Any:
    if name == "fell":
        if not isinstance(value, (bool, np.bool_)):
            raise QuadcrawlError(f"metric 'fell' is {value!r}, not a boolean")
        return bool(value)
    if value is None and name == "min_static_margin_m":  # a sample without support
        return None
    number = float(value)
    if not math.isfinite(number):
        raise QuadcrawlError(f"metric {name!r} is {number!r}, not a finite number")
    return number


def _one_line(error: BaseException) -> str:
    text = f"{type(error).__name__}: {error}".replace("\r", " ").replace("\n", " ")
    return text if len(text) <= _MESSAGE_LENGTH else text[:_MESSAGE_LENGTH - 3] + "..."


def _crash(spec: RunSpec, error: BaseException | str) -> RunResult:
    message = error if isinstance(error, str) else _one_line(error)
    return RunResult(spec.run_id, "error", message)


# ----------------------------------------------------------------------------- results table


def columns(study: Study) -> tuple[str, ...]:
    """The columns of a study's ``results.csv``."""
    return LEAD_COLUMNS + tuple(p.path for p in study.parameters) + study.metrics + \
        TAIL_COLUMNS


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        import json

        return json.dumps(value if isinstance(value, list) else list(value))
    return str(value)


class ResultsTable:
    """``results.csv``, append-only: one row per finished run, durable at once."""

    def __init__(self, path: Path, header: tuple[str, ...], resume: bool,
                 retry_errors: bool = False, runner: str = "simulation"):
        """Open (or create) the table.

        Args:
            path: The CSV file.
            header: The study's columns.
            resume: Continue an existing table (else it must not exist).
            retry_errors: With ``resume``, drop the rows of failed runs (status
                ``error``) so that they run again; the other rows stay as they are.
            runner: The runner of the new rows; recorded rows must have the same.

        Raises:
            QuadcrawlError: The file exists without ``resume``, its columns differ, or
                its rows were made by another runner.
        """
        self.path = path
        self.header = header
        self.runner = runner
        self.rows: list[dict[str, str]] = []
        exists = os.path.lexists(path)
        if exists and not resume:
            raise QuadcrawlError(f"{path}: exists; add `resume=True` to continue this sweep, "
                                 "or choose another `out`")
        if exists:
            _check_ours(path)
            self.rows = self._read_existing()
            _check_runner(path, self.rows, runner)
        if retry_errors and any(row["status"] == "error" for row in self.rows):
            self._drop_errors()
        fresh = not exists or path.stat().st_size == 0
        flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
        if not exists:
            flags |= os.O_EXCL  # a file appearing meanwhile is not ours
        try:
            descriptor = os.open(path, flags, 0o644)
        except OSError as error:
            raise QuadcrawlError(f"{path}: cannot open the table ({error.strerror}); "
                                 "choose another `out`") from error
        self._handle = os.fdopen(descriptor, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._handle, lineterminator="\n")
        if fresh:
            self._write(list(header))

    def _read_existing(self) -> list[dict[str, str]]:
        """The table's rows; its columns are checked before anything is changed.

        A row cut by a kill (the last one, short or unterminated) is dropped by rewriting
        the table without it.
        """
        text = self.path.read_bytes().decode("utf-8", errors="replace")
        if not text:
            return []
        header, rows, torn = parse_table(text)
        if tuple(header) != self.header:
            raise QuadcrawlError(
                f"{self.path}: its columns ({', '.join(header)[:200]}) are not this study's "
                f"({', '.join(self.header)[:200]}); the parameters or metrics changed: "
                "choose another `out`")
        found = [dict(zip(header, row, strict=True)) for row in rows]
        if torn:
            self._rewrite(found)
        return found

    def _rewrite(self, rows: list[dict[str, str]]) -> None:
        """Replace the table by ``rows`` atomically (a new file of a random name, renamed)."""
        import io
        import secrets

        buffer = io.StringIO(newline="")
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(self.header)
        writer.writerows([row[name] for name in self.header] for row in rows)
        temporary = self.path.with_name(f".{self.path.name}.{secrets.token_hex(8)}")
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                             | getattr(os, "O_NOFOLLOW", 0), 0o644)
        with os.fdopen(descriptor, "w", encoding="utf-8", newline="") as handle:
            handle.write(buffer.getvalue())
            handle.flush()
            os.fsync(handle.fileno())
        temporary.replace(self.path)

    def _drop_errors(self) -> None:
        """Rewrite the table without its error rows (atomically: a new file, renamed)."""
        self.rows = [row for row in self.rows if row["status"] != "error"]
        self._rewrite(self.rows)

    @property
    def run_ids(self) -> set[str]:
        """Ids of the runs already in the table."""
        return {row["run_id"] for row in self.rows}

    def append(self, spec: RunSpec, result: RunResult) -> None:
        """Append one run's row and make it durable (flush and fsync)."""
        values = {"run_id": spec.run_id, "index": spec.index, "status": result.status,
                  "message": result.message, "runner": self.runner,
                  "controller": spec.controller,
                  "terrain": spec.terrain_label, "terrain_seed": spec.terrain_seed,
                  "seed": spec.seed, "sample": spec.sample, "elapsed_s": result.elapsed_s,
                  "cpu_s": result.cpu_s,
                  **dict(spec.overrides), **result.metrics}
        row = [_cell(values.get(name)) for name in self.header]
        self._write(row)
        self.rows.append(dict(zip(self.header, row, strict=True)))

    def _write(self, row: list[str]) -> None:
        self._writer.writerow(row)
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def close(self) -> None:
        """Close the file."""
        self._handle.close()


def _check_runner(path: Path, rows: list[dict[str, str]], runner: str) -> None:
    """Refuse to mix runners in one table: a resumed sweep keeps the runner it began with."""
    found = sorted({row["runner"] for row in rows} - {runner})
    if found:
        raise QuadcrawlError(
            f"{path}: its runs were made by the runner {found[0]!r}, not {runner!r}; "
            f"resume with `runner={found[0]}`, or choose another `out` for the {runner!r} "
            "runs")


def parse_table(text: str) -> tuple[list[str], list[list[str]], bool]:
    """Header, rows and whether the last row was cut, by the ``csv`` module's quoting.

    A cell may hold a quoted newline or comma; a last row that is unterminated or has
    the wrong number of cells (a kill mid-write) is left out.
    """
    import io

    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader)
    except (StopIteration, csv.Error):
        return [], [], bool(text)
    rows, torn = [], False
    try:
        rows = [row for row in reader if row]
    except csv.Error:  # an unterminated quote: the row a kill cut
        torn = True
    if not text.endswith("\n"):
        torn = True
    if torn and rows:
        rows.pop()
    bad = [row for row in rows if len(row) != len(header)]
    if bad and bad[-1] is rows[-1]:
        rows.pop()
        torn = True
    return header, [row for row in rows if len(row) == len(header)], torn


def _check_ours(path: Path) -> None:
    """Refuse a ``results.csv`` that a sweep of quadcrawl did not write (before reading it).

    It must be a regular file (not a link) beside this user's ``study.json`` of quadcrawl
    (:func:`~quadcrawl.output.is_generated`): a user's own table is never rewritten.
    """
    from quadcrawl.output import is_generated

    if path.is_symlink() or not path.is_file():
        raise QuadcrawlError(f"{path}: a symbolic link or not a file; refusing to write "
                             "through it (move it away or choose another `out`)")
    if not is_generated(path.parent / STUDY):
        raise QuadcrawlError(f"{path}: not written by a sweep of quadcrawl (no study.json of "
                             "quadcrawl beside it); refusing to touch it (move it away or "
                             "choose another `out`)")


def read_results(path: str | Path) -> list[dict[str, str]]:
    """The rows of a ``results.csv`` (strings, as written); a row cut by a kill is skipped."""
    header, rows, _ = parse_table(Path(path).read_text("utf-8"))
    return [dict(zip(header, row, strict=True)) for row in rows]


# ----------------------------------------------------------------------------- progress


@dataclass(frozen=True)
class SweepProgress:
    """Where a sweep stands.

    Attributes:
        total: Runs in the study.
        done: Runs finished, including those found when resuming.
        new: Runs finished in this call.
        fell: Finished runs whose robot fell.
        errors: Finished runs that raised or crashed.
        elapsed_s: Wall time of this call so far [s].
        last: The result just recorded (``None`` for the initial report).
        last_spec: Its spec.
    """

    total: int
    done: int
    new: int
    fell: int
    errors: int
    elapsed_s: float
    last: RunResult | None = None
    last_spec: RunSpec | None = None

    @property
    def runs_per_minute(self) -> float:
        """Throughput of this call [runs/min] (0 before the first run)."""
        return 60.0 * self.new / self.elapsed_s if self.new and self.elapsed_s > 0 else 0.0

    @property
    def eta_s(self) -> float | None:
        """Estimated time left [s], or ``None`` before the first run."""
        if not self.new:
            return None
        return (self.total - self.done) * self.elapsed_s / self.new


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` did.

    Attributes:
        total: Runs in the study.
        skipped: Runs already done (resume).
        new: Runs done now.
        ok: Runs (all, old and new) that finished with the robot standing.
        fell: Runs whose robot fell.
        errors: Runs that raised or crashed.
        elapsed_s: Wall time [s].
        workers: Worker count (``None`` for a Dask cluster).
    """

    total: int
    skipped: int
    new: int
    ok: int
    fell: int
    errors: int
    elapsed_s: float
    workers: int | None

    @property
    def runs_per_minute(self) -> float:
        """Throughput of this call [runs/min]."""
        return 60.0 * self.new / self.elapsed_s if self.new and self.elapsed_s > 0 else 0.0


# ----------------------------------------------------------------------------- the sweep


def default_workers() -> int:
    """The CPU cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def run_sweep(study: Study, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False,
              retry_errors: bool = False, runner: str = "simulation",
              progress: Callable[[SweepProgress], None] | None = None) -> SweepSummary:
    """Run the study's missing runs and record each result as it arrives.

    The local workers are spawned and import the calling script again: call this from a
    script under ``if __name__ == "__main__":``, or every worker re-runs the script.

    Args:
        study: The study (see :func:`~quadcrawl.studies.spec.load_study`).
        out: Output folder (created if needed).
        workers: Local worker processes (default: the usable cores). Ignored with
            ``scheduler``.
        scheduler: Address of a Dask distributed scheduler, e.g. ``"tcp://host:8786"``.
        resume: Continue a sweep in ``out``: run only the ids not yet in ``results.csv``.
        retry_errors: With ``resume``, also run again the runs recorded as errors (their
            rows are replaced; the rows of the other runs are kept as they are).
        runner: Runner name (see :func:`resolve_runner`).
        progress: Called after every recorded run (and once at the start).

    Raises:
        QuadcrawlError: ``out`` holds a sweep and ``resume`` is false, another sweep is
            writing to ``out`` (its lock, :mod:`~quadcrawl.studies.sweep_lock`), the
            table belongs to another study, the runner or the simulation cannot be loaded,
            the scheduler address is malformed, or Dask is missing or the scheduler cannot
            be reached. Nothing has run then.
    """
    resolve_runner(runner)
    if scheduler is not None:
        scheduler = check_scheduler_address(scheduler)
    if runner == "simulation":
        _check_simulation(study)
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise QuadcrawlError(f"`workers={workers}`: expected a count in [1, {MAX_WORKERS}]")
    out = check_folder(out)  # empty, a file, under a file, read-only: refused here
    out.mkdir(parents=True, exist_ok=True)
    if retry_errors and not resume:
        raise QuadcrawlError("retrying the failed runs continues a sweep: add `resume=True`")
    lock = FolderLock(out).acquire()  # one writer: a second sweep of ``out`` is refused
    try:
        table = ResultsTable(out / RESULTS, columns(study), resume, retry_errors, runner)
    except BaseException:
        lock.release()
        raise
    try:
        recorder = _ResultWriter(study, out, table, progress)
        todo = [spec for spec in study.runs if spec.run_id not in recorder.done_ids]
        _check_run_files(out, todo)
        write_json(out / STUDY, {**_study_json(study), "runner": runner,
                                 "simulated": runner in MEASURED_RUNNERS}, "sweep")
        recorder.report(None, None)
        if todo and scheduler is not None:
            _run_dask(todo, runner, scheduler, recorder.record)
        elif todo:
            check_running(out / _RUNNING)
            _run_pool(todo, runner, workers or default_workers(), out / _RUNNING,
                      recorder.record)
    finally:
        table.close()
        lock.release()
    counts = recorder.counts()
    return SweepSummary(
        total=len(study.runs), skipped=len(study.runs) - len(todo), new=recorder.new,
        ok=counts["ok"], fell=counts["fell"], errors=counts["error"],
        elapsed_s=time.perf_counter() - recorder.start,
        workers=None if scheduler else (workers or default_workers()))


class _ResultWriter:
    """Writes results as they come (the only writer) and reports progress."""

    def __init__(self, study: Study, out: Path, table: ResultsTable,
                 progress: Callable[[SweepProgress], None] | None):
        self.study = study
        self.out = out
        self.table = table
        self.progress = progress
        self.ids = {spec.run_id for spec in study.runs}
        self.specs = {spec.run_id: spec for spec in study.runs}
        self.status = {row["run_id"]: row["status"] for row in table.rows
                       if row["run_id"] in self.ids}
        self.done_ids = set(self.status)
        self.new = 0
        self.start = time.perf_counter()

    def record(self, result: RunResult) -> None:
        spec = self.specs[result.run_id]
        body = {"spec": spec.to_json(), "status": result.status, "message": result.message,
                "metrics": result.metrics, "elapsed_s": result.elapsed_s,
                "cpu_s": result.cpu_s, "where": result.where, "traceback": result.traceback}
        write_json(self.out / RUNS / f"{spec.run_id}.json", body, "sweep")
        self.table.append(spec, result)
        self.status[spec.run_id] = result.status
        self.new += 1
        self.report(result, spec)

    def counts(self) -> dict[str, int]:
        values = list(self.status.values())
        return {name: values.count(name) for name in STATUSES}

    def report(self, result: RunResult | None, spec: RunSpec | None) -> None:
        if self.progress is None:
            return
        counts = self.counts()
        self.progress(SweepProgress(
            total=len(self.ids), done=len(self.status), new=self.new, fell=counts["fell"],
            errors=counts["error"], elapsed_s=time.perf_counter() - self.start,
            last=result, last_spec=spec))


def _check_simulation(study: Study) -> None:
    """Import the simulation and load the terrain files before any run starts."""
    try:
        from quadcrawl.simulation.terrain import load_terrain
        importlib.import_module("quadcrawl.simulation.loop")
    except ImportError as error:
        raise SimulationError(f"the simulation cannot be imported: {error}") from error
    for case in study.terrains:
        if case.digest is not None:
            load_terrain(case.spec)


def _check_run_files(out: Path, todo: Iterable[RunSpec]) -> None:
    check_writable(out / RUNS / f"{spec.run_id}.json" for spec in todo)


def _study_json(study: Study) -> dict[str, Any]:
    return {
        "source": study.source, "name": study.name, "design": study.design,
        "duration_s": study.duration, "controllers": list(study.controllers),
        "metrics": list(study.metrics), "samples": study.samples, "seed": study.seed,
        "terrains": [case.label for case in study.terrains],
        "parameters": {p.path: p.describe() for p in study.parameters},
        "runs": [spec.to_json() for spec in study.runs],
    }


# ----------------------------------------------------------------------------- process pool


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C stops the sweep in the parent, not the runs mid-step."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


#: How often a worker without ``prctl`` checks that its parent still runs [s].
PARENT_POLL_S = 0.5


def _worker_init(parent: int) -> None:
    """Worker initialiser: ignore Ctrl-C (see :func:`_ignore_sigint`) and die with the parent.

    On Linux the kernel kills the worker when the thread that started it ends
    (``prctl(PR_SET_PDEATHSIG, SIGKILL)``; :func:`run_sweep`'s caller, which waits for the
    pool); elsewhere a daemon thread checks every :data:`PARENT_POLL_S` that the parent
    is still the worker's parent. Either way a parent killed by SIGKILL leaves no worker
    computing on.
    """
    _ignore_sigint()
    if not _set_parent_death_signal():
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                         name="quadcrawl-parent-watch").start()
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


def _set_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; False where unsupported."""
    import ctypes
    import ctypes.util
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int) -> None:
    """Exit this process at once when ``parent`` is no longer its parent."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def _stop(pool: Any) -> None:
    """Stop a pool at once: cancel the queued runs and terminate the running workers."""
    processes = list(getattr(pool, "_processes", None) or {})
    workers = [pool._processes[pid] for pid in processes if pid in pool._processes]
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers:
        process.terminate()
    for process in workers:
        process.join(timeout=5.0)


def _run_pool(todo: list[RunSpec], runner: str, workers: int, running: Path,
              record: Callable[[RunResult], None]) -> None:
    """Run on local processes; repeat alone the runs a dying worker had started."""
    queue = todo
    try:
        while queue:
            _clear(running, queue)
            broken = _pool_round(queue, runner, workers, running, record)
            suspects = [s for s in broken if (running / s.run_id).exists()]
            if broken and not suspects and len(broken) == len(queue):
                raise QuadcrawlError("the worker processes died before any run started "
                                     "(can they import quadcrawl?)")
            for spec in suspects:
                _clear(running, [spec])
                if _pool_round([spec], runner, 1, running, record):
                    record(_crash(spec, "the worker process died during this run (a crash "
                                  "in the simulation?); it died again when run alone"))
            queue = [s for s in broken if s not in suspects]
    finally:
        _clear(running, todo)
        with contextlib.suppress(OSError):
            running.rmdir()  # only when empty: a user's files there stay


def check_running(running: Path) -> None:
    """Refuse a ``.running`` that is a link or a file (the sweep keeps run markers there)."""
    if running.is_symlink() or (running.exists() and not running.is_dir()):
        raise QuadcrawlError(f"{running}: a symbolic link or a file where the sweep keeps "
                             "its run markers; move it away or choose another `out`")


def _clear(running: Path, specs: Iterable[RunSpec]) -> None:
    """Remove the markers of ``specs`` (empty files named by run id); nothing else."""
    running.mkdir(parents=True, exist_ok=True)
    for spec in specs:
        marker = running / spec.run_id
        with contextlib.suppress(OSError):
            info = marker.lstat()
            if stat.S_ISREG(info.st_mode) and info.st_size == 0:
                marker.unlink()


def _pool_round(queue: list[RunSpec], runner: str, workers: int, running: Path,
                record: Callable[[RunResult], None]) -> list[RunSpec]:
    """One pool's life: record what finishes; return the runs lost to a broken pool."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    broken: list[RunSpec] = []
    pool = ProcessPoolExecutor(min(workers, len(queue)),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(execute_run, spec, runner, str(running)): spec
                   for spec in queue}
        for future in as_completed(futures):
            spec = futures[future]
            try:
                result = future.result()
            except BrokenProcessPool:
                broken.append(spec)
                continue
            except (Exception, SystemExit) as error:  # raised outside the runner's guard
                result = _crash(spec, error)
            record(result)
    except BaseException:  # Ctrl-C, SIGTERM (the command raises it as Ctrl-C), an error
        _stop(pool)
        raise
    pool.shutdown(wait=True)
    return broken


# ----------------------------------------------------------------------------- dask

#: Schemes of Dask's comm layer; an address without one is ``tcp``.
SCHEMES: tuple[str, ...] = ("tcp", "tls", "ucx", "ws", "wss", "inproc")
#: Those a sweep can use: the others need what a sweep does not pass (why, by scheme).
UNSUPPORTED: dict[str, str] = {
    "tls": "needs certificates (a Dask security configuration) that a sweep does not pass",
    "wss": "needs certificates (a Dask security configuration) that a sweep does not pass",
    "ucx": "needs the UCX libraries (ucx-py) and a UCX network",
}
#: Seconds without any Dask worker after which the runs left are recorded as errors.
NO_WORKER_S = 30.0
#: Seconds between two looks at the cluster while waiting for results.
POLL_S = 2.0


def check_scheduler_address(address: str) -> str:
    """Check a Dask scheduler address before anything runs: ``[scheme://]host:port``.

    The scheme must be one of :data:`SCHEMES` and not :data:`UNSUPPORTED` (``tcp``,
    ``ws``, or ``inproc`` for a scheduler of this process, taken as it is), the port a
    number in 1-65535, and the host must resolve.

    Returns:
        The address, unchanged.

    Raises:
        QuadcrawlError: The address is malformed or its host unknown.
    """
    shown = address if len(address) <= 100 else address[:97] + "..."
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEMES:
        raise QuadcrawlError(f"scheduler {shown!r}: unknown scheme {scheme!r} (expected one "
                             f"of {', '.join(SCHEMES)})")
    if scheme in UNSUPPORTED:
        raise QuadcrawlError(f"scheduler {shown!r}: {scheme}:// {UNSUPPORTED[scheme]}; use "
                             "tcp://host:port (through an SSH tunnel across networks)")
    if scheme == "inproc":  # a scheduler of this process (LocalCluster(processes=False))
        pid = rest.split("/")[1] if rest.count("/") >= 1 else ""
        if pid != str(os.getpid()):
            raise QuadcrawlError(f"scheduler {shown!r}: inproc:// names a scheduler inside "
                                 "one Python process, not this one; use tcp://host:port")
        return address
    host, colon, port = rest.rstrip("/").rpartition(":")
    host = host.strip("[]")
    if not colon or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise QuadcrawlError(f"scheduler {shown!r}: expected [scheme://]host:port with a "
                             "port in 1-65535, e.g. tcp://127.0.0.1:8786")
    try:
        socket.getaddrinfo(host, int(port), type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as error:
        raise QuadcrawlError(f"scheduler {shown!r}: unknown host {host!r} ({error})") from error
    return address



def _run_dask(todo: list[RunSpec], runner: str, address: str,
              record: Callable[[RunResult], None]) -> None:
    """Run on an existing Dask distributed cluster."""
    try:
        from dask.distributed import Client
    except ImportError as error:
        raise QuadcrawlError("`scheduler` needs Dask: pip install 'quadcrawl[cluster]' "
                             "(dask[distributed])") from error
    client = _connect(Client, address)
    with client:
        specs = {}
        futures = []
        for spec in todo:
            future = client.submit(execute_run, spec, runner, None, pure=False,
                                   key=f"quadcrawl-run-{spec.run_id}")
            specs[future.key] = spec
            futures.append(future)
        try:
            _collect(client, futures, specs, record)
        except BaseException:
            client.cancel(futures)
            raise


def _connect(client_class: Any, address: str) -> Any:
    """A Dask client of ``address``, given up after :data:`CONNECT_TIMEOUT_S` (and a margin).

    Dask's own timeout covers the connection, not a scheduler that accepts it and never
    answers; the connection is made in a thread that is abandoned past the deadline.

    Raises:
        QuadcrawlError: The scheduler cannot be reached or does not answer in time.
    """
    found: dict[str, Any] = {}

    def connect() -> None:
        try:
            found["client"] = client_class(address, set_as_default=False,
                                           timeout=f"{CONNECT_TIMEOUT_S}s")
        except Exception as error:
            found["error"] = error

    thread = threading.Thread(target=connect, name="quadcrawl-dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT_S + 5.0)
    if "client" in found:
        return found["client"]
    if "error" in found:
        error = found["error"]
        raise QuadcrawlError(f"`scheduler={address}`: cannot connect "
                             f"({type(error).__name__}: {error})") from error
    raise QuadcrawlError(f"`scheduler={address}`: no answer within {CONNECT_TIMEOUT_S:g} s "
                         "(is it a Dask scheduler?)")


def _collect(client: Any, futures: list[Any], specs: dict[str, RunSpec],
             record: Callable[[RunResult], None]) -> None:
    """Record results as they finish; runs left without any worker for long are errors.

    A run whose worker died is retried by Dask on another worker (and recorded as an
    error once Dask gives up on it); with no worker left for :data:`NO_WORKER_S`, every
    run not finished is recorded as an error, so the sweep always ends.
    """
    import queue

    from dask.distributed import as_completed

    finished: queue.Queue[Any] = queue.Queue()

    def feed() -> None:  # as_completed blocks while no worker is left: a thread of its own
        with contextlib.suppress(Exception):
            for future in as_completed(futures, loop=client.loop):
                finished.put(future)

    threading.Thread(target=feed, name="quadcrawl-dask-results", daemon=True).start()
    pending = {future.key: future for future in futures}
    seen = time.monotonic()
    while pending:
        try:
            future = finished.get(timeout=POLL_S)
        except queue.Empty:
            future = None
        if future is not None and future.key in pending:
            del pending[future.key]
            try:
                result = future.result()
            except Exception as error:  # a killed worker, a lost connection
                result = _crash(specs[future.key], error)
            record(result)
            future.release()
            seen = time.monotonic()
            continue
        try:
            workers = len(client.scheduler_info().get("workers", {}))
        except Exception:  # a scheduler gone: no worker either
            workers = 0
        if workers:
            seen = time.monotonic()
        elif time.monotonic() - seen > NO_WORKER_S:
            for key in pending:
                record(_crash(specs[key], f"no Dask worker for {NO_WORKER_S:g} s (the "
                                          "workers died or left); not run"))
            client.cancel(list(pending.values()))
            return
