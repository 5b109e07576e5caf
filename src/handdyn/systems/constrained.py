r"""The constrained systems of MLS §6.1, ready to use: numeric :class:`handdyn.ConstrainedSystem` s with vectorized
NumPy code, and their SymPy models (``*_symbolic()``, a :class:`handdyn.symbolic.LagrangianModel`).

=============================  ==================  =========================================  ===========
system                         q                   constraints                                holonomic
=============================  ==================  =========================================  ===========
:func:`planar_pendulum`        (x, y)              x ẋ + y ẏ = 0  (h = (x² + y² − l²)/2)        yes
:func:`rolling_disk`           (x, y, θ, φ)        ẋ = ρ cos θ φ̇, ẏ = ρ sin θ φ̇                no
:func:`four_bar`               (θ1, θ2, θ3, θ4)    loop closure, three rows (one dof)         yes
:func:`knife_edge`             (x, y, θ)           −sin θ ẋ + cos θ ẏ = 0                     no
:func:`rs_example`             (r1, r2, s)         ṡ + a(r)ᵀṙ = 0                             iff a = ∇φ
=============================  ==================  =========================================  ===========

Every system uses the convention M q̈ + C q̇ + N + Aᵀλ = F of :mod:`handdyn.constrained`, with A as in the table
(the pendulum's A = [x, y] is :math:`\partial h/\partial q`, so its λ is the rod tension divided by l).

The systems are defined in private modules (``_constrained_numeric``, ``_four_bar`` and, for the SymPy models,
``_constrained_symbolic``); this module is their public namespace.
"""

from ._constrained_numeric import (
    KnifeEdge,
    PlanarPendulum,
    RollingDisk,
    knife_edge,
    planar_pendulum,
    rolling_disk,
    rs_example,
)
from ._constrained_symbolic import (
    four_bar_symbolic,
    knife_edge_symbolic,
    planar_pendulum_symbolic,
    rolling_disk_symbolic,
    rs_example_symbolic,
)
from ._four_bar import FourBar, four_bar

__all__ = [
    "FourBar",
    "KnifeEdge",
    "PlanarPendulum",
    "RollingDisk",
    "four_bar",
    "four_bar_symbolic",
    "knife_edge",
    "knife_edge_symbolic",
    "planar_pendulum",
    "planar_pendulum_symbolic",
    "rolling_disk",
    "rolling_disk_symbolic",
    "rs_example",
    "rs_example_symbolic",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
