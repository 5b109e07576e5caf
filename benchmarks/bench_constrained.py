"""Constrained Lagrangian mechanics (MLS 6.1): symbolic derivation against SymPy's LagrangesMethod, the generated
mass matrix against Pinocchio's crba, and the four-bar's constrained accelerations per call.

Run alone with ``python benchmarks/bench_constrained.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from _timing import fmt_time, per_call, side_by_side, table

TITLE = "Constrained systems (MLS 6.1): symbolic derivation, generated code, constrained accelerations"

SRC = str(Path(__file__).resolve().parent.parent / "src")

_HANDDYN = """
import time
from handdyn import symbolic as hs
t0 = time.perf_counter()
ce = hs.planar_chain_equations({n})   # symbolic lengths l_i, masses m_i, g: M (kinematic), C (Christoffel), N
print(time.perf_counter() - t0)
"""

_SYMPY = """
import time
import sympy as sp
from sympy.physics.mechanics import (LagrangesMethod, Lagrangian, Point, ReferenceFrame, RigidBody,
                                     dynamicsymbols, inertia)
n = {n}
q = dynamicsymbols(f"q1:{{n + 1}}")
l = sp.symbols(f"l1:{{n + 1}}", positive=True)
m = sp.symbols(f"m1:{{n + 1}}", positive=True)
g = sp.Symbol("g")
t0 = time.perf_counter()
N = ReferenceFrame("N"); O = Point("O"); O.set_vel(N, 0)
prev, P, bodies = N, O, []
for i in range(n):
    A = prev.orientnew(f"A{{i}}", "Axis", [q[i], prev.z]); A.set_ang_vel(prev, q[i].diff() * prev.z)
    G = P.locatenew(f"G{{i}}", l[i] / 2 * A.x); G.v2pt_theory(P, N, A)
    Pn = P.locatenew(f"P{{i}}", l[i] * A.x); Pn.v2pt_theory(P, N, A)
    B = RigidBody(f"B{{i}}", G, A, m[i], (inertia(A, 0, 0, m[i] * l[i] ** 2 / 12), G))
    B.potential_energy = m[i] * g * G.pos_from(O).dot(N.y)
    bodies.append(B); prev, P = A, Pn
LM = LagrangesMethod(Lagrangian(N, *bodies), q)
LM.form_lagranges_equations()
MM, F = LM.mass_matrix, LM.forcing
print(time.perf_counter() - t0)
"""


def _fresh(code: str) -> float:
    """Run a derivation in a fresh interpreter (no SymPy cache shared between the two) and return its time."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    return float(out.stdout.strip().splitlines()[-1])


def _pinocchio_chain(L: list[float], m: list[float], g: float = 9.81):  # type: ignore[no-untyped-def]
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    for i in range(len(L)):
        placement = pin.SE3(np.eye(3), np.array([L[i - 1] if i else 0.0, 0.0, 0.0]))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint_{i + 1}")
        Iz = m[i] * L[i] ** 2 / 12
        model.appendBodyToJoint(
            jid, pin.Inertia(m[i], np.array([L[i] / 2, 0.0, 0.0]), np.diag([Iz, Iz, Iz])), pin.SE3.Identity()
        )
        parent = jid
    model.gravity.linear = np.array([0.0, -g, 0.0])
    return model, model.createData()


def _derivation() -> tuple[str, dict[int, float]]:
    rows, ratios = [], {}
    for n in range(2, 7):
        ours = min(_fresh(_HANDDYN.format(n=n)) for _ in range(2))
        theirs = _fresh(_SYMPY.format(n=n))
        ratios[n] = theirs / ours
        rows.append([n, fmt_time(ours), fmt_time(theirs), f"{theirs / ours:.1f}×"])
    head = [
        "n links",
        "handdyn `hs.planar_chain_equations` (M, C, N)",
        "SymPy `LagrangesMethod` (M, forcing)",
        "speed-up",
    ]
    return table(head, rows), ratios


def _mass_matrix() -> tuple[str, dict[int, float], dict[int, float]]:
    import pinocchio as pin

    import handdyn as hd
    from handdyn import symbolic as hs

    try:
        import numba  # noqa: F401

        have_numba = True
    except ImportError:  # pragma: no cover
        have_numba = False
    rows, ratios, nratios = [], {}, {}
    rng = np.random.default_rng(0)
    for n in range(2, 7):
        L = [0.3 + 0.05 * i for i in range(n)]
        m = [1.0 + 0.2 * i for i in range(n)]
        ce = hs.planar_chain_equations(L, m, g=9.81)
        f_py = hs.generate(ce.M, [ce.q], vector=False)
        f_nb = hs.generate(ce.M, [ce.q], vector=False, backend="numba") if have_numba else None
        model, data = _pinocchio_chain(L, m)
        chain = hd.planar_chain(L, m)
        q = rng.uniform(-3, 3, n)
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        err = float(np.abs(f_py(q) - Mp).max())
        t_py = per_call(lambda: f_py(q))  # noqa: B023
        t_nb = per_call(lambda: f_nb(q)) if f_nb is not None else float("nan")  # noqa: B023
        t_pin = per_call(lambda: pin.crba(model, data, q))  # noqa: B023
        t_hd = per_call(lambda: hd.mass_matrix(chain, q))  # noqa: B023
        Q = rng.uniform(-3, 3, (1000, n))
        t_batch = per_call(lambda: f_py(Q)) / 1000  # noqa: B023
        ratios[n] = t_py / t_pin
        if f_nb is not None:
            nratios[n] = t_nb / t_pin
        rows.append(
            [
                n,
                fmt_time(t_py),
                fmt_time(t_nb) if f_nb is not None else "n/a",
                fmt_time(t_pin),
                f"{t_py / t_pin:.1f}×" + (f" / {t_nb / t_pin:.1f}×" if f_nb is not None else ""),
                fmt_time(t_batch),
                fmt_time(t_hd),
                f"{err:.0e}",
            ]
        )
    head = [
        "n",
        "generated M(q), Python",
        "generated, `backend='numba'`",
        "Pinocchio `crba`",
        "ratio to crba (Python / numba)",
        "generated, per state in a batch of 1000",
        "`hd.mass_matrix` (POE)",
        "max diff to crba",
    ]
    return table(head, rows), ratios, nratios


def _four_bar() -> str:
    import pinocchio as pin

    import handdyn as hd
    from handdyn import _compiled as _k

    load = os.getloadavg()[0]
    fb = hd.systems.four_bar()
    gen = hd.systems.four_bar_symbolic(fb.lengths, fb.masses, fb.g).numeric()
    model, data = _pinocchio_chain(list(fb.lengths), list(fb.masses), fb.g)
    rng = np.random.default_rng(1)
    q = fb.assemble(0.7)
    dq = fb.velocity(q, 1.3)
    tau = np.zeros(4)
    Qb = fb.assemble(rng.uniform(-3, 3, 1000))
    dQb = fb.velocity(Qb, rng.standard_normal(1000))
    t = hd.constrained.constrained_terms(fb, q, dq)
    rhs = -t.C @ dq - t.N
    c = t.Adot @ dq
    A, gamma = t.A, c
    a_pin = pin.forwardDynamics(model, data, q, dq, tau, A, gamma)
    err = float(np.abs(a_pin - hd.constrained_accelerations(fb, q, dq)).max())
    M, C, N = t.M, t.C, t.N
    Ad = t.Adot
    ddq, lam, out, noF = np.empty(4), np.empty(3), np.empty(7), np.zeros(0)
    t_fb, t_gen, t_kkt, t_kern, t_pin = side_by_side(
        lambda: hd.constrained_accelerations(fb, q, dq),
        lambda: hd.constrained_accelerations(gen, q, dq),
        lambda: hd.solve_constrained(t.M, A, rhs, c),
        lambda: _k.kkt_dynamics_one(M, C, N, A, Ad, dq, noF, 1e-10, out),
        lambda: pin.forwardDynamics(model, data, q, dq, tau, A, gamma),
    )
    t_terms = per_call(lambda: fb.terms(q, dq))
    t_gterms = per_call(lambda: gen.terms(q, dq))
    t_one = per_call(lambda: _k.kkt_solve_one(M, A, rhs, c, 1e-10, ddq, lam))
    rows = [
        ["`hd.constrained_accelerations(four_bar, q, dq)`", fmt_time(t_fb), f"{t_fb / t_pin:.2f}×"],
        ["  of which the four-bar's `terms(q, dq)` (M, C, N, A, Ȧ: one compiled call, `_compiled.loop_terms_one`)",
         fmt_time(t_terms), f"{t_terms / t_pin:.2f}×"],
        [
            "  the same, per state in a batch of 1000",
            fmt_time(per_call(lambda: hd.constrained_accelerations(fb, Qb, dQb)) / 1000), "",
        ],
        ["  with the generated four-bar (`four_bar_symbolic().numeric()`)", fmt_time(t_gen), f"{t_gen / t_pin:.2f}×"],
        ["  of which the generated `terms(q, dq)` (straight-line Python)", fmt_time(t_gterms),
         f"{t_gterms / t_pin:.2f}×"],
        [
            "  generated, per state in a batch of 1000",
            fmt_time(per_call(lambda: hd.constrained_accelerations(gen, Qb, dQb)) / 1000), "",
        ],
        ["  the KKT core `hd.solve_constrained(M, A, rhs, Ȧq̇)` (checks + one compiled call)", fmt_time(t_kkt),
         f"{t_kkt / t_pin:.2f}×"],
        ["  the compiled KKT kernel alone, `_compiled.kkt_solve_one` / `kkt_dynamics_one` (with r, c and the checks)",
         f"{fmt_time(t_one)} / {fmt_time(t_kern)}", f"{t_kern / t_pin:.2f}×"],
        ["Pinocchio `forwardDynamics(model, data, q, v, tau, J, gamma)` (its own M, nle; KKT)", fmt_time(t_pin), "1×"],
    ]
    r_gen, r_fb, r_kkt = t_gen / t_pin, t_fb / t_pin, t_kkt / t_pin
    # the absolute targets were set when forwardDynamics took 2.3 us on this machine (issue 15): 20 us = 8.7x it,
    # 5 us = 2.2x it; on a loaded machine the side-by-side ratio is what counts
    return table(["four-bar linkage (n = 4, k = 3), one call", "time", "/ forwardDynamics"], rows) + (
        f"\n\nPinocchio's constrained accelerations equal handdyn's to {err:.0e} (its `lambda_c` is −λ). "
        f"Load average at the start of this section (2 cores, shared): {load:.1f}; the five rows of the targets are "
        "measured side by side, the best of 3 rounds. The absolute targets were set when `forwardDynamics` took "
        "2.3 µs here (20 µs = 8.7× it, 5 µs = 2.2× it); under this run's load it takes "
        f"{fmt_time(t_pin)}, so they are also given in units of it.\n\n"
        f"Targets: generated system ≤ 5× `forwardDynamics`: **{r_gen:.1f}×, {'met' if r_gen <= 5 else 'NOT met'}** "
        f"(bounded by the generated Python `terms`, {t_gterms / t_pin:.1f}× of it alone); "
        f"the four-bar with its NumPy-callable interface ≤ 20 µs: **{fmt_time(t_fb)} = {r_fb:.1f}× "
        f"`forwardDynamics`, {'met' if t_fb <= 20e-6 else 'NOT met'} absolute, "
        f"{'met' if r_fb <= 8.7 else 'NOT met'} in its units (≤ 8.7×)**; the KKT core ≤ 5 µs: **{fmt_time(t_kkt)} = "
        f"{r_kkt:.1f}×, {'met' if t_kkt <= 5e-6 else 'NOT met'} absolute, {'met' if r_kkt <= 2.2 else 'NOT met'} in "
        "its units (≤ 2.2×)**. What bounds them: a call of a compiled kernel costs its dispatch (~0.3 µs an "
        "argument on a quiet machine) and each NumPy allocation or attribute check ~0.1-1 µs; a four-bar call is "
        "two kernel calls (the terms, the KKT solve with its checks), four allocations and the type and shape "
        "tests that let the compiled path run (anything else takes the checked NumPy path)."
    )


def run() -> str:
    deriv, dratio = _derivation()
    mm, mratio, nratio = _mass_matrix()
    fb = _four_bar()
    d5, m5, n5 = dratio[5], mratio[5], nratio.get(5, float("nan"))
    worst = max(mratio.values())
    return "\n".join(
        [
            "### Symbolic derivation of the planar n-link chain",
            "",
            "Symbolic lengths, masses and g. handdyn builds M from the kinematics (Σ m Jᵀ J + I Jθᵀ Jθ, products of",
            "sines and cosines turned into sums at once) and C from the Christoffel symbols; SymPy differentiates the",
            "Lagrangian of frames, points and rigid bodies. Each derivation runs in a fresh interpreter (import time",
            "excluded); handdyn's is the best of two runs.",
            "",
            deriv,
            "",
            f"Target ≥ 10× faster than `LagrangesMethod` at n = 5: **{d5:.1f}×, {'met' if d5 >= 10 else 'NOT met'}**.",
            "",
            "### Generated mass matrix against Pinocchio",
            "",
            "The same chain (uniform rods) in Pinocchio, built programmatically with revolute-z joints; `crba` fills",
            "the upper triangle only, handdyn's generated code returns the full symmetric matrix as a new array.",
            "",
            mm,
            "",
            f"Target: generated code within 3× of Pinocchio's call time. At n = 5: default (pure Python) backend "
            f"**{m5:.1f}×, {'met' if m5 <= 3 else 'NOT met'}** (worst over n = 2..6: {worst:.1f}×); "
            f"`backend='numba'` **{n5:.1f}×, {'met' if n5 <= 3 else 'NOT met'}**.",
            "A Python call of straight-line code that builds a NumPy array costs about a microsecond whatever it",
            "computes (`np.array` of 25 floats alone is ~0.65 µs), against a sub-microsecond C++ call; the optional",
            "Numba backend (compiled on first call, ~0.5 s per function) removes that, and batches of states",
            "(vectorized NumPy code) cost less per state than a Pinocchio call.",
            "",
            "### Constrained accelerations of the four-bar linkage",
            "",
            fb,
        ]
    )


if __name__ == "__main__":
    sys.path.insert(0, SRC)
    print(run())
