r"""Grasp synthesis: :func:`synthesize_grasps`.

The method (bilevel in spirit, after DexGraspNet and BODex): many candidates side by side start from random
object poses near the hand's grasp centre and random joint angles within the limits; a batched damped
Gauss–Newton descent (:mod:`._optimize`) brings every fingertip sphere onto the surface, keeps the links and the
palm out of the object and drives DexGraspNet's net-wrench energy down; then each candidate's contacts are read
off the geometry (the closest surface point of each fingertip sphere, z the inward normal) and judged by the exact
force-closure cone program (:func:`handdyn.grasp.force_closure_quality`, the same number as
:func:`handdyn.force_closure`). A grasp is kept when it is force-closure, no hand point sinks more than
``tolerance`` into the object and every fingertip is within ``tolerance`` of the surface.
"""

from __future__ import annotations

from collections.abc import Sequence
from time import perf_counter
from typing import Any

import numpy as np

from .._validation import FloatArray, as_array, as_int, as_positive, as_scalar, as_se3, check_instance
from ..chains import Chain, ChainSet, forward_kinematics
from ..errors import InputError, ShapeError
from ..grasp import CONTACT_MODELS, MARGIN_TOL, Contact, ferrari_canny, force_closure_quality, hand_jacobian_from_chains
from ..lie import inv_se3, make_se3
from ._graspset import GraspSet
from ._hands import SynthesisHand
from ._kinematics import hand_points, point_layout
from ._optimize import DescentOptions, StepTimes, SurfaceProxy, descend, surface_query

__all__ = ["as_synthesis_hand", "contact_frames_from_normals", "evaluate_grasps", "synthesize_grasps"]


def as_synthesis_hand(fingers: Any, tip_radius: Any = None) -> SynthesisHand:
    """A :class:`SynthesisHand` from one, or from chains with ``tip_radius`` (joint limits ±π)."""
    if isinstance(fingers, SynthesisHand):
        if tip_radius is None:
            return fingers
        return SynthesisHand(fingers.fingers, tip_radius, fingers.lower, fingers.upper,
                             palm_points=fingers.palm_points, palm_radius=fingers.palm_radius, name=fingers.name)
    if isinstance(fingers, Chain):
        fingers = [fingers]
    if isinstance(fingers, ChainSet) or (isinstance(fingers, Sequence) and fingers
                                         and all(isinstance(c, Chain) for c in fingers)):
        if tip_radius is None:
            raise InputError("tip_radius: the hand has no fingertip radii; give tip_radius= (metres, a float or one "
                             "per finger) or a SynthesisHand (hd.synthesis.allegro(), ...)")
        return SynthesisHand(fingers, as_positive(tip_radius, "tip_radius", (None,) if np.ndim(tip_radius) else (),
                                                  what="fingertip radii"))
    raise InputError("fingers: expected a SynthesisHand, a ChainSet or a sequence of Chain, got "
                     f"{type(fingers).__name__}")


def _check_shape(shape: Any) -> None:
    for attr in ("closest_point", "bounding_radius", "sample_surface"):
        if not hasattr(shape, attr):
            raise InputError(f"shape: expected a handdyn.shapes shape (Sphere, Box, Cylinder, Capsule, Mesh), got "
                             f"{type(shape).__name__} without {attr!r}")


def contact_frames_from_normals(points: FloatArray, inward: FloatArray) -> FloatArray:
    """Contact frames (..., 4, 4): origin at ``points``, z along the unit ``inward`` normals, x, y completing a
    right-handed frame (x ⟂ z, chosen from the coordinate axis least aligned with z)."""
    points = as_array(points, "points", (3,), finite=True)
    inward = as_array(inward, "inward", (3,), finite=True)
    if points.shape[:-1] != inward.shape[:-1]:
        raise ShapeError(f"points, inward: expected the same leading shape, got {points.shape} and {inward.shape}")
    if not np.all(np.linalg.norm(inward, axis=-1) > 0):
        raise InputError("inward: expected nonzero normals, got a zero vector")
    return _frames_from_normals(points, inward)


def _frames_from_normals(points: FloatArray, inward: FloatArray) -> FloatArray:
    """:func:`contact_frames_from_normals` without the checks (the synthesis loop's normals are unit already)."""
    z = inward / np.linalg.norm(inward, axis=-1, keepdims=True)
    helper = np.eye(3)[np.argmin(np.abs(z), axis=-1)]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    g = np.zeros(points.shape[:-1] + (4, 4))
    g[..., :3, 0], g[..., :3, 1], g[..., :3, 2], g[..., :3, 3] = x, y, z, points
    g[..., 3, 3] = 1.0
    return g


def _cond_J_h(hand: SynthesisHand, theta: FloatArray, g_pc: FloatArray, contacts: list[Contact]) -> FloatArray:
    if theta.shape[0] == 0:
        return np.zeros(0)
    J = hand_jacobian_from_chains(list(hand.chains), hand.fingers.split(theta), g_pc, contacts, check=False)
    s = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)


def _exact_where_it_matters(shape: Any, proxy: SurfaceProxy, y: FloatArray, radius: FloatArray,
                            k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Distances, closest points and normals: exact (the shape's own query) for the fingertips and every point
    whose distance to the surface may be below its clearance + 2 mm (the proxy grid's lower bound); the proxy's
    elsewhere (those points are clear of the surface by more than that, or deep inside, which rejects the grasp
    either way)."""
    sd, q, n, bound = proxy.lookup(y)
    near = bound < radius + 2e-3
    near[:, :k] = True
    if np.any(near):
        sd_e, q_e, n_e = surface_query(shape, y[near])
        sd[near], q[near], n[near] = sd_e, q_e, n_e
    return sd, q, n


def evaluate_grasps(hand: SynthesisHand, shape: Any, g_po: FloatArray, theta: FloatArray, *,
                    contact_model: str = "point", mu: float = 0.5, gamma: float | None = None,
                    epsilon: bool = True, seed: Any = 0, times: StepTimes | None = None,
                    tolerance: float = 1e-3, proxy: SurfaceProxy | None = None) -> tuple[GraspSet, np.ndarray]:
    """Every measure of a :class:`GraspSet` at (g_po, θ) (B candidates) and the mask of the accepted ones.
    Distances are the shape's exact ones (with a ``proxy``, exact for every point near the surface)."""
    check_instance(hand, SynthesisHand, "hand")
    _check_shape(shape)
    g_po = as_se3(g_po, "g_po")
    times = StepTimes() if times is None else times
    t0 = perf_counter()
    layout = point_layout(hand)
    hp = hand_points(hand, layout, g_po, theta, with_jacobian=False)
    t1 = perf_counter()
    if proxy is None:
        sd, q, n = surface_query(shape, hp.y_o)
    else:
        sd, q, n = _exact_where_it_matters(shape, proxy, hp.y_o, layout.radius, hand.k)
    t2 = perf_counter()
    k = hand.k
    tip_distance = sd[:, :k] - layout.radius[:k]
    penetration = np.maximum(0.0, -(sd - layout.radius)).max(axis=1)
    g_oc = _frames_from_normals(q[:, :k], -n[:, :k])
    g_tc = np.einsum("bkij,bjl,bklm->bkim", inv_se3(hp.g_pt), g_po, g_oc)
    quality = np.asarray(force_closure_quality(g_oc, contact_model, mu, gamma, check=False), dtype=float).reshape(-1)
    fc = quality > MARGIN_TOL
    ok = fc & (penetration < tolerance) & (np.abs(tip_distance).max(axis=1) < tolerance)
    eps = np.full(theta.shape[0], np.nan)
    cond = np.full(theta.shape[0], np.nan)
    idx = np.flatnonzero(ok)
    cs = [Contact(np.eye(4), contact_model, mu=mu, gamma=gamma) for _ in range(k)]
    if idx.size:
        cond[idx] = _cond_J_h(hand, theta[idx], np.einsum("bij,bkjl->bkil", g_po[idx], g_oc[idx]), cs)
        if epsilon and contact_model != "rigid":
            for b in idx:
                eps[b] = ferrari_canny([c.with_frame(g, check=False) for c, g in zip(cs, g_oc[b])])
    slack = np.minimum(theta - hand.lower, hand.upper - theta)
    seeds = np.broadcast_to(np.asarray(seed, dtype=np.int64), (theta.shape[0],)).copy()
    gs = GraspSet(g_po, theta, g_oc, g_tc, fc, quality, eps, penetration, tip_distance, slack, cond, seeds,
                  hand=hand.name, shape=_geometry(shape), contact_model=contact_model, mu=float(mu),
                  gamma=float(gamma or 0.0), attempts=int(theta.shape[0]))
    times.kinematics += t1 - t0
    times.distances += t2 - t1
    times.quality += perf_counter() - t2
    return gs, ok


_PROXIES: dict[int, tuple[Any, SurfaceProxy]] = {}


def _proxy_for(shape: Any) -> SurfaceProxy:
    """The mesh's surface proxy, built once per shape object (0.1–0.3 s: a dataset's shards reuse it); the cache
    holds a weak reference, so an entry dies with its shape."""
    import weakref

    hit = _PROXIES.get(id(shape))
    if hit is not None and hit[0]() is shape:
        return hit[1]
    proxy = SurfaceProxy(shape)
    key = id(shape)
    _PROXIES[key] = (weakref.ref(shape, lambda _: _PROXIES.pop(key, None)), proxy)
    return proxy


def _geometry(shape: Any) -> dict[str, Any]:
    try:
        return dict(shape.geometry())
    except (AttributeError, NotImplementedError, TypeError):  # a shape without a description: its type
        return {"shape": type(shape).__name__}


def _random_rotations(rng: np.random.Generator, B: int) -> FloatArray:
    q = rng.standard_normal((B, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def _grasp_centre(hand: SynthesisHand) -> FloatArray:
    mid = 0.5 * (hand.lower + hand.upper)
    return forward_kinematics(hand.fingers, mid)[:, :3, 3].mean(axis=0)


def _initial(hand: SynthesisHand, shape: Any, B: int, rng: np.random.Generator,
             g_po: FloatArray | None) -> tuple[FloatArray, FloatArray]:
    lo, hi = hand.lower, hand.upper
    theta = lo + (hi - lo) * rng.uniform(0.1, 0.6, size=(B, hand.n))
    if g_po is not None:
        return np.broadcast_to(g_po, (B, 4, 4)).copy(), theta
    c = _grasp_centre(hand)
    p = c + 0.3 * float(shape.bounding_radius) * rng.standard_normal((B, 3))
    return make_se3(_random_rotations(rng, B), p), theta


def _check_reach(hand: SynthesisHand, shape: Any, g_po: FloatArray | None, rng: np.random.Generator) -> None:
    """Raise when the object cannot be touched by every fingertip (sampled workspace)."""
    samples = hand.lower + (hand.upper - hand.lower) * rng.uniform(size=(2048, hand.n))
    tips = forward_kinematics(hand.fingers, samples)[:, :, :3, 3]  # (S, k, 3)
    if g_po is not None:
        g_op = inv_se3(g_po)
        y = tips @ g_op[:3, :3].T + g_op[:3, 3]
        gap = np.abs(shape.signed_distance(y) - hand.tip_radius).min(axis=0)  # (k,)
        far = [i for i in range(hand.k) if gap[i] > 0.01]
        if far:
            raise InputError(f"g_po: fingers {far} cannot reach the object at this pose (their fingertip spheres come "
                             f"no closer than {gap[far].round(4).tolist()} m to its surface)")
        return
    surf = shape.sample_surface(512, seed=0).points
    width = 2.0 * float(np.linalg.norm(surf, axis=1).min())  # ≈ the smallest width through the centre of mass
    sq = np.einsum("sij,sij->si", tips, tips)  # |a - b|² = |a|² + |b|² - 2 a·b, one product per finger pair
    span = max(float(np.sqrt(max(0.0, (sq[:, i, None] + sq[None, :256, j] - 2.0 * tips[:, i] @ tips[:256, j].T).max())))
               for i in range(hand.k) for j in range(hand.k) if i != j) if hand.k > 1 else 0.0
    reach = span + 2.0 * float(hand.tip_radius.max())
    if hand.k < 2 or width > reach:
        raise InputError(f"shape: the object (smallest width about {width:.3g} m) is wider than the hand can span "
                         f"({reach:.3g} m between fingertip sphere surfaces): the hand cannot reach around it")


def _check_args(n: Any, contact_model: str, mu: Any, gamma: Any, tolerance: float) -> tuple[int, float]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
        raise InputError(f"n: expected a number of candidate grasps >= 1, got {n!r}")
    if contact_model not in CONTACT_MODELS or contact_model in ("rigid", "frictionless"):
        raise InputError(f"contact_model: expected 'point' or 'soft' (frictional fingertips), got {contact_model!r}")
    try:
        m = as_scalar(mu, "mu", finite=False)
    except InputError:
        raise InputError(f"mu: expected a friction coefficient > 0, got {mu!r}") from None
    if not np.isfinite(m) or m <= 0:
        raise InputError(f"mu: expected a friction coefficient > 0, got {mu!r}")
    if contact_model == "soft" and (gamma is None or not np.isfinite(gamma) or gamma <= 0):
        raise InputError(f"gamma: soft fingers need a torsional friction coefficient > 0 (m), got {gamma!r}")
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise InputError(f"tolerance: expected a distance > 0 in metres, got {tolerance!r}")
    return int(n), m


def synthesize_grasps(
    fingers: Any,
    shape: Any,
    n: int,
    *,
    tip_radius: Any = None,
    contact_model: str = "point",
    mu: float = 0.5,
    gamma: float | None = None,
    seed: int = 0,
    g_po: Any = None,
    batch: int = 256,
    tolerance: float = 1e-3,
    epsilon: bool = True,
    keep: str = "valid",
    options: DescentOptions | None = None,
    times: StepTimes | None = None,
) -> GraspSet:
    r"""Synthesize force-closure grasps of ``shape`` by the hand ``fingers`` from ``n`` candidates.

    Parameters
    ----------
    fingers : SynthesisHand, ChainSet or sequence of Chain
        The hand in its palm frame (:func:`handdyn.synthesis.allegro`, ``trifinger``, ``planar_two_finger``, or
        chains with ``tip_radius``).
    shape : handdyn.shapes shape
        The object (frame at its centre of mass).
    n : int
        Candidates to try (batched ``batch`` at a time).
    tip_radius : float or (k,), optional
        Fingertip sphere radii (required for bare chains; overrides a SynthesisHand's).
    contact_model : {"point", "soft"}
    mu, gamma : float
        Friction coefficient (> 0) and, for soft fingers, torsional friction (m).
    seed : int
        Candidate batch *b* draws from ``numpy.random.default_rng([seed, b])``: the result is a function of
        (seed, n, batch) only.
    g_po : array-like (4, 4), optional
        Fix the object's pose in the palm frame (default: free, i.e. a free palm pose).
    tolerance : float
        Largest penetration and fingertip gap accepted (m).
    epsilon : bool
        Compute the Ferrari–Canny ε of the accepted grasps.
    keep : {"valid", "all"}
        Return the accepted grasps (default) or every candidate.

    Returns
    -------
    GraspSet
        The accepted grasps (possibly none, with ``reason``); ``attempts`` = n.

    Raises
    ------
    InputError
        n ≤ 0, μ ≤ 0, an unknown contact model, a hand without tip radii, an object the hand cannot reach.
    """
    N, m = _check_args(n, contact_model, mu, gamma, tolerance)
    if keep not in ("valid", "all"):
        raise InputError(f"keep: expected 'valid' or 'all', got {keep!r}")
    hand = as_synthesis_hand(fingers, tip_radius)
    _check_shape(shape)
    seed, batch = as_int(seed, "seed", minimum=0), as_int(batch, "batch", minimum=1)
    g_fix = None if g_po is None else np.asarray(g_po, dtype=float).reshape(4, 4)
    _check_reach(hand, shape, g_fix, np.random.default_rng([seed, 2**31]))
    opt = DescentOptions() if options is None else options
    times = StepTimes() if times is None else times
    layout = point_layout(hand)
    proxy = _proxy_for(shape) if _geometry(shape).get("shape") == "mesh" else None
    parts = []
    for b, start in enumerate(range(0, N, batch)):
        B = min(batch, N - start)
        rng = np.random.default_rng([seed, b])
        g0, th0 = _initial(hand, shape, B, rng, g_fix)
        g1, th1 = descend(hand, layout, shape, g0, th0, rng, opt, times, fixed_object=g_fix is not None,
                          proxy=proxy)
        gs, ok = evaluate_grasps(hand, shape, g1, th1, contact_model=contact_model, mu=m, gamma=gamma,
                                 epsilon=epsilon, seed=seed * 1_000_003 + b, times=times, tolerance=tolerance,
                                 proxy=proxy)
        parts.append(gs if keep == "all" else gs[np.flatnonzero(ok)])
    out = GraspSet.concatenate(parts)
    n_ok = int(np.count_nonzero(out.is_force_closure))
    reason = (f"{n_ok} of {N} candidates are force-closure with penetration and fingertip gaps < {tolerance:g} m"
              if n_ok else f"no grasp found: none of {N} candidates is force-closure with penetration and fingertip "
                           f"gaps < {tolerance:g} m (try more candidates, a higher mu, or another object pose)")
    return GraspSet(**{f: getattr(out, f) for f in ("g_po", "theta", "g_oc", "g_tc", "is_force_closure", "quality",
                                                     "epsilon", "penetration", "tip_distance", "joint_slack",
                                                     "cond_J_h", "seed")},
                    hand=hand.name, shape=_geometry(shape), contact_model=contact_model, mu=m,
                    gamma=float(gamma or 0.0), attempts=N, reason=reason)


def __dir__() -> list[str]:
    return list(__all__)
