"""Run every benchmark (``benchmarks/bench_*.py``) and write ``docs/performance.md``.

Each benchmark module defines ``TITLE`` and ``run() -> str`` (a markdown section with its tables, the peers it ran
side by side and the targets it checks). Run one alone with ``python benchmarks/bench_NAME.py``.

Usage: ``make bench`` (all) or ``python benchmarks/run_all.py NAME ...`` (only those sections are rewritten; the
others in ``docs/performance.md`` are kept as they were, each with the date and machine of its own run).
"""

from __future__ import annotations

import datetime as _dt
import importlib.util
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
ORDER = ("import", "foundation", "constrained", "grasp", "tendon", "hand", "control", "hierarchy", "report", "cli",
         "fuzz", "synthesis", "threads")


def _machine() -> str:
    import numpy as np

    try:
        import threadpoolctl  # type: ignore[import-not-found]

        blas = ", ".join(f"{i['internal_api']} {i.get('version')}" for i in threadpoolctl.threadpool_info())
    except ImportError:
        blas = "n/a"
    return (
        f"Python {platform.python_version()}, NumPy {np.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} cores; BLAS: {blas}; OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '-')}"
    )


def _load(name: str):  # type: ignore[no-untyped-def]
    path = HERE / f"bench_{name}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sections(text: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for name in ORDER:
        a, b = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
        if a in text and b in text:
            out[name] = text[text.index(a) : text.index(b) + len(b)]
    return out


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(HERE))
    sys.path.insert(0, str(ROOT / "src"))
    names = argv or [n for n in ORDER if (HERE / f"bench_{n}.py").exists()]
    out = ROOT / "docs" / "performance.md"
    sections = _sections(out.read_text(encoding="utf-8")) if out.exists() else {}
    for name in names:
        mod = _load(name)
        print(f"running {name} ...", flush=True)
        body = mod.run().strip()
        sections[name] = "\n".join(
            [
                f"<!-- bench:{name} -->",
                f"## {mod.TITLE}",
                "",
                f"Run on {_dt.date.today().isoformat()}: {_machine()}.",
                "",
                body,
                f"<!-- /bench:{name} -->",
            ]
        )
    parts = [
        "# Performance",
        "",
        "Written by `make bench` (`benchmarks/run_all.py`). Every number is a time or a ratio measured in one run "
        "on one machine, handdyn side by side with its peer (best of repeated loops, wall time). Regenerate after "
        "a change that touches a hot path.",
    ]
    parts += ["\n" + sections[n] for n in ORDER if n in sections]
    out.write_text("\n".join(parts) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
