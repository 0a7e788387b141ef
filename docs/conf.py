"""Sphinx configuration of the mcttool documentation (``make docs``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))
os.environ.setdefault("MPLBACKEND", "Agg")

import mcttool  # noqa: E402

project = "mcttool"
author = "mcttool developers"
copyright = "2026, mcttool developers"
release = getattr(mcttool, "__version__", "0.1.0")

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    # MathJax 3 shipped inside the package, copied into _static/mathjax: the pages render their
    # equations with no network (sphinx.ext.mathjax alone loads MathJax from a CDN).
    "sphinx-mathjax-offline",
    "sphinx.ext.viewcode",
    "numpydoc",
    "mct_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
master_doc = "index"
exclude_patterns = ["_build", "gen_modules/*.rst~", "Thumbs.db", ".DS_Store"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
# Every display equation carries a number, e.g. (3), per page; a labelled one is cited with
# {eq}`label`.
math_number_all = True
mathjax_path = "mathjax/tex-chtml.js"   # the local copy (sphinx-mathjax-offline), not a CDN

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "none"
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

html_theme = "furo"
html_title = "mcttool"
html_static_path = ["_static"]   # study_overview.png (README figure)
