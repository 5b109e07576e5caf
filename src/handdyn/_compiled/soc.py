r"""The algebra of one second-order cone block :math:`Q^3 = \{u : \|(u_1, u_2)\| \le u_0\}`, shared by the
interior-point methods of :mod:`.socp` (one cone QP) and ``grasp._conic._socp_batch`` (many, in vector lanes).

The helpers take and return scalars only: array arguments of compiled helpers cost reference-count atomics in the
inner loops of the batched kernel. :math:`J = \mathrm{diag}(1, -1, -1)`; the Nesterov–Todd scaling of a block is
:math:`W = \eta\,(2 v v^T - J)`, :math:`W^{-1} = (2 a a^T - J)/\eta`, :math:`a = J v` (Vandenberghe, *The CVXOPT
linear and quadratic cone program solvers*, 2010, §4).
"""

from __future__ import annotations

import math

from .options import INLINE, nb


@nb.njit(**INLINE)
def jnorm(u0: float, u1: float, u2: float) -> float:  # pragma: no cover - compiled
    """sqrt(uᵀJu) = sqrt(u₀² − ‖ū‖²), as a product to keep relative accuracy near the boundary."""
    nu = math.sqrt(u1 * u1 + u2 * u2)
    return math.sqrt((u0 - nu) * (u0 + nu))


@nb.njit(**INLINE)
def nt_block(s0, s1, s2, z0, z1, z2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The NT scaling (v0, v1, v2, η) of a block from s and z in the interior: with ŝ = s/‖s‖_J, ẑ = z/‖z‖_J, the
    normalised NT point w = (ŝ + Jẑ)/γ (wᵀJw = 1, γ = sqrt(2 (1 + ŝᵀẑ))), v = (w + e)/sqrt(2 (w₀ + 1)) its square
    root and η = sqrt(‖s‖_J / ‖z‖_J)."""
    sn = jnorm(s0, s1, s2)
    zn = jnorm(z0, z1, z2)
    s0, s1, s2 = s0 / sn, s1 / sn, s2 / sn
    z0, z1, z2 = z0 / zn, z1 / zn, z2 / zn
    g2 = 2.0 * math.sqrt(0.5 * (1.0 + s0 * z0 + s1 * z1 + s2 * z2))
    w0 = (s0 + z0) / g2 + 1.0  # the normalised NT point w, plus e ...
    sq = math.sqrt(2.0 * w0)
    v0 = w0 / sq  # ... and its square root v = (w + e) / sqrt(2 (w0 + 1))
    v1 = (s1 - z1) / g2 / sq
    v2 = (s2 - z2) / g2 / sq
    return v0, v1, v2, math.sqrt(sn / zn)


@nb.njit(**INLINE)
def w_block(v0, v1, v2, e, u0, u1, u2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """W u = η (2 v vᵀ − J) u."""
    t = 2.0 * e * (v0 * u0 + v1 * u1 + v2 * u2)
    return v0 * t - e * u0, v1 * t + e * u1, v2 * t + e * u2


@nb.njit(**INLINE)
def winv_block(v0, v1, v2, ie, u0, u1, u2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """W⁻¹ u = (2 a aᵀ − J) u / η with a = J v, given ie = 1/η."""
    t = 2.0 * ie * (v0 * u0 - v1 * u1 - v2 * u2)
    return v0 * t - ie * u0, -v1 * t + ie * u1, -v2 * t + ie * u2


@nb.njit(**INLINE)
def jmul_block(x0, x1, x2, y0, y1, y2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Jordan product x ∘ y = (xᵀy, x₀ȳ + y₀x̄)."""
    return x0 * y0 + x1 * y1 + x2 * y2, x0 * y1 + y0 * x1, x0 * y2 + y0 * x2


@nb.njit(**INLINE)
def jdiv_block(l0, l1, l2, idet, il0, d0, d1, d2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """q with λ ∘ q = d, λ in the interior: q0 = (l0 d0 − l1 d1 − l2 d2) / det λ, q_i = (d_i − q0 l_i) / l0,
    given idet = 1/det λ = 1/(l0² − l1² − l2²) and il0 = 1/l0."""
    q0 = (l0 * d0 - l1 * d1 - l2 * d2) * idet
    return q0, (d1 - q0 * l1) * il0, (d2 - q0 * l2) * il0


@nb.njit(**INLINE)
def soc_step(u0, u1, u2, d0, d1, d2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Largest α ≥ 0 with u + α d in Q³, for u in its interior (inf if unbounded).

    The smallest positive root of (u + αd)ᵀJ(u + αd) = aα² + 2bα + c (c > 0): c/(√(b² − ac) − b) when b < 0
    (any a), (b + √(b² − ac))/(−a) when b ≥ 0 and a < 0, none otherwise; both forms without cancellation.
    Branch-free (both quotients are formed), so that it vectorises across lanes.
    """
    nu = math.sqrt(u1 * u1 + u2 * u2)
    c = (u0 - nu) * (u0 + nu)
    a = d0 * d0 - d1 * d1 - d2 * d2
    b = u0 * d0 - u1 * d1 - u2 * d2
    sq = math.sqrt(max(b * b - a * c, 0.0))
    r1 = c / (sq - b)
    r2 = (b + sq) / (-a)
    return r1 if b < 0 else (r2 if a < 0 else math.inf)
