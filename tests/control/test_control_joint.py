"""Joint-space control: computed torque under the exact model (Pinocchio's forward dynamics), the closed-loop decay
rate against the roots of s² + k_v s + k_p, PD with gravity compensation and its Lyapunov function, bad gains."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]


def _pin_aba(chain: hd.Chain, th: np.ndarray, dth: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Pinocchio's forward dynamics (ABA) on the chain's own reduced URDF model, gravity in Pinocchio's world."""
    b = chain.pinocchio
    assert b is not None
    model = b.model
    data = model.createData()
    model.gravity.linear = b.g_bw[:3, :3].T @ chain.gravity
    return np.array(pin.aba(model, data, b.q_of_theta(th), dth, tau))


def _pin_forward(chains: list[hd.Chain], th: np.ndarray, dth: np.ndarray, tau: np.ndarray) -> np.ndarray:
    fs = hd.ChainSet(chains)
    return np.concatenate([_pin_aba(c, th[sl], dth[sl], tau[sl]) for c, sl in zip(chains, fs.slices())])


def _spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + np.eye(n))


@pytest.mark.parametrize("gains", ["scalar", "diagonal", "matrix"])
def test_exact_model_gives_linear_error_dynamics(
    ur5: hd.Chain, allegro: list[hd.Chain], rng: np.random.Generator, gains: str
) -> None:
    """θ̈ = θ̈_d − K_v ė − K_p e under Pinocchio's ABA on the URDF (UR5) and on the four Allegro fingers (ChainSet),
    at random states and references: 1e-9 relative (handdyn's RNEA equals Pinocchio to ~1e-15; the tolerance
    leaves room for the conditioning of M in ABA)."""
    for chains in ([ur5], allegro):
        target: hd.chains.AnyChain = chains[0] if len(chains) == 1 else hd.ChainSet(chains)
        n = target.n
        Kp: object
        Kv: object
        if gains == "scalar":
            Kp, Kv = 49.0, 14.0
        elif gains == "diagonal":
            Kp, Kv = rng.uniform(10, 100, n), rng.uniform(5, 20, n)
        else:
            Kp, Kv = _spd(rng, n, 40.0), _spd(rng, n, 10.0)
        P, D = hd.control.gain_matrix(Kp, n), hd.control.gain_matrix(Kv, n)
        for _ in range(5):
            th, dth, thd, dthd, ddthd = (rng.uniform(-1.5, 1.5, n) for _ in range(5))
            tau = hd.computed_torque(target, th, dth, thd, dthd, ddthd, Kp, Kv)
            ddth = _pin_forward(chains, th, dth, tau)
            want = ddthd - D @ (dth - dthd) - P @ (th - thd)
            assert np.abs(ddth - want).max() <= 1e-9 * max(1.0, np.abs(want).max())


def test_sign_convention_is_stabilising(ur5: hd.Chain) -> None:
    """e = θ − θ_d: a joint ahead of its reference (e > 0, at rest) is accelerated back, θ̈ = −K_p e."""
    n = ur5.n
    thd = np.zeros(n)
    th = thd + 0.1 * np.eye(n)[2]
    tau = hd.computed_torque(ur5, th, np.zeros(n), thd, np.zeros(n), np.zeros(n), 25.0, 10.0)
    np.testing.assert_allclose(_pin_aba(ur5, th, np.zeros(n), tau), -25.0 * (th - thd), atol=1e-10)


@given(shape=st.sampled_from(BATCH_SHAPES), seed=st.integers(0, 2**32 - 1))
def test_batched_states(allegro: list[hd.Chain], shape: tuple[int, ...], seed: int) -> None:
    """A batch of states gives the per-state torques (1e-12: the same kernels, one state at a time)."""
    fs = hd.ChainSet(allegro)
    rng = np.random.default_rng(seed)
    args = [rng.uniform(-1, 1, shape + (fs.n,)) for _ in range(5)]
    tau = hd.computed_torque(fs, *args, Kp=30.0, Kv=np.full(fs.n, 8.0))
    assert tau.shape == shape + (fs.n,)
    flat = [a.reshape(-1, fs.n) for a in args]
    for i in range(flat[0].shape[0]):
        one = hd.computed_torque(fs, *(a[i] for a in flat), Kp=30.0, Kv=np.full(fs.n, 8.0))
        np.testing.assert_allclose(tau.reshape(-1, fs.n)[i], one, rtol=1e-12, atol=1e-12)
    # a single reference broadcast against a batch of states
    tau_b = hd.computed_torque(fs, args[0], args[1], flat[2][0], flat[3][0], flat[4][0], 30.0, 8.0)
    assert tau_b.shape == shape + (fs.n,)


def _rk4(f, x: np.ndarray, t: float, h: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    k1 = f(t, x)
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_closed_loop_decay_rate(ur5: hd.Chain) -> None:
    """Tracking a minimum-jerk motion from an offset, on Pinocchio's ABA plant (RK4, h = 2 ms): with k_p = 20,
    k_v = 12 the roots of s² + 12 s + 20 are −2 and −10, so e(t) = e₀(10e^{−2t} − 2e^{−10t})/8 for ė(0) = 0.
    The simulated error follows this to 1e-7 (RK4 truncation, h⁴ terms) and the fitted rate of ‖e‖ over
    t ∈ [1.5, 3] s is 2 to 1e-4 (the e^{−10t} term is 4e-6 of the other there)."""
    n = ur5.n
    q0, q1 = np.zeros(n), np.array([0.5, -0.8, 0.6, 0.3, -0.4, 0.7])
    T = 2.0
    kp, kv = 20.0, 12.0
    e0 = np.array([0.05, -0.04, 0.03, 0.06, -0.02, 0.04])

    def f(t: float, x: np.ndarray) -> np.ndarray:
        th, dth = x[:n], x[n:]
        thd, dthd, ddthd = hd.min_jerk(t, T, q0, q1)
        tau = hd.computed_torque(ur5, th, dth, thd, dthd, ddthd, kp, kv)
        return np.concatenate([dth, _pin_aba(ur5, th, dth, tau)])

    h, steps = 2e-3, 1500
    x = np.concatenate([q0 + e0, np.zeros(n)])
    ts = np.arange(steps + 1) * h
    errs = [e0]
    for i in range(steps):
        x = _rk4(f, x, ts[i], h)
        errs.append(x[:n] - hd.min_jerk(ts[i + 1], T, q0, q1)[0])
    E = np.array(errs)
    exact = e0 * ((10 * np.exp(-2 * ts) - 2 * np.exp(-10 * ts)) / 8)[:, None]
    np.testing.assert_allclose(E, exact, atol=1e-7 * np.abs(e0).max())
    late = ts >= 1.5
    rate = -np.polyfit(ts[late], np.log(np.linalg.norm(E[late], axis=1)), 1)[0]
    roots = np.roots([1.0, kv, kp])
    assert abs(rate - float(-roots.real.max())) < 1e-4


# --------------------------------------------------------------------------------- PD + gravity comp.
def test_pd_gravity_compensation_lyapunov_identity(allegro: list[hd.Chain], rng: np.random.Generator) -> None:
    """Along the closed loop of PD + G, V̇ = θ̇ᵀMθ̈ + ½θ̇ᵀṀθ̇ + eᵀK_pθ̇ equals −θ̇ᵀK_vθ̇ exactly (skew-symmetry of
    Ṁ − 2C), with θ̈ from Pinocchio's ABA and Ṁ from handdyn: 1e-9 relative."""
    chain = allegro[0]
    n = chain.n
    Kp, Kv = _spd(rng, n, 2.0), _spd(rng, n, 0.3)
    for _ in range(10):
        th, dth, thd = rng.uniform(-1, 1, n), rng.normal(size=n), rng.uniform(-1, 1, n)
        tau = hd.pd_gravity_compensation(chain, th, dth, thd, Kp, Kv)
        np.testing.assert_allclose(tau, -Kp @ (th - thd) - Kv @ dth + hd.gravity_forces(chain, th), rtol=1e-12)
        ddth = _pin_aba(chain, th, dth, tau)
        M, Md = hd.mass_matrix(chain, th), hd.chains.mass_matrix_dot(chain, th, dth)
        Vdot = dth @ M @ ddth + 0.5 * dth @ Md @ dth + (th - thd) @ Kp @ dth
        np.testing.assert_allclose(Vdot, -dth @ Kv @ dth, rtol=1e-9, atol=1e-12)


def test_pd_gravity_compensation_converges(ur5: hd.Chain) -> None:
    """From rest 0.3 rad away, PD + G brings the UR5 to its set point: V(t) never increases (beyond RK4's 1e-9) and
    ‖e‖, ‖θ̇‖ fall below 1e-9 of ‖e₀‖ within 4 s (the slowest mode of the loop linearised at the set point,
    M ë + K_v ė + K_p e = 0, decays at 6.4/s: e^{−25} ≈ 1e-11 after 4 s; the margin covers the nonlinear start)."""
    n = ur5.n
    thd = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.2])
    Kp, Kv = np.array([400, 400, 200, 50, 50, 20.0]), np.array([60, 60, 30, 6, 6, 2.0])

    def f(t: float, x: np.ndarray) -> np.ndarray:
        th, dth = x[:n], x[n:]
        tau = hd.pd_gravity_compensation(ur5, th, dth, thd, Kp, Kv)
        return np.concatenate([dth, _pin_aba(ur5, th, dth, tau)])

    x = np.concatenate([thd + 0.3, np.zeros(n)])
    h = 2e-3
    V = [float(hd.control.pd_lyapunov(ur5, x[:n], x[n:], thd, Kp))]
    for i in range(2000):
        x = _rk4(f, x, i * h, h)
        V.append(float(hd.control.pd_lyapunov(ur5, x[:n], x[n:], thd, Kp)))
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    e0 = 0.3 * np.sqrt(n)
    assert np.linalg.norm(x[:n] - thd) < 1e-9 * e0 and np.linalg.norm(x[n:]) < 1e-9 * e0


# ---------------------------------------------------------------------------------------------- errors
def test_gain_errors() -> None:
    n = 3
    with pytest.raises(hd.InputError, match="Kp: expected a positive definite gain, got the scalar -1 <= 0"):
        hd.control.gain_matrix(-1.0, n, "Kp")
    with pytest.raises(hd.InputError, match=r"Kv: expected a positive definite gain, got the diagonal \[1. 0. 2.\]"):
        hd.control.gain_matrix([1.0, 0.0, 2.0], n, "Kv")
    with pytest.raises(hd.InputError, match="Kp: expected a symmetric matrix, got max"):
        hd.control.gain_matrix(np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), n, "Kp")
    with pytest.raises(hd.InputError, match="Kp: expected a positive definite matrix, got smallest eigenvalue -1"):
        hd.control.gain_matrix(np.diag([1.0, -1.0, 2.0]), n, "Kp")
    with pytest.raises(hd.ShapeError, match=r"Kp: expected a scalar, shape \(3,\) or \(3, 3\), got shape \(2,\)"):
        hd.control.gain_matrix([1.0, 2.0], n, "Kp")
    with pytest.raises(hd.InputError, match="Kv: expected finite values"):
        hd.control.gain_matrix(np.nan, n, "Kv")
    with pytest.raises(hd.InputError, match="Kp: expected a number"):
        hd.control.gain_matrix("stiff", n, "Kp")


def test_computed_torque_bad_input(ur5: hd.Chain) -> None:
    z = np.zeros(6)
    with pytest.raises(hd.InputError, match="Kv: expected a positive definite gain, got the scalar 0 <= 0"):
        hd.computed_torque(ur5, z, z, z, z, z, 10.0, 0.0)
    with pytest.raises(hd.ShapeError, match=r"theta_d: expected shape \(\.\.\., 6\), got \(5,\)"):
        hd.computed_torque(ur5, z, z, np.zeros(5), z, z, 10.0, 5.0)
    with pytest.raises(hd.InputError, match="ddtheta_d: expected finite values"):
        hd.computed_torque(ur5, z, z, z, z, np.full(6, np.nan), 10.0, 5.0)
    with pytest.raises(hd.InputError, match=r"chain: expected a handdyn\.Chain or ChainSet, got list"):
        hd.computed_torque([ur5], z, z, z, z, z, 10.0, 5.0)  # type: ignore[arg-type]
    with pytest.raises(hd.InputError, match="Kp: expected a positive definite matrix"):
        hd.pd_gravity_compensation(ur5, z, z, z, -np.eye(6), 5.0)
    with pytest.raises(hd.ShapeError, match=r"dtheta_d: expected shape \(\.\.\., 6\), got \(3,\)"):
        hd.pd_gravity_compensation(ur5, z, z, z, 10.0, 5.0, dtheta_d=np.zeros(3))
