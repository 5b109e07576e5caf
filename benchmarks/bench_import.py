"""`import handdyn` (issue 10: under 1 s warm), side by side with the imports it cannot avoid: NumPy and Numba (the
compiled kernels' decorators). Each import runs in a fresh interpreter; the best of 7 warm runs (bytecode cached) of
the importing process's CPU time and wall time. What `import handdyn` must not load (SymPy, MuJoCo, scipy.integrate)
is a property checked by tests/test_architecture.py; its time is measured here, not in a timed test.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import table

SRC = Path(__file__).resolve().parents[1] / "src"

TITLE = "Import: `import handdyn` against NumPy and Numba (issue 10)"
CODE = ("import sys, time; sys.path.insert(0, {src!r}); t = time.process_time(); w = time.perf_counter(); "
        "import {mod}; print(time.process_time() - t, time.perf_counter() - w)")


def _best(mod: str, repeats: int = 7) -> tuple[float, float]:
    cpu, wall = [], []
    for _ in range(repeats + 1):  # the first run may compile bytecode: dropped
        out = subprocess.run([sys.executable, "-c", CODE.format(src=str(SRC), mod=mod)], capture_output=True,
                             text=True, check=True).stdout.split()
        cpu.append(float(out[0]))
        wall.append(float(out[1]))
    return min(cpu[1:]), min(wall[1:])


def run() -> str:
    rows, res = [], {}
    for mod in ("numpy", "numba", "handdyn"):
        res[mod] = _best(mod)
        rows.append([f"`import {mod}`", f"{res[mod][0]:.3f} s", f"{res[mod][1]:.3f} s"])
    cpu, wall = res["handdyn"]
    own = cpu - res["numba"][0]
    ok = wall < 1.0
    return (table(["import (fresh interpreter, best of 7 warm)", "CPU", "wall"], rows)
            + f"\n\nTarget `import handdyn` < 1 s warm (wall): {'met' if ok else 'NOT met'} ({wall:.2f} s). "
              f"Numba (which imports NumPy) is {res['numba'][0]:.2f} s of it; handdyn's own modules (the eagerly "
              f"imported subpackages lie … systems, their dataclasses and the kernels' decorators; scene, report, "
              f"symbolic and synthesis load on first use) are the other {own:.2f} s of CPU.\n")


if __name__ == "__main__":
    print(run())
