r"""The grasp controller of a redundant hand (MLS §6.3 with §6.5.1): J_h (m × N) of full row rank, m < N.

The finger velocities are no longer fixed by the object's: :math:`J_h\dot\theta = G^TV` leaves the internal motions
:math:`\mathcal N(J_h)` (spanned by :math:`K_h`, :func:`handdyn.hand.hand_null_space`) free. The controller takes
the commanded object acceleration *a* of the square law and contact forces *f* with :math:`Gf = M_oa + C_oV + N_o`
(method 1 or 2, unchanged), and a posture acceleration :math:`\ddot\theta_N` for the internal motions, and commands

.. math::
    \ddot\theta^* = J_h^+(G^Ta - \dot J_h\dot\theta) + (I - J_h^+J_h)\ddot\theta_N, \qquad
    \tau = J_h^Tf + M_f\ddot\theta^* + C_f\dot\theta + N_f
         = \underbrace{J_h^Tf + M_fJ_h^+(G^Ta - \dot J_h\dot\theta) + C_f\dot\theta + N_f}_{\text{object task}}
         + \underbrace{M_f(I - J_h^+J_h)\ddot\theta_N}_{\tau_N},

with :math:`J_h^+ = J_h^T(J_hJ_h^T)^{-1}` and θ̇ the measured finger velocities made consistent with the grasp
constraint (:math:`\dot\theta + J_h^+(G^TV - J_h\dot\theta)`, its part in :math:`\mathcal N(J_h)` kept).

*Closed loop.* (θ̈*, a, f) satisfy the finger equations :math:`M_f\ddot\theta + C_f\dot\theta + N_f =
\tau - J_h^Tf`, the object's :math:`M_o\dot V + C_oV + N_o = Gf` and the differentiated constraint
:math:`J_h\ddot\theta + \dot J_h\dot\theta = G^T\dot V` (as :math:`J_h(I - J_h^+J_h) = 0` and
:math:`J_hJ_h^+ = I`). The constrained dynamics (MLS (6.19)) have unique accelerations, and unique contact forces
when J_h has full row rank (:math:`\mathcal N(J_h^T) = 0`), so the plant's are exactly these: :math:`\dot V = a =
a_d - K_ve_V - K_pe_g`, the closed loop of the square law (MLS (6.40)), whatever :math:`\ddot\theta_N`. The
null-space torque :math:`\tau_N` changes θ̈ by :math:`(I - J_h^+J_h)\ddot\theta_N \in \mathcal N(J_h)` and
leaves V̇ and f as they are: it does no work on the object. For a square J_h, :math:`J_h^+ = J_h^{-1}`,
:math:`\tau_N = 0` and the law is the square one (θ̈* = XV̇ + ẊV).

*The posture task* (the gains are the controller's parameters):

.. math::
    \ddot\theta_N = -K_{N,v}\dot\theta - K_{N,p}(\theta - \theta_{\mathrm{nom}})
      - k_{\mathrm{lim}}\nabla\phi_{\mathrm{lim}}(\theta) + k_{\mathrm{man}}\nabla\textstyle\sum_c\log w_c(\theta),

with :math:`\phi_{\mathrm{lim}} = \sum_i \frac{(u_i - l_i)^2}{4(u_i - \theta_i)(\theta_i - l_i)}` (1 at the middle
of each joint's range, infinite at its limits; off without joint limits) and the manipulability
:math:`w_c = \sqrt{\det J_cJ_c^T}` of finger c at its contact (MLS §3.4; its log-gradient
:math:`\mathrm{tr}(J_c^+\partial J_c/\partial\theta_j)` grows without bound towards a singular finger posture).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .. import _compiled as _k
from .._validation import FloatArray
from ..chains import dynamics_terms
from ..hand import GraspState, HandObjectSystem, hand_jacobian, hand_jacobian_dot
from ..lie import lift_se2

__all__: list[str] = []


class RedundantTerms(NamedTuple):
    """What one tick of the redundant law needs (see the module docstring)."""

    J_h: FloatArray  # (m, N)
    J_pinv: FloatArray  # (N, m) J_h⁺
    dtheta: FloatArray  # (N,) θ̇ consistent with the grasp constraint
    Jd_dtheta: FloatArray  # (m,) J̇_h θ̇
    M_f: FloatArray
    C_f: FloatArray
    N_f: FloatArray
    M_o: FloatArray
    C_o: FloatArray
    N_o: FloatArray
    grad_log_w: FloatArray  # (N,) ∇ Σ_c log w_c
    sigma: FloatArray  # (2, k) smallest and largest singular value of each finger block
    status: int


def contact_structure(hand: HandObjectSystem) -> tuple[np.ndarray, np.ndarray]:
    """The row offsets (k + 1,) and the twist component of every constraint row (m,) of the hand's contacts, as
    the compiled kernels take them (from the public ``row_offsets`` and ``rows``)."""
    offs = np.array(hand.row_offsets, dtype=np.int64)
    comp = np.array([q for rows in hand.rows for q in rows], dtype=np.int64)
    return offs, comp


def grasp_pack(hand: HandObjectSystem, structure: tuple[np.ndarray, np.ndarray], cs: GraspState
               ) -> tuple[Any, ...]:
    """The plain tuple of a :class:`handdyn._compiled.GraspPack` for the hand with the grasp state's frames."""
    return (structure[0], structure[1], cs.g_oc, cs.g_tc, cs.G, hand.body.mass, hand.body.inertia, hand.planar,
            hand.atol)


def redundant_terms(hand: HandObjectSystem, structure: tuple[np.ndarray, np.ndarray], grasp: GraspState,
                    theta: FloatArray, dtheta: FloatArray, g_po: FloatArray, V: FloatArray, check: bool
                    ) -> RedundantTerms:
    """The compiled terms (:func:`handdyn._compiled.redundant_tick_terms`); ``status`` as there."""
    N, m, d, k = hand.n, hand.m, hand.dim, hand.k
    g4 = np.ascontiguousarray(lift_se2(g_po)) if hand.planar else g_po
    out = (np.empty((m, N)), np.empty((m, m)), np.empty((N, m)), np.empty(N), np.empty(m), np.empty((N, N)),
           np.empty((N, N)), np.empty(N), np.empty((d, d)), np.empty((d, d)), np.empty(d), np.empty(N),
           np.empty((2, k)))
    status = _k.redundant_tick_terms(tuple(hand.fingers.packed), grasp_pack(hand, structure, grasp),
                                     theta, dtheta, g4, g_po, V, check, out)
    J, _L, Jp, dth, Jd, Mf, Cf, Nf, Mo, Co, No, grad, sig = out
    return RedundantTerms(J, Jp, dth, Jd, Mf, Cf, Nf, Mo, Co, No, grad, sig, int(status))


def redundant_terms_numpy(hand: HandObjectSystem, grasp: GraspState, theta: FloatArray, dtheta: FloatArray,
                          g_po: FloatArray, V: FloatArray) -> RedundantTerms:
    """The same terms from the public NumPy functions of :mod:`handdyn.hand` and :mod:`handdyn.chains` (the
    cross-check of the compiled kernel in the tests): SVDs, a dense pseudo-inverse, J̇_h and ∂J_h/∂θ_j by
    :func:`handdyn.hand_jacobian_dot`."""
    J = hand_jacobian(hand, theta, g_po, contacts=grasp)
    Jp: FloatArray = np.asarray(np.linalg.pinv(J), dtype=float)
    dth = dtheta + Jp @ (grasp.G.T @ V - J @ dtheta)
    dJ = hand_jacobian_dot(hand, theta, dth, g_po, V, contacts=grasp)
    M_f, C_f, N_f = dynamics_terms(hand.fingers, theta, dth)
    M_o, C_o, N_o = hand.object_terms(g_po, V)
    grad = np.zeros(hand.n)
    sig = np.zeros((2, hand.k))
    zero = np.zeros(hand.dim)
    for c, (sl, r0, r1) in enumerate(zip(hand.fingers.slices(), hand.row_offsets[:-1], hand.row_offsets[1:])):
        Jc = J[r0:r1, sl]
        s = np.linalg.svd(Jc, compute_uv=False)
        sig[:, c] = (s[-1] if Jc.shape[0] <= Jc.shape[1] else 0.0), s[0]
        Jcp = np.linalg.pinv(Jc)
        for j in range(sl.start, sl.stop):
            e = np.zeros(hand.n)
            e[j] = 1.0
            dJc = hand_jacobian_dot(hand, theta, e, g_po, zero, contacts=grasp)[r0:r1, sl]
            grad[j] = np.trace(Jcp @ dJc)
    return RedundantTerms(J, Jp, dth, dJ @ dth, M_f, C_f, N_f, M_o, C_o, N_o, grad, sig, 0)


def limit_gradient(theta: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    r""":math:`\nabla\phi_{\mathrm{lim}}` (module docstring), with θ kept at least 0.1 % of the range inside the
    limits (beyond them the barrier would change sign)."""
    span = upper - lower
    eps = 1e-3 * span
    t = np.clip(theta, lower + eps, upper - eps)
    return np.asarray(span**2 * (2.0 * t - upper - lower) / (4.0 * (upper - t) ** 2 * (t - lower) ** 2),
                      dtype=float)


def null_space_acceleration(theta: FloatArray, dtheta: FloatArray, theta_nom: FloatArray, Kp: float, Kv: float,
                            limits: FloatArray | None, k_lim: float, grad_log_w: FloatArray, k_man: float
                            ) -> FloatArray:
    """The posture acceleration θ̈_N of the module docstring (before its projection onto N(J_h))."""
    acc = -Kv * dtheta - Kp * (theta - theta_nom)
    if limits is not None and k_lim:
        acc -= k_lim * limit_gradient(theta, limits[0], limits[1])
    if k_man:
        acc += k_man * grad_log_w
    return np.asarray(acc, dtype=float)


def redundant_accelerations(rt: RedundantTerms, G: FloatArray, a: FloatArray, acc_N: FloatArray
                            ) -> tuple[FloatArray, FloatArray]:
    """θ̈* = J_h⁺(Gᵀa − J̇_hθ̇) + (I − J_h⁺J_h)θ̈_N, and its null-space part (I − J_h⁺J_h)θ̈_N."""
    Jp = rt.J_pinv
    null = acc_N - Jp @ (rt.J_h @ acc_N)
    return Jp @ (G.T @ a - rt.Jd_dtheta) + null, null
