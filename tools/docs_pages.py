"""Generate the documentation pages that come from code: API, scenarios, examples.

``write_pages(out)`` writes the pages under ``out`` (``docs/`` when run by
``docs/conf.py``; the three folders are generated, not kept in git):

- ``api/<package>.rst``: one page per package of :data:`PACKAGES`, every name in its
  ``__all__``: classes and functions by ``automodule`` (their numpydoc docstrings), the
  constants by ``py:data`` with the ``#:`` comment of the module that defines them (a
  constant without one fails the build: :class:`MissingDocError`);

- ``scenarios/<name>.rst``: one page per registered scenario (``rotorlab list``), with its
  one-line description, the command that runs it, its options (flag, default, accepted
  values, help, as ``rotorlab list --verbose`` prints them), its capabilities
  (``montecarlo``, ``codegen``) and the module that defines it;
- ``examples/<stem>.md``: one page per plain-text notebook in ``examples/`` (jupytext
  percent format): ``# %% [markdown]`` cells become MyST text, ``# %%`` cells code blocks. The
  examples are rendered, never executed, by the docs build (the test suite runs them).

Run alone (``python tools/docs_pages.py OUT``) to look at the generated sources.
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

_CELL_RE = re.compile(r"^# %%(.*)$")

#: The packages with an API page, in pipeline order.
PACKAGES = (
    "linear",
    "design",
    "laws",
    "rotation",
    "models",
    "modeling",
    "planning",
    "sim",
    "metrics",
    "ident",
    "campaign",
    "codegen",
    "report",
    "scenarios",
)
#: Longest value repr shown in a constant's signature (else its type is shown).
_VALUE_MAX = 70


class MissingDocError(RuntimeError):
    """A public name the API pages must show has no documentation to show."""


def _title(text: str, char: str = "=") -> str:
    return f"{text}\n{char * len(text)}\n"


def _literal(value: object) -> str:
    """An inline literal of ``value`` that reST accepts (no backquotes inside)."""
    text = repr(value).replace("`", "'")
    return f"``{text}``"


def _text(value: str) -> str:
    """Plain help text (an option's) made safe for reST: `name` becomes an inline literal,
    ``*`` and ``|`` are escaped."""
    text = value.replace("*", r"\*").replace("|", r"\|")
    return re.sub(r"(?<!`)`([^`]+)`(?!`)", r"``\1``", text)


def _constant_doc(package: str, name: str, value: object) -> list[str]:
    """The ``#:`` comment of the submodule of ``package`` that defines constant ``name``."""
    import importlib
    import pkgutil

    from sphinx.pycode import ModuleAnalyzer

    pkg = importlib.import_module(package)
    candidates = [package] + [f"{package}.{m.name}" for m in pkgutil.iter_modules(pkg.__path__)]
    for modname in candidates:
        mod = importlib.import_module(modname)
        if getattr(mod, name, None) is not value:
            continue
        doc = ModuleAnalyzer.for_module(modname).find_attr_docs().get(("", name))
        if doc and any(line.strip() for line in doc):
            return [line for line in doc]
    raise MissingDocError(
        f"{package}.{name} is in __all__ but has no documentation: add a '#:' comment "
        "above its definition."
    )


def api_page(package: str) -> str:
    """The reST source of ``rotorlab.<package>``'s API page."""
    import importlib
    import types

    full = f"rotorlab.{package}"
    module = importlib.import_module(full)
    constants = [
        n
        for n in module.__all__
        if not (
            inspect.isclass(getattr(module, n))
            or callable(getattr(module, n))
            or isinstance(getattr(module, n), types.ModuleType)
        )
    ]
    lines = [_title(full), f".. automodule:: {full}", ""]
    if constants:
        lines += [_title("Constants", "-")]
        for n in constants:
            value = getattr(module, n)
            text = repr(value)
            lines.append(f".. py:data:: {n}")  # in the module automodule set
            if len(text) <= _VALUE_MAX and "\n" not in text:
                lines.append(f"   :value: {text}")
            else:
                lines.append(f"   :type: {type(value).__name__}")
            lines.append("")
            lines += ["   " + s if s else "" for s in _constant_doc(full, n, value)]
            lines.append("")
    if package == "scenarios":
        lines += [
            _title("Scenario modules", "-"),
            "Each module wires library parts into a document's experiments and registers "
            "its scenarios (one page each: :doc:`/scenarios/index`).",
            "",
        ]
        for sub in _scenario_modules():
            lines += [f".. automodule:: {sub}", "   :no-members:", ""]
    return "\n".join(lines)


def _scenario_modules() -> list[str]:
    """The modules that define the registered scenarios, sorted."""
    from rotorlab.scenarios import get_scenario, scenario_names

    return sorted({type(get_scenario(n)).__module__ for n in scenario_names()})


def scenario_page(name: str) -> str:
    """The reST source of scenario ``name``'s page."""
    from rotorlab.scenarios import get_scenario

    sc = get_scenario(name)
    module = type(sc).__module__
    lines = [
        f".. _scenario-{name}:",
        "",
        _title(f"Scenario {name}"),
        _text(sc.description) + ".",
        "",
        ".. code-block:: console",
        "",
        f"   rotorlab run {name} --out out",
        "",
        f"Defined in :mod:`{module}` (class ``{type(sc).__name__}``).",
        "",
        _title("Options", "-"),
    ]
    if not sc.options:
        lines += ["This scenario takes no options beyond ``--seed`` and ``--out``.", ""]
    else:
        lines += [
            ".. list-table::",
            "   :header-rows: 1",
            "   :widths: 18 14 22 46",
            "",
            "   * - flag",
            "     - default",
            "     - accepted values",
            "     - meaning",
        ]
        for o in sc.options:
            choices = (
                ", ".join(_literal(c) for c in o.choices)
                if o.choices
                else "any value the option's check accepts"
            )
            lines += [
                f"   * - ``--{o.name.replace('_', '-')}``",
                f"     - {_literal(o.default)}",
                f"     - {choices}",
                f"     - {_text(o.help)}",
            ]
        lines.append("")
    lines += [
        _title("Capabilities", "-"),
        f"``rotorlab run {name}`` runs the experiment and writes its report and figures "
        "under ``--out``. The command line's other verbs ask the scenario for a "
        "capability; a scenario that defines one may still refuse some options, and one "
        "whose law cannot fly defines ``flight_law`` to raise "
        ":class:`~rotorlab.errors.CapabilityError` with the reason (quoted below).",
        "",
    ]
    for attr, verb in (("campaign", "montecarlo"), ("flight_law", "codegen")):
        fn = getattr(sc, attr, None)
        if not callable(fn):
            lines.append(f"- ``rotorlab {verb} {name}``: not available (no ``{attr}``).")
            continue
        doc = (inspect.getdoc(fn) or "").split("\n\n")[0].replace("\n", " ")
        # the method's docstring is reST already (roles, literals): quoted as is
        lines.append(f"- ``rotorlab {verb} {name}`` (``{attr}``): {doc}")
    lines.append("")
    return "\n".join(lines)


def example_cells(source: str) -> list[tuple[str, str]]:
    """``(kind, text)`` cells of a jupytext percent-format file: kind "markdown" or "code"."""
    cells: list[tuple[str, list[str]]] = []
    kind, body = "code", []
    for line in source.splitlines():
        m = _CELL_RE.match(line)
        if m:
            if any(s.strip() for s in body):
                cells.append((kind, body))
            kind = "markdown" if "[markdown]" in m.group(1) else "code"
            body = []
            continue
        body.append(line)
    if any(s.strip() for s in body):
        cells.append((kind, body))
    out = []
    for kind, body in cells:
        while body and not body[0].strip():
            body = body[1:]
        while body and not body[-1].strip():
            body = body[:-1]
        if kind == "markdown":
            body = [re.sub(r"^# ?", "", s) for s in body]
        out.append((kind, "\n".join(body)))
    return out


def example_page(path: Path) -> str:
    """The MyST Markdown source of the page of example ``path``: its markdown cells as
    text, its code cells as Python blocks."""
    cells = example_cells(path.read_text())
    # the jupytext header (a YAML block in comments before the first cell) is not shown
    if cells and cells[0][0] == "code" and cells[0][1].startswith("# ---"):
        cells = cells[1:]
    lines = [f"({'example-' + path.stem})=", ""]
    first = True
    for kind, text in cells:
        if kind == "markdown":
            lines += [text, ""]
            if first:
                lines += [
                    f"Source: `examples/{path.name}` (jupytext percent format; "
                    f"`python examples/{path.name}` runs it as a script).",
                    "",
                ]
                first = False
        else:
            lines += ["```python", text, "```", ""]
    return "\n".join(lines)


def _fresh(d: Path) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    for old in (*d.glob("*.rst"), *d.glob("*.md")):
        old.unlink()
    return d


def _index(title: str, intro: str, entries: list[str]) -> str:
    return "\n".join(
        [
            _title(title),
            intro,
            "",
            ".. toctree::",
            "   :maxdepth: 1",
            "",
            *("   " + e for e in entries),
            "",
        ]
    )


def write_pages(out: Path) -> list[Path]:
    """Write the API, scenario and example pages (and their indexes) under ``out``;
    return the paths written."""
    from rotorlab.scenarios import scenario_names

    pages: dict[Path, str] = {}
    api = _fresh(out / "api")
    for pkg in PACKAGES:
        pages[api / f"{pkg}.rst"] = api_page(pkg)
    pages[api / "index.rst"] = _index(
        "API reference",
        "One page per package (pipeline stage), each showing every name in the package's "
        "``__all__``: what ``from rotorlab.<package> import ...`` gives you.",
        list(PACKAGES),
    )
    sc = _fresh(out / "scenarios")
    names = scenario_names()
    for name in names:
        pages[sc / f"{name}.rst"] = scenario_page(name)
    pages[sc / "index.rst"] = _index(
        "Scenarios",
        "The documents' experiments as named, runnable objects (``rotorlab list``; "
        ":mod:`rotorlab.scenarios`). One page per scenario, generated from the registry.",
        names,
    )
    ex = _fresh(out / "examples")
    stems = []
    for path in sorted(EXAMPLES.glob("*.py")):
        pages[ex / f"{path.stem}.md"] = example_page(path)
        stems.append(path.stem)
    pages[ex / "index.rst"] = _index(
        "Examples",
        "Plain-text notebooks in ``examples/`` (jupytext percent format: open them in "
        "Jupyter with jupytext, or run them as scripts). The test suite runs every one "
        "(``tests/test_examples.py``); this site shows their source, not their output.",
        stems,
    )
    for path, text in pages.items():
        path.write_text(text)
    return list(pages)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python tools/docs_pages.py OUT_DIR")
    for p in write_pages(Path(sys.argv[1])):
        print(p)
