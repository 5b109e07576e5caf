"""The SymPy models (:class:`handdyn.symbolic.LagrangianModel`) of the constrained systems of
:mod:`handdyn.systems.constrained`. SymPy is imported when one of them is called, not with this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import InputError
from ._constrained_util import _RS_PRESETS

if TYPE_CHECKING:  # pragma: no cover
    from ..constrained.symbolic import LagrangianModel

__all__ = [
    "four_bar_symbolic",
    "knife_edge_symbolic",
    "planar_pendulum_symbolic",
    "rolling_disk_symbolic",
    "rs_example_symbolic",
]


def planar_pendulum_symbolic(m: Any = None, l: Any = None, g: Any = None) -> LagrangianModel:
    """The SymPy model of :func:`planar_pendulum` (symbols m, l, g unless numbers are given)."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    m_, l_, g_ = (
        sp.Symbol(s, positive=True) if v is None else sp.sympify(v) for s, v in (("m", m), ("l", l), ("g", g))
    )
    x, y, dx, dy = sp.symbols("x y dx dy")
    L = m_ * (dx**2 + dy**2) / 2 - m_ * g_ * y
    h = sp.Matrix([(x**2 + y**2 - l_**2) / 2])
    return LagrangianModel(L, [x, y], [dx, dy], h.jacobian([x, y]), h)


def rolling_disk_symbolic(
    m: Any = None, radius: Any = None, I_roll: Any = None, I_steer: Any = None
) -> LagrangianModel:
    """The SymPy model of :func:`rolling_disk`, with F = (0, 0, tau_s, tau_d) in the symbols ``tau_s``, ``tau_d``."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    m_ = sp.Symbol("m", positive=True) if m is None else sp.sympify(m)
    r_ = sp.Symbol("rho", positive=True) if radius is None else sp.sympify(radius)
    Ir = sp.Symbol("I_r", positive=True) if I_roll is None else sp.sympify(I_roll)
    Is = sp.Symbol("I_s", positive=True) if I_steer is None else sp.sympify(I_steer)
    x, y, th, ph = sp.symbols("x y theta phi")
    dx, dy, dth, dph = sp.symbols("dx dy dtheta dphi")
    ts, td = sp.symbols("tau_s tau_d")
    L = m_ * (dx**2 + dy**2) / 2 + Is * dth**2 / 2 + Ir * dph**2 / 2
    A = sp.Matrix([[1, 0, 0, -r_ * sp.cos(th)], [0, 1, 0, -r_ * sp.sin(th)]])
    return LagrangianModel(L, [x, y, th, ph], [dx, dy, dth, dph], A, None, sp.Matrix([0, 0, ts, td]))


def four_bar_symbolic(lengths: Any = None, masses: Any = None, g: Any = None) -> LagrangianModel:
    """The SymPy model of :func:`four_bar` (L of the chain built from the link kinematics, h and A = dh/dq)."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    ls = list(sp.symbols("l1:5", positive=True)) if lengths is None else [sp.sympify(v) for v in lengths]
    ms = list(sp.symbols("m1:5", positive=True)) if masses is None else [sp.sympify(v) for v in masses]
    g_ = sp.Symbol("g", positive=True) if g is None else sp.sympify(g)
    q = list(sp.symbols("theta1:5"))
    dq = list(sp.symbols("dtheta1:5"))
    T: sp.Expr = sp.Integer(0)
    V: sp.Expr = sp.Integer(0)
    px: sp.Expr = sp.Integer(0)
    py: sp.Expr = sp.Integer(0)
    phi: sp.Expr = sp.Integer(0)
    dphi: sp.Expr = sp.Integer(0)
    for i in range(4):
        phi, dphi = phi + q[i], dphi + dq[i]
        cx, cy = px + ls[i] / 2 * sp.cos(phi), py + ls[i] / 2 * sp.sin(phi)
        vx = sum(sp.diff(cx, v) * w for v, w in zip(q, dq))
        vy = sum(sp.diff(cy, v) * w for v, w in zip(q, dq))
        T = T + ms[i] * (vx**2 + vy**2) / 2 + ms[i] * ls[i] ** 2 / 12 * dphi**2 / 2
        V = V + ms[i] * g_ * cy
        px, py = px + ls[i] * sp.cos(phi), py + ls[i] * sp.sin(phi)
    phis = [sum(q[: i + 1]) for i in range(4)]
    h = sp.Matrix(
        [
            sum(ls[i] * sp.cos(phis[i]) for i in range(4)),
            sum(ls[i] * sp.sin(phis[i]) for i in range(4)),
            sum(q) - 2 * sp.pi,
        ]
    )
    return LagrangianModel(T - V, q, dq, h.jacobian(q), h)


def knife_edge_symbolic(m: Any = None, inertia: Any = None, form: str = "regular") -> LagrangianModel:
    """The SymPy model of :func:`knife_edge`; ``form="tan"`` gives MLS's printed ẏ − ẋ tan θ = 0 instead."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    m_ = sp.Symbol("m", positive=True) if m is None else sp.sympify(m)
    I_ = sp.Symbol("I", positive=True) if inertia is None else sp.sympify(inertia)
    x, y, th, dx, dy, dth = sp.symbols("x y theta dx dy dtheta")
    L = m_ * (dx**2 + dy**2) / 2 + I_ * dth**2 / 2
    if form == "regular":
        A = sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])
    elif form == "tan":
        A = sp.Matrix([[-sp.tan(th), 1, 0]])
    else:
        raise InputError(f"form: expected 'regular' or 'tan', got {form!r}")
    return LagrangianModel(L, [x, y, th], [dx, dy, dth], A)


def rs_example_symbolic(a: Any = "nonintegrable", masses: Any = None) -> LagrangianModel:
    """The SymPy model of :func:`rs_example`; ``a`` may also be a pair of expressions in the symbols r1, r2."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    r1, r2, s, dr1, dr2, ds = sp.symbols("r1 r2 s dr1 dr2 ds")
    ms = list(sp.symbols("m1:4", positive=True)) if masses is None else [sp.sympify(v) for v in masses]
    h = None
    if isinstance(a, str):
        if a == "nonintegrable":
            av = [sp.Integer(0), r1]
        elif a == "integrable":
            av = [r2, r1]
            h = sp.Matrix([s + r1 * r2])
        else:
            raise InputError(f"a: expected one of {_RS_PRESETS} or two expressions in r1, r2, got {a!r}")
    else:
        av = [sp.sympify(v) for v in a]
        if len(av) != 2:
            raise InputError(f"a: expected two expressions in r1, r2, got {a!r}")
    L = (ms[0] * dr1**2 + ms[1] * dr2**2 + ms[2] * ds**2) / 2
    return LagrangianModel(L, [r1, r2, s], [dr1, dr2, ds], sp.Matrix([[av[0], av[1], 1]]), h)
