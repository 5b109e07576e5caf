r"""The grasp controller's checks: force closure at construction, the rank, manipulability and conditioning of the hand
Jacobian, and messages that say which finger, which cause and which object motions (MLS §5.3, §6.3).

J_h is block diagonal (finger c makes contact c), so its singular values are those of the fingers' blocks J_c and a
singular J_h is always a finger that cannot move its contact frame along some constrained direction: either the
fingertip cannot translate in some direction (a stretched-out, straight finger or another kinematic singularity of
the finger: the translational rows of J_c lose rank) or it cannot turn about the contact normal (a soft finger whose
joint axes leave the torsion about that normal unreachable). A nonmanipulable grasp is one whose allowable object
twists :math:`\mathcal V = \{V : G^TV \in \mathcal R(J_h)\}` (MLS §6.3) are not all twists: the forbidden ones are
the row space of :math:`(I - J_hJ_h^+)G^T`, reported as screws (axis, point, pitch).
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ..errors import NotForceClosureError, SingularConfigurationError
from ..hand import HandObjectSystem, JacobianCondition, jacobian_condition

__all__: list[str] = []

RANK_RTOL = 1e-9  # singular values below this fraction of the largest count as zero (as in handdyn.hand)


def worst_finger(hand: HandObjectSystem, c: JacobianCondition) -> str:
    """Which finger has the smallest singular value, in words."""
    return (f"{c.who(hand)} has the smallest singular value {c.sigma_min[c.finger]:.3g} (J_h's largest is "
            f"{c.sigma_max:.3g})")


def singular_message(hand: HandObjectSystem, c: JacobianCondition, cond_max: float) -> str:
    """The message of a singular / ill-conditioned J_h: the finger with the smallest singular value and the cause
    (:meth:`handdyn.hand.JacobianCondition.cause`)."""
    return (f"J_h is singular at this configuration (condition number {c.cond:.3g} > cond_max = {cond_max:g}): "
            f"{c.who(hand)} (contact {c.finger}) limits it, smallest singular value {c.sigma_min[c.finger]:.3g} "
            f"against J_h's largest {c.sigma_max:.3g}: {c.cause(hand)}")


def describe_twist(V: FloatArray, planar: bool) -> str:
    """A twist (v, ω) as a screw in words: a translation, or a rotation about an axis through a point."""
    if planar:
        V = np.array([V[0], V[1], 0.0, 0.0, 0.0, V[2]])
    v, w = V[:3], V[3:]
    nw = float(np.linalg.norm(w))

    def vec(x: FloatArray) -> str:
        return "(" + ", ".join(f"{a:.3g}" + "" for a in np.where(np.abs(x) < 1e-12, 0.0, x)) + ")"

    if nw < 1e-9 * max(float(np.linalg.norm(v)), 1e-300):
        return f"translation along {vec(v / np.linalg.norm(v))}"
    q = np.cross(w, v) / nw**2
    h = float(w @ v) / nw**2
    pitch = f", pitch {h:.3g} m/rad" if abs(h) > 1e-9 else ""
    return f"rotation about the axis along {vec(w / nw)} through {vec(q)}{pitch}"


def check_hand_jacobian(hand: HandObjectSystem, J: FloatArray, G: FloatArray,
                        cond_max: float) -> None:
    """Refuse a nonmanipulable grasp (naming the object motions it cannot produce) or a singular / ill-conditioned
    J_h (naming the finger and the cause)."""
    c = jacobian_condition(hand, J)
    U, s, _ = np.linalg.svd(J)
    rank = int(np.sum(s > RANK_RTOL * max(float(s[0]) if s.size else 0.0, 1e-300)))
    if rank < hand.m:
        Ur = U[:, :rank]
        B = G.T - Ur @ (Ur.T @ G.T)  # (I - J J⁺) Gᵀ
        _, sb, Vbt = np.linalg.svd(B)
        bad = Vbt[: int(np.sum(sb > RANK_RTOL * max(float(np.linalg.norm(G, 2)), 1e-300)))]
        if bad.shape[0]:
            motions = "; ".join(describe_twist(b, hand.planar) for b in bad)
            raise SingularConfigurationError(
                f"J_h is singular at this configuration (rank {rank} of {hand.m}) and the grasp is not "
                f"manipulable (allowable twists H != I, MLS 6.3): the fingers cannot produce these object motions "
                f"(body twists (v, w) of the object frame): {motions}. "
                + singular_message(hand, c, cond_max).split(": ", 1)[1]
                + "; controlling such a grasp needs the reduced coordinates of hd.redundant_dynamics"
            )
    if not c.cond <= cond_max:
        raise SingularConfigurationError(singular_message(hand, c, cond_max)
                                         + " (pass allow_singular=True to build the controller anyway)")


def check_force_closure(hand: HandObjectSystem) -> None:
    """Refuse a grasp that is not force-closure, with the verdict and what the contact geometry shows."""
    from ..grasp import force_closure

    fc = force_closure(hand.contacts, check=False)
    if fc.is_force_closure:
        return
    hints = []
    if not hand.planar:
        g_oc = hand.g_oc
        pts, nrm = g_oc[:, :3, 3], g_oc[:, :3, 2]
        sp = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        sn = np.linalg.svd(nrm, compute_uv=False)
        if hand.k >= 2 and sp[1] <= 1e-3 * max(sp[0], 1e-300):
            hints.append("the contact points are (nearly) on one line")
        elif hand.k >= 4 and sp[2] <= 1e-3 * max(sp[0], 1e-300):
            hints.append("the contact points are (nearly) in one plane")
        if sn[1] <= 1e-3 * sn[0]:
            hints.append("the contact normals are (nearly) parallel")
        elif sn[2] <= 1e-3 * sn[0]:
            hints.append("the contact normals are (nearly) in one plane")
    raise NotForceClosureError(
        f"hand: the grasp is not force-closure ({fc.reason}; quality {fc.quality:.3g})"
        + (f": {'; '.join(hints)}" if hints else "")
        + ". Some object wrenches cannot be resisted by any contact forces; pass allow_not_force_closure=True to "
        "control it anyway"
    )
