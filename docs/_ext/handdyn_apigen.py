"""Writes the API reference pages (``docs/api/*.rst``, generated, not in git) from the package's ``__all__``.

One page per public subpackage of :mod:`handdyn`, in the book's order (``BOOK_ORDER``; a subpackage that is not in
the list is found by :func:`pkgutil.iter_modules` and appended, so a new one is never missing). A page documents
the subpackage's module docstring and every name of its ``__all__`` (classes with their public documented members,
functions, constants); a nested public module (``constrained.symbolic``, ``control.hierarchy``, ``systems.grasps``)
gets a section of its page, whose names already documented are linked rather than repeated. The top level's
re-exports get alias entries (``handdyn.adjoint``) that point to their subpackage's entry, so ``handdyn.X`` resolves
as a cross-reference too.

A public name without a docstring (a class, a function, or a constant with no ``#:`` comment or docstring after
its assignment) is a warning, so an undocumented name fails the ``-W`` build.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import types
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging

logger = logging.getLogger(__name__)

PACKAGE = "handdyn"
#: The subpackages in the order of the book (MLS ch. 2 to 6), then the layers above; ``errors`` last.
BOOK_ORDER = ["lie", "chains", "constrained", "grasp", "shapes", "hand", "tendons", "control", "mujoco", "systems",
              "synthesis", "report", "scene", "errors"]
#: The product layer (what ``handdyn demo`` runs, the command line): not part of the library's API.
PRODUCT = {"demos", "cli", "__main__"}
OUT = "api"


def public_subpackages() -> list[str]:
    """Names of the public subpackages (and public top-level modules) of handdyn, in the book's order."""
    pkg = importlib.import_module(PACKAGE)
    found = [m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_") and m.name not in PRODUCT]
    known = [n for n in BOOK_ORDER if n in found]
    return known + sorted(set(found) - set(known))


def _nested(mod: types.ModuleType) -> list[types.ModuleType]:
    """The public modules below ``mod`` that have an ``__all__``, depth first."""
    out: list[types.ModuleType] = []
    for info in pkgutil.iter_modules(getattr(mod, "__path__", [])):
        if info.name.startswith("_"):
            continue
        sub = importlib.import_module(f"{mod.__name__}.{info.name}")
        if hasattr(sub, "__all__"):
            out.append(sub)
        out.extend(_nested(sub))
    return out


def _kind(obj: Any) -> str:
    if inspect.ismodule(obj):
        return "module"
    if inspect.isclass(obj):
        return "class"
    if callable(obj) and not isinstance(obj, types.UnionType):
        return "function"
    return "data"


def _attr_doc(mod: types.ModuleType, name: str) -> list[str] | None:
    """The ``#:`` comment or docstring of a module-level assignment, looked up in ``mod`` and its private modules."""
    prefix = mod.__name__
    import sys

    names = [prefix] + sorted(m for m in sys.modules if m.startswith(prefix + "."))
    for modname in names:
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:
            continue
        if ("", name) in docs:
            return [line for line in docs[("", name)] if line is not None]
    return None


def _value(obj: Any) -> str:
    if isinstance(obj, types.UnionType):
        return " | ".join(a.__name__ for a in obj.__args__)
    text = " ".join(repr(obj).split())
    return text if len(text) <= 100 else text[:97] + "..."


def _underline(title: str, char: str) -> str:
    return f"{title}\n{char * len(title)}\n"


class _Pages:
    def __init__(self) -> None:
        self.canonical: dict[int, tuple[str, str]] = {}  # id(object) -> (documented name, kind) for classes/functions
        self.problems: list[str] = []

    def section(self, mod: types.ModuleType, char: str) -> str:
        lines = [_underline(f"``{mod.__name__}``", char), f".. automodule:: {mod.__name__}", "   :no-members:", "",
                 f".. currentmodule:: {mod.__name__}", ""]
        groups: dict[str, list[str]] = {"class": [], "function": [], "data": []}
        linked: list[str] = []
        for name in mod.__all__:
            obj = getattr(mod, name)
            kind = _kind(obj)
            if kind == "module":
                continue  # its own section or page
            if kind != "data" and id(obj) in self.canonical:
                full, k = self.canonical[id(obj)]
                linked.append(f":{'class' if k == 'class' else 'func'}:`~{full}`")
                continue
            full = f"{mod.__name__}.{name}"
            if kind == "data":
                doc = _attr_doc(mod, name)
                if not doc or not "".join(doc).strip():
                    self.problems.append(f"undocumented public name {full} (add a #: comment above its assignment)")
                    doc = []
                block = [f".. py:data:: {name}", f"   :value: {_value(obj)}", ""] + [f"   {line}" for line in doc]
            else:
                if not (inspect.getdoc(obj) or "").strip():
                    self.problems.append(f"undocumented public name {full}")
                self.canonical[id(obj)] = (full, kind)
                if kind == "class":
                    block = [f".. autoclass:: {name}", "   :members:"]
                    if obj.__bases__ != (object,):  # an exception's place in the hierarchy, a law's base class
                        block.append("   :show-inheritance:")
                else:
                    block = [f".. autofunction:: {name}"]
            groups[kind].extend([*block, ""])
        if linked:
            lines += ["Documented above and re-exported here: " + ", ".join(linked) + ".", ""]
        titles = {"class": "Classes", "function": "Functions", "data": "Constants"}
        for kind, block in groups.items():
            if block:
                lines += [f".. rubric:: {titles[kind]}", "", *block]
        return "\n".join(lines) + "\n"

    def page(self, name: str) -> str:
        mod = importlib.import_module(f"{PACKAGE}.{name}")
        text = self.section(mod, "=")
        for sub in _nested(mod):
            text += "\n" + self.section(sub, "-")
        return text

    def top_level(self) -> str:
        pkg = importlib.import_module(PACKAGE)
        lines = [_underline("The top level: ``handdyn``", "="), f".. automodule:: {PACKAGE}", "   :no-members:", "",
                 f".. currentmodule:: {PACKAGE}", "",
                 "The names ``import handdyn as hd`` gives, each an alias of its subpackage's entry.", ""]
        modules = []
        for name in pkg.__all__:
            obj = getattr(pkg, name)
            kind = _kind(obj)
            if kind == "module":
                modules.append(f":mod:`{obj.__name__}`")
                continue
            if id(obj) not in self.canonical:
                self.problems.append(f"handdyn.{name} is re-exported from no documented subpackage")
                continue
            full, k = self.canonical[id(obj)]
            directive, role = ("class", "class") if k == "class" else ("function", "func")
            summary = (inspect.getdoc(obj) or "").strip().split("\n\n")[0].replace("\n", " ")
            lines += [f".. py:{directive}:: {name}", "   :no-contents-entry:", "",
                      f"   Alias of :{role}:`{full}`." + (f" *{_plain(summary)}*" if summary else ""), ""]
        lines += ["Subpackages: " + ", ".join(modules) + ".", ""]
        return "\n".join(lines) + "\n"


def _plain(text: str) -> str:
    """A summary line without reST markup (it is shown out of its module's context)."""
    import re

    text = re.sub(r":[a-z:]+:`~?([^`<]*?)(?:\s*<[^>]*>)?`", r"\1", text)
    text = re.sub(r"`+([^`]*)`+", r"\1", text)
    text = re.sub(r"\\\(|\\\)|\\\[|\\\]", "", text)
    return text.replace("*", "").replace("\\", "\\\\")


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text(encoding="utf-8") != text:  # unchanged pages keep the incremental build
        path.write_text(text, encoding="utf-8")


def generate(app: Sphinx) -> None:
    if not app.config.handdyn_api_pages:
        return
    out = Path(app.srcdir) / OUT
    out.mkdir(exist_ok=True)
    pages = _Pages()
    names = public_subpackages()
    texts = {name: pages.page(name) for name in names}
    texts["handdyn"] = pages.top_level()
    for name, text in texts.items():
        _write(out / f"{name}.rst", text)
    for stale in set(out.glob("*.rst")) - {out / f"{n}.rst" for n in [*texts, "index"]}:
        stale.unlink()
    toc = "\n".join(f"   {n}" for n in ["handdyn", *names])
    _write(out / "index.rst", _underline("API reference", "=") + "\nOne page per subpackage, in the book's order "
           "(MLS ch. 2 to 6, then the MuJoCo plant, the ready-made systems, reports and scenes).\n\n"
           f".. toctree::\n   :maxdepth: 1\n\n{toc}\n")
    for problem in pages.problems:
        logger.warning(problem, type="handdyn", subtype="api")


def resolve_short_names(app: Sphinx, env: Any, node: Any, contnode: Any) -> Any:
    """Resolve a Python reference that names a documented handdyn object by a shorter path.

    Docstrings write ``handdyn.place_chain`` or ``hd.symbolic.numeric_system`` (the name a reader types), or a
    bare ``planar_pendulum`` from a module that re-exports it; the entry is ``handdyn.chains.place_chain``. The
    reference resolves when exactly one documented entry ends with the name (after ``handdyn.``/``hd.``); an
    unknown or ambiguous name stays unresolved, and so fails the ``-W`` build.
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip(".~")
    for prefix in ("handdyn.", "hd."):
        if target.startswith(prefix):
            target = target[len(prefix):]
    domain = env.get_domain("py")
    names = [n for n in domain.objects if (n == f"{PACKAGE}.{target}" or n.endswith("." + target))
             and not any(part.startswith("_") for part in n.split("."))]  # not autodoc's private canonical names
    deep = [n for n in names if n.count(".") > 1]  # the subpackages' entries, not the top-level aliases
    names = deep if len(deep) == 1 else names
    if len(names) != 1:
        return None
    from sphinx.util.nodes import make_refnode

    entry = domain.objects[names[0]]
    return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, names[0])


def public_bases(app: Sphinx, name: str, obj: Any, options: Any, bases: list[Any]) -> None:
    """Show a class's public bases: a private base (``_NodeLaw``) is replaced by its own bases."""
    i = 0
    while i < len(bases):
        if getattr(bases[i], "__name__", "").startswith("_"):
            bases[i:i + 1] = list(bases[i].__bases__)
        else:
            i += 1


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_config_value("handdyn_api_pages", True, "env", bool)
    app.connect("builder-inited", generate)
    app.connect("missing-reference", resolve_short_names)
    app.connect("autodoc-process-bases", public_bases)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
