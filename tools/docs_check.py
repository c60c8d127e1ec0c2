"""Check the built API reference site (``make docs-check``): links, pages, headings.

Usage::

    python tools/docs_check.py [HTML_DIR] [--python-only]

``HTML_DIR`` defaults to ``docs/_build/html`` (what ``make docs`` writes). Three checks,
each failing with the page and what is wrong:

1. Links (Python, every HTML file): every internal ``href``/``src`` resolves to a file
   of the site, and its ``#fragment``, if any, to an ``id`` (or ``name``) on that page.
   External links (a scheme such as ``https:``, or ``mailto:``) are not followed.
2. Members (Python, every API page): ``api/<package>.html`` documents every name in
   ``rotorlab.<package>.__all__`` (an element with ``id="rotorlab.<package>.<name>"``).
3. Browser (headless Chromium, Debian's ``chromium``): the index and one API page
   (``api/linear.html``) load from ``file://``, and their rendered DOM
   (``--dump-dom``) has the expected title and headings; a screenshot of each
   (``--screenshot``) is a non-blank PNG. With ``--python-only`` (no browser on the
   machine) the same heading checks run on the HTML files as written.

Exit status 0 when every check passes, 1 otherwise (the failures are printed).
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_HTML = ROOT / "docs" / "_build" / "html"

#: The API pages (one per package) and the pages the browser check opens.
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
#: What the index must show: its title, and the toctree entries (the page titles).
INDEX_H1 = "rotorlab"
INDEX_ENTRIES = (
    "rotorlab conventions",
    "Reference documents",
    "Examples",
    "API reference",
    "Scenarios",
)
API_PAGE = "linear"
BROWSER_TIMEOUT_S = 60.0


class _Page(HTMLParser):
    """The ids, links, toctree link texts and main-content headings of one HTML page
    (the sidebar's are not the page's)."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[tuple[str, str]] = []  # (attribute, value)
        self.headings: list[tuple[str, str]] = []  # (tag, text)
        self.toc_texts: list[str] = []
        self.title = ""
        self._open: list[tuple[str, list[str]]] = []  # headings / title being read
        self._in_toc = 0
        self._main = 0  # depth inside the page's main content (role="main")
        self._link_text: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v for k, v in attrs if v is not None}
        for key in ("id", "name"):
            if key in a and tag != "meta":
                self.ids.add(a[key])
        for key in ("href", "src"):
            if key in a:
                self.links.append((key, a[key]))
        if tag == "div" and (self._main or a.get("role") == "main"):
            self._main += 1
        if tag == "title" or (tag in ("h1", "h2", "h3") and self._main):
            self._open.append((tag, []))
        if tag == "div" and "toctree-wrapper" in a.get("class", ""):
            self._in_toc = 1
        elif tag == "div" and self._in_toc:
            self._in_toc += 1
        if tag == "a" and self._in_toc:
            self._link_text = []

    def handle_endtag(self, tag: str) -> None:
        if self._open and self._open[-1][0] == tag:
            t, parts = self._open.pop()
            text = "".join(parts).replace("¶", "").strip()
            if t == "title":
                self.title = text
            else:
                self.headings.append((t, text))
        if tag == "div" and self._in_toc:
            self._in_toc -= 1
        if tag == "div" and self._main:
            self._main -= 1
        if tag == "a" and self._link_text is not None:
            self.toc_texts.append("".join(self._link_text).strip())
            self._link_text = None

    def handle_data(self, data: str) -> None:
        for _t, parts in self._open:
            parts.append(data)
        if self._link_text is not None:
            self._link_text.append(data)


def parse(html: str) -> _Page:
    """Parse one page's HTML."""
    p = _Page()
    p.feed(html)
    p.close()
    return p


def check_links(html_dir: Path) -> tuple[list[str], int, int]:
    """``(failures, pages, links checked)`` for every internal link of the site."""
    pages = sorted(html_dir.rglob("*.html"))
    parsed = {p.resolve(): parse(p.read_text(encoding="utf-8")) for p in pages}
    failures: list[str] = []
    n_links = 0
    for path, page in parsed.items():
        for attr, value in page.links:
            url = urlsplit(value)
            if url.scheme or url.netloc or value.startswith(("mailto:", "javascript:")):
                continue
            n_links += 1
            rel = path.relative_to(html_dir.resolve())
            target = (path.parent / unquote(url.path)).resolve() if url.path else path
            if target.is_dir():
                target = target / "index.html"
            if not target.is_file():
                failures.append(f"{rel}: {attr}={value!r} points to a missing file")
                continue
            if html_dir.resolve() not in target.parents:
                failures.append(f"{rel}: {attr}={value!r} leaves the site")
                continue
            frag = unquote(url.fragment)
            if frag and target.suffix == ".html":
                tpage = parsed.get(target)
                if tpage is None:
                    tpage = parse(target.read_text(encoding="utf-8"))
                if frag not in tpage.ids:
                    failures.append(f"{rel}: {attr}={value!r}: no id {frag!r} on that page")
    return failures, len(pages), n_links


def check_members(html_dir: Path) -> list[str]:
    """Every API page documents every name in its package's ``__all__``."""
    sys.path.insert(0, str(ROOT / "src"))  # this checkout's sources, as docs/conf.py
    failures = []
    for pkg in PACKAGES:
        page_path = html_dir / "api" / f"{pkg}.html"
        if not page_path.is_file():
            failures.append(f"api/{pkg}.html is missing")
            continue
        ids = parse(page_path.read_text(encoding="utf-8")).ids
        module = importlib.import_module(f"rotorlab.{pkg}")
        missing = [n for n in module.__all__ if f"rotorlab.{pkg}.{n}" not in ids]
        if missing:
            failures.append(f"api/{pkg}.html does not document: {', '.join(missing)}")
    return failures


def check_headings(name: str, html: str) -> list[str]:
    """The expected title and headings of page ``name`` ("index" or an API package)."""
    page = parse(html)
    h1 = [text for tag, text in page.headings if tag == "h1"]
    failures = []
    if name == "index":
        if h1 != [INDEX_H1]:
            failures.append(f"index: h1 headings {h1}, expected [{INDEX_H1!r}]")
        missing = [e for e in INDEX_ENTRIES if e not in page.toc_texts]
        if missing:
            failures.append(f"index: the contents lack {missing} (has {page.toc_texts})")
    else:
        want = f"rotorlab.{name}"
        if h1 != [want]:
            failures.append(f"api/{name}: h1 headings {h1}, expected [{want!r}]")
        module = importlib.import_module(want)
        summary = (module.__doc__ or "").strip().split("\n")[0][:40]
        if summary and summary.split(":")[0] not in html:
            failures.append(f"api/{name}: the package summary {summary!r} is not shown")
    if "rotorlab" not in page.title:
        failures.append(f"{name}: page title {page.title!r} does not name rotorlab")
    return failures


def _chromium() -> str | None:
    for exe in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(exe)
        if path:
            return path
    return None


def _browser(exe: str, url: str, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",  # root in a container: the sandbox cannot start
        "--disable-gpu",
        "--no-first-run",
        "--disable-extensions",
        f"--user-data-dir={cwd / 'profile'}",
        *args,
        url,
    ]
    return subprocess.run(
        cmd, capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S, cwd=cwd, check=False
    )


def _blank_png(path: Path) -> str | None:
    """Why the screenshot at ``path`` is unusable, or None when it shows something."""
    if not path.is_file() or path.stat().st_size == 0:
        return "no screenshot written"
    if path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
        return "the screenshot is not a PNG"
    import matplotlib.image
    import numpy as np

    img = matplotlib.image.imread(path)
    if float(np.ptp(img[..., :3])) == 0.0:
        return "the screenshot is blank (one colour)"
    return None


def check_browser(html_dir: Path, exe: str) -> list[str]:
    """Load the index and one API page in headless Chromium; check DOM and screenshot."""
    failures = []
    with tempfile.TemporaryDirectory(prefix="rotorlab-docs-check-") as tmp:
        tmpdir = Path(tmp)
        for name, rel in (("index", "index.html"), (API_PAGE, f"api/{API_PAGE}.html")):
            url = (html_dir / rel).resolve().as_uri()
            dom = _browser(exe, url, "--dump-dom", cwd=tmpdir)
            if dom.returncode != 0 or "<html" not in dom.stdout:
                failures.append(
                    f"{rel}: chromium --dump-dom failed (exit {dom.returncode}): "
                    f"{dom.stderr.strip()[-300:]}"
                )
                continue
            failures += [f"{f} (in Chromium)" for f in check_headings(name, dom.stdout)]
            shot = tmpdir / f"{name}.png"
            _browser(exe, url, f"--screenshot={shot}", "--window-size=1280,900", cwd=tmpdir)
            why = _blank_png(shot)
            if why:
                failures.append(f"{rel}: {why}")
    return failures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("html_dir", nargs="?", type=Path, default=DEFAULT_HTML)
    ap.add_argument(
        "--python-only",
        action="store_true",
        help="no browser: check the headings on the HTML files as written",
    )
    args = ap.parse_args(argv)
    html_dir: Path = args.html_dir
    if not (html_dir / "index.html").is_file():
        print(f"docs-check: no {html_dir / 'index.html'}; build the site first (make docs).")
        return 1
    failures, n_pages, n_links = check_links(html_dir)
    print(f"links: {n_pages} pages, {n_links} internal links checked")
    failures += check_members(html_dir)
    if args.python_only:
        for name, rel in (("index", "index.html"), (API_PAGE, f"api/{API_PAGE}.html")):
            failures += check_headings(name, (html_dir / rel).read_text(encoding="utf-8"))
        print("headings: checked on the HTML files (--python-only, no browser)")
    else:
        exe = _chromium()
        if exe is None:
            print(
                "docs-check: no chromium on PATH (Debian: apt-get install chromium); "
                "rerun with --python-only to check the headings without a browser."
            )
            return 1
        failures += check_browser(html_dir, exe)
        print(f"browser: index.html and api/{API_PAGE}.html loaded in {os.path.basename(exe)}")
    for f in failures:
        print(f"FAIL {f}")
    print("docs-check: " + (f"{len(failures)} failure(s)" if failures else "ok"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
