"""Sweeps: process pool and Dask agree, results are durable, resume repeats nothing, failures
are results, the report replays its worst cases."""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadcrawl import cli
from quadcrawl.design import load_design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.output import MARKER
from quadcrawl.reports.sweep import replay_design, sweep_report, write_sweep_report
from quadcrawl.schema import toml_text
from quadcrawl.studies.spec import load_study, study_from_dict
from quadcrawl.studies.sweep import (
    RESULTS,
    columns,
    execute_run,
    read_results,
    run_sweep,
    synthetic_runner,
)

TESTS = Path(__file__).resolve().parent
HERE = "test_sweep"  # this module, importable by the workers (spawn passes sys.path on)


# ----------------------------------------------------------------------------- runners


def slow_runner(spec):
    """The synthetic runner, 0.15 s per run: slow enough to kill a sweep half-way."""
    time.sleep(0.15)
    return synthetic_runner(spec)


def flaky_runner(spec):
    """Raises on the 'none' controller, returns a NaN on 'contact'."""
    if spec.controller == "none":
        raise ValueError(f"no luck on {spec.terrain_label}\nsecond line")
    metrics = synthetic_runner(spec)
    if spec.controller == "contact":
        metrics["peak_roll_deg"] = float("nan")
    return metrics


def flaky_until_fixed_runner(spec):
    """Raises on the 'none' controller until $QUADCRAWL_TEST_FIXED is set (a bug fixed)."""
    if spec.controller == "none" and not os.environ.get("QUADCRAWL_TEST_FIXED"):
        raise ValueError("not fixed yet")
    return synthetic_runner(spec)


def crash_runner(spec):
    """Kills its worker process on terrain seed 2 (a segfault in the physics, say)."""
    if spec.terrain_seed == 2:
        os._exit(3)
    return synthetic_runner(spec)


def _study(tmp_path, **entries):
    data = {"duration_s": 2.0, "controllers": ["fpfc", "none"],
            "terrain": {"random": 3, "seed": 1},
            "parameters": {"fpfc.delta1": [0.2, 0.4]}, **entries}
    path = tmp_path / "study.toml"
    path.write_text(toml_text(data))
    return load_study(path)


def _rows(out):
    return read_results(Path(out) / RESULTS)


def _without_time(rows):
    return {r["run_id"]: {k: v for k, v in r.items() if k not in ("elapsed_s", "cpu_s")}
            for r in rows}


# ----------------------------------------------------------------------------- pool


def test_pool_records_every_run_once(tmp_path):
    study = _study(tmp_path)
    updates = []
    summary = run_sweep(study, tmp_path / "out", workers=2, runner="synthetic",
                        progress=updates.append)
    rows = _rows(tmp_path / "out")
    assert sorted(r["run_id"] for r in rows) == sorted(s.run_id for s in study.runs)
    assert summary.new == summary.total == 12 and summary.skipped == 0
    assert summary.ok + summary.fell + summary.errors == 12
    with (tmp_path / "out" / RESULTS).open() as handle:
        assert tuple(next(csv.reader(handle))) == columns(study)
    for spec in study.runs:
        body = json.loads((tmp_path / "out" / "runs" / f"{spec.run_id}.json").read_text())
        assert MARKER in body["generated_by"] and body["spec"] == spec.to_json()
        assert body["metrics"] == {k: v for k, v in synthetic_runner(spec).items()}
    assert [u.done for u in updates] == list(range(13))
    assert updates[-1].eta_s == 0.0 and updates[-1].runs_per_minute > 0
    assert not (tmp_path / "out" / ".running").exists()


def test_failures_are_results(tmp_path):
    study = _study(tmp_path, controllers=["fpfc", "none", "contact"])
    summary = run_sweep(study, tmp_path / "out", workers=2, runner=f"{HERE}:flaky_runner")
    rows = _rows(tmp_path / "out")
    assert len(rows) == 18 and summary.errors == 12
    by_controller = {c: [r for r in rows if r["controller"] == c]
                     for c in ("fpfc", "none", "contact")}
    assert all(r["status"] in ("ok", "fell") for r in by_controller["fpfc"])
    assert all(r["status"] == "error" and r["message"].startswith("ValueError: no luck on")
               and "\n" not in r["message"] for r in by_controller["none"])
    assert all(r["status"] == "error" and "not a finite number" in r["message"]
               and r["peak_roll_deg"] == "" for r in by_controller["contact"])
    failed = json.loads((tmp_path / "out" / "runs" / f"{by_controller['none'][0]['run_id']}"
                         ".json").read_text())
    assert "Traceback" in failed["traceback"] and "flaky_runner" in failed["traceback"]


def test_a_crashing_worker_costs_only_its_run(tmp_path):
    study = _study(tmp_path, controllers=["fpfc"])
    summary = run_sweep(study, tmp_path / "out", workers=2, runner=f"{HERE}:crash_runner")
    rows = {r["run_id"]: r for r in _rows(tmp_path / "out")}
    assert len(rows) == 6 and summary.errors == 2
    for spec in study.runs:
        row = rows[spec.run_id]
        if spec.terrain_seed == 2:
            assert row["status"] == "error" and "worker process died" in row["message"]
        else:
            assert row["status"] in ("ok", "fell")


def test_fell_status_and_kept_metrics(tmp_path):
    study = _study(tmp_path, metrics=["peak_roll_deg"],
                   parameters={"fpfc.delta1": [0.2, 40.0, 400.0]}, controllers=["none"])
    run_sweep(study, tmp_path / "out", workers=1, runner="synthetic")
    rows = _rows(tmp_path / "out")
    assert set(rows[0]) == set(columns(study)) and "peak_pitch_deg" not in rows[0]
    for row in rows:
        fell = synthetic_runner(study.run(row["run_id"]))["fell"]
        assert row["status"] == ("fell" if fell else "ok")
    assert {r["status"] for r in rows} == {"ok", "fell"}


def test_execute_run_never_raises():
    study = study_from_dict({"duration_s": 1.0})
    result = execute_run(study.runs[0], "no.such.module:run")
    assert result.status == "error" and "cannot be imported" in result.message


# ----------------------------------------------------------------------------- resume


def test_resume_after_a_kill_repeats_no_run(tmp_path):
    study = _study(tmp_path, terrain={"random": 6, "seed": 1}, controllers=["fpfc"])
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), *sys.path])}
    process = subprocess.Popen(
        [sys.executable, "-m", "quadcrawl", "sweep", study.source, "--out", str(out),
         "--workers", "1", "--runner", f"{HERE}:slow_runner", "--no-report"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and process.poll() is None:
            if (out / RESULTS).exists() and len(_rows(out)) >= 3:
                break
            time.sleep(0.02)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the sweep and its worker, mid-run
        process.wait()
    before = (out / RESULTS).read_bytes()
    finished = read_results(out / RESULTS)
    assert 3 <= len(finished) < len(study.runs), "the sweep should have been cut half-way"
    summary = run_sweep(study, out, workers=2, runner=f"{HERE}:slow_runner", resume=True)
    after = (out / RESULTS).read_bytes()
    assert after.startswith(before[:before.rfind(b"\n") + 1])  # finished rows untouched
    ids = [r["run_id"] for r in _rows(out)]
    assert sorted(ids) == sorted(s.run_id for s in study.runs)  # each exactly once
    assert summary.skipped == len(finished) and summary.new == len(study.runs) - len(finished)


def test_resume_drops_a_cut_row_and_refuses_other_studies(tmp_path):
    study = _study(tmp_path)
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner="synthetic")
    text = (out / RESULTS).read_text()
    lines = text.splitlines(keepends=True)
    cut = "".join(lines[:-2]) + lines[-2][:17]  # a kill during the write of a row
    (out / RESULTS).write_text(cut)
    summary = run_sweep(study, out, workers=1, runner="synthetic", resume=True)
    assert summary.new == 2 and summary.skipped == 10
    assert sorted(r["run_id"] for r in _rows(out)) == sorted(s.run_id for s in study.runs)
    assert _without_time(_rows(out)) == _without_time(read_results_text(text))
    with pytest.raises(QuadcrawlError, match="add `resume=True`"):
        run_sweep(study, out, workers=1, runner="synthetic")
    other = _study(tmp_path, parameters={"fpfc.delta2": [0.3]})
    with pytest.raises(QuadcrawlError, match="columns"):
        run_sweep(other, out, workers=1, runner="synthetic", resume=True)
    assert len(_rows(out)) == 12  # nothing ran for the refused study


def read_results_text(text):
    return list(csv.DictReader(text.splitlines()))


def test_foreign_run_file_is_not_overwritten(tmp_path):
    study = _study(tmp_path)
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    foreign = out / "runs" / f"{study.runs[3].run_id}.json"
    foreign.write_text("{}")
    with pytest.raises(QuadcrawlError, match="refusing to overwrite"):
        run_sweep(study, out, workers=1, runner="synthetic")
    assert foreign.read_text() == "{}" and len(_rows(out)) == 0


# ----------------------------------------------------------------------------- dask


def _local_cluster(processes):
    """Two worker processes of one thread, or one process with four threads."""
    distributed = pytest.importorskip("dask.distributed")
    workers, threads = (2, 1) if processes else (1, 4)
    return distributed.LocalCluster(n_workers=workers, threads_per_worker=threads,
                                    processes=processes, dashboard_address=None,
                                    silence_logs=logging.ERROR)


def test_dask_and_pool_agree_synthetic(tmp_path):
    study = _study(tmp_path)
    run_sweep(study, tmp_path / "pool", workers=2, runner="synthetic")
    with _local_cluster(processes=False) as cluster:
        summary = run_sweep(study, tmp_path / "dask", scheduler=cluster.scheduler_address,
                            runner="synthetic")
    assert summary.workers is None and summary.new == 12
    assert _without_time(_rows(tmp_path / "pool")) == _without_time(_rows(tmp_path / "dask"))


def test_unreachable_scheduler_runs_nothing(tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr("quadcrawl.studies.sweep.CONNECT_TIMEOUT_S", 1.0)
    study = _study(tmp_path)
    with pytest.raises(QuadcrawlError, match="cannot connect"):
        run_sweep(study, tmp_path / "out", scheduler="tcp://127.0.0.1:9", runner="synthetic")
    assert len(_rows(tmp_path / "out")) == 0


def _tiny_simulation_study(tmp_path):
    import quadcrawl.simulation.loop  # noqa: F401 - the project's own: must import
    return _study(tmp_path, duration_s=1.0, controllers=["none", "fpfc"],
                  terrain=["paper-humps", {"random": 1, "seed": 3}], parameters={})


@pytest.fixture(scope="module")
def pool_simulation(tmp_path_factory):
    """The real simulation, 4 runs of 1 s, on a pool of two processes: (study, rows)."""
    tmp_path = tmp_path_factory.mktemp("pool-simulation")
    study = _tiny_simulation_study(tmp_path)
    summary = run_sweep(study, tmp_path / "pool", workers=2)
    assert summary.errors == 0, [r["message"] for r in _rows(tmp_path / "pool")]
    return study, tmp_path / "pool"


def test_simulation_on_a_pool_replays_exactly(pool_simulation, capsys):
    """The worst run of the report, replayed by its ``quadcrawl simulate`` line, gives the
    pool's numbers to the last bit."""
    study, out = pool_simulation
    pool = _without_time(_rows(out))
    assert len(pool) == 4 and all(float(r["peak_pitch_deg"]) > 0 for r in pool.values())
    worst = sweep_report(study, out).summary["worst"][0]  # replay it exactly
    argv = shlex.split(worst["replay"])
    assert argv[:2] == ["quadcrawl", "simulate"]
    assert cli.main([*argv[1:], "--frames", "0", "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)["runs"][worst["controller"]]
    row = pool[worst["run_id"]]
    for name in study.metrics:
        assert replayed[name] == (row[name] == "true" if name == "fell" else float(row[name]))


@pytest.mark.slow
def test_simulation_on_pool_and_dask_cluster_agree(pool_simulation, tmp_path):
    """Dask worker processes and Dask threads give the pool's rows.

    Threads share one process and its compiled libraries, but each run owns its compiled
    controller and servo objects (their buffers), so runs in threads agree without a lock,
    also once the libraries are loaded.
    """
    study, out = pool_simulation
    pool = _without_time(_rows(out))
    for processes, sweeps in ((True, 1), (False, 2)):  # threads: again with warm caches
        with _local_cluster(processes=processes) as cluster:
            for k in range(sweeps):
                out = tmp_path / f"dask-{processes}-{k}"
                run_sweep(study, out, scheduler=cluster.scheduler_address)
                assert _without_time(_rows(out)) == pool


# ----------------------------------------------------------------------------- report, CLI


def test_report_replays_the_worst_cases(tmp_path):
    design = tmp_path / "robot.toml"
    design.write_text('[gait]\nsequence = ["LF", "RB", "RF", "LB"]\n[payload]\nmass = 80.0\n')
    study = _study(tmp_path, design="robot.toml", samples=2,
                   terrain=["flat", {"random": 3, "seed": 1}],
                   parameters={"fpfc.delta1": [0.2, 0.4],
                               "payload.mass": {"uniform": [0.0, 150.0]}})
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner="synthetic")
    report = sweep_report(study, out)
    written = write_sweep_report(report, out)
    assert {p.name for p in written} >= {"report.md", "summary.json", "terrains.png",
                                         "metrics_by_controller.png", "effect_fpfc_delta1.png",
                                         "effect_payload_mass.png"}
    for path in written:
        assert MARKER.encode() in path.read_bytes()[:512]
    worst = report.summary["worst"]
    assert len(worst) == 5
    tilts = [w["tilt_deg"] for w in worst]
    falls = [w["status"] == "fell" for w in worst]
    assert falls == sorted(falls, reverse=True)
    assert all(a >= b for a, b, fa, fb in zip(tilts, tilts[1:], falls, falls[1:], strict=False)
               if fa == fb)
    text = (out / "report.md").read_text()
    for case in worst:
        spec = study.run(case["run_id"])
        assert case["replay"] in text
        # the seed where the terrain takes one: simulate refuses it on a fixed terrain
        assert ("--seed" in case["replay"]) == (spec.terrain == "random"), case["replay"]
        if spec.terrain == "random":
            assert f"--seed {spec.seed}" in case["replay"]
        replay = out / "replay" / f"{spec.run_id}.toml"
        replayed = load_design(replay)
        expected = load_design(study.design, spec.overrides_dict())
        assert dataclasses.replace(replayed, source="") == dataclasses.replace(expected,
                                                                               source="")
        assert replay_design(study, spec).encode() == replay.read_bytes()
    best = report.summary["best"]
    means = [b["tilt_mean_deg"] for b in best if b["fell"] + b["error"] == 0]
    assert means == sorted(means)


def test_cli_sweep_json_report_and_errors(tmp_path, capsys):
    study = _study(tmp_path)
    out = tmp_path / "out"
    code = cli.main(["sweep", study.source, "--out", str(out), "--workers", "1",
                     "--runner", "synthetic", "--json"])
    captured = capsys.readouterr()
    assert code == 0
    data = json.loads(captured.out)
    assert data["runs_new"] == 12 and data["runs_total"] == 12
    assert "sweep: 12/12 runs" in captured.err
    assert (out / "report.md").exists() and (out / "summary.json").exists()
    code = cli.main(["sweep", study.source, "--out", str(out), "--runner", "synthetic",
                     "--resume", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["runs_new"] == 0
    code = cli.main(["sweep", study.source, "--out", str(out), "--runner", "synthetic"])
    err = capsys.readouterr().err  # the library names its parameters, the CLI its flags
    assert code == 2 and "add --resume to continue this sweep, or choose another --out" in err
    assert "`" not in err
    bad = tmp_path / "bad.toml"
    bad.write_text('duration_s = 1.0\n[parameters]\n"fpfc.gain" = [1.0]\n')
    code = cli.main(["sweep", str(bad), "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert code == 2 and "parameters.fpfc.gain" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "bad").exists()
    assert cli.main(["sweep", study.source, "--check"]) == 0
    assert "12 run(s)" in capsys.readouterr().out


@pytest.mark.parametrize("extra", [
    ["--out", "out"], ["--resume"], ["--retry-errors"], ["--workers", "2"],
    ["--scheduler", "tcp://127.0.0.1:8786"], ["--runner", "synthetic"], ["--no-report"],
    ["--runner", "simulation", "--no-report"],
])
def test_check_refuses_the_options_of_a_run(tmp_path, capsys, monkeypatch, extra):
    """--check ran nothing and silently ignored these; now they are refused in one line."""
    monkeypatch.chdir(tmp_path)
    study = _study(tmp_path)
    assert cli.main(["sweep", study.source, "--check", *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--check" in err
    for flag in extra:
        if flag.startswith("--"):
            assert flag in err
    assert not (tmp_path / "out").exists()


def test_scheduler_without_dask_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # as if not installed
    study = _study(tmp_path)
    with pytest.raises(QuadcrawlError, match=r"quadcrawl\[cluster\]"):
        run_sweep(study, tmp_path / "out", scheduler="tcp://127.0.0.1:8786",
                  runner="synthetic")


def test_retry_errors_reruns_only_the_failed_runs(tmp_path, monkeypatch):
    study = _study(tmp_path)
    out = tmp_path / "out"
    runner = f"{HERE}:flaky_until_fixed_runner"
    run_sweep(study, out, workers=1, runner=runner)  # 'none' runs fail
    lines = (out / RESULTS).read_text().splitlines(keepends=True)
    good = [line for line in lines[1:] if ",error," not in line]
    assert len(good) == 6
    with pytest.raises(QuadcrawlError, match="add `resume=True`"):
        run_sweep(study, out, workers=1, runner=runner, retry_errors=True)
    monkeypatch.setenv("QUADCRAWL_TEST_FIXED", "1")  # the spawned workers inherit it
    summary = run_sweep(study, out, workers=1, runner=runner, resume=True,
                        retry_errors=True)
    assert summary.new == 6 and summary.errors == 0
    after = (out / RESULTS).read_text().splitlines(keepends=True)
    assert after[:7] == lines[:1] + good  # the finished rows, byte for byte, in order
    assert sorted(r["run_id"] for r in _rows(out)) == sorted(s.run_id for s in study.runs)
