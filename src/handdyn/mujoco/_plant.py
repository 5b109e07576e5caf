r"""MuJoCo as an independent plant for handdyn models: :func:`mujoco_plant` compiles :func:`mjcf_hand` into a
:class:`MujocoPlant`, the MuJoCo model and data with index maps and the conversions between MuJoCo's quantities and
handdyn's (MLS) ones (the joint and object conventions are in ``_mjcf`` and ``_conventions``). Nothing here imports
MuJoCo until it is used.

Conventions verified by the tests (``tests/mujoco/test_mujoco_bridge.py``)
--------------------------------------------------------------------------
*Connect constraints.* For ``<connect site1="finger contact site" site2="object contact site">`` the constraint
residual is p_1 − p_2 (world), ``efc_J`` its Jacobian and ``qfrc_constraint = efc_Jᵀ efc_force``: the force acting on
body 2 (the object) at the contact point is :math:`-f_{efc}` in world coordinates. The force the finger applies to
the object in the MLS contact frame :math:`c_i` (axes of :math:`g_{po}g_{oc_i}`, z = inward normal) is

.. math:: f_{c_i} = -R_{wc_i}^T f_{efc,i}, \qquad R_{wc_i} = R_{wp}R_{po}R_{oc_i},

(f_1, f_2 tangential, f_3 normal, > 0 when pushing). For a weld the six rows are converted through the object's
columns of ``efc_Jᵀ efc_force`` (the generic path of :meth:`MujocoPlant.equality_wrenches`).

*Real contacts.* ``mj_contactForce`` returns the force in the contact frame, whose rows (``contact.frame``) are the
normal n (pointing from geom1 to geom2) and two tangents, (n, t_1, t_2) right-handed; the force geom1 applies to
geom2 is :math:`\mathrm{frame}^T r_{0:3}` (world). :meth:`MujocoPlant.finger_contacts` turns it into the force the
finger applies to the object, with the MLS frame z = inward normal into the object.

Soft constraints
----------------
MuJoCo's constraints are soft. For the active rows (Jacobian J, :math:`A = JM^{-1}J^T`, unconstrained acceleration
:math:`a_0 = J\ddot q_0 + \dot J\dot q`, reference :math:`a_{ref} = -b\,J\dot q - k\,d\,r` from solref), the
equality forces solve

.. math:: (A + R) f = a_{ref} - a_0, \qquad R = \frac{1 - d}{d}\,\mathrm{diag}(\hat A),

with d the impedance of solimp at the current violation (d = solimp[0] at r = 0, at most 0.9999) and
:math:`\hat A` MuJoCo's approximation of diag(A) (``efc_diagA``, from the bodies' inverse weights at ``qpos0``).
The ideal (hard) constraint has :math:`A f^* = a_{ref} - a_0`, so

.. math:: f - f^* = -(A + R)^{-1} R f^*, \qquad
          \frac{\|f - f^*\|}{\|f^*\|} \le \kappa = \|(A+R)^{-1}R\|_2 \approx \frac{1-d}{d}
          \frac{\max_i \hat A_{ii}}{\lambda_{\min}(A)},

and the accelerations differ by :math:`M^{-1}J^T(f - f^*)`; the constraint itself accelerates apart by
:math:`J\ddot q + \dot J\dot q - a_{ref} = -Rf`. :meth:`MujocoPlant.equality_error` computes κ, f and f* from
MuJoCo's own data, so a comparison with an ideal-constraint model can use ``rtol = κ`` (plus the solver
tolerance). With d = 0.9999, κ is of order 1e-4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_int, check_finite, check_se3
from ..chains import Chain, ChainSet, RigidBody
from ..errors import InputError, ShapeError, SingularConfigurationError, UnknownFrameError
from ..lie import adjoint, inv_se3
from ._conventions import (
    EqualityError,
    FingerContacts,
    PlantState,
    _planar_coordinates,
    _planar_pose,
    body_acceleration_from_qacc,
    free_joint_from_pose,
    pose_from_free_joint,
    quat_to_rotation,
)
from ._mjcf import _as_chains, _body_args, mjcf_hand

__all__ = ["MujocoPlant", "mujoco_plant"]


def _mujoco() -> Any:
    import mujoco

    return mujoco


# ------------------------------------------------------------------------------------------- the plant
@dataclass(eq=False)
class MujocoPlant:
    r"""A compiled MuJoCo model of a handdyn hand (and object), with index maps and MLS conversions.

    Build it with :func:`mujoco_plant`. The readers (``state``, accelerations, forces) read ``data`` as it is:
    call :meth:`forward` after changing the state; after :meth:`step` (``mj_step``) the accelerations and forces in
    ``data`` belong to the state *before* the step.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    xml : str
    fingers : ChainSet
    palm_pose : ndarray, shape (4, 4)
        g_wp.
    body : RigidBody or None
        The object.
    finger_qpos, finger_dof : ndarray of int, shape (N,)
        MuJoCo ``qpos`` / ``qvel`` indices of the finger joints, in handdyn's stacked order.
    object_qpos, object_dof : ndarray of int, shape (7,), (6,)
        The object's free joint (empty without an object); for a planar object (``object_joint="planar"``) the
        (3,), (3,) indices of its slides and hinge.
    planar_object : bool
        The object has the planar joints: :meth:`object_state` and :meth:`set_state` then use SE(2) poses
        g_po (3, 3) and planar body twists :math:`V^b = (R(φ)^T(\dot x, \dot y), \dot φ)` (3,); wrenches
        (f_x, f_y, τ_z) (3,).
    object_body, object_geom : int
    finger_bodies : list of ndarray of int
        Body ids of each finger's links; ``tip_bodies`` (k,) the last links.
    tool_sites, finger_contact_sites, object_contact_sites : ndarray of int, shape (k,)
        Site ids (−1 where absent).
    tip_geoms : ndarray of int, shape (k,)
        The fingertip spheres (−1 where absent).
    constraint : str or None
        The contact constraint, ``"connect"`` or ``"weld"``; ``eq_ids`` (k,) the equality ids, in finger order.
    """

    model: Any
    data: Any
    xml: str
    fingers: ChainSet
    palm_pose: FloatArray
    body: RigidBody | None
    constraint: str | None
    prefixes: tuple[str, ...]

    def __post_init__(self) -> None:
        mj = _mujoco()
        m = self.model

        def idx(kind: Any, name: str, required: bool = True) -> int:
            i = int(mj.mj_name2id(m, kind, name))
            if i < 0 and required:
                raise UnknownFrameError(f"MuJoCo model: no {kind.name[5:].lower()} named {name!r}")
            return i

        jt = mj.mjtObj.mjOBJ_JOINT
        joints = [idx(jt, f"{p}j{j}") for p, c in zip(self.prefixes, self.fingers.chains) for j in range(c.n)]
        self.finger_qpos = np.array([m.jnt_qposadr[j] for j in joints], dtype=np.int64)
        self.finger_dof = np.array([m.jnt_dofadr[j] for j in joints], dtype=np.int64)
        bt = mj.mjtObj.mjOBJ_BODY
        self.finger_bodies = [
            np.array([idx(bt, f"{p}link{j + 1}") for j in range(c.n)], dtype=np.int64)
            for p, c in zip(self.prefixes, self.fingers.chains)
        ]
        self.tip_bodies = np.array([b[-1] for b in self.finger_bodies], dtype=np.int64)
        self._finger_of_body = np.full(m.nbody, -1, dtype=np.int64)
        for i, b in enumerate(self.finger_bodies):
            self._finger_of_body[b] = i
        st, gt = mj.mjtObj.mjOBJ_SITE, mj.mjtObj.mjOBJ_GEOM
        self.tool_sites = np.array([idx(st, f"{p}tool") for p in self.prefixes], dtype=np.int64)
        self.finger_contact_sites = np.array([idx(st, f"{p}contact", False) for p in self.prefixes], dtype=np.int64)
        self.tip_geoms = np.array([idx(gt, f"{p}tip", False) for p in self.prefixes], dtype=np.int64)
        k = self.fingers.k
        self.object_body = idx(bt, "object", self.body is not None)
        self.planar_object = False
        if self.object_body >= 0:
            jo = idx(jt, "object_free", False)
            if jo >= 0:
                a, d = int(m.jnt_qposadr[jo]), int(m.jnt_dofadr[jo])
                self.object_qpos = np.arange(a, a + 7)
                self.object_dof = np.arange(d, d + 6)
            else:
                js = [idx(jt, name) for name in ("object_x", "object_y", "object_rz")]
                self.object_qpos = np.array([m.jnt_qposadr[j] for j in js], dtype=np.int64)
                self.object_dof = np.array([m.jnt_dofadr[j] for j in js], dtype=np.int64)
                self.planar_object = True
            self.object_geom = idx(gt, "object_geom")
            self.object_contact_sites = np.array([idx(st, f"object_contact{i}", False) for i in range(k)])
        else:
            self.object_qpos = np.zeros(0, dtype=np.int64)
            self.object_dof = np.zeros(0, dtype=np.int64)
            self.object_geom = -1
            self.object_contact_sites = np.full(k, -1, dtype=np.int64)
        self.eq_ids = np.array([idx(mj.mjtObj.mjOBJ_EQUALITY, f"contact{i}") for i in range(k)]
                               if self.constraint else [], dtype=np.int64)
        self._g_pw = inv_se3(self.palm_pose)

    # ---------------------------------------------------------------- sizes and stepping
    @property
    def k(self) -> int:
        return self.fingers.k

    @property
    def n(self) -> int:
        return self.fingers.n

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def forward(self) -> None:
        """``mj_forward``: positions, velocities, accelerations and constraint forces at the current state."""
        _mujoco().mj_forward(self.model, self.data)

    def step(self, nstep: int = 1) -> None:
        """``mj_step`` ``nstep`` times with the torques and wrenches currently applied."""
        _mujoco().mj_step(self.model, self.data, as_int(nstep, "nstep", minimum=1))

    # ---------------------------------------------------------------- state
    def set_state(
        self,
        theta: ArrayLike,
        dtheta: ArrayLike | None = None,
        g_po: ArrayLike | None = None,
        Vb_po: ArrayLike | None = None,
        *,
        forward: bool = True,
    ) -> None:
        """Write (θ, θ̇, g_po, V^b_po) (palm frame) into ``qpos``/``qvel`` and, by default, run ``mj_forward``.

        A planar object takes g_po (3, 3) (or (4, 4) turning about z) and V^b_po = (v_x, v_y, ω) (3,).
        """
        d = self.data
        d.qpos[self.finger_qpos] = as_array(theta, "theta", (self.n,), batch=False, finite=True)
        d.qvel[self.finger_dof] = 0.0 if dtheta is None else as_array(dtheta, "dtheta", (self.n,), batch=False,
                                                                       finite=True)
        if g_po is not None or Vb_po is not None:
            if self.object_body < 0:
                raise InputError("g_po: this plant has no object")
            if g_po is None:
                g_po = self.object_state()[0]
            if self.planar_object:
                x, y, phi = _planar_coordinates(_planar_pose(g_po, "g_po"))
                V = np.zeros(3) if Vb_po is None else as_array(Vb_po, "Vb_po", (3,), batch=False, finite=True)
                c, s = np.cos(phi), np.sin(phi)
                d.qpos[self.object_qpos] = (x, y, phi)
                d.qvel[self.object_dof] = (c * V[0] - s * V[1], s * V[0] + c * V[1], V[2])
                if forward:
                    self.forward()
                return
            g = as_array(g_po, "g_po", (4, 4), batch=False)
            check_se3(g, "g_po")
            qp, qv = free_joint_from_pose(self.palm_pose @ g, Vb_po)
            d.qpos[self.object_qpos] = qp
            d.qvel[self.object_dof] = qv
        if forward:
            self.forward()

    def object_state(self) -> tuple[FloatArray, FloatArray]:
        """g_po (4, 4) and V^b_po (6,) of the object from ``qpos``/``qvel`` (planar object: (3, 3) and (3,))."""
        if self.object_body < 0:
            raise InputError("this plant has no object")
        if self.planar_object:
            x, y, phi = self.data.qpos[self.object_qpos]
            dx, dy, dphi = self.data.qvel[self.object_dof]
            c, s = np.cos(phi), np.sin(phi)
            g = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
            return g, np.array([c * dx + s * dy, -s * dx + c * dy, dphi])
        g_wo, V = pose_from_free_joint(self.data.qpos[self.object_qpos], self.data.qvel[self.object_dof])
        return self._g_pw @ g_wo, V

    def state(self) -> PlantState:
        """(θ, θ̇, g_po, V^b_po); g_po and V^b_po are None without an object."""
        th = self.data.qpos[self.finger_qpos].copy()
        dth = self.data.qvel[self.finger_dof].copy()
        if self.object_body < 0:
            return PlantState(th, dth, None, None)
        g, V = self.object_state()
        return PlantState(th, dth, g, V)

    # ---------------------------------------------------------------- inputs
    def set_torques(self, tau: ArrayLike) -> None:
        """Joint torques τ (N,) of the fingers, as ``qfrc_applied`` (no actuator dynamics)."""
        self.data.qfrc_applied[self.finger_dof] = as_array(tau, "tau", (self.n,), batch=False, finite=True)

    def set_object_wrench(self, F: ArrayLike) -> None:
        """An external wrench on the object, F = (f, τ) in its body frame about its centre of mass (planar object:
        (f_x, f_y, τ_z))."""
        if self.object_body < 0:
            raise InputError("F: this plant has no object")
        if self.planar_object:
            Fp = as_array(F, "F", (3,), batch=False, finite=True)
            phi = float(self.data.qpos[self.object_qpos[2]])
            c, s = np.cos(phi), np.sin(phi)
            self.data.qfrc_applied[self.object_dof] = (c * Fp[0] - s * Fp[1], s * Fp[0] + c * Fp[1], Fp[2])
            return
        Fb = as_array(F, "F", (6,), batch=False, finite=True)
        R = quat_to_rotation(self.data.qpos[self.object_qpos[3:]])
        self.data.qfrc_applied[self.object_dof] = np.concatenate([R @ Fb[:3], Fb[3:]])

    # ---------------------------------------------------------------- dynamics readers
    def mass_matrix(self) -> FloatArray:
        """The full MuJoCo inertia matrix (nv, nv) (``mj_fullM``), at the last ``mj_forward``."""
        M = np.zeros((self.model.nv, self.model.nv))
        _mujoco().mj_fullM(self.model, self.data, M)
        return M

    def finger_terms(self) -> tuple[FloatArray, FloatArray]:
        """M(θ) (N, N) and C θ̇ + N (N,) of the fingers from ``mj_fullM`` and ``qfrc_bias``."""
        M = self.mass_matrix()[np.ix_(self.finger_dof, self.finger_dof)]
        return M, self.data.qfrc_bias[self.finger_dof].copy()

    def finger_accelerations(self) -> FloatArray:
        """θ̈ (N,) from ``qacc``."""
        return self.data.qacc[self.finger_dof].copy()

    def object_acceleration(self) -> FloatArray:
        r"""The object's MLS body acceleration :math:`\dot V^b_{po}` (6,) from ``qacc`` (the palm is fixed).

        Planar object: (3,), :math:`\dot v^b = R^T\ddot p - \dot φ\,\hat k\times v^b`, :math:`\ddot φ`.
        """
        if self.object_body < 0:
            raise InputError("this plant has no object")
        d = self.data
        if self.planar_object:
            phi = float(d.qpos[self.object_qpos[2]])
            dphi = float(d.qvel[self.object_dof[2]])
            c, s = np.cos(phi), np.sin(phi)
            vx, vy = d.qvel[self.object_dof[:2]]
            ax, ay, aphi = d.qacc[self.object_dof]
            vb = np.array([c * vx + s * vy, -s * vx + c * vy])
            return np.array([c * ax + s * ay + dphi * vb[1], -s * ax + c * ay - dphi * vb[0], aphi])
        return body_acceleration_from_qacc(d.qpos[self.object_qpos], d.qvel[self.object_dof], d.qacc[self.object_dof])

    # ---------------------------------------------------------------- equality constraints
    def _eq_rows(self) -> list[np.ndarray]:
        """efc rows of each contact equality (in finger order)."""
        d = self.data
        mj = _mujoco()
        ne = int(d.ne)
        types = d.efc_type[:ne]
        ids = d.efc_id[:ne]
        rows = []
        for e in self.eq_ids:
            r = np.flatnonzero((types == mj.mjtConstraint.mjCNSTR_EQUALITY) & (ids == e))
            rows.append(r)
        return rows

    def equality_forces(self) -> FloatArray:
        r"""Forces (k, 3) the fingers apply to the object at the connect points, MLS contact-frame components.

        :math:`f_{c_i} = -R_{wc_i}^T f_{efc,i}` with :math:`R_{wc_i} = R_{wo}R_{oc_i}` (the object-side contact
        frame, z = inward normal): f_3 > 0 when the finger pushes. For a weld these are the force parts of
        :meth:`equality_wrenches`.
        """
        if self.constraint is None:
            raise InputError("this plant has no contact constraints (build it with constraint='connect' or 'weld')")
        if self.constraint == "weld":
            return self.equality_wrenches()[:, :3]
        d, m = self.data, self.model
        R_wo = quat_to_rotation(d.qpos[self.object_qpos[3:]])
        out = np.zeros((self.k, 3))
        for i, rows in enumerate(self._eq_rows()):
            if rows.size == 0:
                continue  # an inactive constraint
            R_wc = R_wo @ quat_to_rotation(m.site_quat[self.object_contact_sites[i]])
            out[i] = -R_wc.T @ d.efc_force[rows]
        return out

    def equality_wrenches(self) -> FloatArray:
        r"""Wrenches (k, 6) the contact equalities apply to the object, in the MLS contact frames.

        From the object's columns of :math:`J_i^T f_i` (rows of equality *i*): the generalised force (f_w, τ^b)
        on the free joint is the body wrench :math:`F^b = (R_{wo}^T f_w, \tau^b)` about the centre of mass, and
        :math:`F_{c_i} = \mathrm{Ad}^T_{g_{oc_i}}F^b` (force first; for a connect the torque about the contact
        point is zero when the sites coincide).
        """
        if self.constraint is None:
            raise InputError("this plant has no contact constraints (build it with constraint='connect' or 'weld')")
        d, m = self.data, self.model
        J = d.efc_J.reshape(-1, m.nv) if d.nefc else np.zeros((0, m.nv))
        R_wo = quat_to_rotation(d.qpos[self.object_qpos[3:]])
        out = np.zeros((self.k, 6))
        for i, rows in enumerate(self._eq_rows()):
            if rows.size == 0:
                continue
            Q = J[rows][:, self.object_dof].T @ d.efc_force[rows]
            Fb = np.concatenate([R_wo.T @ Q[:3], Q[3:]])
            sid = self.object_contact_sites[i]
            g_oc = np.eye(4)
            g_oc[:3, :3] = quat_to_rotation(m.site_quat[sid])
            g_oc[:3, 3] = m.site_pos[sid]
            out[i] = adjoint(g_oc).T @ Fb
        return out

    def site_separation(self) -> FloatArray:
        """p(finger contact site) − p(object contact site), (k, 3) in the palm frame: the drift of a soft connect."""
        d = self.data
        sf, so = self.finger_contact_sites, self.object_contact_sites
        if np.any(sf < 0) or np.any(so < 0):
            raise InputError("this plant has no contact sites on both sides (give g_oc and g_tc)")
        return (self._g_pw[:3, :3] @ (d.site_xpos[sf] - d.site_xpos[so]).T).T

    def equality_error(self) -> EqualityError:
        r"""κ = ‖(A + R)⁻¹R‖₂, the relative error of MuJoCo's equality forces against a hard constraint.

        Recomputed from MuJoCo's data at the last ``mj_forward``: :math:`A = JM^{-1}J^T` over the equality rows,
        R = ``efc_R``, b = ``efc_b``. Valid when the equality rows are the only active constraints (no contacts).
        """
        mj = _mujoco()
        m, d = self.model, self.data
        ne = int(d.ne)
        if ne == 0:
            raise InputError("no active equality constraints")
        if d.nefc != ne:
            raise InputError(
                f"equality_error: {d.nefc - ne} non-equality constraint rows are active (contacts, limits); the "
                "bound holds for equality rows alone"
            )
        J = d.efc_J.reshape(-1, m.nv)[:ne]
        MinvJt = np.zeros((m.nv, ne))
        Jt = np.ascontiguousarray(J.T)
        for c in range(ne):
            col = np.ascontiguousarray(Jt[:, c : c + 1].T)
            out = np.zeros_like(col)
            mj.mj_solveM(m, d, out, col)
            MinvJt[:, c] = out[0]
        A = J @ MinvJt
        A = 0.5 * (A + A.T)
        R = np.diag(d.efc_R[:ne])
        b = d.efc_b[:ne]
        lam_min = float(np.linalg.eigvalsh(A).min())
        if lam_min <= 1e-14 * max(1.0, float(np.abs(A).max())):
            raise SingularConfigurationError(
                "equality_error: the equality rows are dependent (A = J M^-1 J^T is singular)"
            )
        f = -np.linalg.solve(A + R, b)
        f_star = -np.linalg.solve(A, b)
        kappa = float(np.linalg.norm(np.linalg.solve(A + R, R), 2))
        imp = d.efc_KBIP.reshape(-1, 4)[:ne, 2].copy()
        est = float(np.max((1 - imp) / imp * d.efc_diagA[:ne]) / lam_min)
        return EqualityError(kappa, est, f, f_star, imp)

    # ---------------------------------------------------------------- real contacts
    def finger_contacts(self, frames: ArrayLike | None = None) -> FingerContacts:
        r"""MuJoCo's contact forces between each finger and the object, as forces the finger applies to the object.

        For each MuJoCo contact (geom1, geom2) with ``mj_contactForce`` r and frame rows (n, t_1, t_2), the force
        geom1 applies to geom2 is :math:`\mathrm{frame}^T r_{0:3}`; it is negated when the object is geom1, and the
        inward normal is n (object = geom2) or −n.

        Parameters
        ----------
        frames : array-like, shape (k, 3, 3) or (k, 4, 4), optional
            Contact frames in the palm frame (e.g. a controller's g_pc) to take the components ``force_c`` in;
            default: MuJoCo's frame with z the inward normal.
        """
        if self.object_body < 0:
            raise InputError("this plant has no object")
        mj = _mujoco()
        m, d = self.model, self.data
        k = self.k
        Rpw = self._g_pw[:3, :3]
        count = np.zeros(k, dtype=np.int64)
        point = np.zeros((k, 3))
        weight = np.zeros(k)
        force = np.zeros((k, 3))
        torsion = np.zeros(k)
        gap = np.full(k, np.inf)
        best = np.full(k, -np.inf)
        frame = np.tile(np.eye(3), (k, 1, 1))
        r = np.zeros(6)
        for j in range(int(d.ncon)):
            con = d.contact[j]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            if b2 == self.object_body and self._finger_of_body[b1] >= 0:
                i, s = int(self._finger_of_body[b1]), 1.0
            elif b1 == self.object_body and self._finger_of_body[b2] >= 0:
                i, s = int(self._finger_of_body[b2]), -1.0
            else:
                continue
            mj.mj_contactForce(m, d, j, r)
            F = con.frame.reshape(3, 3)  # rows n, t1, t2 (world)
            n_w = s * F[0]
            f_w = s * (F.T @ r[:3])
            count[i] += 1
            force[i] += Rpw @ f_w
            torsion[i] += float(r[3]) if con.dim >= 4 else 0.0  # same sign for both orders: n and τ both flip
            wgt = max(float(r[0]), 0.0)
            point[i] += wgt * (Rpw @ (con.pos - self.palm_pose[:3, 3]))
            weight[i] += wgt
            gap[i] = min(gap[i], float(con.dist))
            if r[0] > best[i]:
                best[i] = float(r[0])
                tx, ty = (F[1], F[2]) if s > 0 else (F[2], F[1])
                frame[i] = Rpw @ np.column_stack([tx, ty, n_w])
        active = count > 0
        for i in range(k):
            if active[i]:
                if weight[i] > 0:
                    point[i] /= weight[i]
                else:
                    point[i] = np.nan  # pragma: no cover - contacts without force are rare; no point to report
        if frames is not None:
            fr = np.asarray(frames, dtype=float)
            if fr.shape == (k, 4, 4):
                fr = fr[:, :3, :3]
            if fr.shape != (k, 3, 3):
                raise ShapeError(f"frames: expected shape ({k}, 3, 3) or ({k}, 4, 4), got {fr.shape}")
            check_finite(fr, "frames")
            frame = fr.copy()
        force_c = np.einsum("kji,kj->ki", frame, force)
        gap[~active] = np.nan
        point[~active] = np.nan
        return FingerContacts(active, count, point, frame, force, force_c, torsion, gap)

    def slip_velocities(self, qvel: ArrayLike | None = None) -> FloatArray:
        r"""Relative tangential velocity (k, 3) of the object's and the finger's material points at each contact
        (palm frame): :math:`v_t = (I - nn^T)(v_{obj}(p) - v_{finger}(p))`; zero where there is no contact.

        Uses the contact with the largest normal force per finger (``mj_jac`` at its position). ``qvel`` (nv,)
        replaces ``data.qvel``: after ``mj_step`` the contacts and kinematics in ``data`` belong to the state
        before the step but ``qvel`` to the state after it; pass the velocities saved before the step.
        """
        if self.object_body < 0:
            raise InputError("this plant has no object")
        mj = _mujoco()
        m, d = self.model, self.data
        qv = d.qvel if qvel is None else as_array(qvel, "qvel", (m.nv,), batch=False)
        out = np.zeros((self.k, 3))
        best = np.full(self.k, -np.inf)
        jp = np.zeros((3, m.nv))
        r = np.zeros(6)
        Rpw = self._g_pw[:3, :3]
        for j in range(int(d.ncon)):
            con = d.contact[j]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            if b2 == self.object_body and self._finger_of_body[b1] >= 0:
                i, fb = int(self._finger_of_body[b1]), b1
            elif b1 == self.object_body and self._finger_of_body[b2] >= 0:
                i, fb = int(self._finger_of_body[b2]), b2
            else:
                continue
            mj.mj_contactForce(m, d, j, r)
            if r[0] <= best[i]:
                continue
            best[i] = float(r[0])
            p = np.array(con.pos)
            mj.mj_jac(m, d, jp, None, p, self.object_body)
            v = jp @ qv
            mj.mj_jac(m, d, jp, None, p, fb)
            v = v - jp @ qv
            n = np.array(con.frame[:3])
            out[i] = Rpw @ (v - (v @ n) * n)
        return out


def mujoco_plant(
    fingers: Chain | ChainSet | Sequence[Chain],
    *,
    theta: ArrayLike | None = None,
    **options: Any,
) -> MujocoPlant:
    """Compile :func:`mjcf_hand` (same keyword arguments) into a :class:`MujocoPlant`.

    ``theta`` (N,), if given, is the initial joint vector (the object starts at ``g_po``); the data are then
    forwarded.

    Examples
    --------
    >>> import handdyn as hd
    >>> plant = hd.mujoco_plant(hd.planar_chain([1.0, 1.0], [1.0, 1.0]))
    >>> plant.set_state([0.3, -0.2], [0.1, 0.5])
    >>> M, bias = plant.finger_terms()
    >>> bool(np.allclose(M, hd.mass_matrix(plant.fingers, [0.3, -0.2])))
    True
    """
    fset = _as_chains(fingers)
    xml = mjcf_hand(fset, **options)
    mj = _mujoco()
    try:
        model = mj.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError(f"MuJoCo could not compile the generated model: {exc}") from exc
    data = mj.MjData(model)
    prefixes = options.get("prefixes") or [f"f{i}_" for i in range(fset.k)]
    body = None
    if options.get("body") is not None or options.get("mass") is not None:
        body = _body_args(options.get("body"), options.get("mass"), options.get("inertia"),
                          options.get("object_shape", "box"), options.get("object_size"))[0]
    palm = options.get("palm_pose")
    plant = MujocoPlant(model, data, xml, fset, np.eye(4) if palm is None else np.asarray(palm, dtype=float), body,
                        options.get("constraint"), tuple(prefixes))
    if theta is not None:
        plant.set_state(theta)
    else:
        plant.forward()
    return plant
