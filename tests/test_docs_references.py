"""Documentation that resolves: docs/references.md and the Markdown files src/ cites.

Pure file reading (no imports of rotorlab): the reference page names the five documents
and cites only paths (and names in them) that exist, and every docstring or comment in
src/rotorlab that names a Markdown file names one that exists, relative to the
repository root.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCES = ROOT / "docs" / "references.md"
SRC = ROOT / "src" / "rotorlab"
DOCUMENTS = ("000", "001", "002", "003", "004")

# A repository path: src/..., tests/..., docs/..., optionally followed by ::name.
PATH_RE = re.compile(
    r"(?<![\w./-])((?:src|tests|docs|bench|tools|examples)/[\w./-]*[\w/])(?:::(\w+))?"
)
# A Markdown file name: README.md, docs/conventions.md, ../x.md (not inside a longer word).
MD_RE = re.compile(r"(?<![\w./-])([\w.-][\w./-]*\.md)\b(?![\w-])")
URL_RE = re.compile(r"\b[a-z][a-z0-9+.-]*://\S+", re.IGNORECASE)


def _md_names(text: str) -> list[tuple[int, str]]:
    """``(line offset, name)`` of every Markdown file named in ``text`` (URLs skipped)."""
    out = []
    for offset, line in enumerate(text.splitlines()):
        for m in MD_RE.finditer(URL_RE.sub(" ", line)):
            out.append((offset, m.group(1)))
    return out


def _exists(rel: str) -> bool:
    return (ROOT / rel.rstrip("/")).exists()


def _defines(path: Path, name: str) -> bool:
    """Whether ``name`` is defined in ``path``: a def/class at any depth, or an assignment."""
    text = path.read_text(encoding="utf-8")
    pattern = rf"^\s*(?:async\s+)?(?:def|class)\s+{name}\b|^{name}\s*(?::[^=\n]*)?="
    return re.search(pattern, text, re.MULTILINE) is not None


@pytest.fixture(scope="module")
def references() -> str:
    return REFERENCES.read_text(encoding="utf-8")


# ---------------------------------------------------------------------------- (a)
@pytest.mark.parametrize("number", DOCUMENTS)
def test_references_page_names_each_document(references, number):
    # a section per document, and its file as distributed beside the repository
    assert re.search(rf"^## {number}\b", references, re.MULTILINE), f"no '## {number}' section"
    assert re.search(rf"`reference/{number}_[0-9a-f]+\.txt`", references), (
        f"docs/references.md does not name reference/{number}_*.txt"
    )


# ---------------------------------------------------------------------------- (b)
def test_every_cited_path_and_name_exists(references):
    cited = PATH_RE.findall(references)
    assert len(cited) > 50  # the page cites modules and tests for every document
    missing = sorted({p for p, _ in cited if not _exists(p)})
    assert not missing, f"docs/references.md cites paths that do not exist: {missing}"
    undefined = sorted(
        {
            f"{p}::{name}"
            for p, name in cited
            if name and p.endswith(".py") and not _defines(ROOT / p, name)
        }
    )
    assert not undefined, f"docs/references.md cites names that are not defined: {undefined}"


def test_references_page_cites_only_existing_markdown(references):
    missing = sorted({name for _, name in _md_names(references) if not _exists(name)})
    assert not missing, f"docs/references.md names Markdown files that do not exist: {missing}"


def test_cited_reference_tests_are_all_listed(references):
    # every tests/test_reference_00N_*.py in the repository appears on the page
    for path in sorted((ROOT / "tests").glob("test_reference_00[0-4]_*.py")):
        assert f"tests/{path.name}" in references, f"tests/{path.name} is not on the page"


# ---------------------------------------------------------------------------- (c)
def _docstrings_and_comments(source: str) -> list[tuple[int, str]]:
    """``(first line, text)`` of every docstring and comment of Python source."""
    found: list[tuple[int, str]] = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            found.append((tok.start[0], tok.string))
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if (
                body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                found.append((body[0].value.lineno, body[0].value.value))
    return found


def _toml_comments(path: Path) -> list[tuple[int, str]]:
    lines = path.read_text(encoding="utf-8").splitlines()
    return [(i, line.split("#", 1)[1]) for i, line in enumerate(lines, 1) if "#" in line]


def _markdown_citations_in_src() -> list[tuple[str, int, str]]:
    """``(file, line, name)`` of every Markdown file a src docstring or comment names."""
    cites = []
    for path in sorted(SRC.rglob("*")):
        if path.suffix == ".py":
            chunks = _docstrings_and_comments(path.read_text(encoding="utf-8"))
        elif path.suffix == ".toml":
            chunks = _toml_comments(path)
        else:
            continue
        rel = path.relative_to(ROOT).as_posix()
        for line, text in chunks:
            cites.extend((rel, line + offset, name) for offset, name in _md_names(text))
    return cites


def test_scanner_finds_docstring_and_comment_citations():
    # The scanner itself: docstrings (module, class, function) and comments are read, with
    # their line numbers; string literals in code, URLs and longer suffixes are not.
    source = (
        '"""Module: see docs/conventions.md."""\n'
        "\n"
        "class A:\n"
        '    """Class: BENCHMARKS.md and\n'
        '    SIM_API.md."""\n'
        "\n"
        "    def f(self):\n"
        '        """https://example.org/blob/main/X.md, notes.mdx."""\n'
        '        return "CODE_STRING.md"  # comment: README.md\n'
    )
    cites = sorted(
        (line + offset, name)
        for line, text in _docstrings_and_comments(source)
        for offset, name in _md_names(text)
    )
    assert cites == [
        (1, "docs/conventions.md"),
        (4, "BENCHMARKS.md"),
        (5, "SIM_API.md"),
        (9, "README.md"),
    ]


def test_src_docstrings_and_comments_cite_existing_markdown_files():
    cites = _markdown_citations_in_src()
    missing = [f"{f}:{line}: {name}" for f, line, name in cites if not _exists(name)]
    assert not missing, (
        "docstrings/comments in src/rotorlab name Markdown files that do not exist "
        "(paths are relative to the repository root):\n  " + "\n  ".join(missing)
    )
