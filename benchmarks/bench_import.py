"""`import handdyn` (issue 10: under 1 s warm), side by side with NumPy (which it cannot avoid) and Numba (which it
no longer imports: the kernels are recorded at import and compiled, or loaded from Numba's cache, on the first kernel
call; the last row is that first call). Each runs in a fresh interpreter; the best of 7 warm runs (bytecode cached) of
the process's CPU time and wall time. What `import handdyn` must not load (SymPy, MuJoCo, scipy.integrate)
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
        "{mod}; print(time.process_time() - t, time.perf_counter() - w)")
#: The first kernel call after `import handdyn`: Numba's import, the dispatchers, one cached kernel's load.
FIRST_CALL = "import handdyn as hd; hd.forward_kinematics(hd.chains.planar_chain([1.0], [1.0]), [0.3])"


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
        res[mod] = _best(f"import {mod}")
        rows.append([f"`import {mod}`", f"{res[mod][0]:.3f} s", f"{res[mod][1]:.3f} s"])
    first = _best(FIRST_CALL)
    rows.append(["`import handdyn` + the first kernel call (Numba imported, one cached kernel loaded)",
                 f"{first[0]:.3f} s", f"{first[1]:.3f} s"])
    cpu, wall = res["handdyn"]
    own = cpu - res["numpy"][0]
    ok = wall < 1.0
    return (table(["import (fresh interpreter, best of 7 warm)", "CPU", "wall"], rows)
            + f"\n\nTarget `import handdyn` < 1 s warm (wall): {'met' if ok else 'NOT met'} ({wall:.2f} s). "
              f"NumPy is {res['numpy'][0]:.2f} s of it; handdyn's own modules (the eagerly imported subpackages "
              f"lie … systems, their dataclasses, the kernels recorded but not compiled; scene, report, symbolic and "
              f"synthesis load on first use) are the other {own:.2f} s of CPU. Numba is imported by the first kernel "
              f"call (+{first[0] - cpu:.2f} s CPU with the cache load), never by a process that runs the kernels as "
              f"Python (`handdyn analyze`, `HANDDYN_JIT=0`).\n")


if __name__ == "__main__":
    print(run())
