"""Issue 24.1: one output root, never left. Every attack is followed by a comparison of the
hashes of a sentinel tree beside the output folder: nothing outside ``--out`` changes."""

from __future__ import annotations

import hashlib
import json
import os
import threading
import warnings
from pathlib import Path

import pytest

from quadcrawl.cli import main
from quadcrawl.errors import QuadcrawlError
from quadcrawl.output import (
    MANIFEST,
    OutputWarning,
    is_generated,
    write_files,
    write_generated,
    write_record,
)
from quadcrawl.studies.sweep_lock import LOCK_NAME, FolderLock


def _tree(root: Path) -> dict[str, str]:
    """Relative path -> SHA-256 (or the link's target) of everything below ``root``."""
    found = {}
    for path in sorted(root.rglob("*")):
        key = str(path.relative_to(root))
        if path.is_symlink():
            found[key] = "link:" + os.readlink(path)
        elif path.is_file():
            found[key] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            found[key] = "dir"
    return found


@pytest.fixture
def sentinel(tmp_path):
    """A user's files beside the output folder, and a check that they never change."""
    folder = tmp_path / "user"
    (folder / "sub").mkdir(parents=True)
    (folder / "victim.txt").write_text("the user's thesis\n")
    (folder / "sub" / "a.txt").write_text("x\n")
    (folder / "quadcrawl.urdf").write_text("<robot name='mine'/>\n")
    before = _tree(folder)
    yield folder
    assert _tree(folder) == before, "a file outside the output folder changed"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _plant(out: Path, *records: dict) -> None:
    out.mkdir(exist_ok=True)
    with (out / MANIFEST).open("a") as handle:
        for entry in records:
            handle.write(json.dumps(entry) + "\n")


@pytest.mark.parametrize("how", ["relative", "absolute"])
def test_a_manifest_entry_leaving_the_folder_removes_nothing(tmp_path, sentinel, capsys, how):
    out = tmp_path / "out"
    victim = sentinel / "victim.txt"
    name = "../user/victim.txt" if how == "relative" else str(victim)
    plain = {"event": "write", "command": "urdf", "file": name, "sha256": _sha(victim)}
    _plant(out, plain, write_record("urdf", name, _sha(victim)))  # even one with a good tag
    with pytest.warns(OutputWarning, match="leaves the folder"):
        assert main(["urdf", "--out", str(out)]) == 0
    capsys.readouterr()


def test_a_planted_entry_of_a_users_file_neither_deletes_nor_overwrites_it(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    (out / "quadcrawl.urdf").write_text("<robot name='mine'/>\n")
    _plant(out, *({"event": "write", "command": command, "file": name,
                   "sha256": _sha(out / name)}
                  for command in ("urdf", "export") for name in ("notes.txt", "quadcrawl.urdf")))
    assert main(["urdf", "--out", str(out)]) == 2  # the URDF is the user's: refused
    assert "quadcrawl.urdf: exists and was not generated" in capsys.readouterr().err
    (out / "quadcrawl.urdf").rename(out / "mine.urdf")
    assert main(["urdf", "--out", str(out)]) == 0
    assert main(["urdf", "--out", str(out), "--name", "other"]) == 0  # quadcrawl.urdf stale
    assert (out / "notes.txt").read_text() == "mine\n"
    assert (out / "mine.urdf").read_text() == "<robot name='mine'/>\n"
    assert not (out / "quadcrawl.urdf").exists() and (out / "other.urdf").is_file()
    capsys.readouterr()


def test_a_manifest_that_is_a_link_is_never_written_through(tmp_path, sentinel, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).symlink_to(sentinel / "victim.txt")
    assert main(["urdf", "--out", str(out)]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST]


def test_predictable_temporary_names_planted_as_links_are_not_used(tmp_path, sentinel, capsys):
    out = tmp_path / "out"
    out.mkdir()
    pid = os.getpid()
    for name in (f".{MANIFEST}.tmp{pid}", f".quadcrawl.urdf.tmp{pid}", f".notes.md.tmp{pid}",
                 f".quadcrawl-staging-{pid}-x", ".libquadcrawl.so.tmp" + str(pid)):
        (out / name).symlink_to(sentinel / "victim.txt")
    assert main(["urdf", "--out", str(out)]) == 0
    write_generated(out / "notes.md", "ours\n")
    write_files(out, {"x.txt": "1\n"}, "demo")
    assert (sentinel / "victim.txt").read_text() == "the user's thesis\n"
    capsys.readouterr()


def test_a_subfolder_that_is_a_link_is_refused_before_anything_is_written(tmp_path, sentinel):
    out = tmp_path / "out"
    out.mkdir()
    (out / "figures").symlink_to(sentinel / "sub", target_is_directory=True)
    with pytest.raises(QuadcrawlError, match=r"figures/a\.txt: a symbolic link .* refusing"):
        write_files(out, {"page.html": "p\n", "figures/a.txt": "new\n"}, "report")
    assert sorted(p.name for p in out.iterdir()) == ["figures"]


def test_stale_removal_never_goes_through_a_linked_subfolder(tmp_path, sentinel):
    out = tmp_path / "out"
    write_files(out, {"sub/a.txt": "x\n", "b.txt": "b\n"}, "demo")
    (out / "sub" / "a.txt").unlink()
    (out / "sub").rmdir()
    (out / "sub").symlink_to(sentinel / "sub", target_is_directory=True)  # same bytes there
    with pytest.warns(OutputWarning, match="through a link"):
        write_files(out, {"b.txt": "b\n"}, "demo")


def test_names_leaving_the_folder_are_refused(tmp_path, sentinel):
    for name in ("../user/victim.txt", str(sentinel / "victim.txt"), "a/../../user/x", ""):
        with pytest.raises(QuadcrawlError, match="expected a relative name"):
            write_files(tmp_path / "out", {name: "overwritten\n"}, "demo")


def test_the_sweep_lock_planted_as_a_link_is_refused(tmp_path, sentinel):
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(sentinel / "victim.txt")
    with pytest.raises(QuadcrawlError, match="lock file is a symbolic link"), FolderLock(out):
        pass
    assert (out / LOCK_NAME).is_symlink()


def test_urdf_and_export_into_one_folder_keep_each_others_files(tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path)]) == 0
    exported = {p.name for p in tmp_path.iterdir()}
    assert main(["urdf", "--out", str(tmp_path)]) == 0
    assert main(["export", "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert exported <= names and {"quadcrawl.urdf", "standing_pose.json"} <= names
    assert is_generated(tmp_path / "quadcrawl.urdf") and is_generated(tmp_path / "Makefile")
    capsys.readouterr()


def test_unrelated_files_in_the_output_folder_all_stay(tmp_path, capsys):
    out = tmp_path / "out"
    (out / ".quadcrawl-staging-999999999-abc").mkdir(parents=True)  # a dead pid's name
    (out / ".quadcrawl-staging-999999999-abc" / "keep.txt").write_text("mine\n")
    (out / ".quadcrawl-staging-probe-1").write_text("mine\n")
    (out / "data.csv").write_text("1,2\n")
    before = _tree(out)
    assert main(["urdf", "--out", str(out)]) == 0
    assert main(["urdf", "--out", str(out), "--name", "b"]) == 0
    after = _tree(out)
    assert {k: v for k, v in after.items() if k in before} == before
    capsys.readouterr()


def test_concurrent_writers_of_one_folder_leave_a_folder_a_rerun_takes(tmp_path):
    errors = []

    def write(index: int) -> None:
        try:
            write_files(tmp_path, {"a.txt": f"{index}\n", f"only{index}.txt": "x\n"}, "demo")
        except QuadcrawlError as error:  # pragma: no cover - would fail the test below
            errors.append(error)

    threads = [threading.Thread(target=write, args=(i,)) for i in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    assert is_generated(tmp_path / "a.txt")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_files(tmp_path, {"a.txt": "again\n"}, "demo")
    assert (tmp_path / "a.txt").read_text() == "again\n"


@pytest.mark.parametrize("at", [1, 2, 3])
def test_an_interrupt_in_the_commit_window_leaves_a_folder_a_rerun_takes(tmp_path, monkeypatch,
                                                                         at):
    import quadcrawl.output as output

    write_files(tmp_path, {"a.txt": "1\n", "b.txt": "2\n", "c.txt": "3\n"}, "demo")
    real, calls = os.replace, []

    def interrupted(*args, **kwargs):
        calls.append(args)
        if len(calls) == at:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(output.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_files(tmp_path, {"a.txt": "10\n", "b.txt": "20\n", "c.txt": "30\n"}, "demo")
    monkeypatch.setattr(output.os, "replace", real)
    write_files(tmp_path, {"a.txt": "100\n", "b.txt": "200\n", "c.txt": "300\n"}, "demo")
    assert (tmp_path / "c.txt").read_text() == "300\n"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".quadcrawl-staging")]


@pytest.mark.parametrize("failure", [QuadcrawlError("infeasible"), KeyboardInterrupt()],
                         ids=["error", "interrupt"])
def test_a_failed_command_leaves_no_folder_it_made(tmp_path, monkeypatch, capsys, failure):
    """The command fails after making ``--out`` (and its missing parents): they go again,
    while a folder the user had stays, and so does a made folder that holds a file."""
    import quadcrawl.reports.margins as margins

    def fail(*_args, **_kwargs):
        raise failure

    monkeypatch.setattr(margins, "margins_report", fail)
    mine = tmp_path / "mine"
    mine.mkdir()
    before = _tree(tmp_path)
    assert main(["margins", "--out", str(mine / "new" / "deeper")]) != 0
    assert _tree(tmp_path) == before  # new/ and deeper/ are gone, mine/ stays
    assert main(["margins", "--out", str(mine)]) != 0
    assert mine.is_dir()
    capsys.readouterr()


def test_a_verdict_that_wrote_nothing_leaves_no_folder(tmp_path, capsys):
    """NOT STABLE with no sway to report (exit 1) wrote no file but kept its folder."""
    design = tmp_path / "bigm.toml"
    design.write_text("[stability]\nrequired_margin = 0.5\n")
    out = tmp_path / "new" / "margins"
    assert main(["margins", "--design", str(design), "--out", str(out), "--no-study"]) == 1
    assert "NOT STABLE" in capsys.readouterr().out
    assert not (tmp_path / "new").exists()


def test_only_empty_made_folders_are_discarded(tmp_path):
    from quadcrawl.cli.common import discard_empty_outputs, output_dir

    out = output_dir(str(tmp_path / "a" / "b"))
    (tmp_path / "a" / "kept.txt").write_text("the user's")
    discard_empty_outputs()
    assert not out.exists() and (tmp_path / "a" / "kept.txt").is_file()
