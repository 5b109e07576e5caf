r"""A free rigid body on SE(3): Newton–Euler equations in body coordinates, and its motion (MLS §4.3, §6.2).

With the body frame *o* at the centre of mass, the body velocity :math:`V = V^b_{po} = (v, \omega)` and the wrench
:math:`F = (f, \tau)` applied to the body, written in *o*, the equations of motion are (MLS (4.16))

.. math:: M_o \dot V + C_o(V) V + N_o(g_{po}) = F, \qquad
          M_o = \begin{bmatrix} m I & 0\\ 0 & \mathcal I_o\end{bmatrix},\quad
          C_o = \begin{bmatrix} m\hat\omega & 0\\ 0 & -\widehat{\mathcal I_o\omega}\end{bmatrix},\quad
          N_o = \begin{bmatrix} -m R_{po}^T g \\ 0\end{bmatrix}.

:math:`C_o V = (\omega\times m v,\ \omega\times\mathcal I_o\omega)`. Of the matrices with this product, the one
chosen here is skew-symmetric (both blocks are), so that :math:`\dot M_o - 2C_o = -2C_o` is skew, as the hand's
object-space dynamics needs (MLS Prop. 6.2); the printed :math:`\hat\omega\mathcal I_o` block gives the same
:math:`C_oV` but is not skew. Gravity *g* is in the palm (spatial) frame *p*.

The pose evolves by :math:`\dot g_{po} = g_{po}\hat V` (body velocity). :func:`integrate_pose` takes one exact
step :math:`g\,e^{\hat V h}` for a constant V, the building block of the Lie-group integrators used by the
simulators.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, as_positive, as_scalar, as_se3, check_finite, check_instance, check_se3
from ..errors import InputError
from ..lie import exp_se3, hat_so3

__all__ = ["RigidBody", "body_dynamics", "body_forward_dynamics", "integrate_pose", "kinetic_energy"]


@dataclass(frozen=True, eq=False, init=False)
class RigidBody:
    """A rigid body with its frame at the centre of mass.

    Parameters
    ----------
    mass : float
        m > 0, kg.
    inertia : array-like, shape (3, 3)
        Rotational inertia about the centre of mass in the body frame, symmetric positive definite, kg·m².
    name : str, optional
    """

    mass: float
    inertia: FloatArray
    name: str
    M: FloatArray = field(repr=False)

    def __init__(self, mass: float, inertia: ArrayLike, name: str = "object") -> None:
        m = as_scalar(mass, "mass", finite=False)
        if not np.isfinite(m) or m <= 0:
            raise InputError(f"mass: expected a positive number, got {mass!r}")
        I = as_array(inertia, "inertia", (3, 3), batch=False)
        check_finite(I, "inertia")
        if float(np.abs(I - I.T).max()) > 1e-12 * max(1.0, float(np.abs(I).max())):
            raise InputError("inertia: expected a symmetric 3x3 matrix")
        if float(np.linalg.eigvalsh(I).min()) <= 0:
            raise InputError(f"inertia: expected a positive definite matrix, eigenvalues {np.linalg.eigvalsh(I)}")
        I = I.copy()
        I.setflags(write=False)
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[3:, 3:] = I
        M.setflags(write=False)
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "inertia", I)
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "M", M)

    @classmethod
    def box(cls, mass: float, size: ArrayLike, name: str = "box") -> RigidBody:
        """A solid box of side lengths ``size`` = (a, b, c) along the body axes."""
        mass = as_scalar(mass, "mass", positive=True)
        a, b, c = as_positive(size, "size", (3,), what="side lengths").tolist()
        I = mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        return cls(mass, I, name)

    @classmethod
    def sphere(cls, mass: float, radius: float, name: str = "sphere") -> RigidBody:
        """A solid sphere."""
        mass, radius = as_scalar(mass, "mass", positive=True), as_scalar(radius, "radius", positive=True)
        return cls(mass, 0.4 * mass * radius**2 * np.eye(3), name)


def body_dynamics(
    body: RigidBody, g_po: ArrayLike, Vb_po: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r""":math:`M_o`, :math:`C_o(V)`, :math:`N_o(g)` of the Newton–Euler equations in body coordinates.

    Parameters
    ----------
    body : RigidBody
    g_po : array-like, shape (..., 4, 4)
    Vb_po : array-like, shape (..., 6)
    gravity : array-like, shape (3,)
        In the spatial frame *p*.

    Returns
    -------
    M_o : ndarray, shape (6, 6) broadcast to (..., 6, 6)
    C_o : ndarray, shape (..., 6, 6), skew-symmetric
    N_o : ndarray, shape (..., 6)
    """
    check_instance(body, RigidBody, "body")
    g = as_se3(g_po, "g_po")
    V = as_array(Vb_po, "Vb_po", (6,), finite=True)
    grav = as_array(gravity, "gravity", (3,), batch=False, finite=True)
    batch = np.broadcast_shapes(g.shape[:-2], V.shape[:-1])
    C = np.zeros(batch + (6, 6))
    C[..., :3, :3] = body.mass * hat_so3(V[..., 3:])
    C[..., 3:, 3:] = -hat_so3(np.einsum("ij,...j->...i", body.inertia, V[..., 3:]))
    N = np.zeros(batch + (6,))
    N[..., :3] = -body.mass * np.einsum("...ji,j->...i", g[..., :3, :3], grav)
    return np.broadcast_to(body.M, batch + (6, 6)), C, N


def body_forward_dynamics(
    body: RigidBody,
    g_po: ArrayLike,
    Vb_po: ArrayLike,
    wrench: ArrayLike,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
) -> FloatArray:
    r""":math:`\dot V = M_o^{-1}(F - C_o V - N_o)` for a body wrench F = (f, τ) in the body frame."""
    _, C, N = body_dynamics(body, g_po, Vb_po, gravity)
    V = as_array(Vb_po, "Vb_po", (6,))
    F = as_array(wrench, "wrench", (6,), finite=True)
    rhs = F - np.einsum("...ij,...j->...i", C, V) - N
    out = np.empty(rhs.shape)
    out[..., :3] = rhs[..., :3] / body.mass
    out[..., 3:] = np.linalg.solve(body.inertia, rhs[..., 3:, None])[..., 0]
    return out


def kinetic_energy(body: RigidBody, Vb_po: ArrayLike) -> FloatArray:
    """½ Vᵀ M_o V."""
    check_instance(body, RigidBody, "body")
    V = as_array(Vb_po, "Vb_po", (6,), finite=True)
    return 0.5 * np.einsum("...i,ij,...j->...", V, body.M, V)


def integrate_pose(g_po: ArrayLike, Vb_po: ArrayLike, h: float, *, check: bool = True) -> FloatArray:
    r"""One exact step of :math:`\dot g = g\hat V` for a constant body velocity: :math:`g\,e^{\hat V h}`.

    The result stays on SE(3) to machine precision whatever the step, unlike integrating the matrix entries.
    ``check=False`` skips the SE(3) test of ``g_po`` (finiteness is still checked): the caller's promise that it is a
    rigid motion, for an integrator's inner loop.
    """
    g = as_array(g_po, "g_po", (4, 4))
    if check:
        check_se3(g, "g_po")
    elif not _k.all_finite(np.ascontiguousarray(g).reshape(-1)):
        raise InputError("g_po: expected finite values, got NaN or inf")
    V = as_array(Vb_po, "Vb_po", (6,), finite=True)
    h = as_scalar(h, "h")  # any sign: a negative step integrates backwards (finite differences use it)
    return g @ exp_se3(V * h)
