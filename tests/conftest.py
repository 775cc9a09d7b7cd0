"""Shared fixtures."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

from quadcrawl.design import PAPER_ATTITUDE_LAW, Design, load_design

# Hypothesis: CI (CI=true) draws 200 examples a property, the quick loop on a developer's
# machine 50; both derandomised, so that a failure repeats. HYPOTHESIS_PROFILE picks one.
settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=50, deadline=None, derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI")
                                                               else "dev"))


@pytest.fixture(scope="session", autouse=True)
def compiled_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Compiled libraries go to a folder of this session, never to the user's cache.

    The variable is inherited by worker processes (process pools, Dask clusters). Under
    pytest-xdist the workers of one run share the folder (its entries are written under a
    lock and renamed into place), so a library or a sway is built once per run, not once
    per worker.
    """
    with pytest.MonkeyPatch.context() as patch:
        if os.environ.get("PYTEST_XDIST_WORKER"):
            folder = tmp_path_factory.getbasetemp().parent / "compiled"
            folder.mkdir(mode=0o700, exist_ok=True)
        else:
            folder = tmp_path_factory.mktemp("compiled")
        patch.setenv("QUADCRAWL_CACHE_DIR", str(folder))
        yield folder


@pytest.fixture(scope="session")
def design() -> Design:
    """The reference robot."""
    return load_design()


@pytest.fixture(scope="session")
def paper_law_design() -> Design:
    """The reference robot with the paper's attitude law alone (5 deg, no integral)."""
    return load_design(overrides=dict(PAPER_ATTITUDE_LAW))


# --- The reference's exported controller, generated and compiled once per session -------
# (test_export.py and test_export_faults.py share it: the same C compiled once).


@pytest.fixture(scope="session")
def plain(design):
    """The design's gait without its sway: the golden files and the export tests use it
    explicitly (the export's default, the gait the design walks: test_one_gait.py)."""
    from quadcrawl.gait.crawl import CrawlGait

    return CrawlGait.from_design(design)


@pytest.fixture(scope="session")
def files(design, plain):
    """The generated files of the reference robot on ``plain``."""
    from quadcrawl.export import library

    return library.export_files(design, gait=plain)


@pytest.fixture(scope="session")
def export_dir(files, tmp_path_factory):
    """A folder holding :func:`files`."""
    from quadcrawl.export import library

    folder = tmp_path_factory.mktemp("export")
    library.write_files(files, folder)
    return folder


@pytest.fixture(scope="session")
def compiled(export_dir, design):
    """The compiled library of :func:`export_dir`, loaded (skipped without a compiler)."""
    from quadcrawl.export import codegen, library
    from quadcrawl.export.compiler import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    return library.load_library(library.build_library(export_dir),
                                codegen.design_digest(design))


@pytest.fixture(scope="session")
def module(export_dir):
    """The generated NumPy module of :func:`export_dir`."""
    from quadcrawl.export import library

    return library.load_python_module(export_dir / "quadcrawl_generated.py")


@pytest.fixture(scope="session")
def reference(design, plain):
    """The NumPy reference FPFC on ``plain``."""
    from quadcrawl.control.fpfc import FpfcController

    return FpfcController.from_design(design, gait=plain)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Run the long tests first, the longest (``slow(minutes=...)``) before the others.

    pytest-xdist hands tests out in this order, so a test of several minutes starts while
    the other workers still have the quick ones to take: the run ends when its last test
    does, not a long test after it. The order is otherwise the collection's.
    """

    def weight(item: pytest.Item) -> float:
        marker = item.get_closest_marker("slow")
        return -1.0 if marker is None else float(marker.kwargs.get("minutes", 0.0))

    items.sort(key=weight, reverse=True)
