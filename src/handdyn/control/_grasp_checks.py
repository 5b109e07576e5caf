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

from .. import _compiled as _k
from .._validation import FloatArray
from ..errors import NotForceClosureError, SingularConfigurationError
from ..hand import HandObjectSystem

__all__: list[str] = []

RANK_RTOL = 1e-9  # singular values below this fraction of the largest count as zero (as in handdyn.hand)


def block_singular_values(J: FloatArray, hand: HandObjectSystem, structure: tuple[np.ndarray, np.ndarray]
                          ) -> FloatArray:
    """The smallest and largest singular value of every finger block of J_h, shape (2, k) (compiled, exact)."""
    sig = np.empty((2, hand.k))
    _k.jh_block_singular_values(np.ascontiguousarray(J), structure[0],
                                np.asarray(hand.fingers.offsets, dtype=np.int64), sig[0], sig[1])
    return sig


def _label(hand: HandObjectSystem, c: int) -> str:
    name = hand.fingers.chains[c].name or hand.contacts[c].name
    return f"finger {c}" + (f" ({name!r})" if name else "")


def worst_finger(hand: HandObjectSystem, sigma: FloatArray) -> str:
    """Which finger has the smallest singular value, in words."""
    c = int(np.argmin(sigma[0]))
    return (f"{_label(hand, c)} has the smallest singular value {sigma[0, c]:.3g} (its block's largest is "
            f"{sigma[1, c]:.3g}; J_h's largest is {sigma[1].max():.3g})")


def _finger_cause(hand: HandObjectSystem, J: FloatArray, c: int) -> str:
    """Why the block of finger c is (nearly) singular: translation or torsion."""
    sl = hand.fingers.slices()[c]
    r0, r1 = hand.row_offsets[c], hand.row_offsets[c + 1]
    Jc = J[r0:r1, sl]
    comps = np.array(hand.rows[c])
    s = np.linalg.svd(Jc, compute_uv=False)
    smin = float(s[-1]) if Jc.shape[0] <= Jc.shape[1] else 0.0
    trans = comps < 3
    if Jc.shape[0] > Jc.shape[1]:
        return (f"its contact has {Jc.shape[0]} constrained directions but the finger only {Jc.shape[1]} joints, so "
                "some contact motions are produced by no joint (the contact over-constrains the finger)")
    Jt = Jc[trans]
    U, st, _ = np.linalg.svd(Jt)
    if Jt.shape[0] and (Jt.shape[0] > Jt.shape[1] or st[-1] <= 2.0 * smin + 1e-300):
        u = U[:, Jt.shape[0] - 1] if Jt.shape[0] <= Jt.shape[1] else U[:, -1]
        return ("its fingertip cannot move along the contact-frame direction "
                f"({', '.join(f'{x:.3g}' for x in u)}): a stretched-out (straight) finger or another kinematic "
                f"singularity of the finger (the translational rows of its Jacobian lose rank, smallest singular "
                f"value {st[-1] if Jt.shape[0] <= Jt.shape[1] else 0.0:.3g})")
    return ("its fingertip moves freely but cannot turn about the contact normal: its joint axes and this contact "
            "normal leave the soft-finger torsion unreachable (the torsion row of its Jacobian is nearly a "
            "combination of the others; move the contact, or use point contacts)")


def singular_message(hand: HandObjectSystem, J: FloatArray, sigma: FloatArray, cond: float, cond_max: float) -> str:
    """The message of a singular / ill-conditioned J_h: the finger with the smallest singular value and the cause."""
    c = int(np.argmin(sigma[0]))
    return (f"J_h is singular at this configuration (condition number {cond:.3g} > cond_max = {cond_max:g}): "
            f"{_label(hand, c)} (contact {c}) limits it, smallest singular value {sigma[0, c]:.3g} against J_h's "
            f"largest {sigma[1].max():.3g}: {_finger_cause(hand, J, c)}")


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
                        structure: tuple[np.ndarray, np.ndarray], cond_max: float) -> None:
    """Refuse a nonmanipulable grasp (naming the object motions it cannot produce) or a singular / ill-conditioned
    J_h (naming the finger and the cause)."""
    sigma = block_singular_values(J, hand, structure)
    lo = float(sigma[0].min())
    cond = float(sigma[1].max()) / lo if lo > 0 else float("inf")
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
                + singular_message(hand, J, sigma, cond, cond_max).split(": ", 1)[1]
                + "; controlling such a grasp needs the reduced coordinates of hd.redundant_dynamics"
            )
    if not cond <= cond_max:
        raise SingularConfigurationError(singular_message(hand, J, sigma, cond, cond_max)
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
