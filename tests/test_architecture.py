"""The package's layout rules (issue 10), checked on the source tree itself.

- Layers: a subpackage imports only from lower ones (deferred imports inside functions included), in the book's
  order ``lie < chains < constrained < grasp < shapes < hand < tendons < control < mujoco < systems < report <
  demos, cli``; the foundation (``errors``, ``_validation``, ``_compiled``) imports no subpackage.
- No private name crosses a subpackage: outside ``handdyn.X``, code imports only the public namespace of ``X``
  (no ``handdyn.X._module``, no ``_name``). The foundation modules are the exception, by design.
- ``__all__`` everywhere, and each namespace shows what its ``__all__`` says (no stray ``np`` in ``dir()``).
- Files a reader can hold (600 lines) and functions a reader can follow (80 lines of body, the docstring not
  counted), except compiled kernels whose docstring says their length is their algorithm.
- ``import handdyn`` is light: no SymPy, MuJoCo or ``scipy.integrate``, and under a second warm.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import handdyn

SRC = Path(handdyn.__file__).resolve().parent
LAYERS = ("lie", "chains", "constrained", "grasp", "shapes", "hand", "tendons", "control", "mujoco", "systems",
          "synthesis", "report", "scene")
TOP = ("demos", "cli", "__main__")  # the product layer: may import every subpackage
FOUNDATION = ("errors", "_validation", "_compiled")
MAX_FILE_LINES = 600
MAX_BODY_LINES = 80
KERNEL_MARK = "length is its algorithm"


def _modules() -> list[tuple[str, Path]]:
    out = []
    for p in sorted(SRC.rglob("*.py")):
        parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out.append((".".join(parts), p))
    return out


def _unit(mod: str) -> str:
    """The layer unit of a dotted module under handdyn: ``handdyn.grasp._map`` -> ``grasp``."""
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else ""


def _imports(mod: str, path: Path) -> list[tuple[str, int]]:
    """Every handdyn module or name imported by a module (top level and inside functions), fully dotted."""
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name.startswith("handdyn")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("handdyn"):
                out += [(f"{target}.{a.name}", node.lineno) for a in node.names]
    return out


MODULES = _modules()


def test_layers_import_only_downwards() -> None:
    order = {name: i for i, name in enumerate(LAYERS)}
    bad = []
    for mod, path in MODULES:
        src = _unit(mod)
        for target, line in _imports(mod, path):
            dst = _unit(target)
            if dst in ("", src) or dst in FOUNDATION:
                continue
            if src in FOUNDATION:
                bad.append(f"{mod}:{line} (foundation) imports {target}")
            elif src in TOP or src == "":
                continue
            elif dst in TOP or order[dst] > order[src]:
                bad.append(f"{mod}:{line} ({src}) imports the higher {target}")
    assert not bad, "\n".join(bad)


def test_no_private_name_crosses_a_subpackage() -> None:
    bad = []
    for mod, path in MODULES:
        for target, line in _imports(mod, path):
            parts = target.split(".")
            if _unit(target) in ("", _unit(mod)) or parts[1] in FOUNDATION:
                continue
            if any(p.startswith("_") for p in parts[2:]):
                bad.append(f"{mod}:{line} imports {target}")
    assert not bad, "\n".join(bad)


def _public_modules() -> list[str]:
    return [m for m, _ in MODULES if not any(p.startswith("_") for p in m.split(".")[1:])]


@pytest.mark.parametrize("name", [m for m in _public_modules() if m.split(".")[-1] not in TOP])
def test_every_public_module_has_all_and_shows_only_it(name: str) -> None:
    mod = importlib.import_module(name)
    assert hasattr(mod, "__all__"), f"{name} has no __all__"
    names = list(mod.__all__)
    assert len(names) == len(set(names)), f"{name}.__all__ has duplicates"
    missing = [n for n in names if not hasattr(mod, n)]
    assert not missing, f"{name}.__all__ names what it does not define: {missing}"
    stray = {"np", "sp", "math", "random", "annotations", "dataclass", "ArrayLike", "FloatArray", "Any"}
    shown = set(dir(mod)) & stray
    assert not shown, f"dir({name}) shows helpers that are not its API: {sorted(shown)}"


def test_symbolic_namespace_is_clean() -> None:
    import handdyn.constrained.symbolic as hs

    assert hd_symbolic() is hs
    shown = {n for n in dir(hs) if not n.startswith("_")}
    assert shown <= set(hs.__all__) | {m.name for m in pkgutil.iter_modules(hs.__path__)}, shown - set(hs.__all__)


def hd_symbolic() -> object:
    return handdyn.symbolic


def test_top_level_is_curated() -> None:
    """About a hundred names: what the README's tour and the tutorials use, plus the subpackages."""
    subpackages = {n for n in handdyn.__all__ if n in LAYERS or n in ("errors", "symbolic")}
    names = set(handdyn.__all__) - subpackages
    assert 60 <= len(names) <= 110, len(names)
    for n in LAYERS:
        assert n in handdyn.__all__


def test_files_a_reader_can_hold() -> None:
    long = [f"{p.relative_to(SRC)}: {n} lines" for _, p in MODULES if (n := p.read_text().count("\n")) > MAX_FILE_LINES]
    assert not long, "\n".join(long)


def test_functions_a_reader_can_follow() -> None:
    long = []
    for _, path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            body, doc = node.body, ast.get_docstring(node) or ""
            if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant):
                body = body[1:]
            if not body:
                continue
            n = body[-1].end_lineno - body[0].lineno + 1  # type: ignore[operator]
            if n > MAX_BODY_LINES and KERNEL_MARK not in " ".join(doc.split()):
                long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name}: {n} lines")
    assert not long, "\n".join(long)


def test_import_is_light() -> None:
    """``import handdyn`` loads none of the heavy engines (they load on first use). Its time (issue 10: under 1 s warm)
    is a benchmark, benchmarks/bench_import.py, side by side with NumPy and Numba: a timed test would fail on a loaded
    machine and pass on a fast one without saying which."""
    code = "import sys; import handdyn; print([m for m in ('sympy', 'mujoco', 'scipy.integrate') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["[]"], f"import handdyn imports {out}"
