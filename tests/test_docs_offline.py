"""Issue 16.7: the built documentation needs no network: no external URL in any page."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

#: An attribute or CSS value holding a URL, and the URLs that leave the site.
_REFERENCE = re.compile(r"""(?:\b(?:src|href|srcset|data|action)\s*=\s*["']|url\(\s*["']?)
                            ([^"')\s]+)""", re.IGNORECASE | re.VERBOSE)
_EXTERNAL = re.compile(r"^(?:[a-z][a-z0-9+.-]*:)?//", re.IGNORECASE)


def external_references(html: Path) -> list[str]:
    """``page: url`` for every URL in a built HTML site that points outside it."""
    found = []
    for page in sorted(html.rglob("*.html")):
        for url in _REFERENCE.findall(page.read_text(encoding="utf-8")):
            if _EXTERNAL.match(url):
                found.append(f"{page.relative_to(html)}: {url}")
    return found


def check_offline_site(html: Path) -> None:
    """Assert that ``html`` is a site that works without a network, MathJax included."""
    assert external_references(html) == []
    page = (html / "generated" / "equations-kinematics.html").read_text(encoding="utf-8")
    assert 'src="../_static/mathjax/tex-chtml.js"' in page
    assert (html / "_static" / "mathjax" / "tex-chtml.js").stat().st_size > 100_000
    fonts = html / "_static" / "mathjax" / "output" / "chtml" / "fonts" / "woff-v2"
    assert any(fonts.glob("*.woff"))


@pytest.mark.parametrize("snippet", [
    '<script src="https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js"></script>',
    '<link rel="stylesheet" href="//fonts.example.org/a.css">',
    '<a href="http://example.org/">x</a>',
    "<style>body { background: url('https://example.org/a.png') }</style>",
])
def test_external_references_are_found(tmp_path, snippet):
    (tmp_path / "page.html").write_text(f"<html><body>{snippet}</body></html>")
    assert len(external_references(tmp_path)) == 1


def test_local_references_pass(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "page.html").write_text(
        '<script src="../_static/mathjax/tex-chtml.js"></script><a href="#eq-7">7</a>'
        '<a href="../index.html">home</a><img src="data:image/png;base64,AAAA">')
    assert external_references(tmp_path) == []
