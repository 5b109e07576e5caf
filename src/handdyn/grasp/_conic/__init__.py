"""Private: the only way into Clarabel and the compiled cone solvers.

* ``_clarabel``: every Clarabel call of the package (settings, CSC data, cones, one-shot and updatable programs,
  status → handdyn errors);
* ``_layout``: friction cones as standard cones (the maps Φ, Ψ and the row layouts);
* ``_structure``: the cached conic data of a grasp structure and its cone margins;
* ``_polish``: polishing an interior-point solution of the contact-force program to the exact optimum;
* ``_socp_batch`` and ``_rank``: the compiled batched interior-point SOCP and the batched rank test before it;
* ``_warm_qp``: the warm-started active-set cone QP of a control loop (public as ``handdyn.grasp.WarmConeQP``;
  its compiled kernel is ``cone_qp_active_set`` in ``handdyn._compiled``).
"""
