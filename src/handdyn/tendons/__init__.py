r"""MLS §6.4: tendon networks (extension functions, coupling matrix), elastic tendons, force-closure verdicts and
tension distribution.

A :class:`TendonNetwork` holds the extension functions :math:`h(\theta)\in\mathbb R^p` of *p* tendons routed over
the *n* joints of a finger (MLS §6.4.1), from pulley radii (:meth:`TendonNetwork.from_pulleys`), from SymPy
expressions whose derivatives are taken exactly (:meth:`TendonNetwork.from_sympy`) or from NumPy callables with
their Jacobian (:meth:`TendonNetwork.from_callables`). Everything is a pure function of (network, state),
broadcasting over leading batch axes: ``theta`` (..., n) gives ``P`` (..., n, p).

Sign convention
---------------
:math:`h_i(\theta)` is the *extension* of tendon *i* in MLS's sense: the displacement of its actuator end, counted
positive in the direction the actuator pulls, i.e. the length of tendon drawn out of the finger towards the
actuator. A joint motion that shortens the tendon's path through the finger increases :math:`h_i`. Tensions are
pulls, :math:`f_i \ge 0`. The power the actuators put into the tendons is :math:`f\cdot\dot e` with
:math:`\dot e = \frac{\partial h}{\partial\theta}\dot\theta = P^T\dot\theta`; inelastic, massless tendons pass it on
to the joints, :math:`\tau\cdot\dot\theta = f\cdot\dot e` for every :math:`\dot\theta`, hence

.. math:: \tau = P(\theta) f, \qquad P(\theta) = \frac{\partial h^T}{\partial\theta}(\theta)\ (n\times p),

exactly as MLS writes it: a pulling tendon drives its joints in the direction that draws it in. The same convention
makes MLS's elastic law :math:`f = K(e + h(0) - h(\theta))` the stretch of the series spring: *e* is how far the
actuator has pulled its end of the spring in, :math:`h(\theta) - h(0)` how far the mechanism has drawn the tendon
end in. In terms of the routed length :math:`L_i(\theta)` of the tendon through the finger (MuJoCo's
``ten_length``), :math:`h_i = c_i - L_i`: MuJoCo's ``ten_J`` is :math:`\partial L/\partial\theta = -P^T`, and a
pulling tension :math:`f_i` is the MuJoCo tendon force :math:`-f_i` (MuJoCo counts tendon forces positive when
they lengthen the tendon), whose joint torque ``ten_J^T (-f)`` is :math:`P f`. The tests check all three statements
on MuJoCo models. The pulley builder :meth:`TendonNetwork.from_pulleys` takes signed radii in this convention:
:math:`h_i = l_i + \sum_j r_{ij}\theta_j`, and :math:`r_{ij} > 0` means that tendon *i* pulls joint *j* towards
positive :math:`\theta_j`.

Force closure and tensions (MLS §6.4.3)
---------------------------------------
A network is force-closure at θ if every joint torque is produced by strictly positive tensions; equivalently *P* is
surjective and some :math:`f_N > 0` has :math:`P f_N = 0`. :func:`tendon_force_closure` decides it by a linear
program and returns the certificate either way (an internal tension, or a joint torque direction no pulling
tensions can produce). :func:`tendon_tensions` distributes a wanted torque over the tendons with
:math:`f \ge f_{min}` (and optionally :math:`f \le f_{max}`): the minimum-norm solution (a QP), the
minimum-maximum solution (an LP, ties broken by the minimum norm) or MLS's :math:`P^+\tau + f_N` form; it uses
closed forms and small vectorised active-set enumerations that exploit the block structure of the routing, with an
exact generic solver (Lawson–Hanson NNLS for the QP, HiGHS for the LP) as the fallback (all in private
modules of this package), and raises :class:`~handdyn.errors.InfeasibleError` with the violating torque
direction when no tensions exist.

Modules (private; everything public is re-exported here): ``_network`` (the model), ``_sympy`` (SymPy routings),
``_kinematics`` (§6.4.1), ``_elastic`` (§6.4.2), ``_closure`` (force closure, N+1 and 2N), ``_remedies`` (what to
change when a certificate says no), ``_tensions`` (tension distribution) with its solvers ``_blocks``,
``_min_norm`` and ``_min_max``.
"""

from ._closure import (
    TendonForceClosure,
    classify_tendon_network,
    fewest_tendons,
    n_plus_one_network,
    tendon_force_closure,
    two_n_network,
)
from ._elastic import (
    ElasticEquilibrium,
    elastic_coupling_matrix,
    elastic_equilibrium,
    elastic_extensions,
    elastic_forward_dynamics,
    elastic_tensions,
    joint_stiffness,
    tendon_stiffness_torque,
)
from ._kinematics import (
    coupling_matrix,
    coupling_matrix_derivative,
    tendon_extensions,
    tendon_forward_dynamics,
    tendon_torques,
    tendon_velocities,
)
from ._network import TendonFinger, TendonNetwork
from ._remedies import REMEDY_KINDS, TendonRemedy, tendon_remedies
from ._tensions import TENSION_METHODS, tendon_tensions, tension_bounds

__all__ = [
    "REMEDY_KINDS",
    "TENSION_METHODS",
    "ElasticEquilibrium",
    "TendonFinger",
    "TendonForceClosure",
    "TendonNetwork",
    "TendonRemedy",
    "classify_tendon_network",
    "coupling_matrix",
    "coupling_matrix_derivative",
    "elastic_coupling_matrix",
    "elastic_equilibrium",
    "elastic_extensions",
    "elastic_forward_dynamics",
    "elastic_tensions",
    "fewest_tendons",
    "joint_stiffness",
    "n_plus_one_network",
    "tendon_extensions",
    "tendon_force_closure",
    "tendon_forward_dynamics",
    "tendon_remedies",
    "tendon_stiffness_torque",
    "tendon_tensions",
    "tendon_torques",
    "tendon_velocities",
    "tension_bounds",
    "two_n_network",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
