r"""The other systems of MLS §6.2: several arms holding one object, a robot holding a tool, and a manipulator
whose tool point is constrained to a surface (hybrid position/force).

**Welded grasps.** A robot that holds an object rigidly (a gripper that does not slip, two arms lifting a box, a
tool in a flange) transmits the full wrench: a ``"rigid"`` contact (:class:`handdyn.Contact`), :math:`B_c = I_6`.
:func:`rigid_grasp` welds an object to the tool frames of k arms at a posture; the result is an ordinary
:class:`handdyn.HandObjectSystem` with :math:`J_h = \mathrm{diag}(\mathrm{Ad}^{-1}_{g_{pc_i}}J^s_i)` (6k × N) and
:math:`G = [\mathrm{Ad}^T_{g_{oc_1}^{-1}} \cdots]` (6 × 6k), so :func:`handdyn.object_dynamics` gives
:math:`\tilde M, \tilde C, \tilde N` when :math:`J_h` is square (k 6-joint arms) and
:func:`handdyn.redundant_dynamics` otherwise.

* *Coordinated lifting* (two arms, J_h 12 × 12): :math:`\mathcal N(G)` has dimension 6: the **internal wrenches**
  that squeeze, pull, shear and twist the object without moving it, all of which the arms control
  (:math:`\mathcal R(J_h) = \mathbb R^{12}`). :func:`internal_wrench_forces` writes one as "arm i applies the wrench
  W at the object's origin, arm j applies −W", and :func:`squeeze_forces` the squeeze along, and the twist about,
  the line through the two grasp points.
* *A robot holding a tool* (one arm, J_h 6 × 6, the tool the object, frame at its centre of mass): with
  :math:`J = J^b_{po}` the body Jacobian of the tool frame, :math:`X = J_h^{-1}G^T = J^{-1}` and

  .. math:: \tilde M = M_o + J^{-T}M_fJ^{-1} = M_o + \Lambda,\qquad \Lambda = (JM_f^{-1}J^T)^{-1},

  the arm's operational-space inertia at the tool frame plus the tool's own (likewise :math:`\tilde C` and
  :math:`\tilde N`).

**Hybrid position/force** (MLS §6.2, the constrained manipulator). A chain whose tool point :math:`p(\theta)` (the
origin of :math:`g_{st}(\theta)g_{tc}`) must stay on a plane through :math:`p_0` with unit normal *n* pointing to the
free side (:class:`PlaneConstraint`; for a planar arm a line in its plane) obeys

.. math::
    M\ddot\theta + C\dot\theta + N + A^T\lambda = \tau, \qquad h(\theta) = n^T(p_0 - p(\theta)) = 0,
    \qquad A = \frac{\partial h}{\partial\theta} = -n^TJ_p,

with :math:`J_p = J^s_v - \hat pJ^s_\omega` the velocity Jacobian of the tool point. The surface pushes the tool
point with the force :math:`\lambda n` (−Aᵀλ = J_pᵀ nλ), so **λ is the normal contact force**, positive when the
tool presses on the surface (:func:`plane_constraint_system` builds the :class:`handdyn.ConstrainedSystem`).

In task coordinates :math:`\dot x = J_x\dot\theta = (R_s^TJ_p\dot\theta,\ R_s^TJ^s_\omega\dot\theta)`, the tool
point's velocity and the angular velocity in the surface axes :math:`R_s = [t_1\ t_2\ n]` (planar chains:
:math:`(v_t, v_n, \omega_z)`), the operational-space form is

.. math::
    \Lambda\ddot x + \mu + p = F + e_n\lambda,\qquad \Lambda = (J_xM^{-1}J_x^T)^{-1},\quad
    \mu = \Lambda(J_xM^{-1}C\dot\theta - \dot J_x\dot\theta),\quad p = \Lambda J_xM^{-1}N,\quad
    F = \bar J^T\tau,\ \bar J = M^{-1}J_x^T\Lambda,

(:math:`F = J_x^{-T}\tau` for a square :math:`J_x`). On the surface :math:`\ddot x_n = 0`, so it splits into the
**position-controlled** (free) directions f and the **force-controlled** normal direction:

.. math::
    \Lambda_{ff}\ddot x_f + \mu_f + p_f = F_f, \qquad
    \lambda = \Lambda_{nf}\ddot x_f + \mu_n + p_n - F_n :

the free-direction forces set the motion along the surface, the normal one (given the motion) the contact force.
:func:`hybrid_dynamics` returns every term, :func:`hybrid_accelerations` the motion and the contact force of given
joint torques, :func:`hybrid_torques` the joint torques that produce a wanted free-direction acceleration and a
wanted normal force (the inverse dynamics a hybrid position/force controller runs every tick).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar, check_finite, check_instance, check_se3
from ..chains import (
    Chain,
    ChainSet,
    coriolis_matrix,
    dynamics_terms,
    forward_kinematics,
    link_poses,
    mass_matrix,
    rigid_body_parameters,
    spatial_jacobian,
    spatial_jacobian_dot,
)
from ..constrained import ConstrainedSystem
from ..errors import InputError, ShapeError, SingularConfigurationError
from ..lie import hat_so3, inv_se3
from ._system import HandObjectSystem

__all__ = [
    "HybridDynamics",
    "PlaneConstraint",
    "hybrid_accelerations",
    "hybrid_dynamics",
    "hybrid_torques",
    "internal_wrench_forces",
    "plane_constraint_system",
    "rigid_grasp",
    "squeeze_forces",
]


# ============================================================================================ welded grasps
def rigid_grasp(
    arms: Sequence[Chain] | ChainSet,
    theta: ArrayLike,
    mass: float,
    inertia: ArrayLike,
    *,
    g_po: ArrayLike | None = None,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    atol: float = 1e-6,
    name: str = "",
) -> tuple[HandObjectSystem, FloatArray]:
    r"""Weld a rigid object to the tool frames of one or more arms at the posture θ (MLS §6.2).

    Contact *i* is a ``"rigid"`` contact whose frame is arm *i*'s tool frame at θ:
    :math:`g_{oc_i} = g_{po}^{-1}g_{pt_i}(\theta)`, :math:`g_{t_ic_i} = I`.

    Parameters
    ----------
    arms : sequence of Chain, or ChainSet
        Common base frame *p*; each holds the object with its last link.
    theta : array-like, shape (N,)
        The grasp posture (all arms' joints stacked).
    mass, inertia : float, array-like (3, 3)
        The object's mass and rotational inertia about its centre of mass, in the object frame *o*.
    g_po : array-like, shape (4, 4), optional
        The object frame (at its centre of mass) in *p*; default: at the centroid of the tool points, with the
        axes of *p*. For a tool held by one arm pass :math:`g_{pt}(\theta)g_{to}` (``g_to``: the tool's centre of
        mass frame in the flange frame).
    gravity : array-like, shape (3,)
    atol : float
        Grasp-consistency tolerance of the system (m).

    Returns
    -------
    hand : HandObjectSystem
    g_po : ndarray, shape (4, 4)

    Examples
    --------
    >>> import handdyn as hd
    >>> arm = hd.planar_chain([0.4, 0.3], [1.0, 0.8], gravity=(0.0, 0.0, -9.81))
    >>> hand, g_po = hd.rigid_grasp([arm], [0.3, 0.5], 0.5, 1e-3 * np.eye(3))
    >>> hand.contacts[0].model, hd.hand_jacobian(hand, [0.3, 0.5]).shape
    ('rigid', (6, 2))
    """
    from ..grasp import Contact

    if not isinstance(arms, (ChainSet, list, tuple)):
        raise InputError(f"arms: expected a ChainSet or a sequence of handdyn.Chain, got {type(arms).__name__}")
    chains = arms.chains if isinstance(arms, ChainSet) else tuple(arms)
    if not chains or not all(isinstance(c, Chain) for c in chains):
        raise InputError("arms: expected a non-empty sequence of handdyn.Chain")
    fset = ChainSet(chains, gravity=np.asarray(gravity, dtype=float))
    t = as_array(theta, "theta", (None,), batch=False)
    if t.shape != (fset.n,):
        raise ShapeError(f"theta: expected shape ({fset.n},) (the joints of arms), got {t.shape}")
    check_finite(t, "theta")
    g_pt = forward_kinematics(fset, t)
    if g_po is None:
        g = np.eye(4)
        g[:3, 3] = g_pt[:, :3, 3].mean(axis=0)
    else:
        g = as_array(g_po, "g_po", (4, 4), batch=False)
        check_se3(g, "g_po")
    g_op = inv_se3(g)
    contacts = [Contact(g_op @ g_pt[i], "rigid", name=chains[i].name or f"arm {i + 1}") for i in range(len(chains))]
    hand = HandObjectSystem(fset, contacts, mass, inertia, gravity=gravity, atol=atol, name=name)
    return hand, np.array(g)


def _weld_index(hand: HandObjectSystem, i: int, name: str) -> int:
    if not isinstance(hand, HandObjectSystem):
        raise InputError(f"hand: expected a HandObjectSystem, got {type(hand).__name__}")
    if not (isinstance(i, int | np.integer) and 0 <= i < hand.k):
        raise InputError(f"{name}: expected a contact index in [0, {hand.k}), got {i!r}")
    if hand.contacts[i].model != "rigid" or hand.planar:
        raise InputError(f"{name}: contact {i} is a {hand.contacts[i].model!r} contact; internal wrenches between "
                         "arms need spatial 'rigid' (welded) contacts")
    return int(i)


def internal_wrench_forces(hand: HandObjectSystem, W: ArrayLike, pair: tuple[int, int] = (0, 1)) -> FloatArray:
    r"""The contact forces of an internal wrench between two welded arms: arm *i* applies the wrench *W* to the
    object (at its origin, object coordinates, force first), arm *j* applies −W, the others nothing.

    .. math:: f_{c_i} = G_i^{-1}W,\qquad f_{c_j} = -G_j^{-1}W, \qquad Gf_c = 0,

    with :math:`G_i = \mathrm{Ad}^T_{g_{oc_i}^{-1}}` the contacts' blocks of the grasp map. The 6-dimensional space
    of such forces is :math:`\mathcal N(G)` of a two-arm grasp; the joint torques that add it without moving the
    object are :math:`J_h^Tf_c`.

    Returns
    -------
    ndarray, shape (Σm,)
        Contact-frame components (the wrench each arm applies to the object, in its contact frame).
    """
    check_instance(hand, HandObjectSystem, "hand")
    i = _weld_index(hand, pair[0], "pair[0]")
    j = _weld_index(hand, pair[1], "pair[1]")
    if i == j:
        raise InputError(f"pair: expected two different contacts, got {pair}")
    Wv = as_array(W, "W", (6,), batch=False)
    check_finite(Wv, "W")
    f = np.zeros(hand.m)
    for c, s in ((i, 1.0), (j, -1.0)):
        o = hand.row_offsets[c]
        f[o:o + 6] = s * np.linalg.solve(hand.contacts[c].G, Wv)
    return f


def squeeze_forces(hand: HandObjectSystem, squeeze: float = 0.0, twist: float = 0.0,
                   pair: tuple[int, int] = (0, 1)) -> FloatArray:
    r"""The internal forces that squeeze the object along, and twist it about, the line through two weld points.

    With *u* the unit vector from grasp point *i* to grasp point *j* (object coordinates), arm *i* pushes with the
    force ``squeeze`` · u and the torque ``twist`` · u at its grasp point, arm *j* with the opposite
    (:func:`internal_wrench_forces` with :math:`W = (s u,\ p_i \times s u + t u)`). ``squeeze`` > 0 compresses the
    object (N), ``twist`` is in N·m.
    """
    check_instance(hand, HandObjectSystem, "hand")
    s, t = as_scalar(squeeze, "squeeze"), as_scalar(twist, "twist")
    i = _weld_index(hand, pair[0], "pair[0]")
    j = _weld_index(hand, pair[1], "pair[1]")
    if i == j:
        raise InputError(f"pair: expected two different contacts, got {pair}")
    p_i, p_j = hand.contacts[i].position, hand.contacts[j].position
    d = p_j - p_i
    L = float(np.linalg.norm(d))
    if L < 1e-12:
        raise InputError(f"pair: the grasp points of contacts {i} and {j} coincide; no line to squeeze along")
    u = d / L
    W = np.concatenate([s * u, np.cross(p_i, s * u) + t * u])
    return internal_wrench_forces(hand, W, (i, j))


# ============================================================================================ hybrid position/force
@dataclass(frozen=True, eq=False, init=False)
class PlaneConstraint:
    r"""A plane (a line, for a planar chain) on which a chain's tool point must stay: h(θ) = nᵀ(p₀ − p(θ)) = 0.

    Parameters
    ----------
    point : array-like, shape (3,)
        A point :math:`p_0` of the plane, in the chain's base frame.
    normal : array-like, shape (3,)
        The normal *n* pointing to the free side (away from the material); normalised here. The contact force
        on the tool point is λn, λ > 0 when it presses on the surface.
    g_tc : array-like, shape (4, 4), optional
        The tool point (pen tip) frame in the chain's tool frame (default identity): the constrained point is
        the origin of :math:`g_{st}(\theta)g_{tc}`.
    tangent : array-like, shape (3,), optional
        The first tangent axis :math:`t_1` of the surface frame (projected onto the plane); default: for a normal
        in the xy plane, n turned by −90° about z (so that a planar chain has axes (t, n, z)), else the unit
        vector of the plane closest to the x axis.
    """

    point: FloatArray
    normal: FloatArray
    g_tc: FloatArray
    R_s: FloatArray = field(repr=False)  # [t1 t2 n], the surface axes

    def __init__(self, point: ArrayLike, normal: ArrayLike, g_tc: ArrayLike | None = None,
                 tangent: ArrayLike | None = None) -> None:
        p0 = as_array(point, "point", (3,), batch=False)
        n = as_array(normal, "normal", (3,), batch=False)
        check_finite(p0, "point")
        check_finite(n, "normal")
        ln = float(np.linalg.norm(n))
        if ln < 1e-12:
            raise InputError("normal: expected a nonzero vector")
        n = n / ln
        if tangent is None:
            t1 = np.array([n[1], -n[0], 0.0]) if abs(n[2]) < 1e-12 else np.array([1.0, 0.0, 0.0])
        else:
            t1 = as_array(tangent, "tangent", (3,), batch=False)
        t1 = t1 - (t1 @ n) * n
        if float(np.linalg.norm(t1)) < 1e-9:
            t1 = np.array([0.0, 1.0, 0.0]) - n[1] * n
        t1 /= np.linalg.norm(t1)
        R = np.column_stack([t1, np.cross(n, t1), n])
        tc = np.eye(4) if g_tc is None else as_array(g_tc, "g_tc", (4, 4), batch=False)
        check_se3(tc, "g_tc")
        for k, v in (("point", p0), ("normal", n), ("g_tc", tc), ("R_s", R)):
            v = np.array(v, dtype=float)
            v.setflags(write=False)
            object.__setattr__(self, k, v)

    def __repr__(self) -> str:
        return (f"<PlaneConstraint through {np.array2string(self.point, precision=4)}, normal "
                f"{np.array2string(self.normal, precision=4)}>")


def _is_planar(chain: Chain) -> bool:
    """All joints move the chain in the xy plane (revolute about z, prismatic in xy)."""
    X = np.asarray(chain.twists)
    return bool(np.all(np.abs(X[:, [2, 3, 4]]) < 1e-12))


def _check_plane(chain: object, surface: object) -> tuple[Chain, PlaneConstraint]:
    if not isinstance(chain, Chain):
        raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
    if not isinstance(surface, PlaneConstraint):
        raise InputError(f"surface: expected a handdyn.PlaneConstraint, got {type(surface).__name__}")
    return chain, surface


def _tip(chain: Chain, surface: PlaneConstraint, t: FloatArray, dt: FloatArray | None
         ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
    """p, J_p, J_ω (spatial) and, with θ̇, their derivatives J̇_p, J̇_ω."""
    p = (forward_kinematics(chain, t) @ surface.g_tc)[:3, 3]
    Js = spatial_jacobian(chain, t)
    Jw = Js[3:]
    Jp = Js[:3] - hat_so3(p) @ Jw
    if dt is None:
        return p, Jp, Jw, None, None
    dJs = spatial_jacobian_dot(chain, t, dt)
    pdot = Jp @ dt
    dJw = dJs[3:]
    dJp = dJs[:3] - hat_so3(pdot) @ Jw - hat_so3(p) @ dJw
    return p, Jp, Jw, dJp, dJw


def plane_constraint_system(chain: Chain, surface: PlaneConstraint, *, name: str = "") -> ConstrainedSystem:
    r"""The chain with its tool point on the plane, as a :class:`handdyn.ConstrainedSystem` (MLS (6.5)).

    q = θ, :math:`M, C, N` of the chain, the single holonomic constraint
    :math:`h(\theta) = n^T(p_0 - p(\theta))` with :math:`A = -n^TJ_p`, :math:`\dot A = -n^T\dot J_p`, and the
    energy :math:`\tfrac12\dot\theta^TM\dot\theta - \sum_i m_i\,g^Tp_{c_i}(\theta)` (so that
    :func:`handdyn.simulate` records it). The multiplier is the normal contact force (module docstring).
    """
    chain, surface = _check_plane(chain, surface)
    n_vec = surface.normal
    coms = np.array([rigid_body_parameters(M)[1] for M in chain.link_inertias])
    masses = np.array([rigid_body_parameters(M)[0] for M in chain.link_inertias])
    grav = np.asarray(chain.gravity, dtype=float)

    def h(q: FloatArray) -> FloatArray:
        p = (forward_kinematics(chain, q) @ surface.g_tc)[:3, 3]
        return np.array([n_vec @ (surface.point - p)])

    def A(q: FloatArray) -> FloatArray:
        return -(n_vec @ _tip(chain, surface, q, None)[1])[None, :]

    def Adot(q: FloatArray, dq: FloatArray) -> FloatArray:
        dJp = _tip(chain, surface, q, dq)[3]
        assert dJp is not None
        return -(n_vec @ dJp)[None, :]

    def energy(q: FloatArray, dq: FloatArray) -> float:
        L = link_poses(chain, q)
        pc = np.einsum("nij,nj->ni", L[:, :3, :3], coms) + L[:, :3, 3]
        return float(0.5 * dq @ mass_matrix(chain, q) @ dq - masses @ (pc @ grav))

    def terms(q: FloatArray, dq: FloatArray) -> tuple[FloatArray, ...]:
        M, C, N = dynamics_terms(chain, q, dq)
        _, Jp, _, dJp, _ = _tip(chain, surface, q, dq)
        assert dJp is not None
        return M, C, N, -(n_vec @ Jp)[None, :], -(n_vec @ dJp)[None, :]

    return ConstrainedSystem(
        mass=lambda q: mass_matrix(chain, q),
        coriolis=lambda q, dq: coriolis_matrix(chain, q, dq),
        forces=lambda q, dq: dynamics_terms(chain, q, dq)[2],
        constraint=A,
        constraint_dot=Adot,
        n=chain.n,
        k=1,
        holonomic=h,
        energy=energy,
        coordinates=chain.joint_names,
        name=name or f"{chain.name or 'chain'} on a plane",
        terms=terms,
    )


class HybridDynamics(NamedTuple):
    r"""The operational-space form :math:`\Lambda\ddot x + \mu + p = F + e_n\lambda` of a chain on a plane, and
    its split into free (position-controlled) and normal (force-controlled) directions. Task coordinates: the tool
    point's velocity and the angular velocity in the surface axes (6; planar chains 3: (v_t, v_n, ω_z))."""

    Lambda: FloatArray  # (k, k) task-space inertia
    mu: FloatArray  # (k,) velocity terms Λ(J M⁻¹ C θ̇ − J̇ θ̇)
    p: FloatArray  # (k,) gravity (and other N) terms Λ J M⁻¹ N
    J: FloatArray  # (k, n) task Jacobian J_x
    dJ_dtheta: FloatArray  # (k,) J̇_x θ̇
    Jbar: FloatArray  # (n, k) dynamically consistent inverse M⁻¹ J_xᵀ Λ (F = Jbarᵀ τ)
    free: tuple[int, ...]  # indices of the free task directions
    normal: int  # index of the normal direction
    M: FloatArray  # (n, n) joint-space inertia
    h: float  # constraint value nᵀ(p₀ − p(θ)) (0 on the surface)
    dh: float  # its rate


def hybrid_dynamics(chain: Chain, theta: ArrayLike, dtheta: ArrayLike, surface: PlaneConstraint
                    ) -> HybridDynamics:
    r"""The operational-space dynamics of a chain whose tool point is on a plane, split into position- and
    force-controlled directions (module docstring; MLS §6.2).

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (n,)
    surface : PlaneConstraint

    Returns
    -------
    HybridDynamics

    Raises
    ------
    SingularConfigurationError
        If :math:`J_xM^{-1}J_x^T` is singular (fewer joints than task coordinates, or a singular posture).
    """
    chain, surface = _check_plane(chain, surface)
    t = as_array(theta, "theta", (chain.n,), batch=False)
    dt = as_array(dtheta, "dtheta", (chain.n,), batch=False)
    check_finite(t, "theta")
    check_finite(dt, "dtheta")
    p_tip, Jp, Jw, dJp, dJw = _tip(chain, surface, t, dt)
    assert dJp is not None and dJw is not None
    planar = _is_planar(chain) and abs(surface.normal[2]) < 1e-12
    # planar: axes (t, n, z), task (v_t, v_n, ω_z); spatial: axes (t1, t2, n), task (v, ω) in them
    Rs = np.column_stack([surface.R_s[:, 0], surface.normal, [0.0, 0.0, 1.0]]) if planar else surface.R_s
    J6 = np.vstack([Rs.T @ Jp, Rs.T @ Jw])
    dJ6 = np.vstack([Rs.T @ dJp, Rs.T @ dJw])
    rows = [0, 1, 5] if planar else list(range(6))
    Jx, dJx = J6[rows], dJ6[rows]
    normal = 1 if planar else 2
    if Jx.shape[0] > chain.n:
        raise SingularConfigurationError(
            f"chain: {chain.n} joints cannot move the tool point along all {Jx.shape[0]} task directions; the "
            "operational-space inertia (J M^-1 J^T)^-1 does not exist")
    M, C, N = dynamics_terms(chain, t, dt)
    MiJt = np.linalg.solve(M, Jx.T)
    Linv = Jx @ MiJt
    s = np.linalg.svd(Linv, compute_uv=False)
    if s[-1] <= 1e-12 * s[0]:
        raise SingularConfigurationError(
            f"J_x M^-1 J_x^T is singular at this configuration (condition number {s[0] / max(s[-1], 1e-300):.3g}): "
            "the tool point cannot move in some task direction")
    Lam = np.linalg.inv(Linv)
    Lam = 0.5 * (Lam + Lam.T)
    Jbar = MiJt @ Lam
    mu = Jbar.T @ (C @ dt) - Lam @ (dJx @ dt)
    pN = Jbar.T @ N
    free = tuple(i for i in range(Jx.shape[0]) if i != normal)
    hval = float(surface.normal @ (surface.point - p_tip))
    dh = float(-(surface.normal @ (Jp @ dt)))
    return HybridDynamics(Lam, mu, pN, Jx, dJx @ dt, Jbar, free, normal, M, hval, dh)


def hybrid_accelerations(chain: Chain, theta: ArrayLike, dtheta: ArrayLike, surface: PlaneConstraint,
                         tau: ArrayLike) -> tuple[FloatArray, float, FloatArray]:
    r"""The motion and the contact force under joint torques τ, from the split form:
    :math:`\ddot x_f = \Lambda_{ff}^{-1}(F_f - \mu_f - p_f)`, :math:`\lambda = \Lambda_{nf}\ddot x_f + \mu_n + p_n -
    F_n`, and :math:`\ddot\theta = M^{-1}(\tau + J_x^Te_n\lambda - C\dot\theta - N)`.

    Returns
    -------
    ddx_free : ndarray, shape (k − 1,)
        Accelerations of the free task coordinates (tangential, and angular).
    force : float
        λ, the normal contact force (> 0 pressing).
    ddtheta : ndarray, shape (n,)
    """
    hd_ = hybrid_dynamics(chain, theta, dtheta, surface)
    tq = as_array(tau, "tau", (chain.n,), batch=False)
    check_finite(tq, "tau")
    F = hd_.Jbar.T @ tq
    f, nidx = list(hd_.free), hd_.normal
    L = hd_.Lambda
    a_f = np.linalg.solve(L[np.ix_(f, f)], F[f] - hd_.mu[f] - hd_.p[f])
    lam = float(L[nidx, f] @ a_f + hd_.mu[nidx] + hd_.p[nidx] - F[nidx])
    t = np.asarray(theta, dtype=float)
    dt = np.asarray(dtheta, dtype=float)
    M, C, N = dynamics_terms(chain, t, dt)
    ddth = np.linalg.solve(M, tq + hd_.J[nidx] * lam - C @ dt - N)
    return np.asarray(a_f, dtype=float), lam, np.asarray(ddth, dtype=float)


def hybrid_torques(chain: Chain, theta: ArrayLike, dtheta: ArrayLike, surface: PlaneConstraint,
                   ddx_free: ArrayLike, force: float, *, tau_null: ArrayLike | None = None) -> FloatArray:
    r"""Joint torques for a wanted acceleration along the free directions and a wanted normal contact force
    (hybrid position/force inverse dynamics, MLS §6.2):

    .. math::
        F_f = \Lambda_{ff}\ddot x_f + \mu_f + p_f,\quad F_n = \Lambda_{nf}\ddot x_f + \mu_n + p_n - \lambda_d,
        \quad \tau = J_x^TF + (I - J_x^T\bar J^T)\tau_0

    (the last term only for a redundant chain: it moves the null space without changing the task motion or the
    force).

    Parameters
    ----------
    ddx_free : array-like, shape (k − 1,)
        Wanted accelerations of the free task coordinates, in the order of ``HybridDynamics.free``.
    force : float
        Wanted normal force λ_d (> 0 pressing).
    tau_null : array-like, shape (n,), optional
        τ₀ of the null-space term.
    """
    force = as_scalar(force, "force")
    hd_ = hybrid_dynamics(chain, theta, dtheta, surface)
    f, nidx = list(hd_.free), hd_.normal
    a_f = as_array(ddx_free, "ddx_free", (len(f),), batch=False)
    check_finite(a_f, "ddx_free")
    L = hd_.Lambda
    F = np.zeros(L.shape[0])
    F[f] = L[np.ix_(f, f)] @ a_f + hd_.mu[f] + hd_.p[f]
    F[nidx] = L[nidx, f] @ a_f + hd_.mu[nidx] + hd_.p[nidx] - float(force)
    tau = hd_.J.T @ F
    if tau_null is not None:
        t0 = as_array(tau_null, "tau_null", (chain.n,), batch=False, finite=True)
        tau = tau + t0 - hd_.J.T @ (hd_.Jbar.T @ t0)
    return np.asarray(tau, dtype=float)
