"""The warm re-solve of the contact-force cone QP in one compiled call (handdyn._compiled.cone_qp_warm_step, used by
ActiveSetQP.solve_warm and so by hd.grasp.WarmConeQP and the grasp controller) against the wrapper it replaced:
copies of the last state, the tolerance from two NumPy reductions, then cone_qp_active_set. Bit for bit (the same
kernel on the same numbers), also across a warm solve that fails (the state must then stay as it was)."""

from __future__ import annotations

import numpy as np

import handdyn as hd
from handdyn import _compiled as _k


def _reference(qp, G, W, r):  # type: ignore[no-untyped-def]
    """The former ActiveSetQP.solve_warm: copies, the tolerance, the kernel; (status, the new state)."""
    st = [a.copy() for a in (qp.f, qp.lam, qp.nu_n, qp.nu_l, qp.act_n, qp.act_l, qp.act_a, qp.nu_a)]
    f, lam, nu_n, nu_l, act_n, act_l, act_a, nu_a = st
    scale = 1.0 + float(np.abs(W).max()) + float(np.abs(r).max())
    status = _k.cone_qp_active_set(qp.P, G, W, r, qp.nidx, qp.nlen, qp.ncoef, qp.nnorm, qp.ln, qp.lsign, qp.lb,
                                   qp.cinfo, qp.ccoef, qp.ncon, qp.lcon, act_n, act_l, act_a, f, lam, nu_n, nu_l,
                                   nu_a, 1e-11 * scale, 8, 4)
    return status, (f, lam, nu_n, nu_l, nu_a, act_n, act_l, act_a)


def _state(qp):  # type: ignore[no-untyped-def]
    return (qp.f, qp.lam, qp.nu_n, qp.nu_l, qp.nu_a, qp.act_n, qp.act_l, qp.act_a)


def test_warm_step_equals_the_former_wrapper_bit_for_bit() -> None:
    """Twenty warm re-solves along a drifting wrench with a normal-force bound (the active set changes on the way),
    and one with a wrench far outside the bounded cones (the warm Newton fails): every answer and every state array
    equal to the former wrapper's exactly; after the failure the state is the one before it."""
    cs = hd.systems.three_soft_finger_grasp().contacts
    offsets = [0]
    for c in cs:
        offsets.append(offsets[-1] + c.m)
    G = np.ascontiguousarray(hd.grasp_map(cs))
    r = np.ascontiguousarray(3.0 * hd.grasp.max_margin_internal_force(cs)[0])
    wq = hd.grasp.WarmConeQP(cs, offsets, 6.0, hd.grasp.ContactForceSolver(cs, max_normal=6.0))
    wq.solve(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), G, r)  # cold: the warm state
    qp = wq._qp
    rng = np.random.default_rng(7)
    W = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    statuses = set()
    for i in range(21):
        W = W + rng.normal(size=6) * np.array([0.3, 0.3, 0.5, 0.01, 0.01, 0.01])
        if i == 20:
            W = np.array([0.0, 0.0, 500.0, 0.0, 0.0, 0.0])  # beyond 3 x 6 N of normal force: no warm answer
        W = np.ascontiguousarray(W)
        before = tuple(a.copy() for a in _state(qp))
        status, ref = _reference(qp, G, W, r)
        statuses.add(status)
        f = qp.solve_warm(G, W, r)
        if status == 0:
            assert f is not None
            np.testing.assert_array_equal(f, ref[0])
            for a, b in zip(_state(qp), ref):
                np.testing.assert_array_equal(a, b)
        else:
            assert f is None
            for a, b in zip(_state(qp), before):
                np.testing.assert_array_equal(a, b)
    assert 0 in statuses and len(statuses) > 1  # both branches ran
