r"""The lower level of the synthesis: damped Gauss–Newton descent, batched over many candidate grasps, on

.. math:: E(\xi, \theta) = \sum_{i \le k} \phi_i^2 + \sum_{j} \min(0, \phi_j)^2
   + w_{fc}^2 \Big\| \sum_i \begin{bmatrix} \nu_i \\ (x_i \times \nu_i)/\rho \end{bmatrix} \Big\|^2

with :math:`\phi = d(y) - r` the signed distance of a hand point to the object's surface less its clearance (the
fingertip spheres must touch, :math:`\phi_i = 0`; links and palm must not sink in), :math:`\nu_i` the inward
normal at fingertip *i*'s closest surface point :math:`x_i` and ρ the object's bounding radius. The last term is
DexGraspNet's differentiable force-closure energy (the net wrench of unit normal forces, zero for a grasp that
equal normal forces balance); it only steers the descent: the verdict is the exact cone program
(:func:`handdyn.grasp.force_closure_quality`). Joint angles are clipped to their limits after each step, steps are
bounded (a trust region), and a decaying random perturbation in the first iterations (annealing) moves candidates
out of poor basins.
"""

from __future__ import annotations

from dataclasses import dataclass
from time import perf_counter
from typing import Any

import numpy as np

from .._validation import FloatArray, as_int, as_scalar
from ..errors import InputError
from ..lie import exp_se3
from ._hands import SynthesisHand
from ._kinematics import PointLayout, cross, distance_jacobian, hand_points, tip_jacobian

__all__ = ["DescentOptions", "StepTimes", "SurfaceProxy", "descend", "surface_query"]


@dataclass(frozen=True)
class DescentOptions:
    """Options of ``descend``: iterations, the force-closure weight, damping, trust region, annealing."""

    iterations: int = 25
    w_fc: float = 0.02
    damping: float = 1e-6
    max_translation: float = 0.01
    max_rotation: float = 0.2
    max_joint_step: float = 0.2
    anneal_iterations: int = 8
    anneal_joint: float = 0.15
    anneal_translation: float = 0.005
    polish_iterations: int = 8

    def __post_init__(self) -> None:
        as_int(self.iterations, "iterations", minimum=0)  # 0: no descent (evaluate the start)
        as_int(self.anneal_iterations, "anneal_iterations", minimum=0)
        as_int(self.polish_iterations, "polish_iterations", minimum=0)
        for name in ("w_fc", "damping", "max_translation", "max_rotation", "max_joint_step", "anneal_joint",
                     "anneal_translation"):
            as_scalar(getattr(self, name), name, positive=True)


@dataclass
class StepTimes:
    """Seconds spent in kinematics, distance queries, quality and updates."""

    kinematics: float = 0.0
    distances: float = 0.0
    quality: float = 0.0
    updates: float = 0.0

    def total(self) -> float:
        return self.kinematics + self.distances + self.quality + self.updates


def surface_query(shape: Any, points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed distances (...,), closest surface points (..., 3) and unit outward normals (..., 3), from one
    ``closest_point`` call (the signed distance is :math:`(p - q)\\cdot n`, exact for every shape whose normal
    is the gradient of its signed distance)."""
    cp = shape.closest_point(points)
    q, n = np.asarray(cp.point, dtype=float), np.asarray(cp.normal, dtype=float)
    return np.einsum("...i,...i->...", points - q, n), q, n


class SurfaceProxy:
    r"""A fast stand-in for a shape's exact queries during the descent: ``samples`` points on the surface with their
    outward normals (``shape.sample_surface``) in a k-d tree; a query point *p* takes its nearest sample *s* and the
    tangent plane there, :math:`d \approx (p - s)\cdot n_s`, :math:`q = p - d\,n_s`. Exact on a planar face when
    the nearest sample lies on the face of the true closest point; otherwise within about the sample spacing times
    the angle between neighbouring faces. Used for meshes, whose exact queries (trimesh) cost ~0.5 ms a point; the
    final evaluation (:func:`evaluate_grasps`) answers with the exact query wherever it matters.

    Most hand points (links, palm) are far from the surface and a k-d tree search is slowest for them; they are
    answered by :meth:`lookup` from a grid instead, built without a search: the cells holding a sample are marked,
    a Euclidean distance transform (``scipy.ndimage``) gives every cell its nearest marked cell and so a sample
    near its closest surface point, and a flood fill from the grid's border through the cells off the (dilated)
    shell tells the cells outside from those inside. A point takes its cell's sample and tangent plane. The grid
    covers the samples' bounds plus ``margin``; a point outside it is farther than ``margin`` from the surface.

    Attributes
    ----------
    spacing : float
        The covering radius h of the samples, estimated as the largest nearest-neighbour distance between them:
        the true distance of any point differs from its distance to the nearest sample by at most about h.
    cell, margin : float
        The grid's cell edge and how far it reaches beyond the samples' bounds (m).
    """

    def __init__(self, shape: Any, samples: int = 20000, seed: int = 0, cell: float = 0.0025,
                 margin: float = 0.025) -> None:
        from scipy import ndimage
        from scipy.spatial import cKDTree

        if not (hasattr(shape, "sample_surface") and hasattr(shape, "bounding_radius")):
            raise InputError(f"shape: expected a handdyn.shapes shape (Sphere, Box, Cylinder, Capsule, Mesh), got "
                             f"{type(shape).__name__}")
        samples, seed = as_int(samples, "samples", minimum=2), as_int(seed, "seed", minimum=0)
        cell, margin = as_scalar(cell, "cell", positive=True), as_scalar(margin, "margin", positive=True)
        s = shape.sample_surface(samples, seed=seed)
        self.points = np.asarray(s.points, dtype=float)
        self.normals = np.asarray(s.normals, dtype=float)
        self.tree = cKDTree(self.points)
        d, _ = self.tree.query(self.points, k=2)
        self.spacing = float(d[:, 1].max())
        self.bounding_radius = float(shape.bounding_radius)
        self.cell, self.margin = float(cell), float(margin)
        lo, hi = self.points.min(axis=0) - margin, self.points.max(axis=0) + margin
        self.counts = np.maximum(np.ceil((hi - lo) / cell).astype(int), 1)
        self.origin = lo
        dims = tuple(int(c) for c in self.counts)
        home = np.ravel_multi_index(tuple(np.floor((self.points - lo) / cell).astype(np.int64).T), dims)
        rep = np.full(int(np.prod(dims)), -1, dtype=np.int64)
        rep[home] = np.arange(self.points.shape[0])
        marked = (rep >= 0).reshape(dims)
        dist, ind = ndimage.distance_transform_edt(~marked, sampling=cell, return_indices=True)
        self.cell_sample = rep[np.ravel_multi_index(tuple(ind), dims).ravel()].astype(np.int32)
        # lower bound of a cell's points' distance to the surface: its sample may sit half a cell diagonal from
        # the marked cell's centre, the point another half diagonal from its own, the surface h from the samples
        self.cell_bound = dist.ravel() - np.sqrt(3.0) * cell - self.spacing
        shell = ndimage.binary_dilation(marked, iterations=1)
        lab, _ = ndimage.label(~shell)
        faces = np.concatenate([lab[0].ravel(), lab[-1].ravel(), lab[:, 0].ravel(), lab[:, -1].ravel(),
                                lab[:, :, 0].ravel(), lab[:, :, -1].ravel()])
        border = np.setdiff1d(np.unique(faces), [0])
        self.cell_inside = ((lab > 0) & ~np.isin(lab, border)).ravel()

    def query(self, p: FloatArray, eps: float = 0.0) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Approximate signed distances (...,), closest points, outward normals, and the distance to the chosen
        sample (...,); with ``eps`` > 0 the sample is within (1 + eps) times the nearest one's distance (k-d tree
        approximate search)."""
        flat = p.reshape(-1, 3)
        dist, i = self.tree.query(flat, eps=eps)
        n = self.normals[i]
        sd = np.einsum("ij,ij->i", flat - self.points[i], n)
        q = flat - sd[:, None] * n
        b = p.shape[:-1]
        return sd.reshape(b), q.reshape(p.shape), n.reshape(p.shape), dist.reshape(b)

    def lookup(self, p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Like :meth:`query` from the grid (no search): the tangent plane of the cell's sample, and in place of
        the sample distance a lower bound of the distance to the surface (see ``__init__``); where the bound is
        positive the side is the flood fill's and the signed distance at least the bound in size. Outside the
        grid: signed distance and bound ``margin``, normal zero, closest point the point itself."""
        flat = p.reshape(-1, 3)
        c = np.floor((flat - self.origin) / self.cell).astype(np.int64)
        within = np.all((c >= 0) & (c < self.counts), axis=1)
        lin = np.ravel_multi_index(tuple(np.where(within[:, None], c, 0).T), tuple(int(m) for m in self.counts))
        i = self.cell_sample[lin]
        n = np.where(within[:, None], self.normals[i], 0.0)
        sd = np.einsum("ij,ij->i", flat - self.points[i], n)
        bound = self.cell_bound[lin]
        far = bound > 0
        side = np.where(self.cell_inside[lin], -1.0, 1.0)
        sd = np.where(far, side * np.maximum(np.abs(sd), bound), sd)
        sd = np.where(within, sd, self.margin)
        bound = np.where(within, bound, self.margin)
        q = flat - sd[:, None] * n
        b = p.shape[:-1]
        return sd.reshape(b), q.reshape(p.shape), n.reshape(p.shape), bound.reshape(b)


def _query(shape: Any, proxy: SurfaceProxy | None, points: FloatArray,
           layout: PointLayout) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The fingertips (the first k points) searched in the k-d tree, the links and palm from the proxy's grid."""
    if proxy is None:
        return surface_query(shape, points)
    k = layout.k
    # a sample within twice the nearest one's distance: descent only
    sd, q, n, _ = proxy.query(points[:, :k], eps=1.0)
    sd2, q2, n2, _ = proxy.lookup(points[:, k:])
    return (np.concatenate([sd, sd2], axis=1), np.concatenate([q, q2], axis=1), np.concatenate([n, n2], axis=1))


def _residuals(hand: SynthesisHand, layout: PointLayout, shape: Any, g_po: FloatArray, theta: FloatArray,
               rho: float, w_fc: float, times: StepTimes,
               proxy: SurfaceProxy | None = None) -> tuple[FloatArray, FloatArray]:
    """The residual vector r (B, R) and its Jacobian (B, R, 6 + N)."""
    t0 = perf_counter()
    hp = hand_points(hand, layout, g_po, theta)
    t1 = perf_counter()
    sd, q, n = _query(shape, proxy, hp.y_o, layout)
    t2 = perf_counter()
    k = layout.k
    phi = sd - layout.radius  # (B, M)
    dphi = distance_jacobian(layout, hp, n)  # n is the gradient of the signed distance
    active = phi[:, k:] < 0
    nu = -n[:, :k]  # inward normals (B, k, 3)
    w_f = nu.sum(axis=1)
    w_t = cross(q[:, :k], nu).sum(axis=1) / rho
    # d(x × ν)/dq with ν frozen and x moving with the fingertip centre: ν̂ᵀ... = -ν × dx
    dx = tip_jacobian(layout, hp)  # (B, k, 3, Q)
    J_t = -cross(nu[:, :, None, :], np.swapaxes(dx, 2, 3)).sum(axis=1).swapaxes(1, 2) / rho
    r = np.concatenate([phi[:, :k], np.where(active, phi[:, k:], 0.0), w_fc * w_f, w_fc * w_t], axis=1)
    J = np.concatenate([dphi[:, :k], dphi[:, k:] * active[..., None], np.zeros_like(J_t), w_fc * J_t], axis=1)
    times.kinematics += t1 - t0
    times.distances += t2 - t1
    times.updates += perf_counter() - t2
    return r, J


def _step(hand: SynthesisHand, g_po: FloatArray, theta: FloatArray, r: FloatArray, J: FloatArray,
          opt: DescentOptions) -> tuple[FloatArray, FloatArray]:
    """One damped Gauss–Newton step with a trust region; joint angles clipped to their limits."""
    Q = J.shape[-1]
    Jt = np.swapaxes(J, 1, 2)
    A = Jt @ J
    lam = opt.damping + 1e-3 * np.trace(A, axis1=1, axis2=2) / Q
    A += lam[:, None, None] * np.eye(Q)
    dq = -np.linalg.solve(A, Jt @ r[..., None])[..., 0]
    sv = np.linalg.norm(dq[:, :3], axis=1, keepdims=True)
    sw = np.linalg.norm(dq[:, 3:6], axis=1, keepdims=True)
    st = np.abs(dq[:, 6:]).max(axis=1, keepdims=True)
    scale = np.minimum.reduce([np.ones_like(sv), opt.max_translation / np.maximum(sv, 1e-300),
                               opt.max_rotation / np.maximum(sw, 1e-300), opt.max_joint_step / np.maximum(st, 1e-300)])
    dq = dq * scale
    g_new = g_po @ exp_se3(dq[:, :6])
    th_new = np.clip(theta + dq[:, 6:], hand.lower, hand.upper)
    return g_new, th_new


def descend(hand: SynthesisHand, layout: PointLayout, shape: Any, g_po: FloatArray, theta: FloatArray,
            rng: np.random.Generator, opt: DescentOptions, times: StepTimes,
            fixed_object: bool = False, proxy: SurfaceProxy | None = None) -> tuple[FloatArray, FloatArray]:
    """Run the descent from (g_po, θ), batched; then polish without the force-closure term so that the
    fingertips touch the surface. ``fixed_object`` keeps g_po; ``proxy`` answers the distance queries instead of
    the shape."""
    rho = float(shape.bounding_radius)
    total = opt.iterations + opt.polish_iterations
    for it in range(total):
        w_fc = opt.w_fc if it < opt.iterations else 0.0
        r, J = _residuals(hand, layout, shape, g_po, theta, rho, w_fc, times, proxy)
        t0 = perf_counter()
        if fixed_object:
            J[..., :6] = 0.0
        g_new, th_new = _step(hand, g_po, theta, r, J, opt)
        if fixed_object:
            g_new = g_po
        if it < opt.anneal_iterations:
            a = 1.0 - it / opt.anneal_iterations
            th_new = np.clip(th_new + a * opt.anneal_joint * rng.standard_normal(theta.shape), hand.lower, hand.upper)
            if not fixed_object:
                g_new = g_new.copy()
                g_new[:, :3, 3] += a * opt.anneal_translation * rng.standard_normal((theta.shape[0], 3))
        g_po, theta = g_new, th_new
        times.updates += perf_counter() - t0
    return g_po, theta


def __dir__() -> list[str]:
    return list(__all__)
