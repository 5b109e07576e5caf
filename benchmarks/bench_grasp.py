"""Grasp benchmarks: the force-closure test and optimal contact forces for 4 contacts (handdyn vs a bare Clarabel
solve of the same problem vs cvxpy vs scipy linprog on pyramids), warm re-solves, and the batched force-closure
quality of 10,000 grasps vs a Python loop of single calls."""

from __future__ import annotations

import math
import os
import time
import warnings

import clarabel
import numpy as np
from scipy import optimize, sparse

import handdyn as hd
from _timing import best_once, fmt_time, per_call, side_by_side, table

TITLE = "Contacts and grasps (MLS 5)"


def _grasp(rng: np.random.Generator, k: int, model: str, **kw: float) -> list[hd.Contact]:
    while True:
        frames = hd.systems.random_grasp_frames(rng, 1, k, spread=0.3)[0]
        cs = [hd.Contact(g, model, **kw) for g in frames]
        if hd.force_closure(cs).quality > 0.15:
            return cs


def _settings() -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-10  # handdyn's tolerances for the margin program
    return st


# ------------------------------------------------------------------------------------------- peers
def _bare_margin(G: np.ndarray, mu: float, st: clarabel.DefaultSettings) -> float:
    """The margin program as one writes it for Clarabel: x = (f, t), G f = 0, Σ f3 = 1, (μ(f3 − t), f1, f2) ∈ Q³."""
    m = G.shape[1]
    k = m // 3
    A_eq = np.zeros((7, m + 1))
    A_eq[:6, :m] = G
    A_eq[6, 2:m:3] = 1.0
    A_c = np.zeros((m, m + 1))
    for i in range(k):
        A_c[3 * i, 3 * i + 2], A_c[3 * i, m] = -mu, mu
        A_c[3 * i + 1, 3 * i] = -1.0
        A_c[3 * i + 2, 3 * i + 1] = -1.0
    A = sparse.csc_matrix(np.vstack([A_eq, A_c]))
    b = np.zeros(7 + m)
    b[6] = 1.0
    q = np.zeros(m + 1)
    q[m] = -1.0
    cones = [clarabel.ZeroConeT(7)] + [clarabel.SecondOrderConeT(3)] * k
    sol = clarabel.DefaultSolver(sparse.csc_matrix((m + 1, m + 1)), q, A, b, cones, st).solve()
    return float(sol.x[m])


def _bare_forces_data(G: np.ndarray, mu: float) -> tuple:
    m = G.shape[1]
    k = m // 3
    A_c = np.zeros((m, m))
    for i in range(k):
        A_c[3 * i, 3 * i + 2] = -mu
        A_c[3 * i + 1, 3 * i] = -1.0
        A_c[3 * i + 2, 3 * i + 1] = -1.0
    cones = [clarabel.ZeroConeT(6)] + [clarabel.SecondOrderConeT(3)] * k
    return A_c, cones


def _bare_forces(G: np.ndarray, F_o: np.ndarray, mu: float, st: clarabel.DefaultSettings) -> np.ndarray:
    """min ½‖f‖² s.t. G f = F_o, (μ f3, f1, f2) ∈ Q³, built from scratch."""
    m = G.shape[1]
    A_c, cones = _bare_forces_data(G, mu)
    A = sparse.csc_matrix(np.vstack([G, A_c]))
    b = np.concatenate([F_o, np.zeros(m)])
    sol = clarabel.DefaultSolver(sparse.identity(m, format="csc"), np.zeros(m), A, b, cones, st).solve()
    return np.asarray(sol.x)


def _pyramid_lp_margin(G: np.ndarray, mu: float, edges: int = 8) -> float:
    """The LP test on inscribed pyramids: max t s.t. Σ α_ij w_ij = 0, Σ α = 1, α ≥ t (HiGHS)."""
    cone = hd.FrictionCone("point", mu=mu)
    E = cone.edges(edges)
    k = G.shape[1] // 3
    W = np.concatenate([G[:, 3 * i : 3 * i + 3] @ E.T for i in range(k)], axis=1)  # (6, k E)
    n = W.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.zeros((7, n + 1))
    A_eq[:6, :n] = W
    A_eq[6, :n] = 1.0
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    A_ub = np.hstack([-np.eye(n), np.ones((n, 1))])  # t - α <= 0
    res = optimize.linprog(c, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=b_eq, bounds=[(None, None)] * (n + 1))
    return float(-res.fun)


def _pyramid_lp_forces(G: np.ndarray, F_o: np.ndarray, mu: float, edges: int = 8) -> np.ndarray:
    """min total normal force s.t. G f = F_o with f on inscribed pyramids (an LP peer of the force problem)."""
    E = hd.FrictionCone("point", mu=mu).edges(edges)
    k = G.shape[1] // 3
    W = np.concatenate([G[:, 3 * i : 3 * i + 3] @ E.T for i in range(k)], axis=1)
    res = optimize.linprog(np.ones(W.shape[1]), A_eq=W, b_eq=F_o, bounds=[(0, None)] * W.shape[1])
    return np.asarray(res.x)


# ------------------------------------------------------------------------------------------- run
def _resolves(solver: hd.grasp.ContactForceSolver, bare: clarabel.DefaultSolver, Gs: list[np.ndarray],
              Fs: list[np.ndarray], A_c: np.ndarray, entries: tuple[np.ndarray, np.ndarray]
              ) -> tuple[float, float, float]:
    """A sequence of 64 re-solves (G_i, F_i), cycled: handdyn's warm solver and bare Clarabel's update-and-solve
    measured side by side, and the share of handdyn's re-solves that needed no cold solve."""
    rows, cols = entries
    it = {"i": 0}

    def ours() -> None:
        i = it["i"] = (it["i"] + 1) % 64
        solver.solve(Fs[i], Gs[i], check=False)

    def theirs() -> None:
        i = it["i"] = (it["i"] + 1) % 64
        bare.update(A=np.vstack([Gs[i], A_c])[rows, cols], b=np.concatenate([Fs[i], np.zeros(12)]))
        bare.solve()

    t_ours, t_bare = side_by_side(ours, theirs)
    warm = []
    for _ in range(64):
        ours()
        warm.append(solver.info["solver"] == "active set (warm)")
    return t_ours, t_bare, float(np.mean(warm))


def run() -> str:
    import cvxpy as cp

    rng = np.random.default_rng(7)
    mu = 0.5
    cs = _grasp(rng, 4, "point", mu=mu)
    G = hd.grasp_map(cs)
    st = _settings()
    F_o = np.array([0.3, -0.2, 1.5, 0.01, -0.02, 0.005])
    out: list[str] = [f"Load average at the start (2 cores, a shared machine): {os.getloadavg()[0]:.1f}.\n"]

    # ---------------------------------------------------------------- force closure, 4 point contacts
    r = hd.force_closure(cs)
    t_hd, t_bare = side_by_side(lambda: hd.force_closure(cs), lambda: _bare_margin(G, mu, st))
    from handdyn import _compiled
    from handdyn.grasp._conic._structure import structure_of
    from handdyn.grasp._map import RANK_RTOL

    cst = structure_of(cs)
    fbuf = np.empty(cst.layout.m)
    t_kernel = per_call(lambda: _compiled.fc_margin(G, cst.Phi_b, cst.e, cst.n_soc, cst.layout.k, RANK_RTOL, fbuf))
    Gp = cp.Parameter((6, 12))
    f = cp.Variable(12)
    t = cp.Variable()
    cons = [Gp @ f == 0, cp.sum(f[2::3]) == 1]
    cons += [cp.norm(f[3 * i : 3 * i + 2]) <= mu * (f[3 * i + 2] - t) for i in range(4)]
    prob = cp.Problem(cp.Maximize(t), cons)
    Gp.value = G
    prob.solve(solver=cp.CLARABEL)

    def cvx_fc() -> None:
        Gp.value = G
        prob.solve(solver=cp.CLARABEL)

    t_cvx = per_call(cvx_fc, min_time=0.5)
    t_lp = per_call(lambda: _pyramid_lp_margin(G, mu))
    lp_val = _pyramid_lp_margin(G, mu)
    ratio = t_hd / t_bare
    out.append("### Force-closure test, 4 point contacts (μ = 0.5)\n")
    out.append(
        table(
            ["method", "time per grasp", "margin t*", "note"],
            [
                [
                    "`hd.force_closure` (QR + compiled cone QP + checked certificate)",
                    fmt_time(t_hd),
                    f"{r.margin:.9f}",
                    "validation, G, rank, certificate included",
                ],
                [
                    "  the compiled margin program alone (`_compiled.fc_margin`)",
                    fmt_time(t_kernel),
                    "",
                    "",
                ],
                [
                    "bare Clarabel, same program (f, t; G f = 0, Σ f₃ = 1)",
                    fmt_time(t_bare),
                    f"{_bare_margin(G, mu, st):.9f}",
                    "no rank test, no certificate check",
                ],
                ["cvxpy + Clarabel (parametrised, compiled once)", fmt_time(t_cvx), f"{float(t.value):.9f}", ""],
                [
                    "scipy linprog (HiGHS), 8-edge inscribed pyramids",
                    fmt_time(t_lp),
                    f"{lp_val:.9f}",
                    "a conservative approximation",
                ],
            ],
        )
    )
    out.append(
        f"\nhanddyn / bare Clarabel = **{ratio:.2f}×** (target ≤ 0.5×: {'met' if ratio <= 0.5 else 'NOT met'}). "
        "The compiled kernel is a small part of the call; the rest is Python: validating the contacts, the grasp "
        "map, the cached cone structure, the cone margins of the certificate and the result object.\n"
    )

    # ---------------------------------------------------------------- optimal contact forces
    f_ref = hd.optimal_contact_forces(cs, F_o)
    t_once, t_once_np, t_bare_f = side_by_side(
        lambda: hd.optimal_contact_forces(cs, F_o),
        lambda: hd.optimal_contact_forces(cs, F_o, polish=False),
        lambda: _bare_forces(G, F_o, mu, st),
    )
    solver = hd.grasp.ContactForceSolver(cs)
    solver_p = hd.grasp.ContactForceSolver(cs, polish=True)
    Gs = [
        hd.grasp_map(
            [
                c.with_frame(hd.exp_se3(np.r_[1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2] * rng.normal(size=6)) @ c.g_oc)
                for c in cs
            ]
        )
        for _ in range(64)
    ]
    Fs = [F_o + 0.05 * rng.normal(size=6) for _ in range(64)]
    it = {"i": 0}

    def warm_p() -> None:
        i = it["i"] = (it["i"] + 1) % 64
        solver_p.solve(Fs[i], Gs[i], check=False)

    t_warm_p = per_call(warm_p)
    # bare Clarabel with its update API (the floor of a warm re-solve): the G block kept as structural entries
    A_c, cones = _bare_forces_data(G, mu)
    stu = _settings()
    stu.tol_gap_abs = stu.tol_gap_rel = stu.tol_feas = 1e-9  # the reusable solver's tolerance
    stu.presolve_enable = False
    mask = np.vstack([np.ones((6, 12), dtype=bool), A_c != 0])
    cols, rows = np.nonzero(mask.T)  # column by column: the CSC order of the entries

    def csc_of(Gi: np.ndarray) -> sparse.csc_matrix:
        Ai = np.vstack([Gi, A_c])
        indptr = np.concatenate([[0], np.cumsum(mask.sum(axis=0))])
        return sparse.csc_matrix((Ai[rows, cols], rows, indptr), shape=Ai.shape)

    bare = clarabel.DefaultSolver(
        sparse.identity(12, format="csc"), np.zeros(12), csc_of(G), np.concatenate([F_o, np.zeros(12)]), cones, stu
    )
    t_jump, t_bare_jump, jump_share = _resolves(solver, bare, Gs, Fs, A_c, (rows, cols))
    # a control loop: 1 ms ticks of an object turning at 0.5 rad/s and moving at 5 cm/s, the wrench changing
    # smoothly (period 64 ms); the sequence is played forwards and backwards so that it has no jump
    xi = np.r_[0.05, -0.03, 0.02, 0.3, -0.2, 0.3] * 1e-3
    traj = [hd.exp_se3(i * xi) for i in range(32)]
    traj += traj[::-1]
    Gs_s = [hd.grasp_map([c.with_frame(g @ c.g_oc) for c in cs]) for g in traj]
    Fs_s = [F_o + 0.1 * np.sin(2 * np.pi * np.r_[0.0, 1, 2, 3, 4, 5] / 6 + i / 10) * np.r_[1, 1, 1, 0.03, 0.03, 0.03]
            for i in range(64)]
    t_warm, t_bare_warm, warm_share = _resolves(solver, bare, Gs_s, Fs_s, A_c, (rows, cols))
    Gq = cp.Parameter((6, 12))
    Fq = cp.Parameter(6)
    x = cp.Variable(12)
    pf = cp.Problem(
        cp.Minimize(0.5 * cp.sum_squares(x)),
        [Gq @ x == Fq] + [cp.norm(x[3 * i : 3 * i + 2]) <= mu * x[3 * i + 2] for i in range(4)],
    )

    def cvx_f() -> None:
        i = it["i"] = (it["i"] + 1) % 64
        Gq.value, Fq.value = Gs[i], Fs[i]
        pf.solve(solver=cp.CLARABEL)

    t_cvx_f = per_call(cvx_f, min_time=0.5)
    Gq.value, Fq.value = G, F_o
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pf.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    t_lp_f = per_call(lambda: _pyramid_lp_forces(G, F_o, mu))
    ratio_f = t_once / t_bare_f
    out.append("### Optimal contact forces, 4 point contacts: min ½‖f‖² s.t. G f = F_o, f ∈ FC\n")
    out.append(
        table(
            ["method", "time per solve", "max abs. difference to handdyn"],
            [
                ["`hd.optimal_contact_forces` (one-shot, exact optimum: compiled IPM + active-set Newton)",
                 fmt_time(t_once), "0"],
                [
                    "`hd.optimal_contact_forces(..., polish=False)` (one-shot)",
                    fmt_time(t_once_np),
                    f"{np.abs(hd.optimal_contact_forces(cs, F_o, polish=False) - f_ref).max():.1e}",
                ],
                [
                    "bare Clarabel, same SOCP built from scratch",
                    fmt_time(t_bare_f),
                    f"{np.abs(_bare_forces(G, F_o, mu, st) - f_ref).max():.1e}",
                ],
                ["`ContactForceSolver.solve(F_o, G, check=False)` warm re-solve, a control loop's ticks (exact)",
                 fmt_time(t_warm), ""],
                ["bare Clarabel warm re-solve (`DefaultSolver.update(A=, b=)`), the same ticks", fmt_time(t_bare_warm),
                 ""],
                ["`ContactForceSolver.solve` re-solve, 64 random jumps of G and F_o (exact)", fmt_time(t_jump), ""],
                ["same, `polish=True`", fmt_time(t_warm_p), ""],
                ["bare Clarabel re-solve, the same jumps", fmt_time(t_bare_jump), ""],
                ["cvxpy + Clarabel (parametrised G, F_o)", fmt_time(t_cvx_f), f"{np.abs(x.value - f_ref).max():.1e}"],
                ["scipy linprog (HiGHS): min Σ f₃ on 8-edge pyramids (a different, LP problem)", fmt_time(t_lp_f), "–"],
            ],
        )
    )
    out.append(
        f"\none-shot handdyn (exact optimum) / bare Clarabel = **{ratio_f:.2f}×** (target ≤ 0.5×: "
        f"{'met' if ratio_f <= 0.5 else 'NOT met'}); warm re-solve **{fmt_time(t_warm)}** (target ≤ 25 µs: "
        f"{'met' if t_warm <= 25e-6 else 'NOT met'}), against {fmt_time(t_bare_warm)} for bare Clarabel's own "
        f"data update and solve, measured in turn with it ({t_warm / t_bare_warm:.2f}×). The warm re-solve is "
        "Newton's method on the KKT equations of the last active set (compiled, `cone_qp_active_set`; "
        f"{warm_share * 100:.0f} % of the control-loop ticks and {jump_share * 100:.0f} % of the random jumps "
        "needed no cold solve), exact to a KKT residual of 1e-11 "
        "relative; a cold solve is the compiled interior-point method (`_compiled.coneqp`, the Boyd–Wegbreit "
        "reduction) refined by the same Newton method. Clarabel 0.11 has no warm start of its iterates: its "
        "re-solve runs as many iterations as a cold solve. Pairs of the targets are measured side by side, the "
        "best of 3 rounds each.\n"
    )

    # ---------------------------------------------------------------- batched quality
    rows_b = []
    per_grasp = []
    for model, k, kw in (("point", 4, {"mu": 0.5}), ("soft", 3, {"mu": 0.5, "gamma": 0.005})):
        n = 10_000
        frames = hd.systems.random_grasp_frames(np.random.default_rng(11), n, k)
        hd.grasp.force_closure_quality(frames[:100], model, **kw)  # warm up
        # on a shared machine: the best of 3 batched calls, and of the loops over 3 thirds of the grasps (scaled
        # to all of them), so that both sides are best-of-3 measurements over the same work
        def batch(frames: np.ndarray = frames, model: str = model, kw: dict = kw) -> np.ndarray:
            return hd.grasp.force_closure_quality(frames, model, **kw)

        q = batch()
        t_batch = best_once(batch)
        per_grasp.append(t_batch / n * 1e6)
        thirds = np.array_split(np.arange(n), 3)
        q_loop = np.empty(n)
        t_loop = math.inf
        for idx in thirds:
            t0 = time.perf_counter()
            q_loop[idx] = [hd.grasp.force_closure_quality(g, model, **kw) for g in frames[idx]]
            t_loop = min(t_loop, (time.perf_counter() - t0) * n / idx.size)
        contacts = [[hd.Contact(g, model, **kw) for g in fr] for fr in frames]
        t_loop_fc = math.inf
        for idx in thirds:
            t0 = time.perf_counter()
            for i in idx:
                hd.force_closure(contacts[i])
            t_loop_fc = min(t_loop_fc, (time.perf_counter() - t0) * n / idx.size)
        finite = np.isfinite(q_loop)
        diff = float(np.abs(q[finite] - q_loop[finite]).max())
        rows_b.append(
            [
                f"{k} {model} contacts",
                f"{t_batch:.3f} s",
                f"{t_loop:.2f} s (**{t_loop / t_batch:.1f}×**)",
                f"{t_loop_fc:.2f} s (**{t_loop_fc / t_batch:.1f}×**)",
                f"{diff:.1e}",
                f"{int(np.sum(q > hd.grasp.MARGIN_TOL))}",
            ]
        )
    out.append("### Batched force-closure quality, 10,000 random grasps\n")
    out.append(
        table(
            [
                "grasps",
                "`force_closure_quality(frames)`",
                "loop of single `force_closure_quality`",
                "loop of `force_closure` (contacts prebuilt)",
                "max abs. Δ quality",
                "force-closure",
            ],
            rows_b,
        )
    )
    worst = min(float(r[2].split("**")[1].rstrip("×")) for r in rows_b)
    out.append(
        f"\nTarget ≥ 10× the loop of single calls: {'met' if worst >= 10 else 'NOT met'} (worst {worst:.1f}×). "
        f"The batched path costs {per_grasp[0]:.1f} µs (point) and {per_grasp[1]:.1f} µs (soft) per grasp, "
        "everything included (validating the frames, the grasp maps, their rank from a compiled QR, the dual "
        "programs and their solution): the interior-point iterations (about 10 Newton steps per grasp) are compiled "
        "with Numba and run 64 grasps side by side in vector lanes, a lane taking the next grasp as soon as its own "
        "has converged. The Δ quality of the soft fingers (γ = 0.005) comes from the single path, which reports the "
        "smallest cone margin of its interior-point force, whose torsion term |f₄|/γ amplifies the ~1e-10 "
        "feasibility tolerance by 1/γ."
    )
    out.append(
        "\nThe batched quality is the same number as `force_closure(...).quality` (the largest smallest cone "
        "margin of an internal force, normal forces summing to 1), computed from the dual program by a compiled "
        "primal-dual interior-point method (`handdyn.grasp._conic._socp_batch`); rank-deficient grasp maps and the "
        "items without an internal force (quality −inf, where the dual program is unbounded) take the Clarabel path of "
        "`force_closure`. The loop of `force_closure` on prebuilt `Contact` objects leaves out building the contacts "
        "(≈ 40 µs each) and is the stricter comparison. Times: the best of 3 batched calls; the loops, the best of "
        "their runs over 3 thirds of the grasps, scaled to 10,000."
    )
    return "\n".join(out)


if __name__ == "__main__":
    print(run())
