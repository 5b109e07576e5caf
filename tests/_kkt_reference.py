"""An independent full-system reference for hand-object systems with any contact models (point, soft, rigid and
their mixtures), used by test_redundant.py and test_cooperative.py.

Fingers: Pinocchio (crba, rnea, LOCAL_WORLD_ALIGNED frame Jacobians and classical accelerations); URDF chains use
their own Pinocchio model, POE chains (SCARA fingers, planar arms) a Pinocchio model built here joint by joint from
the chain's twists and link inertias. Object: Newton–Euler in body coordinates written here. Constraints: for every
force component a contact transmits, the finger's material point at the contact moves like the object's along the
contact axis (force rows), or the finger's angular velocity equals the object's about it (torque rows: the torsion
of a soft finger, all three for a weld). The KKT system is solved with ``hd.solve_constrained(...,
dependent="lstsq")``, whose minimum-norm multipliers are the contact forces orthogonal to the indeterminate ones.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pinocchio as pin

import handdyn as hd


def pinocchio_from_chain(chain: hd.Chain) -> tuple[Any, int]:
    """A Pinocchio model of a POE chain (twists in the base frame at θ = 0), and the id of its tool frame."""
    model = pin.Model()
    parent, g_prev = 0, np.eye(4)
    for i, xi in enumerate(np.asarray(chain.twists)):
        v, w = xi[:3], xi[3:]
        if np.linalg.norm(w) > 1e-12:  # revolute: xi = (-w x q, w), q = w x v / |w|^2
            axis, q, joint = w, np.cross(w, v) / (w @ w), pin.JointModelRZ()
        else:
            axis, q, joint = v, np.zeros(3), pin.JointModelPZ()
        z = axis / np.linalg.norm(axis)
        ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = ref - (ref @ z) * z
        x /= np.linalg.norm(x)
        g_j = hd.make_se3(np.column_stack([x, np.cross(z, x), z]), q)
        jid = model.addJoint(parent, joint, pin.SE3(np.linalg.inv(g_prev) @ g_j), f"j{i}")
        m, com, Ic = hd.chains.rigid_body_parameters(chain.link_inertias[i])
        g_jl = np.linalg.inv(g_j) @ chain.link_frames[i]
        R = g_jl[:3, :3]
        model.appendBodyToJoint(jid, pin.Inertia(m, R @ com + g_jl[:3, 3], R @ Ic @ R.T), pin.SE3.Identity())
        parent, g_prev = jid, g_j
    fid = model.addFrame(pin.Frame("tool", parent, pin.SE3(np.linalg.inv(g_prev) @ chain.g_st0),
                                   pin.FrameType.OP_FRAME))
    return model, fid


class FingerModel:
    """One finger in Pinocchio: model, data, tool frame id, pose of Pinocchio's world in the palm frame."""

    def __init__(self, chain: hd.Chain, gravity: np.ndarray) -> None:
        b = chain.pinocchio
        if b is not None:
            self.model = b.model.copy()
            self.fid = b.tip_frame
            self.g_bw = np.asarray(b.g_bw)
            self.q_of = b.q_of_theta
        else:
            self.model, self.fid = pinocchio_from_chain(chain)
            self.g_bw = np.eye(4)
            self.q_of = lambda t: np.asarray(t, dtype=float)
        self.model.gravity.linear = self.g_bw[:3, :3].T @ gravity
        self.data = self.model.createData()


def finger_models(hand: hd.HandObjectSystem) -> list[FingerModel]:
    return [FingerModel(c, np.asarray(hand.gravity)) for c in hand.fingers.chains]


def kkt_terms(hand: hd.HandObjectSystem, fm: list[FingerModel], theta: np.ndarray, dtheta: np.ndarray,
              g_po: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M (n+6, n+6), h (n+6) (bias: C ν + N), A (rows, n+6), drift (rows) = Ȧ ν for the spatial system."""
    n, m_obj = hand.n, hand.body.mass
    I_o = hand.body.inertia
    R = g_po[:3, :3]
    v, w = V[:3], V[3:]
    w_w = R @ w
    Mf = np.zeros((n, n))
    hf = np.zeros(n)
    rows: list[np.ndarray] = []
    drift: list[float] = []
    for i, (f, sl) in enumerate(zip(fm, hand.fingers.slices())):
        q, dq = f.q_of(theta[sl]), dtheta[sl]
        model, data = f.model, f.data
        M = pin.crba(model, data, q)
        Mf[sl, sl] = np.triu(M) + np.triu(M, 1).T
        hf[sl] = pin.rnea(model, data, q, dq, np.zeros_like(dq))
        pin.forwardKinematics(model, data, q, dq, np.zeros_like(dq))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, f.fid, pin.LOCAL_WORLD_ALIGNED)
        vel = pin.getFrameVelocity(model, data, f.fid, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(model, data, f.fid, pin.LOCAL_WORLD_ALIGNED)
        Rwp = f.g_bw[:3, :3].T
        Jv, Jw = Rwp.T @ J[:3], Rwp.T @ J[3:]
        vf, wf = Rwp.T @ vel.linear, Rwp.T @ vel.angular
        af, alf = Rwp.T @ acc.linear, Rwp.T @ acc.angular
        p_tip = (f.g_bw @ data.oMf[f.fid].homogeneous)[:3, 3]
        g_oc = hand.g_oc[i]
        g_pc = g_po @ g_oc
        r_f = g_pc[:3, 3] - p_tip
        r_o = R @ g_oc[:3, 3]
        J_pt = Jv - hd.hat_so3(r_f) @ Jw
        acc_f = af + np.cross(alf, r_f) + np.cross(wf, np.cross(wf, r_f))
        acc_o = R @ np.cross(w, v + np.cross(w, g_oc[:3, 3]))
        rel_v = (vf + np.cross(wf, r_f)) - (R @ v + np.cross(w_w, r_o))
        Rc = g_pc[:3, :3]
        for col in hand.contacts[i].columns:
            d = Rc[:, col % 3]
            row = np.zeros(n + 6)
            if col < 3:  # the contact point moves with the object along d
                row[sl] = d @ J_pt
                row[n:n + 3] = -d @ R
                row[n + 3:] = d @ R @ hd.hat_so3(g_oc[:3, 3])
                drift.append(d @ (acc_f - acc_o) + np.cross(w_w, d) @ rel_v)
            else:  # equal angular velocities about d
                row[sl] = d @ Jw
                row[n + 3:] = -d @ R
                drift.append(d @ alf + np.cross(w_w, d) @ (wf - w_w))
            rows.append(row)
    Mall = np.zeros((n + 6, n + 6))
    Mall[:n, :n] = Mf
    Mall[n:n + 3, n:n + 3] = m_obj * np.eye(3)
    Mall[n + 3:, n + 3:] = I_o
    h = np.concatenate([hf, m_obj * np.cross(w, v) - m_obj * R.T @ hand.gravity, np.cross(w, I_o @ w)])
    return Mall, h, np.array(rows), np.array(drift)


def kkt(hand: hd.HandObjectSystem, fm: list[FingerModel], theta: np.ndarray, dtheta: np.ndarray, g_po: np.ndarray,
        V: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θ̈, V̇, contact forces): the least-squares KKT solution (minimum-norm multipliers)."""
    M, h, A, c = kkt_terms(hand, fm, theta, dtheta, g_po, V)
    rhs = np.concatenate([tau, np.zeros(6)]) - h
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hd.constrained.RankDeficientWarning)
        acc, lam = hd.solve_constrained(M, A, rhs, c, dependent="lstsq")
    return acc[:hand.n], acc[hand.n:], lam


def admissible_velocity(hand: hd.HandObjectSystem, fm: list[FingerModel], theta: np.ndarray, g_po: np.ndarray,
                        rng: np.random.Generator, scale: float = 0.1, extra: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """A random (θ̇, V) with A(θ̇, V) = 0 (and ``extra`` (θ̇, V) = 0), from an SVD null space of the reference
    constraint matrix."""
    _, _, A, _ = kkt_terms(hand, fm, theta, np.zeros(hand.n), g_po, np.zeros(6))
    if extra is not None:
        A = np.vstack([A, extra])
    _, s, Vt = np.linalg.svd(A)
    r = int(np.sum(s > 1e-9 * s[0]))
    nu = Vt[r:].T @ rng.normal(size=Vt.shape[0] - r) * scale
    return nu[:hand.n], nu[hand.n:]


def solve_ik(hand: hd.HandObjectSystem, theta: np.ndarray, g_po: np.ndarray, iters: int = 50) -> np.ndarray:
    """Finger joints that put every contact point on its object contact (and, for a weld, the frames on each
    other), by Gauss–Newton from ``theta``."""
    th = np.array(theta, dtype=float)
    for _ in range(iters):
        worst = 0.0
        g_pt = hd.forward_kinematics(hand.fingers, th) @ hand.g_tc
        Js = hd.spatial_jacobian(hand.fingers, th)
        for i, sl in enumerate(hand.fingers.slices()):
            target = g_po @ hand.g_oc[i]
            Ji = Js[6 * i:6 * i + 6, sl]
            if hand.contacts[i].model == "rigid":
                err = hd.log_se3(np.linalg.inv(g_pt[i]) @ target)
                err = hd.lie.vee_se3(err) if np.ndim(err) == 2 else err
                Jc = hd.adjoint_inv(g_pt[i]) @ Ji
            else:
                p = g_pt[i][:3, 3]
                err = target[:3, 3] - p
                Jc = Ji[:3] - hd.hat_so3(p) @ Ji[3:]
            th[sl] += np.linalg.lstsq(Jc, err, rcond=None)[0]
            worst = max(worst, float(np.abs(err).max()))
        if worst < 1e-14:
            break
    return th


def rk4_full(hand: hd.HandObjectSystem, fm: list[FingerModel], theta: np.ndarray, dtheta: np.ndarray,
             g_po: np.ndarray, V: np.ndarray, tau: np.ndarray, t_final: float, dt: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The full constrained system, classical RK4 on (θ, p, R, θ̇, V) with R re-orthonormalised after each step.
    Returns θ(t), g_po(t), contact forces f(t) at every step."""
    n = hand.n

    def f(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th, p, Rv, dth, Vv = y[:n], y[n:n + 3], y[n + 3:n + 12], y[n + 12:2 * n + 12], y[2 * n + 12:]
        Rm = Rv.reshape(3, 3)
        g = hd.make_se3(Rm, p)
        ddth, dV, lam = kkt(hand, fm, th, dth, g, Vv, tau)
        dy = np.concatenate([dth, Rm @ Vv[:3], (Rm @ hd.hat_so3(Vv[3:])).ravel(), ddth, dV])
        return dy, lam

    y = np.concatenate([theta, g_po[:3, 3], g_po[:3, :3].ravel(), dtheta, V])
    steps = round(t_final / dt)
    ths, gs, fs = [], [], []
    for k in range(steps + 1):
        k1, lam = f(y)
        ths.append(y[:n].copy())
        gs.append(hd.make_se3(y[n + 3:n + 12].reshape(3, 3), y[n:n + 3]))
        fs.append(lam)
        if k == steps:
            break
        k2, _ = f(y + dt / 2 * k1)
        k3, _ = f(y + dt / 2 * k2)
        k4, _ = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        U, _, Wt = np.linalg.svd(y[n + 3:n + 12].reshape(3, 3))
        y[n + 3:n + 12] = (U @ Wt).ravel()
    return np.array(ths), np.array(gs), np.array(fs)
