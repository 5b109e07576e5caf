r"""Private: the Numba kernels, grouped by concept. Callers do ``from .. import _compiled as _k`` and ``_k.name(...)``.

The public functions of :mod:`handdyn.chains`, :mod:`handdyn.hand` and :mod:`handdyn.control` validate their
arguments, flatten the batch axes and call the entry points re-exported here; each writes into preallocated arrays
and returns a status code (0 ok). Modules:

- :mod:`.packs` — :class:`ChainPack` (a chain set) and :class:`GraspPack` (a hand's object and contacts), the
  named tuples the kernels take (as plain tuples, see there), and their builders.
- :mod:`.se3` — SE(3) exponential, adjoints, brackets, logarithm, tracking errors, pose step.
- :mod:`.linalg` — small dense LU / Cholesky, finiteness checks.
- :mod:`.kinematics` — forward kinematics, link poses, Jacobians and their derivatives (MLS ch. 3).
- :mod:`.dynamics` — M, ∂M/∂θ, C, gravity, recursive Newton–Euler (MLS ch. 4).
- :mod:`.hand` — the hand–object system: object-space dynamics, accelerations, full KKT (MLS §6.2–6.3).
- :mod:`.redundant` — redundant hands: the terms of a control tick with a J_h of full row rank (J_h⁺, θ̇ made
  consistent, J̇_hθ̇, the fingers' manipulability gradient) and the exact singular values of J_h by finger block.
- :mod:`.cone` — the warm-started active-set cone QP of grasp force optimisation.
- :mod:`.kkt` — the constrained equations of motion of one state (MLS (6.5)–(6.6)).
- :mod:`.planar` — the closed-form terms of a planar chain with its loop closed (the four-bar linkage).
- :mod:`.soc` — the second-order cone algebra (Nesterov–Todd scaling blocks, the step to the cone boundary) the
  cone solvers share.
- :mod:`.threads` — ``threads=N`` for the batched entry points: N contiguous chunks run by a thread pool on the
  GIL-free kernels (the default runs the kernel directly).
- :mod:`.socp` — one small second-order cone QP by an interior-point method, and the force-closure margin program.
- :mod:`.tick` — one grasp-control tick and one simulation step of a hand in as few calls as possible.
- :mod:`.warmqp` — the warm re-solve of the contact-force cone QP in one call.
- :mod:`.redtick` — the redundant hand's control tick (null-space posture task included) in two calls.
- :mod:`.options` — the compile options every kernel shares, and ``nb``, the lazy stand-in for Numba: no kernel
  module imports Numba; the first kernel call does (:func:`materialise`), or, after :func:`use_jit` ``(False)``,
  never (the kernels then run as plain Python).
"""

from .cone import cone_active_set_of, cone_margins_min, cone_qp_active_set
from .dynamics import rnea_batch, terms_batch
from .hand import hand_accelerations, hand_kkt, hand_terms
from .kkt import kkt_dynamics_one, kkt_solve_batch, kkt_solve_one, states_finite
from .kinematics import fk_batch, jacobian_batch, jacobian_dot_batch, link_poses_batch
from .linalg import all_finite, lu_factor_checked, lu_solve_vec
from .options import interpreted, jit_enabled, materialise, nb, use_jit
from .packs import ChainPack, GraspPack, chain_pack, pack_rows, stack_packs
from .planar import loop_terms_batch, loop_terms_one
from .warmqp import cone_qp_warm_step
from .redtick import redundant_tick_prepare, redundant_tick_torques, redundant_tick_views
from .redundant import jh_block_singular_values, redundant_dynamics_terms, redundant_tick_terms
from .se3 import pose_step, se3_errors
from .tick import grasp_step, grasp_tick_terms, grasp_tick_torques, hand_jacobian_blocks, tick_views
from .socp import coneqp, fc_margin

__all__ = [
    "ChainPack",
    "GraspPack",
    "all_finite",
    "chain_pack",
    "cone_active_set_of",
    "cone_margins_min",
    "cone_qp_active_set",
    "cone_qp_warm_step",
    "coneqp",
    "fc_margin",
    "fk_batch",
    "grasp_step",
    "grasp_tick_terms",
    "grasp_tick_torques",
    "hand_accelerations",
    "hand_jacobian_blocks",
    "hand_kkt",
    "hand_terms",
    "interpreted",
    "jacobian_batch",
    "jacobian_dot_batch",
    "jh_block_singular_values",
    "jit_enabled",
    "kkt_dynamics_one",
    "kkt_solve_batch",
    "kkt_solve_one",
    "link_poses_batch",
    "loop_terms_batch",
    "loop_terms_one",
    "lu_factor_checked",
    "lu_solve_vec",
    "materialise",
    "nb",
    "pack_rows",
    "pose_step",
    "redundant_dynamics_terms",
    "redundant_tick_prepare",
    "redundant_tick_terms",
    "redundant_tick_torques",
    "redundant_tick_views",
    "rnea_batch",
    "se3_errors",
    "stack_packs",
    "states_finite",
    "terms_batch",
    "tick_views",
    "use_jit",
]
