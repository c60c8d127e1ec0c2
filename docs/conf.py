"""Sphinx configuration of rotorlab's API reference site (``make docs``, ``make docs-check``).

Sphinx + numpydoc, because rotorlab's docstrings are numpydoc (``Parameters`` /
``Returns`` / ``Attributes`` sections) and cross-reference with Sphinx roles
(``:func:``, ``:class:``, ``:mod:``); myst-parser reads the Markdown pages
(conventions.md, references.md, the generated example pages). The scenario and example
pages, the API pages (one per package) and the example pages are generated from the
packages' ``__all__``, the scenario registry and ``examples/`` by ``tools/docs_pages.py``
into ``docs/api``, ``docs/scenarios`` and ``docs/examples`` at the start of every build
(not kept in git); the examples are rendered, never executed, here.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# This checkout's sources first (an editable install elsewhere must not be documented).
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))

import docs_pages  # noqa: E402

import rotorlab  # noqa: E402

project = "rotorlab"
author = "rotorlab contributors"
release = version = rotorlab.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path: list[str] = []

# autodoc: members in each package's __all__ (re-exports included), in source order.
autodoc_default_options = {
    "members": True,
    "imported-members": True,
    "member-order": "bysource",
}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry types and units
autoclass_content = "class"
autodoc_mock_imports: list[str] = []

# numpydoc: no autosummary member tables (each package page lists its members itself).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# A documented object without a docstring fails the build (GL08). Class attributes
# documented by a ``#:`` comment (autodoc reads those; numpydoc's check does not) are
# listed here.
numpydoc_validation_checks = {"GL08"}
numpydoc_validation_exclude = {r"\.Model\.quaternion$"}

myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

html_theme = "alabaster"
html_title = f"rotorlab {release}"
html_static_path: list[str] = []
html_theme_options = {"description": "control toolkit for quadcopters and lab rigs"}


def _generate(app: object) -> None:
    docs_pages.write_pages(DOCS)


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("builder-inited", _generate)
    return {"parallel_read_safe": True}
