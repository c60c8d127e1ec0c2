"""The API reference site's generated pages and its link checker.

These call ``tools/docs_pages.py`` (what ``docs/conf.py`` runs at the start of a build)
without Sphinx's HTML builder: a page per registered scenario with every option, a page
per package naming every constant in its ``__all__``; and ``tools/docs_check.py``'s link
checker on a two-page site. The full build is not a test: a fresh Sphinx build with
warnings as errors costs 25-50 s of CPU (autodoc and numpydoc over about 1000 objects),
more than a slow test may take on this 2-core machine; ``make docs`` (any warning, a
malformed or missing docstring, fails it) and ``make docs-check`` (headless Chromium,
links, members, headings) run it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import docs_check  # noqa: E402
import docs_pages  # noqa: E402

from rotorlab.scenarios import get_scenario, scenario_names  # noqa: E402


def test_a_page_per_scenario_with_every_option(tmp_path):
    pytest.importorskip("sphinx")  # the constants' '#:' comments are read by sphinx.pycode
    written = docs_pages.write_pages(tmp_path)
    names = scenario_names()
    assert {p.stem for p in (tmp_path / "scenarios").glob("*.rst")} == {*names, "index"}
    for name in names:
        page = (tmp_path / "scenarios" / f"{name}.rst").read_text()
        assert f"rotorlab run {name}" in page
        for o in get_scenario(name).options:
            assert f"``--{o.name.replace('_', '-')}``" in page, (name, o.name)
    assert {p.stem for p in (tmp_path / "api").glob("*.rst")} == {*docs_pages.PACKAGES, "index"}
    assert all(p.is_file() for p in written)


def test_api_pages_cover_the_packages_docs_check_checks():
    assert docs_check.PACKAGES == docs_pages.PACKAGES


def test_an_undocumented_constant_is_refused():
    pytest.importorskip("sphinx")
    import rotorlab.linear

    # a value no module of the package defines has no '#:' comment to show
    with pytest.raises(docs_pages.MissingDocError, match="'#:' comment"):
        docs_pages._constant_doc("rotorlab.linear", "NOT_A_CONSTANT", object())
    doc = docs_pages._constant_doc("rotorlab.linear", "METHODS", rotorlab.linear.METHODS)
    assert any("discretization methods" in line for line in doc)


def test_example_cells_split_markdown_and_code():
    src = "# %% [markdown]\n# # Title\n# text\n\n# %%\nx = 1\n\n# %%\nprint(x)\n"
    assert docs_pages.example_cells(src) == [
        ("markdown", "# Title\ntext"),
        ("code", "x = 1"),
        ("code", "print(x)"),
    ]


def test_link_checker_finds_a_broken_link_and_a_missing_fragment(tmp_path):
    (tmp_path / "index.html").write_text(
        '<html><body><div id="top"></div><a href="a.html#nowhere">a</a>'
        '<a href="missing.html">m</a><a href="#top">t</a><a href="https://x.org/">x</a>'
        "</body></html>"
    )
    (tmp_path / "a.html").write_text('<html><body><p id="here">a</p></body></html>')
    failures, pages, links = docs_check.check_links(tmp_path)
    assert (pages, links) == (2, 3)  # the external link is not followed
    assert len(failures) == 2
    assert any("missing.html" in f and "missing file" in f for f in failures)
    assert any("no id 'nowhere'" in f for f in failures)
