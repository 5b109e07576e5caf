"""The kernels' lazy compilation (handdyn._compiled.options): `import handdyn` does not import Numba, the first kernel
call puts real dispatchers everywhere (so the hot paths pay nothing), and with the JIT off the same kernels run as
plain Python and give the compiled results (the cross-check of `handdyn analyze`'s Numba-free path)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _python(code: str, **env: str) -> str:
    e = {**os.environ, "PYTHONPATH": SRC, "OPENBLAS_NUM_THREADS": "1", **env}
    if "HANDDYN_JIT" not in env:
        e.pop("HANDDYN_JIT", None)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, check=False, timeout=900)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_import_does_not_load_numba_and_first_call_materialises_every_kernel() -> None:
    out = _python(
        "import sys, numpy as np, handdyn as hd\n"
        "from handdyn import _compiled as k\n"
        "from handdyn._compiled import hand, kinematics\n"
        "print('numba' in sys.modules, type(k.fk_batch).__name__)\n"
        "hd.forward_kinematics(hd.chains.planar_chain([1.0], [1.0]), [0.3])\n"
        "import numba\n"
        "d = numba.core.registry.CPUDispatcher\n"
        "print('numba' in sys.modules, isinstance(k.fk_batch, d), isinstance(kinematics.kin, d),\n"
        "      isinstance(hand.chain_terms, d), isinstance(k.coneqp, d))\n")
    first, second = out.split("\n")[:2]
    assert first == "False Kernel"  # import handdyn leaves Numba alone: the kernels are recorded, not compiled
    # one kernel call: Numba loaded, and the package namespace and the kernel modules (kernels calling kernels,
    # helpers imported from sibling modules) hold the dispatchers themselves
    assert second == "True True True True True"


def test_kernels_with_jit_off_run_as_python_without_numba() -> None:
    code = ("import sys, json, numpy as np, handdyn as hd\n"
            "ch = hd.chains.planar_chain([1.0, 0.5], [1.0, 2.0])\n"
            "print(json.dumps([hd.forward_kinematics(ch, [0.3, -0.7]).tolist(),\n"
            "                  hd.mass_matrix(ch, [0.3, -0.7]).tolist()]))\n"
            "print('numba' in sys.modules)\n")
    text, loaded = _python(code, HANDDYN_JIT="0").split("\n")[:2]
    assert loaded == "False"
    g_py, M_py = (np.array(x) for x in json.loads(text))
    # the planar 2R arm's closed forms (MLS Example 4.3): an independent check of the Python run
    t1, t12 = 0.3, 0.3 - 0.7
    assert np.allclose(g_py[:2, 3], [np.cos(t1) + 0.5 * np.cos(t12), np.sin(t1) + 0.5 * np.sin(t12)], atol=1e-15)
    assert np.allclose(g_py[:2, :2], [[np.cos(t12), -np.sin(t12)], [np.sin(t12), np.cos(t12)]], atol=1e-15)
    import handdyn as hd

    ch = hd.chains.planar_chain([1.0, 0.5], [1.0, 2.0])
    # the same arithmetic compiled: equal to rounding (IEEE operations in the same order, no fastmath)
    assert np.allclose(g_py, hd.forward_kinematics(ch, [0.3, -0.7]), rtol=0, atol=1e-15)
    assert np.allclose(M_py, hd.mass_matrix(ch, [0.3, -0.7]), rtol=1e-14, atol=1e-15)


def _close(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        return [m for k in a for m in _close(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        return [m for i, (u, v) in enumerate(zip(a, b, strict=True)) for m in _close(u, v, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        # 1e-9 relative: the same kernels, run by CPython instead of LLVM; only libm's transcendental functions may
        # differ by an ulp, amplified at most by the conditioning of the IK, J_h (cond ~ 400) and the cone programs
        return [] if abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b)) else [f"{path}: {a} vs {b}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


@pytest.mark.parametrize("name", ["allegro-sphere", "three-soft-fingers-box", "trifinger-cube", "tendon-finger",
                                  "four-bar"])
def test_analyze_without_numba_equals_the_compiled_analysis(name: str) -> None:
    out = _python(
        "import sys, json\n"
        "from handdyn import _compiled\n"
        "_compiled.use_jit(False)\n"
        "from handdyn.scene import analyze, load_scene\n"
        f"print(json.dumps(analyze(load_scene({name!r})))); print('numba' in sys.modules)\n")
    text, loaded = out.split("\n")[:2]
    assert loaded == "False"  # the analysis ran without importing Numba
    from handdyn.scene import analyze, load_scene

    assert _close(json.loads(text), json.loads(json.dumps(analyze(load_scene(name))))) == []


def test_interpreted_restores_the_setting_after_the_block() -> None:
    from handdyn._compiled import interpreted, options

    before = options._STATE["jit"]
    with pytest.raises(RuntimeError, match="inside"):
        with interpreted():
            assert options._STATE["jit"] is False
            raise RuntimeError("inside")
    assert options._STATE["jit"] == before  # a test calling `handdyn analyze` in-process keeps its compiled kernels


def test_no_module_imports_numba_at_import_time() -> None:
    """A kernel decorated by the real ``numba.njit`` could not call the lazy kernels (Numba cannot type a
    :class:`Kernel` global) and would bring Numba back into ``import handdyn``: kernel modules say
    ``from .options import nb`` (or ``from ..._compiled import nb``)."""
    import re

    root = Path(SRC) / "handdyn"
    bad = [str(p.relative_to(root)) for p in root.rglob("*.py")
           if re.search(r"^(import numba|from numba)", p.read_text(encoding="utf-8"), re.M)]
    assert bad == []
