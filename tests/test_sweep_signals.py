"""Sweeps under concurrency and signals: the folder lock, SIGTERM, SIGKILL of the parent,
and the checks made before the first run (scheduler address, report targets)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadcrawl import cli
from quadcrawl.errors import QuadcrawlError
from quadcrawl.studies import sweep_lock
from quadcrawl.studies.spec import load_study
from quadcrawl.studies.sweep import (
    RESULTS,
    check_scheduler_address,
    read_results,
    run_sweep,
    synthetic_runner,
)
from quadcrawl.studies.sweep_lock import LOCK_NAME, FolderLock, pid_alive

TESTS = Path(__file__).resolve().parent
HERE = "test_sweep_signals"  # importable by the workers (spawn passes sys.path on)


def slow_runner(spec):
    """The synthetic runner, 0.1 s per run."""
    time.sleep(0.1)
    return synthetic_runner(spec)


def sleepy_runner(spec):
    """A run of a minute: a worker left behind by its parent would compute on."""
    time.sleep(60.0)
    return synthetic_runner(spec)


#: Environment variable naming the gate file of :func:`gated_runner`.
GATE = "QUADCRAWL_TEST_GATE"


def gated_runner(spec):
    """The synthetic runner, held while the file named by ``$QUADCRAWL_TEST_GATE`` exists."""
    while os.path.exists(os.environ.get(GATE, "")):
        time.sleep(0.05)
    return synthetic_runner(spec)


def _study(tmp_path, random=6, parameters='"fpfc.delta1" = [0.2, 0.4]'):
    path = tmp_path / "study.toml"
    path.write_text(f'duration_s = 2.0\ncontrollers = ["fpfc"]\nterrain = {{ random = {random}, '
                    f'seed = 1 }}\n[parameters]\n{parameters}\n')
    return load_study(path)


def _sweep_process(study, out, runner, *extra, workers=2):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), *sys.path])}
    return subprocess.Popen(
        [sys.executable, "-m", "quadcrawl", "sweep", study.source, "--out", str(out),
         "--workers", str(workers), "--runner", f"{HERE}:{runner}", "--no-report", *extra],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)


def _workers_of(pid: int) -> list[int]:
    """PIDs of the multiprocessing workers whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if int(stat[1]) == pid and stat[0] != "Z" and b"spawn_main" in command:
            out.append(int(entry.name))
    return out


def _wait_for(condition, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


def _alive(pids):
    return [pid for pid in pids if pid_alive(pid)]


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


# ----------------------------------------------------------------------------- the lock


def test_a_second_writer_is_refused_while_the_first_runs(tmp_path):
    study = _study(tmp_path)
    out = tmp_path / "out"
    first = _sweep_process(study, out, "slow_runner", workers=1)
    try:
        assert _wait_for(lambda: (out / LOCK_NAME).exists() and (out / RESULTS).exists())
        holder = json.loads((out / LOCK_NAME).read_text())
        assert holder["pid"] == first.pid
        with pytest.raises(QuadcrawlError, match=f"another sweep.*pid {first.pid}"):
            run_sweep(study, out, workers=1, runner="synthetic", resume=True)
    finally:
        _, stderr = first.communicate(timeout=60)
    assert first.returncode == 0, stderr
    ids = [row["run_id"] for row in read_results(out / RESULTS)]
    assert sorted(ids) == sorted(spec.run_id for spec in study.runs)
    assert not (out / LOCK_NAME).exists()  # released at the end


def test_two_concurrent_resumes_never_duplicate_a_run(tmp_path):
    study = _study(tmp_path, random=8)
    out = tmp_path / "out"
    first = _sweep_process(study, out, "slow_runner")  # the runner the resumes keep
    assert first.communicate(timeout=120) and first.returncode == 0
    rows = (out / RESULTS).read_text().splitlines(keepends=True)
    (out / RESULTS).write_text("".join(rows[:4]))  # 3 of 16 runs done: resume the rest
    both = [_sweep_process(study, out, "slow_runner", "--resume") for _ in range(2)]
    results = [p.communicate(timeout=120) for p in both]
    codes = sorted(p.returncode for p in both)
    assert codes in ([0, 0], [0, 2]), results
    if codes == [0, 2]:
        refused = next(r for p, r in zip(both, results, strict=True) if p.returncode == 2)
        assert "another sweep is writing there" in refused[1]
        assert "Traceback" not in refused[1]
    ids = [row["run_id"] for row in read_results(out / RESULTS)]
    assert len(ids) == len(set(ids)) == len(study.runs)


def test_a_stale_lock_is_taken_over(tmp_path):
    study = _study(tmp_path, random=1)
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / LOCK_NAME).write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename,
                                             "started": 0.0}))
    summary = run_sweep(study, out, workers=1, runner="synthetic")
    assert summary.new == len(study.runs)


def test_the_portable_lock_refuses_a_live_pid_and_takes_a_dead_one(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_lock, "fcntl", None)
    import socket

    path = tmp_path / LOCK_NAME
    path.write_text(json.dumps({"pid": os.getppid(), "host": socket.gethostname()}))
    with pytest.raises(QuadcrawlError, match=f"pid {os.getppid()}"):
        FolderLock(tmp_path).acquire()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    path.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname()}))
    with FolderLock(tmp_path):
        assert json.loads(path.read_text())["pid"] == os.getpid()
        with FolderLock(tmp_path):  # re-entrant
            pass
        assert path.exists()
    assert not path.exists()


def test_the_flock_lock_refuses_another_process(tmp_path):
    if sweep_lock.fcntl is None:
        pytest.skip("no flock on this platform")
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; sys.path[:0] = sys.argv[2:]; "
         "from quadcrawl.studies.sweep_lock import FolderLock; "
         "FolderLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(30)",
         str(tmp_path), *sys.path], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(QuadcrawlError, match=f"pid {holder.pid}"):
            FolderLock(tmp_path).acquire()
    finally:
        holder.kill()
        holder.wait()
    with FolderLock(tmp_path):  # its holder was killed: the lock is free again
        pass


# ----------------------------------------------------------------------------- signals


def _signal_while_running(process, out, sig):
    """Send ``sig`` once both workers hold runs; return the workers' pids and stderr."""
    try:
        assert _wait_for(lambda: len(_workers_of(process.pid)) == 2 and any(
            (out / ".running").glob("*")) if (out / ".running").exists() else False)
        workers = _workers_of(process.pid)
        process.send_signal(sig)
        _, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    return workers, stderr


@needs_proc
def test_sigterm_stops_the_sweep_like_ctrl_c_and_leaves_no_worker(tmp_path):
    study = _study(tmp_path)
    out = tmp_path / "out"
    process = _sweep_process(study, out, "sleepy_runner", workers=2)
    workers, stderr = _signal_while_running(process, out, signal.SIGTERM)
    assert process.returncode == 143, stderr  # 128 + SIGTERM, as a shell reports it
    assert "interrupted (signal SIGTERM)" in stderr and "Traceback" not in stderr
    assert _wait_for(lambda: not _alive(workers), timeout=5.0), _alive(workers)
    assert not (out / LOCK_NAME).exists()


@needs_proc
def test_ctrl_c_stops_the_sweep_and_the_next_run_into_the_folder_completes(tmp_path,
                                                                           monkeypatch):
    study = _study(tmp_path)
    out, gate = tmp_path / "out", tmp_path / "gate"
    gate.write_text("closed")
    monkeypatch.setenv(GATE, str(gate))
    process = _sweep_process(study, out, "gated_runner", workers=2)
    workers, stderr = _signal_while_running(process, out, signal.SIGINT)
    assert process.returncode == 130, stderr
    last = stderr.strip().splitlines()[-1]
    assert "interrupted" in last and "Traceback" not in stderr, stderr
    assert _wait_for(lambda: not _alive(workers), timeout=5.0), _alive(workers)
    assert not (out / LOCK_NAME).exists()
    gate.unlink()  # the runs go through now
    code = cli.main(["sweep", study.source, "--out", str(out), "--workers", "2", "--resume",
                     "--runner", f"{HERE}:gated_runner", "--no-report"])
    assert code == 0
    ids = [row["run_id"] for row in read_results(out / RESULTS)]
    assert sorted(ids) == sorted(spec.run_id for spec in study.runs)  # each once


@needs_proc
def test_workers_die_with_a_parent_killed_by_sigkill(tmp_path):
    study = _study(tmp_path)
    out = tmp_path / "out"
    process = _sweep_process(study, out, "sleepy_runner", workers=2)
    try:
        assert _wait_for(lambda: len(_workers_of(process.pid)) == 2 and any(
            (out / ".running").glob("*")) if (out / ".running").exists() else False)
        workers = _workers_of(process.pid)
        process.kill()  # the parent only, not its process group
        process.communicate(timeout=30)
        assert _wait_for(lambda: not _alive(workers), timeout=5.0), _alive(workers)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # whatever is left, not to leak it


# ----------------------------------------------------------------------------- checks first


@pytest.mark.parametrize("address, message", [
    ("nonsense", "host:port"), ("tcp://host:notaport", "host:port"),
    ("tcp://127.0.0.1:99999", "host:port"), ("http://127.0.0.1:8786", "unknown scheme"),
    ("tcp://no-such-host.invalid:8786", "unknown host"), ("tcp://:8786", "host:port"),
])
def test_a_bad_scheduler_address_is_refused_before_anything(tmp_path, address, message):
    study = _study(tmp_path, random=1)
    with pytest.raises(QuadcrawlError, match=message):
        run_sweep(study, tmp_path / "out", scheduler=address, runner="synthetic")
    assert not (tmp_path / "out").exists()


def test_good_scheduler_addresses_pass_the_check():
    for address in ("tcp://127.0.0.1:8786", "127.0.0.1:8786", "ws://localhost:8786",
                    f"inproc://10.0.0.1/{os.getpid()}/1", "tcp://[::1]:8786"):
        assert check_scheduler_address(address) == address


def test_cli_refuses_a_bad_scheduler_in_one_line(tmp_path, capsys):
    study = _study(tmp_path, random=1)
    out = tmp_path / "out"
    assert cli.main(["sweep", study.source, "--out", str(out), "--scheduler", "nonsense"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler" in err and "host:port" in err
    assert not out.exists()
    # --check runs nothing: a scheduler (good or bad) is refused with it
    assert cli.main(["sweep", study.source, "--check", "--scheduler", "nonsense"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler" in err and "--check" in err


def test_a_foreign_report_file_is_refused_before_the_first_run(tmp_path, capsys):
    study = _study(tmp_path, random=1)
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("my notes\n")
    assert cli.main(["sweep", study.source, "--out", str(out), "--runner", "synthetic"]) == 2
    assert "report.md" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]  # nothing ran
    (out / "replay").mkdir()
    (out / "replay" / f"{study.runs[0].run_id}.toml").write_text("x = 1\n")
    (out / "report.md").unlink()
    assert cli.main(["sweep", study.source, "--out", str(out), "--runner", "synthetic"]) == 2
    assert not (out / RESULTS).exists()
    assert cli.main(["sweep", study.source, "--out", str(out), "--runner", "synthetic",
                     "--no-report"]) == 0  # no report: nothing of the user's at risk


def test_the_effect_plots_x_axis_has_its_unit():
    from quadcrawl.design.writer import key_unit
    from quadcrawl.reports.sweep import effect_label

    assert key_unit("payload.mass") == "kg" and key_unit("fpfc.delta1") == "m/rad"
    assert key_unit("no.such.key") == ""
    assert effect_label("payload.mass", "uniform [50.0, 200.0]") == \
        "payload.mass [kg] (uniform [50.0, 200.0])"
    assert effect_label("fpfc.delta1", "grid 0.15, 0.3").startswith("fpfc.delta1 [m/rad] (")
