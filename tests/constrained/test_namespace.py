"""The namespaces of handdyn.constrained and handdyn.constrained.symbolic: public names only, SymPy imported lazily."""

from __future__ import annotations

import os
import subprocess
import sys

import handdyn as hd
import handdyn.constrained as hc

_HELPERS = ("np", "sp", "random", "math", "itertools", "annotations", "warnings", "dataclass", "Any")


def test_constrained_dir_shows_only_the_public_names() -> None:
    assert dir(hc) == [*hc.__all__, "symbolic"]
    assert not set(_HELPERS) & set(dir(hc))
    for name in hc.__all__:
        assert getattr(hc, name) is not None
        assert not name.startswith("_")


def test_symbolic_dir_shows_only_the_public_names() -> None:
    from handdyn.constrained import symbolic as hs

    assert hs is hd.symbolic
    assert dir(hs) == list(hs.__all__)
    assert not set(_HELPERS) & set(dir(hs))
    for name in hs.__all__:
        assert getattr(hs, name) is not None


def test_importing_handdyn_constrained_does_not_import_sympy() -> None:
    code = (
        "import sys, handdyn, handdyn.constrained; assert 'sympy' not in sys.modules; "
        "dir(handdyn.constrained); assert 'sympy' not in sys.modules; print('ok')"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "ok"
