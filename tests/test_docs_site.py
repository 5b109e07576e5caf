"""The documentation site (docs/, Sphinx): every name of every public ``__all__`` has an entry in the built
inventory, the API pages follow the book's order, the site loads nothing from the network, and the index opens in
headless Chromium without console errors with its equations rendered by the vendored MathJax (screenshot in
``$HANDDYN_SCREENSHOTS``, default ``reports/screenshots``).

``make test`` builds the site with warnings as errors (``make docs-strict``, the tutorials executed) and points
``HANDDYN_DOCS_SITE`` at it; without it this file builds the site itself with ``-W`` into a scratch folder, the
tutorials not executed (``HANDDYN_DOCS_NO_EXEC``), which takes about a minute. The subpackages are discovered
(``pkgutil``), so a new one is checked without editing this file."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import shutil
import subprocess
import sys
import tempfile
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import handdyn

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# The product layer (what ``handdyn demo`` runs, the command line) is not part of the library's API reference.
PRODUCT = {"handdyn.demos", "handdyn.cli", "handdyn.__main__"}
CHROMIUM = os.environ.get("HANDDYN_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SHOTS = Path(os.environ.get("HANDDYN_SCREENSHOTS", ROOT / "reports" / "screenshots"))
LOAD_MS = 120_000  # MathJax typesets the index in well under a second when idle; a loaded 2-core machine is slower


@pytest.fixture(scope="module")
def site() -> Iterator[tuple[Path, bool]]:
    """The built site's folder, and whether its tutorials were executed."""
    given = os.environ.get("HANDDYN_DOCS_SITE")
    if given:
        path = Path(given)
        assert (path / "objects.inv").is_file(), f"HANDDYN_DOCS_SITE={given} holds no built site (make docs)"
        yield path, True
        return
    scratch = Path(tempfile.mkdtemp(prefix="handdyn-site-"))
    env = {**os.environ, "HANDDYN_DOCS_NO_EXEC": "1", "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-W", "--keep-going", "-E", str(DOCS),
           str(scratch / "html"), "-d", str(scratch / "doctrees")]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"the site does not build with -W:\n{done.stdout[-4000:]}\n{done.stderr[-8000:]}"
    yield scratch / "html", False
    shutil.rmtree(scratch, ignore_errors=True)


def public_modules() -> list[types.ModuleType]:
    """handdyn and every public module below it that has an ``__all__`` (product layer excluded)."""
    out = [handdyn]
    for info in pkgutil.walk_packages(handdyn.__path__, "handdyn."):
        name = info.name
        if any(part.startswith("_") for part in name.split(".")) or any(
                name == p or name.startswith(p + ".") for p in PRODUCT):
            continue
        mod = importlib.import_module(name)
        if hasattr(mod, "__all__"):
            out.append(mod)
    return out


def _inventory(site_dir: Path) -> dict[str, dict[str, Any]]:
    from sphinx.util.inventory import InventoryFile

    with open(site_dir / "objects.inv", "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    return {kind: dict(entries) for kind, entries in inv.items()}


def _resolve(name: str) -> Any:
    parts = name.split(".")
    obj: Any = importlib.import_module(parts[0])
    for i, part in enumerate(parts[1:], 1):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            obj = importlib.import_module(".".join(parts[: i + 1]))
    return obj


def test_the_subpackages_are_found() -> None:
    names = {m.__name__ for m in public_modules()}
    # The book's parts (a lower bound: a new subpackage is found without editing this list).
    for sub in ("lie", "chains", "constrained", "constrained.symbolic", "grasp", "hand", "tendons", "control",
                "control.hierarchy", "mujoco", "systems", "report", "scene", "errors"):
        assert f"handdyn.{sub}" in names


def test_every_public_name_has_an_entry(site: tuple[Path, bool]) -> None:
    """Every name of every ``__all__`` has an entry: under its own module, or (a re-export: the top level,
    ``systems.grasps`` re-exported by ``systems``) under another documented name of the same object."""
    inv = _inventory(site[0])
    py = {name for kind, entries in inv.items() if kind.startswith("py:") for name in entries}
    by_last: dict[str, list[str]] = {}
    for name in py:
        by_last.setdefault(name.rsplit(".", 1)[-1], []).append(name)
    missing = []
    checked = 0
    for mod in public_modules():
        for name in mod.__all__:
            checked += 1
            full = f"{mod.__name__}.{name}"
            if full in py:
                continue
            obj = getattr(mod, name)
            same = [e for e in by_last.get(name, []) if (inspect.ismodule(obj) or inspect.isclass(obj) or callable(obj))
                    and not any(p.startswith("_") for p in e.split(".")) and _resolve(e) is obj]
            if not same:
                missing.append(full)
    assert checked > 300, checked  # the walk found the package's names
    assert not missing, f"public names without an entry on the site: {missing}"


def test_api_pages_in_the_book_order(site: tuple[Path, bool]) -> None:
    text = (site[0] / "api" / "index.html").read_text(encoding="utf-8")
    order = ["lie", "chains", "constrained", "grasp", "hand", "tendons", "control", "mujoco", "systems", "report",
             "scene", "errors"]
    positions = [text.find(f'href="{name}.html"') for name in order]
    assert all(p >= 0 for p in positions), dict(zip(order, positions))
    assert positions == sorted(positions), dict(zip(order, positions))
    grasp = (site[0] / "api" / "grasp.html").read_text(encoding="utf-8")
    assert 'id="handdyn.grasp.force_closure"' in grasp
    assert 'href="#handdyn.grasp.force_closure"' in grasp  # ForceClosureResult's cross-reference, resolved


def test_the_site_loads_nothing_from_the_network(site: tuple[Path, bool]) -> None:
    remote = re.compile(r"""<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)=["'](?:https?:)?//""", re.I)
    offenders = [str(p.relative_to(site[0])) for p in site[0].rglob("*.html") if remote.search(p.read_text("utf-8"))]
    assert not offenders, f"pages that load a network resource: {offenders}"
    assert (site[0] / "_static" / "mathjax" / "tex-chtml.js").is_file()


def test_tutorials_are_executed(site: tuple[Path, bool]) -> None:
    if not site[1]:
        pytest.skip("this build did not execute the tutorials (make test builds the site with them)")
    page = (site[0] / "tutorial_grasp.html").read_text(encoding="utf-8")
    assert page.count('class="handdyn-figure"') >= 4  # the grasp, the planar grasps, epsilon, the forces
    assert "handdyn-output" in page and "force-closure up to delta" in page
    tendons = (site[0] / "tutorial_tendons.html").read_text(encoding="utf-8")
    assert tendons.count('class="handdyn-figure"') >= 2 and "reverse tendon t3" in tendons


def _missing(what: str) -> None:
    msg = f"{what} (as root: apt-get install -y chromium; pip install -r requirements.txt)"
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        pytest.fail(f"CI: {msg}")
    pytest.skip(msg)


def _open_and_check(ctx: Any, page_name: str, shot: str, min_rendered: int, site_dir: Path) -> None:
    """Open a page from a file:// URL (network off), wait for MathJax, screenshot it, check it."""
    page = ctx.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
    page.goto((site_dir / page_name).resolve().as_uri(), wait_until="load", timeout=LOAD_MS)
    page.wait_for_function("window.MathJax !== undefined && MathJax.startup !== undefined "
                           "&& MathJax.startup.promise !== undefined", timeout=LOAD_MS, polling=200)
    page.evaluate("MathJax.startup.promise")
    rendered = page.evaluate("document.querySelectorAll('mjx-container').length")
    raw = page.evaluate("Array.from(document.querySelectorAll('.math')).filter("
                        "e => !e.querySelector('mjx-container')).length")
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / shot), full_page=False)
    page.close()
    assert not errors, f"{page_name}: {errors}"
    assert rendered >= min_rendered, f"{page_name}: {rendered} equations rendered by MathJax"
    assert raw == 0, f"{page_name}: {raw} equations left as TeX"


@pytest.mark.browser
@pytest.mark.slow
def test_index_in_chromium_renders_the_equations(site: tuple[Path, bool]) -> None:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed")
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        _missing(f"no browser at {CHROMIUM}")
    profile = tempfile.mkdtemp(prefix="handdyn-chromium-")
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, args=ARGS, headless=True,
                                                       viewport={"width": 1400, "height": 1000}, offline=True)
            try:
                _open_and_check(ctx, "index.html", "docs_index.png", 2, site[0])
                _open_and_check(ctx, "api/grasp.html", "docs_api_grasp.png", 20, site[0])
            finally:
                ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


BAD_PAGES = {
    "a broken cross-reference": ("See :func:`handdyn.no_such_function`.\n", "reference target not found"),
    "a docstring that does not parse": (".. automodule:: baddoc\n   :members:\n", "Undefined substitution"),
}


@pytest.mark.parametrize("case", list(BAD_PAGES))
def test_the_strict_build_fails_on(case: str, tmp_path: Path) -> None:
    """The site's configuration with -W (what ``make test`` runs) rejects the page: the checks have teeth."""
    page, message = BAD_PAGES[case]
    (tmp_path / "conf.py").write_text(
        f"import runpy\nsite = runpy.run_path({str(DOCS / 'conf.py')!r})\n"
        "globals().update({k: v for k, v in site.items() if not k.startswith('__')})\n"
        "handdyn_api_pages = False\nhanddyn_exec_pages = []\nhtml_static_path = []\nhtml_css_files = []\n",
        encoding="utf-8")
    (tmp_path / "baddoc.py").write_text('"""A module."""\n\n\ndef f():\n    """The bound |f| <= 1."""\n',
                                        encoding="utf-8")
    (tmp_path / "index.rst").write_text(f"Title\n=====\n\n{page}", encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    done = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-W", str(tmp_path),
                           str(tmp_path / "_build")], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode != 0, f"{case}: the -W build passed"
    assert message in done.stderr, done.stderr[-3000:]


def test_an_undocumented_public_name_is_reported() -> None:
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import handdyn_apigen
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    mod = types.ModuleType("handdyn_fake")
    mod.__all__ = ["documented", "undocumented", "LIMIT"]  # type: ignore[attr-defined]
    mod.documented = lambda: None  # type: ignore[attr-defined]
    mod.documented.__doc__ = "Has a docstring."
    mod.undocumented = lambda: None  # type: ignore[attr-defined]
    mod.LIMIT = 3  # type: ignore[attr-defined]
    pages = handdyn_apigen._Pages()
    text = pages.section(mod, "=")
    assert ".. autofunction:: documented" in text and ".. py:data:: LIMIT" in text
    assert pages.problems == ["undocumented public name handdyn_fake.undocumented",
                              "undocumented public name handdyn_fake.LIMIT (add a #: comment above its assignment)"]
