r"""Exact constrained Lagrangian mechanics with SymPy (MLS §6.1), and fast NumPy code generated from it.

Import it as ``from handdyn import symbolic as hs`` (``import handdyn`` does not import SymPy). Inputs are plain
SymPy symbols: the coordinates ``q`` and velocities ``dq`` (lists of :class:`sympy.Symbol`) and a Lagrangian
``L`` (an expression in q, dq and parameters). For :math:`L = \tfrac12\dot q^TM(q)\dot q + b(q)^T\dot q - V(q)`,

.. math::
    \frac{d}{dt}\frac{\partial L}{\partial\dot q} - \frac{\partial L}{\partial q}
    = M\ddot q + C\dot q + N,\qquad
    C_{ij} = \tfrac12\sum_k\Big(\frac{\partial M_{ij}}{\partial q_k} + \frac{\partial M_{ik}}{\partial q_j}
    - \frac{\partial M_{kj}}{\partial q_i}\Big)\dot q_k,\qquad
    N = \Big(\frac{\partial b}{\partial q} - \frac{\partial b}{\partial q}^T\Big)\dot q + \frac{\partial V}{\partial q}

(MLS (4.22) for C; the gyroscopic part of N is zero for the book's systems). With Pfaffian constraints
:math:`A(q)\dot q = 0` the multipliers are MLS (6.6), the same convention as :mod:`handdyn.constrained`
(M q̈ + C q̇ + N + Aᵀλ = F). Also here: the Lagrange–d'Alembert equations for a partition q = (q1, q2)
(:func:`lagrange_dalembert`), the spurious terms of substituting a constraint into L (:func:`spurious_terms`),
the Frobenius test (:func:`is_holonomic`) and h(q) for integrable constraints (:func:`holonomic_constraint`).

Code generation (:func:`generate`): common subexpressions are eliminated once (``sympy.cse``) and printed twice,
as straight-line Python on floats (``math``) for a single state, and as NumPy code for batches of states.
:func:`numeric_system` turns a Lagrangian and constraints into a :class:`handdyn.ConstrainedSystem`.

For speed on kinematic chains, :func:`rigid_body_equations` builds M directly as
:math:`\sum_i m_iJ_{p_i}^TJ_{p_i} + J_{\omega_i}^T\mathcal I_iJ_{\omega_i}` from the Jacobians of the bodies'
positions, with products of sines and cosines turned into sums (so that
:math:`\sin a\sin b + \cos a\cos b` becomes :math:`\cos(a-b)` without calling ``simplify``), rather than
differentiating an expanded Lagrangian twice.

Modules (private; everything is re-exported here): ``_expressions`` (input checks, :func:`is_zero`,
:func:`combine_trig`), ``_lagrange`` (Lagrange's equations, Christoffel symbols, rigid bodies and planar chains),
``_constraints`` (Pfaffian constraints, multipliers, holonomy), ``_reduction`` (Lagrange–d'Alembert, spurious terms)
and ``_codegen`` (:func:`generate`, :func:`numeric_system`, :func:`system_from_terms`).
"""

from __future__ import annotations

from ._codegen import LagrangianModel, generate, numeric_system, system_from_terms
from ._constraints import (
    ConstrainedEquations,
    constrained_equations,
    constraint_dot,
    holonomic_constraint,
    is_holonomic,
    multipliers,
    pfaffian,
)
from ._expressions import combine_trig, is_zero
from ._lagrange import (
    Body,
    ChainEquations,
    christoffel_coriolis,
    energy_function,
    lagrange_equations,
    planar_chain_equations,
    rigid_body_equations,
)
from ._reduction import Reduction, lagrange_dalembert, spurious_terms

__all__ = [
    "Body",
    "ChainEquations",
    "ConstrainedEquations",
    "LagrangianModel",
    "Reduction",
    "christoffel_coriolis",
    "combine_trig",
    "constrained_equations",
    "constraint_dot",
    "energy_function",
    "generate",
    "holonomic_constraint",
    "is_holonomic",
    "is_zero",
    "lagrange_dalembert",
    "lagrange_equations",
    "multipliers",
    "numeric_system",
    "pfaffian",
    "planar_chain_equations",
    "rigid_body_equations",
    "spurious_terms",
    "system_from_terms",
]


def __dir__() -> list[str]:
    # the public names only (not the private modules' helpers, nor ``annotations``)
    return list(__all__)
