"""The documentation's code runs: every ```python block of the README and of docs/tutorial_*.md, in order, in one
namespace per page."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = [DOCS.parent / "README.md", DOCS / "getting_started.md", *sorted(DOCS.glob("tutorial_*.md"))]


def code_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_tutorial_code_runs(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)  # figures a page saves go to a scratch folder
    namespace: dict[str, object] = {"__name__": f"tutorial_{page.stem}"}
    blocks = code_blocks(page.read_text(encoding="utf-8"))
    assert blocks, f"{page.name} has no python code"
    for i, block in enumerate(blocks):
        try:
            exec(compile(block, f"{page.name}[block {i + 1}]", "exec"), namespace)
        except Exception as exc:  # pragma: no cover - the message names the block
            raise AssertionError(f"{page.name}, code block {i + 1} fails: {exc!r}\n{block}") from exc


ALL_PAGES = [DOCS.parent / "README.md", DOCS.parent / "CONTRIBUTING.md", *sorted(DOCS.glob("*.md"))]


@pytest.mark.parametrize("page", ALL_PAGES, ids=[p.name for p in ALL_PAGES])
def test_every_name_the_docs_mention_exists(page: Path) -> None:
    """Every ``hd.a.b`` and ``handdyn.a.b`` a page names resolves (the names follow the package's layout)."""
    import importlib

    import handdyn

    text = page.read_text(encoding="utf-8")
    missing = []
    for ref in sorted(set(re.findall(r"\b(?:hd|handdyn)((?:\.[A-Za-z_][A-Za-z_0-9]*)+)", text))):
        obj: object = handdyn
        path = "handdyn"
        for part in ref.strip(".").split("."):
            path += "." + part
            if hasattr(obj, part):
                obj = getattr(obj, part)
                continue
            try:  # a module not imported yet (handdyn.constrained.symbolic, a private module named on purpose)
                obj = importlib.import_module(path)
            except ImportError:
                if isinstance(obj, type) or (not hasattr(obj, "__path__") and not hasattr(obj, "__file__")):
                    break  # an attribute of an object (``hd.Contact.g_oc``): the object exists, enough here
                missing.append(f"hd{ref}")
                break
    assert not missing, f"{page.name} names what does not exist: {missing}"
