r"""The tendon-driven fingers of MLS §6.4, ready to use: links from :func:`handdyn.planar_chain` (joints about z,
gravity −y in the plane of motion) and their tendon networks.

Default dimensions are those of a small robot finger (a human index finger's proximal and middle phalanges):
links of 50 mm and 40 mm weighing 50 g and 30 g (uniform rods), pulleys of 6–8 mm radius, an off-axis tendon
guide 6 mm from the joint axis with guides 10 mm either side of it, tendon springs of 5 kN/m. Every number can
be changed by keyword.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_array, as_scalar
from ..chains import planar_chain
from ..errors import InputError
from ..tendons import TendonFinger, TendonNetwork

__all__ = ["elastic_tendon_finger", "off_axis_extension", "planar_tendon_finger"]


def _pos(name: str, v: float) -> float:
    v = as_scalar(v, name, finite=False)  # text, complex and bool refused by name
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{name}: expected a positive length (m), got {v!r}")
    return float(v)


def off_axis_extension(theta: Any, a: Any, b: Any) -> Any:
    r"""The nonlinear term of MLS §6.4.1 (a tendon crossing a joint off its axis),
    :math:`2\sqrt{a^2+b^2}\cos(\tan^{-1}(a/b) + \theta/2) - 2b`.

    Geometry (derived here, and checked against a MuJoCo spatial tendon in the tests): a tendon runs straight
    between two guides, one on each link of a revolute joint, each at distance :math:`d = \sqrt{a^2+b^2}` from the
    joint axis, at :math:`(-b, a)` in the proximal link and :math:`(b, a)` in the distal one (a is the tendon's
    distance from the axis at θ = 0, b the distance of each guide from the joint along the link). At θ the guides
    are at angles :math:`\pi - \alpha` and :math:`\alpha + \theta` with :math:`\alpha = \tan^{-1}(a/b)`, so the
    chord between them has length :math:`2d\sin(\frac{\pi - 2\alpha - \theta}{2}) = 2d\cos(\alpha + \theta/2)`,
    which is 2b at θ = 0: the expression is the change of the tendon's routed length, valid for
    :math:`0 \le \theta \le \pi - 2\alpha`. For θ < 0 the chord would pass closer than *a* to the axis, through the
    joint's body, and the tendon wraps it instead (length :math:`2b - a\theta`, the same value and slope at 0).
    """
    import sympy as sp  # SymPy only when a routing is built (import handdyn stays light)

    # numbers are checked (a, b positive lengths, θ finite); SymPy expressions are taken as they are
    a = a if isinstance(a, sp.Basic) else _pos("a", a)
    b = b if isinstance(b, sp.Basic) else _pos("b", b)
    if not isinstance(theta, sp.Basic):
        theta = as_array(theta, "theta", finite=True)
    d = sp.sqrt(a**2 + b**2)
    return 2 * d * sp.cos(sp.atan(a / b) + theta / 2) - 2 * b


def planar_tendon_finger(
    *,
    link_lengths: Sequence[float] = (0.05, 0.04),
    masses: Sequence[float] = (0.05, 0.03),
    R1: float = 0.008,
    R2: float = 0.006,
    a: float = 0.006,
    b: float = 0.010,
    lengths: Sequence[float] = (0.2, 0.2, 0.2, 0.2),
    damping: Sequence[float] | None = None,
    printed_signs: bool = True,
) -> TendonFinger:
    r"""The planar two-joint finger with four tendons of MLS §6.4.1, one of them nonlinear:

    .. math::
        h_1 &= l_1 + 2\sqrt{a^2+b^2}\cos(\tan^{-1}(a/b) + \theta_1/2) - 2b - R_2\theta_2, \quad
        0 \le \theta_1 \le \pi - 2\tan^{-1}(a/b) \\
        h_2 &= l_2 - R_1\theta_1, \qquad h_3 = l_3 + R_1\theta_1, \qquad h_4 = l_4 + R_1\theta_1 + R_2\theta_2,

    so :math:`P = \begin{bmatrix} -\sqrt{a^2+b^2}\sin(\tan^{-1}(a/b)+\theta_1/2) & -R_1 & R_1 & R_1 \\
    -R_2 & 0 & 0 & R_2\end{bmatrix}`, force-closure over the whole domain. θ₁ < 0 is outside the domain of
    tendon 1 (see :func:`off_axis_extension`) and raises.

    On signs: the printed :math:`h_1` measures tendon 1's *routed length* (its nonlinear term is the length change
    of a chord on the flexor side of joint 1, checked against MuJoCo), whereas handdyn, like MLS's
    :math:`\tau = P f` and :math:`f = K(e + h(0) - h)`, counts h as the actuator-end displacement, minus the routed
    length. The default keeps the printed formulas (so P is the printed matrix, and every verdict and tension of the
    book's analysis is reproduced); ``printed_signs=False`` gives the physically routed finger,
    :math:`h_i = 2l_i - h_i^{printed}`, :math:`P = -P^{printed}`: the same verdicts, the same internal tensions, and
    the tensions of torque τ there are those of −τ in the printed reading.

    Parameters
    ----------
    link_lengths, masses : sequence of 2 floats
        Links (m, kg), uniform rods.
    R1, R2 : float
        Pulley radii at joints 1 and 2 (m).
    a, b : float
        Off-axis routing of tendon 1 over joint 1 (m).
    lengths : sequence of 4 floats
        Nominal extensions :math:`l_i` (m).
    damping : sequence of 2 floats, optional
        Viscous joint damping (N·m·s/rad).
    printed_signs : bool

    Returns
    -------
    TendonFinger
    """
    R1, R2, a, b = (_pos(nm, v) for nm, v in (("R1", R1), ("R2", R2), ("a", a), ("b", b)))
    if np.ndim(lengths) == 1 and len(lengths) != 4:
        raise InputError(f"lengths: expected 4 nominal extensions, got {len(lengths)}")
    import sympy as sp

    t1, t2 = sp.symbols("theta1 theta2", real=True)
    l1, l2, l3, l4 = as_array(lengths, "lengths", (4,), batch=False, finite=True).tolist()
    printed = [
        l1 + off_axis_extension(t1, a, b) - R2 * t2,
        l2 - R1 * t1,
        l3 + R1 * t1,
        l4 + R1 * t1 + R2 * t2,
    ]
    exprs = printed if printed_signs else [2 * li - hi for li, hi in zip((l1, l2, l3, l4), printed)]
    upper = float(np.pi - 2 * np.arctan(a / b))
    net = TendonNetwork.from_sympy(
        exprs,
        [t1, t2],
        domain=[t1 >= 0, t1 <= upper],
        tendon_names=("t1_off_axis", "t2", "t3", "t4"),
        name="MLS 6.4 tendon finger" + ("" if printed_signs else " (routed)"),
    )
    chain = planar_chain(link_lengths, masses, damping=damping, name="tendon finger")
    return TendonFinger(chain, net, name=net.name)


def elastic_tendon_finger(
    *,
    link_lengths: Sequence[float] = (0.05, 0.04),
    masses: Sequence[float] = (0.05, 0.03),
    r11: float = 0.008,
    r12: float = 0.006,
    r21: float = 0.008,
    r31: float = 0.008,
    r41: float = 0.008,
    r42: float = 0.006,
    stiffness: Sequence[float] = (5000.0, 5000.0, 5000.0, 5000.0),
    lengths: Sequence[float] = (0.2, 0.2, 0.2, 0.2),
    damping: Sequence[float] | None = None,
) -> TendonFinger:
    r"""The planar finger with four position-controlled elastic tendons of MLS §6.4.2:

    .. math::
        h_1 = l_1 + r_{11}\theta_1 - r_{12}\theta_2,\quad h_2 = l_2 - r_{21}\theta_1,\quad
        h_3 = l_3 + r_{31}\theta_1,\quad h_4 = l_4 - r_{41}\theta_1 + r_{42}\theta_2,

    :math:`P = \begin{bmatrix} r_{11} & -r_{21} & r_{31} & -r_{41} \\ -r_{12} & 0 & 0 & r_{42}\end{bmatrix}`,
    tensions :math:`f = K(e + h(0) - h(\theta))` with :math:`K = \mathrm{diag}(k_i)` (``network.stiffness``), the
    stiffness term :math:`S(\theta) = P K P^T\theta` and :math:`Q = P K`.

    Parameters
    ----------
    link_lengths, masses : sequence of 2 floats
    r11, r12, r21, r31, r41, r42 : float
        Pulley radii (m), positive; the signs are those of the book.
    stiffness : sequence of 4 floats
        Tendon spring stiffnesses (N/m).
    lengths : sequence of 4 floats
    damping : sequence of 2 floats, optional

    Returns
    -------
    TendonFinger
    """
    r11, r12, r21, r31, r41, r42 = (_pos(nm, v) for nm, v in (("r11", r11), ("r12", r12), ("r21", r21),
                                                               ("r31", r31), ("r41", r41), ("r42", r42)))
    radii = [[r11, -r12], [-r21, 0.0], [r31, 0.0], [-r41, r42]]
    net = TendonNetwork.from_pulleys(
        radii, lengths, stiffness=stiffness, tendon_names=("t1", "t2", "t3", "t4"), name="MLS 6.4 elastic finger"
    )
    chain = planar_chain(link_lengths, masses, damping=damping, name="elastic tendon finger")
    return TendonFinger(chain, net, name=net.name)


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
