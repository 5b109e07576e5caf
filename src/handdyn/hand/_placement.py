r"""Setting up a grasp on an object of known shape: fingertip inverse kinematics that puts spherical fingertips on
the surface (MLS §5.2 contact frames, §6.2 the hand–object system), and the check that contact normals point into
the object.

A fingertip is a sphere of radius r whose centre is a point of the finger's tool frame (its origin unless
``tip_offset`` says otherwise). It touches the surface at a point q with outward normal n when its centre is at
q + r n; the contact frame is then :func:`handdyn.contact_frame` (q, −n): z the inward normal.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_int, as_scalar, check_finite, check_instance, check_se3
from ..chains import Chain, ChainSet, forward_kinematics, spatial_jacobian
from ..errors import InfeasibleError, InputError, NotForceClosureError
from ..grasp import Contact, ForceClosureResult, contact_frame, force_closure
from ..lie import inv_se3, lift_se2
from ..shapes import Shape
from ._system import HandObjectSystem, grasp_residual

__all__ = ["ContactNormalWarning", "FingertipPlacement", "check_contact_normals", "fingertip_ik", "joint_limits",
           "place_fingertips"]

NORMAL_TOL_DEG = 5.0  # a contact z axis further than this from the surface's inward normal draws a warning
SURFACE_TOL = 1e-6  # m: a contact point further than this from the surface draws a warning
_PROBE = 1e-4  # × the shape's size: how far outside the surface its normal is probed (see check_contact_normals)
_BIG = 1e10  # a URDF joint without limits has ±max float in Pinocchio: at or beyond this, no limit


class ContactNormalWarning(UserWarning):
    """A contact frame disagrees with the object's shape: its point is off the surface, or its z axis is tilted
    from the surface's inward normal by more than ``NORMAL_TOL_DEG`` (but still points into the object)."""


# ------------------------------------------------------------------------------------------ normals
def check_contact_normals(contacts: Sequence[Any], shape: Shape, *, angle_tol_deg: float = NORMAL_TOL_DEG,
                          surface_tol: float = SURFACE_TOL) -> FloatArray:
    r"""Check each contact's normal (z axis; planar contacts: y axis) against the shape's inward normal there.

    An outward normal (an angle over 90° to the inward normal :math:`-n(q)` at the surface point q nearest the
    contact point; on an edge or a vertex, the nearest direction of its cone of normals) is an **error**: it turns
    every friction cone inside out, so the grasp the model describes pulls on the object — always a modelling
    slip, never an approximation. A normal tilted by more than ``angle_tol_deg`` but within 90°, or a contact
    point more than ``surface_tol`` off the surface, draws a :class:`ContactNormalWarning`: it may be deliberate
    (a shape that only approximates the object, a contact model that tolerates it).

    Parameters
    ----------
    contacts : sequence of Contact, or array-like (k, 4, 4)
        Contacts (or contact frames :math:`g_{oc}`) in the object frame.
    shape : handdyn.shapes.Shape
    angle_tol_deg, surface_tol : float

    Returns
    -------
    ndarray, shape (k,)
        The angle (degrees) between each contact's normal and the inward surface normal.

    Raises
    ------
    InputError
        If a contact's normal points out of the object, naming the contact.
    """
    check_instance(shape, Shape, "shape")
    angle_tol_deg = as_scalar(angle_tol_deg, "angle_tol_deg", positive=True)
    surface_tol = as_scalar(surface_tol, "surface_tol", positive=True)
    if not isinstance(contacts, (Sequence, np.ndarray)) or isinstance(contacts, str):
        raise InputError(f"contacts: expected a sequence of Contact or frames (k, 4, 4), got {type(contacts).__name__}")
    frames, names = _frames_and_names(contacts)
    p, z = frames[:, :3, 3], frames[:, :3, 2]
    # the shape's normal as seen from just outside along the contact's own normal: on a smooth surface the normal
    # at p, on an edge or a vertex the direction of the normal cone nearest the contact's (so that a fingertip on
    # a box edge, whose normal bisects the faces, is not flagged)
    q, n = shape.closest_point(p - _PROBE * shape.bounding_radius * z)
    cos = np.clip(-np.einsum("ij,ij->i", z, n), -1.0, 1.0)
    angle = np.degrees(np.arccos(cos))
    gap = np.abs(shape.signed_distance(p))
    for i in range(len(frames)):
        if cos[i] <= 0:
            raise InputError(
                f"contacts[{i}] ({names[i]}): expected a contact normal (z axis) pointing into the object, got one "
                f"{angle[i]:.1f}° from the inward surface normal {(np.round(-n[i], 6) + 0.0).tolist()} at "
                f"{np.round(q[i], 6).tolist()}: it points out of the {shape.kind}; negate it (hd.contact_frame takes "
                "the inward normal, or outward=True with the shapes' outward normal)")
        if angle[i] > angle_tol_deg:
            warnings.warn(f"contacts[{i}] ({names[i]}): the contact normal is {angle[i]:.1f}° from the {shape.kind}'s "
                          f"inward normal there (tolerance {angle_tol_deg:g}°)", ContactNormalWarning, stacklevel=2)
        if gap[i] > surface_tol:
            warnings.warn(f"contacts[{i}] ({names[i]}): the contact point is {gap[i] * 1e3:.4g} mm from the "
                          f"{shape.kind}'s surface (tolerance {surface_tol * 1e3:g} mm)", ContactNormalWarning,
                          stacklevel=2)
    return angle


def _frames_and_names(contacts: Sequence[Any]) -> tuple[FloatArray, list[str]]:
    """Spatial contact frames (k, 4, 4) with z the normal (planar ones lifted, their y axis made z)."""
    items = list(contacts) if not isinstance(contacts, np.ndarray) else list(contacts.reshape(-1, 4, 4))
    frames, names = [], []
    for i, c in enumerate(items):
        if isinstance(c, Contact):
            g = lift_se2(c.g_oc) if c.planar else np.array(c.g_oc)
            if c.planar:  # the planar normal is the y axis: rotate it to z (x stays in the plane)
                g[:3, :3] = np.column_stack([g[:3, 0], g[:3, 2], g[:3, 1]]) * [1.0, -1.0, 1.0]
            frames.append(g)
            names.append(c.name or f"contact {i}")
        else:
            g = as_array(c, f"contacts[{i}]", (4, 4), batch=False)
            check_se3(g, f"contacts[{i}]")
            frames.append(g)
            names.append(f"contact {i}")
    return np.array(frames).reshape(-1, 4, 4), names


# ------------------------------------------------------------------------------------------ limits and IK
def _chains(fingers: Sequence[Chain] | ChainSet) -> tuple[Chain, ...]:
    ok = isinstance(fingers, (ChainSet, Sequence)) and not isinstance(fingers, str)
    chains = fingers.chains if isinstance(fingers, ChainSet) else tuple(fingers) if ok else ()
    if not chains or not all(isinstance(c, Chain) for c in chains):
        raise InputError("fingers: expected a ChainSet or a sequence of Chain (the fingers in the palm frame)")
    return chains


def joint_limits(fingers: Sequence[Chain] | ChainSet) -> FloatArray:
    """The joint limits (N, 2) of the fingers' stacked joints: lower and upper, from the URDF of chains built by
    :func:`handdyn.chain_from_urdf` (Pinocchio's model), else (−inf, inf)."""
    out = []
    for c in _chains(fingers):
        lim = np.tile([-np.inf, np.inf], (c.n, 1))
        b = c.pinocchio
        if b is not None and not any(b.continuous) and len(b.model.lowerPositionLimit) == c.n:
            lo, hi = np.array(b.model.lowerPositionLimit, float), np.array(b.model.upperPositionLimit, float)
            lim[:, 0] = np.where(lo > -_BIG, lo, -np.inf)
            lim[:, 1] = np.where(hi < _BIG, hi, np.inf)
        out.append(lim)
    return np.concatenate(out)


def _split(chains: tuple[Chain, ...], theta: FloatArray) -> list[FloatArray]:
    offs = np.concatenate([[0], np.cumsum([c.n for c in chains])])
    return [theta[offs[i]:offs[i + 1]] for i in range(len(chains))]


def _tip(chain: Chain, th: FloatArray, offset: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The fingertip centre (3,) in the palm and its Jacobian (3, n): v_p = v_s + ω_s × p (MLS (3.54), (2.53))."""
    g = forward_kinematics(chain, th)
    p = g[:3, :3] @ offset + g[:3, 3]
    Js = spatial_jacobian(chain, th)
    return p, Js[:3] + np.cross(Js[3:].T, p).T


def _dls(residual: Any, th0: FloatArray, lo: FloatArray, hi: FloatArray, tol: float,
         iterations: int = 200) -> FloatArray:
    """Damped least squares with joint clamping: minimum-norm steps Δθ = −Jᵀ(J Jᵀ + λI)⁻¹e (λ = 1e-6 m², steps
    capped at 0.3 rad), joints that a step would push past a limit held there; so a redundant finger stays near
    the posture it starts from."""
    th = np.clip(th0, lo, hi)
    for _ in range(iterations):
        e, J = residual(th)
        if float(np.linalg.norm(e)) <= tol:
            break
        free = np.ones(th.size, dtype=bool)
        step = np.zeros(th.size)
        for _ in range(th.size):
            Jf = J[:, free]
            step = np.zeros(th.size)
            step[free] = -Jf.T @ np.linalg.solve(Jf @ Jf.T + 1e-6 * np.eye(len(e)), e)
            size = float(np.linalg.norm(step))
            if size > 0.3:
                step *= 0.3 / size
            out = free & ((th + step < lo) | (th + step > hi))
            if not out.any():
                break
            free &= ~out
            if not free.any():
                break
        th = np.clip(th + step, lo, hi)
    return th


def _solve(chain: Chain, residual: Any, th0: FloatArray, lim: FloatArray, tol: float) -> FloatArray:
    """Damped least squares from th0 (:func:`_dls`); if that stalls (clamped against a limit), bounded nonlinear
    least squares (SciPy's trust-region reflective method) from th0, the better of the two."""
    lo, hi = lim[:, 0], lim[:, 1]
    th = _dls(residual, th0, lo, hi, tol)
    if float(np.linalg.norm(residual(th)[0])) <= tol:
        return th
    from scipy.optimize import least_squares  # deferred: scipy.optimize costs ~0.4 s, and DLS usually converges
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    x0 = np.clip(th0, lo + 1e-9 * span, hi - 1e-9 * span)
    r = least_squares(lambda t: residual(t)[0], x0, jac=lambda t: residual(t)[1], bounds=(lo, hi), method="trf",
                      xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    x = np.asarray(r.x, dtype=float)
    return x if np.linalg.norm(residual(x)[0]) < np.linalg.norm(residual(th)[0]) else th


def _starts(th0: FloatArray, lim: FloatArray, n_starts: int, rng: np.random.Generator) -> list[FloatArray]:
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    return [th0, (lo + hi) / 2] + [rng.uniform(lo, hi) for _ in range(max(0, n_starts - 2))]


def fingertip_ik(fingers: Sequence[Chain] | ChainSet, targets: ArrayLike, theta0: ArrayLike | None = None, *,
                 joint_limits: ArrayLike | None = None, tip_offset: ArrayLike | None = None, tol: float = 1e-9,
                 n_starts: int = 8, seed: int = 0) -> tuple[FloatArray, FloatArray]:
    r"""Joint angles that put each fingertip centre at its target (palm frame), within the joint limits.

    Per finger, :math:`\min_{\theta_i} \lVert p_i(\theta_i) - p_i^*\rVert^2` subject to
    :math:`\theta_{lo} \le \theta_i \le \theta_{hi}`, with the chain's own Jacobian: damped least squares with
    joint clamping (minimum-norm steps, so a redundant finger stays near its start), then, if that stalls,
    SciPy's bounded trust-region reflective least squares; from ``theta0``, then the middle of the limits, then
    random postures within them (seeded) until one reaches within ``tol``; the closest is returned otherwise.

    Parameters
    ----------
    fingers : ChainSet or sequence of Chain
        In the palm frame.
    targets : array-like, shape (k, 3)
        Fingertip centres in the palm frame.
    theta0 : array-like, shape (N,), optional
        The first guess (default: the middle of the limits, zero where unlimited).
    joint_limits : array-like, shape (N, 2), optional
        Default :func:`joint_limits` (the URDF's).
    tip_offset : array-like, shape (k, 3), optional
        Each fingertip centre in its tool frame (default: the tool origin).
    tol : float
        Metres.
    n_starts, seed : int

    Returns
    -------
    theta : ndarray, shape (N,)
    distance : ndarray, shape (k,)
        How far each fingertip centre stays from its target (m).
    """
    chains = _chains(fingers)
    tol, n_starts = as_scalar(tol, "tol", positive=True), as_int(n_starts, "n_starts", minimum=1)
    k, N = len(chains), sum(c.n for c in chains)
    tgt = as_array(targets, "targets", (k, 3), batch=False)
    check_finite(tgt, "targets")
    lim, th_init, offs = _ik_inputs(chains, theta0, joint_limits, tip_offset)
    theta, dist = th_init.copy(), np.zeros(k)
    rng = np.random.default_rng(seed)
    o = 0
    for i, c in enumerate(chains):
        sl = slice(o, o + c.n)
        o += c.n

        def res(t: FloatArray, c: Chain = c, i: int = i) -> tuple[FloatArray, FloatArray]:
            p, J = _tip(c, t, offs[i])
            return p - tgt[i], J

        best = (np.inf, th_init[sl])
        for start in _starts(th_init[sl], lim[sl], n_starts, rng):
            th = _solve(c, res, start, lim[sl], tol)
            d = float(np.linalg.norm(res(th)[0]))
            if d < best[0]:
                best = (d, th)
            if d <= tol:
                break
        dist[i], theta[sl] = best
    assert theta.shape == (N,)
    return theta, dist


def _ik_inputs(chains: tuple[Chain, ...], theta0: ArrayLike | None, limits: ArrayLike | None,
               tip_offset: ArrayLike | None) -> tuple[FloatArray, FloatArray, FloatArray]:
    k, N = len(chains), sum(c.n for c in chains)
    lim = joint_limits(chains) if limits is None else as_array(limits, "joint_limits", (N, 2), batch=False)
    if np.any(np.isnan(lim)) or np.any(lim[:, 0] > lim[:, 1]):
        raise InputError(f"joint_limits: expected (N, 2) rows lower <= upper, got {lim.tolist()}")
    if theta0 is None:
        mid = (lim[:, 0] + lim[:, 1]) / 2
        th = np.where(np.isfinite(mid), mid, 0.0)
    else:
        th = as_array(theta0, "theta0", (N,), batch=False)
        check_finite(th, "theta0")
    offs = np.zeros((k, 3)) if tip_offset is None else as_array(tip_offset, "tip_offset", (k, 3), batch=False)
    return lim, th, offs


# ------------------------------------------------------------------------------------------ placement
@dataclass(frozen=True, eq=False)
class FingertipPlacement:
    """The outcome of :func:`place_fingertips`.

    Attributes
    ----------
    hand : HandObjectSystem or None
        The consistent hand–object system (None when ``ok`` is False).
    theta : ndarray, shape (N,)
        The finger posture found (the closest one when not ``ok``).
    g_po : ndarray, shape (4, 4)
    points, normals : ndarray, shape (k, 3)
        The contact points on the surface and the outward normals there, object frame.
    g_oc : ndarray, shape (k, 4, 4)
        The contact frames (z the inward normal).
    gaps : ndarray, shape (k,)
        Signed distance of each fingertip sphere to the surface (m): 0 touching, < 0 penetrating.
    residual : ndarray, shape (k,)
        Distance of each fingertip centre from where it should be (m).
    limit_slack : ndarray, shape (N,)
        min(θ − θ_lo, θ_hi − θ) per joint (≥ 0 within the limits).
    closure : ForceClosureResult or None
    ok : bool
    reason : str
        Why not, in words ("" when ok).
    """

    hand: HandObjectSystem | None
    theta: FloatArray
    g_po: FloatArray
    points: FloatArray
    normals: FloatArray
    g_oc: FloatArray
    gaps: FloatArray
    residual: FloatArray
    limit_slack: FloatArray
    closure: ForceClosureResult | None
    ok: bool
    reason: str


def _close_onto(chains: tuple[Chain, ...], shape: Shape, g_po: FloatArray, radii: FloatArray, th_init: FloatArray,
                lim: FloatArray, offs: FloatArray, tol: float, n_starts: int, seed: int
                ) -> tuple[FloatArray, FloatArray]:
    """Without targets: each fingertip sphere onto the nearest surface, f_i(θ_i) = d(p_i(θ_i)) − r_i = 0 (the
    distance's gradient is the outward normal), from the same starts as :func:`fingertip_ik`."""
    g_op = inv_se3(g_po)
    R, t = g_op[:3, :3], g_op[:3, 3]
    theta, gap = th_init.copy(), np.zeros(len(chains))
    rng = np.random.default_rng(seed)
    o = 0
    for i, c in enumerate(chains):
        sl = slice(o, o + c.n)
        o += c.n

        def res(th: FloatArray, c: Chain = c, i: int = i) -> tuple[FloatArray, FloatArray]:
            p, J = _tip(c, th, offs[i])
            po = R @ p + t
            d = shape.signed_distance(po) - radii[i]
            return np.atleast_1d(d), (shape.normal(po) @ R @ J)[None, :]

        best = (np.inf, th_init[sl])
        for start in _starts(th_init[sl], lim[sl], n_starts, rng):
            th = _solve(c, res, start, lim[sl], tol)
            d = abs(float(res(th)[0][0]))
            if d < best[0]:
                best = (d, th)
            if d <= tol:
                break
        gap[i], theta[sl] = best
    return theta, gap


def _why_not(chains: tuple[Chain, ...], bad: np.ndarray, resid: FloatArray, theta_free: FloatArray,
             free_resid: FloatArray, lim: FloatArray, tol: float) -> str:
    """The reason the fingertips do not reach: joint limits (reachable without them) or out of reach."""
    offs = np.concatenate([[0], np.cumsum([c.n for c in chains])])
    out = []
    for i in bad:
        c = chains[i]
        label = f"finger {i} ({c.name})" if c.name else f"finger {i}"
        if free_resid[i] <= tol:
            th = theta_free[offs[i]:offs[i + 1]]
            lo, hi = lim[offs[i]:offs[i + 1], 0], lim[offs[i]:offs[i + 1], 1]
            js = [f"{c.joint_names[j]} at {th[j]:.3f} rad outside [{lo[j]:.3f}, {hi[j]:.3f}]"
                  for j in range(c.n) if th[j] < lo[j] - 1e-9 or th[j] > hi[j] + 1e-9]
            out.append(f"joint limits: {label} reaches its contact only with {', '.join(js) or 'a joint at a limit'}")
        else:
            out.append(f"unreachable: {label}'s fingertip gets no closer than {resid[i] * 1e3:.4g} mm to where it "
                       f"touches the object ({free_resid[i] * 1e3:.4g} mm without joint limits)")
    return "; ".join(out)


def _tip_radii(tip_radius: ArrayLike, k: int) -> FloatArray:
    r = np.full(k, as_scalar(tip_radius, "tip_radius")) if np.ndim(tip_radius) == 0 else as_array(
        tip_radius, "tip_radius", (k,), batch=False)
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise InputError(f"tip_radius: expected fingertip radii >= 0 (m), one or one per finger ({k}), got "
                         f"{r.tolist()}")
    return np.array(r)


def place_fingertips(fingers: Sequence[Chain] | ChainSet, shape: Shape, g_po: ArrayLike,
                     targets: ArrayLike | None = None, *, tip_radius: ArrayLike, contact_model: str = "point",
                     mu: float | None = None, gamma: float | None = None, mass: float | None = None,
                     density: float | None = None,
                     theta0: ArrayLike | None = None, joint_limits: ArrayLike | None = None,
                     tip_offset: ArrayLike | None = None, gravity: ArrayLike = (0.0, 0.0, -9.81),
                     require_force_closure: bool = True, tol: float = 1e-6, raise_on_failure: bool = True,
                     n_starts: int = 8, seed: int = 0, name: str = "") -> FingertipPlacement:
    r"""Put the fingertips on the object's surface and build the consistent hand–object system (MLS §6.2).

    Finger *i*'s fingertip sphere (radius :math:`r_i`) touches the surface at :math:`q_i` with outward normal
    :math:`n_i` when its centre is at :math:`g_{po}(q_i + r_i n_i)`. With ``targets``, :math:`q_i` is the surface
    point nearest ``targets[i]`` (object frame) and the centres are placed there by :func:`fingertip_ik`; without,
    each fingertip closes onto the nearest surface from ``theta0`` (:math:`d(p_i) = r_i`). The contacts are
    :func:`handdyn.contact_frame` (q_i, −n_i) (z the inward normal), the finger-side frames
    :math:`g_{t_ic_i}` put the same frame at :math:`p_i - r_i n_i`, so that :func:`grasp_residual` is the distance
    each fingertip stays from its place; the object is the solid shape (``mass`` or ``density``).

    Parameters
    ----------
    fingers : ChainSet or sequence of Chain
        The fingers that touch (e.g. ``hd.allegro_hand()[:3]``), in the palm frame.
    shape : handdyn.shapes.Shape
        Any shape (it needs ``closest_point`` and ``signed_distance``).
    g_po : array-like, shape (4, 4)
        The object's pose in the palm frame.
    targets : array-like, shape (k, 3), optional
        Where the contacts should be, object frame (projected onto the surface).
    tip_radius : float or array-like (k,)
        Fingertip sphere radii, m (0: point fingertips).
    contact_model, mu, gamma : the contacts' model and friction (see :class:`handdyn.Contact`).
    mass, density : float
        Exactly one: the object's mass (kg) or density (kg/m³).
    theta0, joint_limits, tip_offset, n_starts, seed : see :func:`fingertip_ik`.
    gravity : array-like, shape (3,)
        Palm frame.
    require_force_closure : bool
        A grasp that is not force-closure (:func:`handdyn.force_closure`) is a failure.
    tol : float
        Metres: how far a fingertip may stay from its place (also the system's ``atol``).
    raise_on_failure : bool
        Raise (:class:`~handdyn.errors.InfeasibleError`, or :class:`~handdyn.errors.NotForceClosureError`) with the
        reason, or return the placement with ``ok`` False and ``reason``.
    name : str

    Returns
    -------
    FingertipPlacement

    Examples
    --------
    Three TriFinger fingertips on a 4 cm ball:

    >>> import handdyn as hd
    >>> ball, g_po = hd.shapes.Sphere(0.04), hd.make_se3(np.eye(3), [0.0, 0.0, 0.05])
    >>> targets = 0.04 * np.array([[0.0, -1.0, 0.3], [0.87, 0.5, 0.3], [-0.87, 0.5, 0.3]])
    >>> pl = hd.hand.place_fingertips(hd.systems.trifinger_fingers(), ball, g_po, targets, tip_radius=0.0095,
    ...                               mu=0.8, mass=0.1)
    >>> pl.ok, bool(pl.residual.max() < 1e-6), pl.closure.is_force_closure
    (True, True, True)
    """
    chains = _chains(fingers)
    k = len(chains)
    if not isinstance(shape, Shape):
        raise InputError(f"shape: expected a handdyn.shapes shape (Sphere, Box, Cylinder, Capsule, Mesh), got "
                         f"{type(shape).__name__}")
    g = as_array(g_po, "g_po", (4, 4), batch=False)
    check_se3(g, "g_po")
    radii = _tip_radii(tip_radius, k)
    body = shape.mass_properties(mass=mass, density=density)
    lim, th_init, offs = _ik_inputs(chains, theta0, joint_limits, tip_offset)
    g_op = inv_se3(g)
    if targets is not None:
        tg = as_array(targets, "targets", (k, 3), batch=False)
        check_finite(tg, "targets")
        q, n = shape.closest_point(tg)
        want = (g[:3, :3] @ (q + radii[:, None] * n).T).T + g[:3, 3]
        theta, _ = fingertip_ik(chains, want, th_init, joint_limits=lim, tip_offset=offs, tol=tol * 1e-3,
                                n_starts=n_starts, seed=seed)
    else:
        theta, _ = _close_onto(chains, shape, g, radii, th_init, lim, offs, tol * 1e-3, n_starts, seed)
    centres = np.array([_tip(c, th, offs[i])[0] for i, (c, th) in enumerate(zip(chains, _split(chains, theta)))])
    c_o = (g_op[:3, :3] @ centres.T).T + g_op[:3, 3]
    if targets is None:
        q, n = shape.closest_point(c_o)
    resid = np.linalg.norm(c_o - (q + radii[:, None] * n), axis=-1)
    gaps = shape.signed_distance(c_o) - radii
    slack = np.minimum(theta - lim[:, 0], lim[:, 1] - theta)
    g_oc = contact_frame(q, n, outward=True)
    contacts = [Contact(g_oc[i], contact_model, mu, gamma, name=chains[i].name or f"finger {i}") for i in range(k)]
    closure = force_closure(contacts)
    reason = ""
    bad = np.flatnonzero(resid > tol)
    if bad.size:
        free = np.tile([-np.inf, np.inf], (len(theta), 1))
        if targets is not None:
            th_free, free_resid = fingertip_ik(chains, want, theta, joint_limits=free, tip_offset=offs, tol=tol * 1e-3,
                                               n_starts=n_starts, seed=seed)
        else:
            th_free, free_gap = _close_onto(chains, shape, g, radii, theta, free, offs, tol * 1e-3, n_starts, seed)
            free_resid = np.abs(free_gap)
        reason = _why_not(chains, bad, resid, th_free, free_resid, lim, tol)
    elif require_force_closure and not closure.is_force_closure:
        reason = f"no force closure: {closure.reason}"
    hand = None
    if not reason:
        hand = _consistent_hand(chains, contacts, body, g, theta, centres, radii, n, gravity, tol, name)
        check_contact_normals(contacts, shape)
    elif raise_on_failure:
        err = NotForceClosureError if reason.startswith("no force closure") else InfeasibleError
        raise err(f"place_fingertips: {reason}")
    return FingertipPlacement(hand, theta, g, q, n, g_oc, gaps, resid, slack, closure, not reason, reason)


def _consistent_hand(chains: tuple[Chain, ...], contacts: list[Contact], body: Any, g_po: FloatArray,
                     theta: FloatArray, centres: FloatArray, radii: FloatArray, n_o: FloatArray, gravity: ArrayLike,
                     tol: float, name: str) -> HandObjectSystem:
    """The system whose finger-side contact frames sit at p_i − r_i n_i, oriented as the object-side ones."""
    g_pt = [forward_kinematics(c, th) for c, th in zip(chains, _split(chains, theta))]
    R = g_po[:3, :3]
    g_tc = np.zeros((len(chains), 4, 4))
    for i, c in enumerate(contacts):
        g_pc = np.eye(4)
        g_pc[:3, :3] = R @ c.g_oc[:3, :3]
        g_pc[:3, 3] = centres[i] - radii[i] * (R @ n_o[i])
        g_tc[i] = inv_se3(g_pt[i]) @ g_pc
    hand = HandObjectSystem(chains, contacts, body.mass, body.inertia, g_tc=g_tc, gravity=gravity, atol=tol, name=name)
    res = float(grasp_residual(hand, theta, g_po).max())
    if res > tol:  # pragma: no cover - the residuals were checked above
        raise InfeasibleError(f"place_fingertips: the grasp residual {res:.3g} m exceeds tol = {tol:g} m")
    return hand
