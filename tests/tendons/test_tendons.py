"""Tendon networks (MLS 6.4): extension functions, coupling matrix, dynamics, elastic tendons, force closure.

References: finite differences of h, SymPy (exact derivatives of the book's formulas), the power balance
tau . dtheta = f . de along motions, the work-energy theorem on simulated motions, the book's printed P, S and Q,
and cvxpy for the force-closure LP and the internal tension.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import handdyn as hd
from handdyn.systems.tendons import off_axis_extension

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]


@pytest.fixture(scope="module")
def finger() -> hd.TendonFinger:
    return hd.systems.planar_tendon_finger()


@pytest.fixture(scope="module")
def elastic() -> hd.TendonFinger:
    return hd.systems.elastic_tendon_finger()


def fd_jacobian(fun, theta, eps=1e-6):
    """Central differences of fun (..., n) -> (..., m): result (..., m, n)."""
    theta = np.asarray(theta, float)
    cols = []
    for j in range(theta.shape[-1]):
        d = np.zeros(theta.shape[-1])
        d[j] = eps
        cols.append((fun(theta + d) - fun(theta - d)) / (2 * eps))
    return np.stack(cols, axis=-1)


def random_theta(rng, shape=()):
    """Postures inside the off-axis tendon's domain 0 <= theta_1 <= pi - 2 atan(a/b) (about 2.06 rad)."""
    return np.stack([rng.uniform(0.05, 1.5, shape), rng.uniform(-0.8, 1.2, shape)], axis=-1)


# ---------------------------------------------------------------------------------------------------------------
# Extension functions and the coupling matrix
# ---------------------------------------------------------------------------------------------------------------


def test_book_finger_P_is_the_printed_matrix(finger, rng):
    net = finger.network
    a, b, R1, R2 = 0.006, 0.010, 0.008, 0.006
    for th in random_theta(rng, (20,)):
        s = -np.hypot(a, b) * np.sin(np.arctan(a / b) + th[0] / 2)
        printed = np.array([[s, -R1, R1, R1], [-R2, 0.0, 0.0, R2]])
        # SymPy lambdified vs the printed formula: both double precision, a few ulps of 0.01.
        np.testing.assert_allclose(hd.coupling_matrix(net, th), printed, rtol=0, atol=1e-15)
    h = hd.tendons.tendon_extensions(net, [0.0, 0.0])
    np.testing.assert_allclose(h, [0.2, 0.2, 0.2, 0.2], atol=1e-15)  # h(0) = l


def test_P_against_finite_differences(finger, elastic, rng):
    for net in (finger.network, elastic.network, hd.tendons.n_plus_one_network([0.01, 0.012, 0.008])):
        th = random_theta(rng, (5,)) if net.n_joints == 2 else rng.uniform(-1, 1, (5, net.n_joints))
        P = hd.coupling_matrix(net, th)
        P_fd = np.swapaxes(fd_jacobian(lambda t, net=net: hd.tendons.tendon_extensions(net, t), th), -1, -2)
        # Central differences with step 1e-6: truncation ~1e-12 * |h'''| ~ 1e-14, rounding ~ eps * 0.2 m / 1e-6.
        np.testing.assert_allclose(P, P_fd, rtol=0, atol=1e-9)


def test_dP_against_finite_differences(finger, rng):
    net = finger.network
    th = random_theta(rng, (4,))
    dP = hd.tendons.coupling_matrix_derivative(net, th)  # [j, i, k] = dP_ji / dtheta_k
    dP_fd = fd_jacobian(lambda t: hd.coupling_matrix(net, t), th)
    np.testing.assert_allclose(dP, dP_fd, rtol=0, atol=1e-9)  # as above, P is O(0.01)
    assert np.abs(dP[..., 0, 0, 0]).min() > 1e-4  # the off-axis tendon is nonlinear in theta_1
    assert np.all(dP[..., :, 1:, :] == 0)  # pulleys are linear


def test_sympy_pulleys_and_callables_agree(rng):
    R = rng.uniform(-0.02, 0.02, (5, 3))
    l = rng.uniform(0.1, 0.3, 5)
    t = sp.symbols("t1:4")
    net_p = hd.TendonNetwork.from_pulleys(R, l)
    net_s = hd.TendonNetwork.from_sympy([l[i] + sum(R[i, j] * t[j] for j in range(3)) for i in range(5)], t)
    net_c = hd.TendonNetwork.from_callables(
        lambda th: l + th @ R.T, lambda th: np.broadcast_to(R, th.shape[:-1] + R.shape), 3, 5
    )
    th = rng.uniform(-1, 1, (7, 3))
    for other in (net_s, net_c):
        np.testing.assert_allclose(
            hd.tendons.tendon_extensions(other, th), hd.tendons.tendon_extensions(net_p, th), atol=1e-15
        )
        np.testing.assert_allclose(hd.coupling_matrix(other, th), hd.coupling_matrix(net_p, th), atol=1e-17)
    assert net_p.is_linear and not net_s.is_linear
    np.testing.assert_array_equal(net_s.pattern, R.T != 0)
    np.testing.assert_array_equal(hd.coupling_matrix(net_p, None), R.T)


def test_from_sympy_params_by_name_and_symbol():
    th, a, b, l = sp.symbols("theta a b l")
    h = l + off_axis_extension(th, a, b)
    net1 = hd.TendonNetwork.from_sympy([h], [th], {"a": 0.006, b: 0.01, "l": 0.1}, domain=th >= 0)
    assert net1.domain_text == "theta >= 0"
    np.testing.assert_allclose(hd.tendons.tendon_extensions(net1, [0.0]), [0.1], atol=1e-16)
    # The moment arm at theta = 0 is -a, and it grows to -sqrt(a^2+b^2) as the chord swings out.
    np.testing.assert_allclose(hd.coupling_matrix(net1, [0.0]), [[-0.006]], atol=1e-16)
    np.testing.assert_allclose(
        hd.coupling_matrix(net1, [np.pi - 2 * np.arctan(0.6)]), [[-np.hypot(0.006, 0.01)]], rtol=1e-14
    )


def test_off_axis_formula_is_the_chord_between_two_guides(rng):
    """The printed nonlinear term is the length change of a straight segment between guides at (-b, a) on the
    proximal link and (b, a) on the distal one: check against the plain Euclidean distance."""
    a, b = 0.006, 0.010
    th = sp.Symbol("theta")
    f = sp.lambdify(th, off_axis_extension(th, a, b))
    for t in rng.uniform(0.0, np.pi - 2 * np.arctan(a / b), 50):
        A = np.array([-b, a])
        Bd = np.array([b, a])
        B = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) @ Bd
        np.testing.assert_allclose(f(t), np.linalg.norm(B - A) - 2 * b, rtol=0, atol=1e-17)


@pytest.mark.parametrize("shape", BATCH_SHAPES)
def test_batch_shapes(finger, rng, shape):
    net = finger.network
    th = random_theta(rng, shape)
    P = hd.coupling_matrix(net, th)
    h = hd.tendons.tendon_extensions(net, th)
    dP = hd.tendons.coupling_matrix_derivative(net, th)
    assert P.shape == shape + (2, 4) and h.shape == shape + (4,) and dP.shape == shape + (2, 4, 2)
    flat = th.reshape(-1, 2)
    for k, t in enumerate(flat):
        np.testing.assert_array_equal(P.reshape(-1, 2, 4)[k], hd.coupling_matrix(net, t))
        np.testing.assert_array_equal(h.reshape(-1, 4)[k], hd.tendons.tendon_extensions(net, t))
    f = rng.uniform(1, 5, shape + (4,))
    tau = hd.tendon_torques(net, th, f)
    np.testing.assert_allclose(tau, np.einsum("...ji,...i->...j", P, f), atol=1e-15)


# ---------------------------------------------------------------------------------------------------------------
# Power balance and dynamics
# ---------------------------------------------------------------------------------------------------------------


@given(
    th0=st.tuples(st.floats(0.2, 1.3), st.floats(-0.7, 1.0)),
    v=st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
    acc=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    f=st.lists(st.floats(0.0, 50.0), min_size=4, max_size=4),
)
def test_power_balance_along_motions(finger, th0, v, acc, f):
    """tau . dtheta = f . de with tau = P f and de the time derivative of h(theta(t)) along the motion, by central
    differences in time (nothing here uses P to compute de)."""
    net = finger.network
    t, dt = 0.05, 1e-6

    def theta(s):
        return np.asarray(th0) + np.asarray(v) * s + 0.5 * np.asarray(acc) * s**2

    de = (hd.tendons.tendon_extensions(net, theta(t + dt)) - hd.tendons.tendon_extensions(net, theta(t - dt))) / (
        2 * dt
    )
    dtheta = np.asarray(v) + np.asarray(acc) * t
    f = np.asarray(f)
    tau = hd.tendon_torques(net, theta(t), f)
    # The time difference has O(dt^2) truncation and ~eps*0.2/dt rounding in de: 1e-10 m/s times f <= 50 N.
    assert abs(tau @ dtheta - f @ de) <= 1e-8
    np.testing.assert_allclose(hd.tendons.tendon_velocities(net, theta(t), dtheta), de, atol=1e-10)


def _energy(chain, th, dth):
    M = hd.mass_matrix(chain, th)
    poses = hd.chains.link_poses(chain, th)
    masses = chain.link_inertias[:, 0, 0]
    V = -np.sum(masses * (poses[:, :3, 3] @ chain.gravity))
    return 0.5 * dth @ M @ dth + V


def test_work_energy_with_constant_tensions(finger):
    """Work-energy theorem: under constant tensions f, E(T) - E(0) = f . (h(theta_T) - h(theta_0)), with E the
    kinetic plus gravitational energy of the links (planar_chain's link frames sit at the centres of mass)."""
    chain, net = finger.chain, finger.network
    th0 = np.array([0.7, 0.4])
    tau = hd.gravity_forces(chain, th0) + np.array([2e-3, -1e-3])
    f = hd.tendon_tensions(net, th0, tau, f_min=2.0)

    def rhs(_t, y):
        return np.concatenate([y[2:], hd.tendons.tendon_forward_dynamics(chain, net, y[:2], y[2:], f)])

    sol = solve_ivp(rhs, (0, 0.15), np.concatenate([th0, [0.0, 0.0]]), rtol=1e-11, atol=1e-13, method="DOP853")
    assert sol.success
    thT, dthT = sol.y[:2, -1], sol.y[2:, -1]
    assert np.all(sol.y[0] > 0.05) and np.abs(thT - th0).max() > 0.05  # in the domain, and it moved
    dE = _energy(chain, thT, dthT) - _energy(chain, th0, np.zeros(2))
    work = f @ (hd.tendons.tendon_extensions(net, thT) - hd.tendons.tendon_extensions(net, th0))
    # Integration error at rtol 1e-11 on energies of ~1e-3 J.
    assert abs(dE - work) <= 1e-9 * (1 + abs(work))


def test_tendon_forward_dynamics_is_the_chain_with_tau_Pf(finger, rng):
    chain, net = finger.chain, finger.network
    th, dth = random_theta(rng, (3,)), rng.normal(size=(3, 2))
    f = rng.uniform(0, 10, (3, 4))
    tau = hd.tendon_torques(net, th, f)
    np.testing.assert_allclose(
        hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f), hd.forward_dynamics(chain, th, dth, tau), atol=1e-12
    )
    # and through the inverse dynamics of the foundation: M ddtheta + C dtheta + N = P f
    dd = hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f)
    np.testing.assert_allclose(hd.inverse_dynamics(chain, th, dth, dd), tau, atol=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# Elastic tendons
# ---------------------------------------------------------------------------------------------------------------


def test_elastic_finger_S_and_Q_are_the_printed_ones(elastic, rng):
    net = elastic.network
    k = np.array([5000.0, 5000.0, 5000.0, 5000.0]) * np.array([1.0, 1.2, 0.8, 1.1])
    r11, r12, r21, r31, r41, r42 = 0.008, 0.006, 0.008, 0.008, 0.008, 0.006
    k1, k2, k3, k4 = k
    S_mat = np.array(
        [
            [k1 * r11**2 + k2 * r21**2 + k3 * r31**2 + k4 * r41**2, -k1 * r11 * r12 - k4 * r41 * r42],
            [-k1 * r11 * r12 - k4 * r41 * r42, k1 * r12**2 + k4 * r42**2],
        ]
    )
    Q = np.array([[k1 * r11, -k2 * r21, k3 * r31, -k4 * r41], [-k1 * r12, 0, 0, k4 * r42]])
    th = rng.uniform(-1, 1, (6, 2))
    np.testing.assert_allclose(hd.tendons.tendon_stiffness_torque(net, th, k), th @ S_mat.T, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(hd.tendons.elastic_coupling_matrix(net, th[0], k), Q, rtol=1e-15)
    # For pulleys the joint stiffness is P K P^T, the matrix of S(theta) = P K P^T theta, at any e.
    np.testing.assert_allclose(hd.tendons.joint_stiffness(net, th[0], rng.normal(size=4), k), S_mat, rtol=1e-13)
    # the network's own stiffness is used by default
    np.testing.assert_allclose(
        hd.tendons.elastic_tensions(net, th[0], np.zeros(4)),
        5000.0 * (0.2 - hd.tendons.tendon_extensions(net, th[0])),
        rtol=1e-14,
    )


def test_elastic_dynamics_identities(elastic, rng):
    chain, net = elastic.chain, elastic.network
    th, dth, e = rng.uniform(-1, 1, (4, 2)), rng.normal(size=(4, 2)), rng.uniform(0, 0.01, (4, 4))
    Qe = np.einsum("...ji,...i->...j", hd.tendons.elastic_coupling_matrix(net, th), e)
    S = hd.tendons.tendon_stiffness_torque(net, th)
    np.testing.assert_allclose(
        hd.tendons.elastic_forward_dynamics(chain, net, th, dth, e),
        hd.forward_dynamics(chain, th, dth, Qe - S),
        atol=1e-10,
    )
    f = hd.tendons.elastic_tensions(net, th, e)
    np.testing.assert_allclose(
        hd.tendons.elastic_forward_dynamics(chain, net, th, dth, e),
        hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f),
    )


def test_joint_stiffness_includes_the_geometric_term(finger, rng):
    """K_theta = -d(P f)/dtheta at fixed e, against finite differences, for the nonlinear off-axis routing."""
    net = finger.network.with_stiffness([3000.0, 4000.0, 5000.0, 6000.0])
    e = np.array([0.01, 0.004, 0.003, 0.006])
    for th in random_theta(rng, (4,)):
        K = hd.tendons.joint_stiffness(net, th, e)

        def tau(t):
            return hd.tendon_torques(net, t, hd.tendons.elastic_tensions(net, t, e))

        K_fd = -fd_jacobian(tau, th)
        # torques O(1e-1) N m, step 1e-6: rounding ~1e-11 / 1e-6.
        np.testing.assert_allclose(K, K_fd, rtol=0, atol=1e-7)
        np.testing.assert_allclose(K, K.T, atol=1e-15)
        P = hd.coupling_matrix(net, th)
        geometric = K - (P * net.stiffness) @ P.T
        assert abs(geometric[0, 0]) > 1e-4  # the dP/dtheta term is really there


def test_elastic_equilibrium_against_fsolve_and_a_damped_simulation(elastic):
    from scipy.optimize import fsolve

    chain = hd.planar_chain([0.05, 0.04], [0.05, 0.03], damping=[2e-3, 2e-3])
    net = elastic.network
    e = np.array([0.004, 0.001, 0.006, 0.002])
    eq = hd.tendons.elastic_equilibrium(net, e, chain=chain)
    assert eq.is_stable and eq.taut and eq.residual < 1e-13

    def resid(t):
        return hd.tendon_torques(net, t, hd.tendons.elastic_tensions(net, t, e)) - hd.gravity_forces(chain, t)

    th_fs = fsolve(resid, np.zeros(2), xtol=1e-12)
    np.testing.assert_allclose(eq.theta, th_fs, atol=1e-10)  # fsolve's relative xtol 1e-12 on O(1) rad
    np.testing.assert_allclose(eq.tensions, hd.tendons.elastic_tensions(net, eq.theta, e), rtol=1e-14)

    def rhs(_t, y):
        return np.concatenate([y[2:], hd.tendons.elastic_forward_dynamics(chain, net, y[:2], y[2:], e)])

    sol = solve_ivp(rhs, (0, 1.5), [0.0, 0.0, 0.0, 0.0], rtol=1e-9, atol=1e-12, method="LSODA")
    # A damped, stable equilibrium attracts the motion: after 1.5 s (about 20 decay times) it is there.
    np.testing.assert_allclose(sol.y[:2, -1], eq.theta, atol=1e-6)


def test_elastic_equilibrium_of_the_nonlinear_finger(finger):
    net = finger.network.with_stiffness([4000.0] * 4)
    e = np.array([0.002, 0.0005, 0.006, 0.003])
    eq = hd.tendons.elastic_equilibrium(net, e, chain=finger.chain, theta0=[0.5, 0.2])
    r = hd.tendon_torques(net, eq.theta, hd.tendons.elastic_tensions(net, eq.theta, e)) - hd.gravity_forces(
        finger.chain, eq.theta
    )
    assert np.abs(r).max() < 1e-13 and eq.theta[0] > 0
    # the reported stiffness is the network's plus gravity's
    Kg = fd_jacobian(lambda t: hd.gravity_forces(finger.chain, t), eq.theta)  # -d(-G)/dtheta
    K = hd.tendons.joint_stiffness(net, eq.theta, e) + Kg
    np.testing.assert_allclose(eq.stiffness, 0.5 * (K + K.T), atol=1e-7)  # central differences of gravity


# ---------------------------------------------------------------------------------------------------------------
# Force closure
# ---------------------------------------------------------------------------------------------------------------


def cvx_margin(P):
    p = P.shape[1]
    Pn = P / np.abs(P).max()
    f, s = cp.Variable(p), cp.Variable()
    prob = cp.Problem(cp.Maximize(s), [Pn @ f == 0, f >= s, cp.sum(f) == p, f >= 0, s <= 1])
    prob.solve(solver=cp.CLARABEL)
    return 0.0 if prob.status == cp.INFEASIBLE else float(s.value)  # infeasible: no f >= 0, f != 0 in null(P)


def cvx_internal(P):
    p = P.shape[1]
    f = cp.Variable(p)
    cp.Problem(cp.Minimize(cp.sum_squares(f)), [P @ f == 0, f >= 1]).solve(solver=cp.CLARABEL)
    return f.value


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_n_plus_one_and_2n_are_force_closure(rng, n):
    r, c = rng.uniform(0.005, 0.02, n), rng.uniform(0.005, 0.02, n)
    # on one joint the two configurations coincide (two antagonists), reported as the fewest, "N+1"
    for net, conf in (
        (hd.tendons.n_plus_one_network(r, c), "N+1"),
        (hd.tendons.two_n_network(r, c), "2N" if n > 1 else "N+1"),
    ):
        res = hd.tendon_force_closure(net)
        assert res.is_force_closure and res.configuration == conf and res.rank == n
        assert hd.tendons.classify_tendon_network(net) == conf
        P = hd.coupling_matrix(net, None)
        fN = res.internal_tension
        assert fN is not None and fN.min() > 0
        np.testing.assert_allclose(P @ fN, 0, atol=1e-15)
        np.testing.assert_allclose(fN, cvx_internal(P), rtol=1e-6)  # Clarabel's default tolerances (~1e-8)
        assert abs(res.margin - cvx_margin(P)) < 1e-6
    np.testing.assert_allclose(
        hd.tendon_force_closure(hd.tendons.n_plus_one_network(r, c)).internal_tension,
        np.append(c / r, 1.0) / min(1.0, (c / r).min()),
        rtol=1e-12,
    )


@given(n=st.integers(1, 5), extra=st.integers(-3, 0), seed=st.integers(0, 2**32 - 1))
def test_n_tendons_or_fewer_are_never_force_closure(n, extra, seed):
    p = n + extra
    if p < 1:
        return
    rng = np.random.default_rng(seed)
    net = hd.TendonNetwork.from_pulleys(rng.uniform(-0.02, 0.02, (p, n)))
    res = hd.tendon_force_closure(net)
    assert not res.is_force_closure and res.internal_tension is None
    assert res.configuration in ("too few tendons", "degenerate")
    d = res.direction
    assert d is not None and abs(np.linalg.norm(d) - 1) < 1e-12
    P = hd.coupling_matrix(net, None)
    # the certificate: no pulling tension pushes the joints along d
    assert np.all(d @ P <= 1e-12 * np.abs(P).max())


def test_random_networks_verdicts_agree_with_cvxpy(rng):
    for _ in range(20):
        n = int(rng.integers(1, 4))
        p = int(rng.integers(n + 1, 2 * n + 3))
        net = hd.TendonNetwork.from_pulleys(rng.normal(size=(p, n)) * 0.01)
        res = hd.tendon_force_closure(net)
        m = cvx_margin(hd.coupling_matrix(net, None))
        assert res.is_force_closure == (m > 1e-6), (res, m)
        if not res.is_force_closure:
            assert np.all(res.direction @ hd.coupling_matrix(net, None) <= 1e-12)


def test_degenerate_routing_is_reported():
    # two tendons with proportional rows on a 2-joint finger, plus an antagonist: P has rank 1
    net = hd.TendonNetwork.from_pulleys([[0.01, 0.02], [0.02, 0.04], [-0.01, -0.02]])
    res = hd.tendon_force_closure(net)
    assert not res.is_force_closure and res.is_degenerate and res.configuration == "degenerate"
    assert res.rank == 1 and "rank 1 < n = 2" in res.reason
    np.testing.assert_allclose(hd.coupling_matrix(net, None).T @ res.direction, 0, atol=1e-15)
    # a joint no tendon crosses
    res2 = hd.tendon_force_closure(hd.TendonNetwork.from_pulleys([[0.01, 0.0], [-0.01, 0.0], [0.02, 0.0]]))
    assert res2.configuration == "degenerate"
    np.testing.assert_allclose(np.abs(res2.direction), [0, 1], atol=1e-15)


def test_book_fingers_are_force_closure(finger, elastic, rng):
    for th in random_theta(rng, (10,)):
        res = hd.tendon_force_closure(finger.network, th)
        assert res.is_force_closure and res.configuration == "force-closure" and res.margin > 0.1
        np.testing.assert_allclose(
            res.internal_tension, cvx_internal(hd.coupling_matrix(finger.network, th)), rtol=1e-6
        )
    assert hd.tendon_force_closure(elastic.network).is_force_closure
    # at the edge of its domain the off-axis tendon is still there
    assert hd.tendon_force_closure(finger.network, [0.0, 0.0]).is_force_closure


def test_fewest_tendons():
    for n in range(1, 7):
        assert hd.tendons.fewest_tendons(n) == n + 1
        assert hd.tendon_force_closure(hd.tendons.n_plus_one_network(np.full(n, 0.01))).is_force_closure
    with pytest.raises(hd.InputError, match="n_joints: expected a positive integer"):
        hd.tendons.fewest_tendons(0)


def test_coupled_2n_is_classified_force_closure_not_2n():
    R = np.array([[0.01, 0.01], [-0.01, 0.0], [0.0, -0.01], [-0.005, -0.005]])
    assert hd.tendons.classify_tendon_network(hd.TendonNetwork.from_pulleys(R)) == "force-closure"


# ---------------------------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------------------------


def test_negative_stiffness_is_refused(elastic):
    with pytest.raises(hd.InputError, match=r"stiffness: expected positive tendon stiffnesses k_i > 0"):
        hd.TendonNetwork.from_pulleys(np.eye(2), stiffness=[1000.0, -5.0])
    with pytest.raises(hd.InputError, match=r"stiffness: expected positive tendon stiffnesses"):
        hd.tendons.elastic_tensions(elastic.network, [0.1, 0.2], np.zeros(4), stiffness=[1, 2, 0, 4])
    with pytest.raises(hd.InputError, match=r"stiffness: expected positive"):
        elastic.network.with_stiffness([1, 2, 3, np.nan])
    with pytest.raises(hd.InputError, match=r"has no tendon stiffnesses; pass stiffness="):
        hd.tendons.elastic_tensions(hd.tendons.n_plus_one_network([0.01]), [0.1], np.zeros(2))


def test_mismatched_shapes_are_refused(finger, elastic):
    with pytest.raises(hd.ShapeError, match=r"lengths: expected shape \(3,\), got \(2,\)"):
        hd.TendonNetwork.from_pulleys(np.ones((3, 2)), [0.1, 0.2])
    with pytest.raises(hd.ShapeError, match=r"theta: expected shape \(\.\.\., 2\), got \(3,\)"):
        hd.coupling_matrix(finger.network, [0.1, 0.2, 0.3])
    with pytest.raises(hd.ShapeError, match=r"tau: expected shape \(\.\.\., 2\), got \(3,\)"):
        hd.tendon_tensions(finger.network, [0.1, 0.2], [1.0, 2.0, 3.0])
    with pytest.raises(hd.ShapeError, match=r"tau: batch shape \(4,\) does not broadcast against theta's \(3,\)"):
        hd.tendon_tensions(finger.network, np.full((3, 2), 0.3), np.zeros((4, 2)))
    with pytest.raises(hd.ShapeError, match=r"f: expected shape \(\.\.\., 4\), got \(3,\)"):
        hd.tendon_torques(finger.network, [0.1, 0.2], [1.0, 2.0, 3.0])
    with pytest.raises(hd.ShapeError, match=r"stiffness: expected shape \(4,\), got \(3,\)"):
        hd.tendons.elastic_tensions(elastic.network, [0.1, 0.2], np.zeros(4), stiffness=[1.0, 2.0, 3.0])
    with pytest.raises(hd.InputError, match=r"network: expected a tendon network on the chain's 3 joints, got 2"):
        hd.TendonFinger(hd.planar_chain([1, 1, 1], [1, 1, 1]), finger.network)
    with pytest.raises(hd.InputError, match=r"net: expected a tendon network on the chain's 3 joints, got 2"):
        hd.tendons.tendon_forward_dynamics(
            hd.planar_chain([1, 1, 1], [1, 1, 1]), finger.network, [0, 0, 0], [0, 0, 0], np.zeros(4)
        )
    with pytest.raises(hd.ShapeError, match=r"h\(theta\) of tendon network 'bad': the callable returned shape \(3,\)"):
        hd.TendonNetwork(lambda t: np.zeros(3), lambda t: np.zeros((2, 1)), 1, 2, name="bad")
    with pytest.raises(hd.InputError, match=r"n_tendons: expected a positive integer, got 0"):
        hd.TendonNetwork(lambda t: t, lambda t: t, 1, 0)
    with pytest.raises(hd.InputError, match=r"tendon_names: expected 2 names, got 1"):
        hd.TendonNetwork.from_pulleys(np.eye(2), tendon_names=["x"])


def test_theta_outside_the_domain_is_refused(finger):
    with pytest.raises(hd.InputError, match=r"theta: outside the domain of tendon network .*theta1 >= 0"):
        hd.coupling_matrix(finger.network, [-0.1, 0.3])
    with pytest.raises(hd.InputError, match=r"outside the domain .* at batch index \(1,\)"):
        hd.tendons.tendon_extensions(finger.network, [[0.1, 0.0], [-0.2, 0.0], [0.3, 0.0]])
    with pytest.raises(hd.InputError, match=r"theta1 <= 2\.06"):
        hd.tendon_tensions(finger.network, [2.5, 0.0], [0.0, 0.0])
    with pytest.raises(hd.InputError, match=r"theta: outside the domain"):
        hd.tendon_force_closure(finger.network, [-1e-3, 0.0])
    # without a declared domain, a non-finite h is caught too
    t = sp.Symbol("t")
    net = hd.TendonNetwork.from_sympy([sp.sqrt(t)], [t], name="sqrt")
    with pytest.raises(hd.InputError, match=r"theta: h\(theta\) of tendon network 'sqrt' is not finite"):
        hd.tendons.tendon_extensions(net, [-1.0])


def test_other_bad_input(finger):
    t, a = sp.symbols("t a")
    with pytest.raises(hd.InputError, match=r"h_exprs: symbols \['a'\] are neither joint variables nor given"):
        hd.TendonNetwork.from_sympy([a * t], [t])
    with pytest.raises(hd.InputError, match=r"theta_symbols: expected a sequence of sympy Symbols"):
        hd.TendonNetwork.from_sympy([t], ["t"])
    with pytest.raises(hd.InputError, match=r"theta: required, the coupling matrix of tendon network"):
        hd.coupling_matrix(finger.network, None)
    with pytest.raises(hd.InputError, match=r"has no second derivatives of h; pass hessian="):
        net = hd.TendonNetwork(lambda th: th, lambda th: np.ones(th.shape[:-1] + (1, 1)), 1, 1, stiffness=[1.0])
        hd.tendons.joint_stiffness(net, [0.1], [0.0])
    with pytest.raises(hd.InputError, match=r"radii: expected positive pulley radii"):
        hd.tendons.two_n_network([0.01, -0.01])
    with pytest.raises(hd.ShapeError, match=r"theta: expected shape \(2,\), one posture, got \(3, 2\)"):
        hd.tendon_force_closure(finger.network, np.full((3, 2), 0.2))


def test_callables_network_with_domain_and_no_hessian(finger):
    """A network from NumPy callables: its domain check, and the equilibrium solver without Hessians (central
    differences of the residual for Newton's matrix) landing on the same root as with SymPy's exact Hessians."""
    sym = finger.network.with_stiffness([4000.0] * 4)

    def h(t):
        return sym.h_fn(t)

    def jac(t):
        return sym.jacobian_fn(t)

    net = hd.TendonNetwork.from_callables(
        h,
        jac,
        2,
        4,
        domain=lambda t: t[..., 0] >= 0,
        domain_text="theta_1 >= 0",
        stiffness=[4000.0] * 4,
        name="callables",
    )
    with pytest.raises(hd.InputError, match=r"outside the domain of tendon network 'callables' \(theta_1 >= 0\)"):
        hd.tendons.tendon_extensions(net, [-0.2, 0.0])
    e = np.array([0.002, 0.0005, 0.006, 0.003])
    eq1 = hd.tendons.elastic_equilibrium(net, e, chain=finger.chain, theta0=[0.5, 0.2])
    eq2 = hd.tendons.elastic_equilibrium(sym, e, chain=finger.chain, theta0=[0.5, 0.2])
    np.testing.assert_allclose(eq1.theta, eq2.theta, atol=1e-12)  # both converge to a 1e-12 torque residual
    np.testing.assert_allclose(eq1.stiffness, eq2.stiffness, atol=1e-6)  # central differences of the residual
