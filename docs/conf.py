"""Sphinx configuration of the quadcrawl documentation (MyST Markdown, warnings as errors).

The equation pages and the figures are not checked in: the local extension
``_ext/quadcrawl_docs.py`` derives them from the code into ``docs/generated/`` at the
start of every build, so a change to an equation changes the documentation.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

import quadcrawl

project = "quadcrawl"
author = "the quadcrawl developers"
copyright = "the quadcrawl developers, BSD-3-Clause"
release = quadcrawl.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 from the package into _static/: no CDN, works offline
    "quadcrawl_docs",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
# errata_*.md are fragments pulled into errata.md; generated/ holds the derived pages.
exclude_patterns = ["_build", "errata_*.md", "generated/errata-*.md", "generated/figures"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False

# Napoleon reads a property docstring "text (x, y): more" as a type; the plain names x and
# y then match several attributes (Hump.x, Hole.x, ...). Such ambiguous references are
# harmless in an API page, every other warning still fails the build.
suppress_warnings = ["ref.python"]

html_theme = "alabaster"
html_title = f"quadcrawl {release}"
html_static_path: list[str] = []
# The pages link to nothing outside the site (tests/test_docs_offline.py): no "powered by".
html_show_sphinx = False
html_theme_options = {"description": "Crawl gaits for hydraulic quadrupeds",
                      "page_width": "1100px", "sidebar_width": "240px",
                      "show_powered_by": False}
