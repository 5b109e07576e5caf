"""Runs the ```python blocks of the tutorial pages at build time and shows what they print and plot.

The pages are the markdown files tests/test_docs.py runs (``handdyn_exec_pages``, patterns of document names). Their
``python`` blocks run in order in one namespace per page, in a scratch working directory; after each block:

- what it printed replaces the page's written output (an indented block right after the code), or is inserted
  when the page shows none, so the numbers on the site are the library's current output;
- every matplotlib figure it left open is drawn below it (PNG, embedded in the page) and closed.

A block that raises is a warning naming the page and the block (so the ``-W`` build fails), and the rest of the
page is not run.
"""

from __future__ import annotations

import base64
import contextlib
import io
import os
import tempfile
import time
import traceback
from fnmatch import fnmatch
from typing import Any

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.transforms import SphinxTransform
from sphinx.util import logging

logger = logging.getLogger(__name__)


def _is_output(node: nodes.Node | None) -> bool:
    """A written output: an indented (language-less) literal block."""
    return isinstance(node, nodes.literal_block) and node.get("language") in (None, "", "none", "default", "text")


def _figures() -> list[nodes.Node]:
    import matplotlib.pyplot as plt

    out: list[nodes.Node] = []
    for num in plt.get_fignums():
        fig = plt.figure(num)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        uri = "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")
        out.append(nodes.image(uri=uri, alt=f"figure {num}", classes=["handdyn-figure"], candidates={"?": uri}))
    return out


class ExecutePython(SphinxTransform):
    default_priority = 500

    def apply(self, **kwargs: Any) -> None:
        docname = self.env.docname
        if not any(fnmatch(docname, p) for p in self.config.handdyn_exec_pages):
            return
        import matplotlib

        matplotlib.use("Agg")
        blocks = [n for n in self.document.findall(nodes.literal_block) if n.get("language") == "python"]
        namespace: dict[str, Any] = {"__name__": f"tutorial_{docname}"}
        start = time.perf_counter()
        cwd = os.getcwd()
        with tempfile.TemporaryDirectory(prefix="handdyn-docs-") as scratch:
            os.chdir(scratch)  # files a page writes go to a scratch folder
            try:
                for i, block in enumerate(blocks, 1):
                    if not self._run(docname, i, block, namespace):
                        break
            finally:
                os.chdir(cwd)
        logger.info(f"handdyn_exec: {docname}: {len(blocks)} blocks in {time.perf_counter() - start:.1f} s")

    def _run(self, docname: str, i: int, block: nodes.literal_block, namespace: dict[str, Any]) -> bool:
        stdout = io.StringIO()
        try:
            with contextlib.redirect_stdout(stdout):
                exec(compile(block.astext(), f"{docname}[block {i}]", "exec"), namespace)
        except Exception:
            logger.warning(f"code block {i} of {docname} fails:\n{traceback.format_exc(limit=-3)}",
                           location=block, type="handdyn", subtype="exec")
            return False
        new: list[nodes.Node] = []
        text = stdout.getvalue().rstrip("\n")
        if text:
            out = nodes.literal_block(text, text, language="none")
            new.append(nodes.container("", out, classes=["handdyn-output"]))
        new.extend(_figures())
        parent = block.parent
        index = parent.index(block)
        following = parent[index + 1] if index + 1 < len(parent) else None
        if text and _is_output(following):
            parent.remove(following)
        for k, node in enumerate(new, 1):
            parent.insert(index + k, node)
        return True


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_config_value("handdyn_exec_pages", [], "env", list)
    app.add_transform(ExecutePython)
    return {"parallel_read_safe": False, "parallel_write_safe": True}
