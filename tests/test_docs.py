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
