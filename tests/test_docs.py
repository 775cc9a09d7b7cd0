"""The documentation: it builds with warnings as errors, and its equations come from the code."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import sympy

from quadcrawl.kinematics import symbolic
from quadcrawl.kinematics.derived_equation import DerivedEquation

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import quadcrawl_docs  # noqa: E402

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")


def _section(page: str, heading: str) -> str:
    """The text of one equation's section (from its heading to the next)."""
    start = page.index(heading)
    end = page.find("\n### ", start + 1)
    return page[start:] if end < 0 else page[start:end]


@pytest.fixture
def modified_eq7(monkeypatch: pytest.MonkeyPatch):
    """Eq 7 changed in the one place it is written: alpha = acos(L_p' / (3 L))."""
    steps = tuple(
        dataclasses.replace(s, function=lambda m, L_pp, L: m.acos(L_pp / (3 * L)))
        if s.number == "7" else s for s in symbolic.INVERSE)
    symbolic.closed_form_ik.cache_clear()
    monkeypatch.setattr(symbolic, "INVERSE", steps)
    yield
    monkeypatch.undo()
    symbolic.closed_form_ik.cache_clear()


def test_equation_pages_change_when_an_equation_changes(modified_eq7) -> None:
    page = quadcrawl_docs.pages()["equations-kinematics.md"]
    L_pp, L = symbolic.symbol("L_pp"), symbolic.symbol("L")
    eq7 = _section(page, "### Eq. (7):")
    assert symbolic.latex(sympy.acos(L_pp / (3 * L))) in eq7
    assert symbolic.latex(sympy.acos(L_pp / (4 * L))) not in eq7
    # the change propagates into the composed closed form of the IK
    closed = _section(page, "### IK: closed form of cy_up")
    assert "3 L" in closed and "4 L" not in closed


def test_equation_pages_show_the_derivation_and_the_paper() -> None:
    pages = quadcrawl_docs.pages()
    kinematics, trajectory = pages["equations-kinematics.md"], pages["equations-trajectory.md"]
    L_pp, L = symbolic.symbol("L_pp"), symbolic.symbol("L")
    assert symbolic.latex(sympy.acos(L_pp / (4 * L))) in _section(kinematics, "### Eq. (7):")
    eq23 = _section(kinematics, "### Eq. (23):")
    assert "The paper prints" in eq23 and "L_{fi}" in eq23 and "L_ft" in eq23
    numbers = [f"### Eq. ({n})" for n in (*range(1, 26), *range(26, 37))]
    missing = [n for n in numbers if n not in kinematics + trajectory and n != "### Eq. (3)"]
    assert missing == []  # eq 3 is the matrix inside eq 2's rows
    assert "3560.41" in _section(trajectory, "### Eq. (31 values)")


def test_equation_page_renders_every_field_of_an_entry() -> None:
    entries = [DerivedEquation("7", "a test", r"a = b", r"a = c", "c was a typo"),
               DerivedEquation("J_x", "a label", r"J = 1")]
    page = quadcrawl_docs.equation_page("T", "intro", entries, quadcrawl_docs.kinematics_group)
    assert "## Inverse kinematics (eqs 1-14)" in page
    assert "```{math}\na = b\n```" in page and "```{math}\na = c\n```" in page
    assert "c was a typo" in page and "### J_x: a label" in page
    assert page.startswith(quadcrawl_docs.HEADER)


def test_pending_errata_fragments_are_included_without_their_title() -> None:
    text = "# Errata: section 4\n\nintro\n\n## F1. a finding\n\nbody\n"
    out = quadcrawl_docs.errata_fragment(text, "errata_fpfc.md")
    assert "Errata: section 4" not in out and "## F1. a finding" in out
    assert "Not written yet" in quadcrawl_docs.errata_fragment(None, "errata_x.md")


@pytest.mark.slow(minutes=1.5)
def test_docs_build_with_warnings_as_errors(tmp_path: Path) -> None:
    source = tmp_path / "docs"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns("_build", "generated",
                                                                "__pycache__"))
    # The pages include files of the repository by relative path (the reference design,
    # the example study and terrain): they stand beside the copy as beside docs/.
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "quadcrawl" / "design").mkdir(parents=True)
    shutil.copy(ROOT / "quadcrawl" / "design" / "reference.toml",
                tmp_path / "quadcrawl" / "design" / "reference.toml")
    out = tmp_path / "html"
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(source), str(out)], capture_output=True, text=True, timeout=1200)
    assert result.returncode == 0, result.stdout + result.stderr
    page = (out / "generated" / "equations-kinematics.html").read_text()
    assert "Eq. (23)" in page and "L_{fi}" in page
    assert (source / "generated" / "figures" / "foot_positions.png").is_file()
    images = {p.name for p in (out / "_images").iterdir()}
    assert {"swing.png", "gait_sequence.png", "margins_paper_cycle.png"} <= images
    assert "K5. Eq 23" in (out / "errata.html").read_text()
    assert (out / "api" / "kinematics.html").read_text().count("inverse_kinematics") > 0
    from test_docs_offline import check_offline_site

    check_offline_site(out)  # MathJax from the package, no CDN, no link leaves the site
