"""threads=N of the batched chain functions (issue 15): the same bits as one thread, since every state of a chunk
is computed by the same compiled arithmetic as in one call over the whole batch; bad values of threads are named."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd


@pytest.fixture(scope="module")
def systems():
    fingers = hd.allegro_hand()
    return [fingers[0], hd.ChainSet(fingers)]


def _calls(chain, Q, V, A):  # type: ignore[no-untyped-def]
    return {
        "forward_kinematics": lambda **kw: hd.forward_kinematics(chain, Q, **kw),
        "link_poses": lambda **kw: hd.chains.link_poses(chain, Q, **kw),
        "spatial_jacobian": lambda **kw: hd.spatial_jacobian(chain, Q, **kw),
        "body_jacobian": lambda **kw: hd.body_jacobian(chain, Q, **kw),
        "spatial_jacobian_dot": lambda **kw: hd.chains.spatial_jacobian_dot(chain, Q, V, **kw),
        "body_jacobian_dot": lambda **kw: hd.chains.body_jacobian_dot(chain, Q, V, **kw),
        "mass_matrix": lambda **kw: hd.mass_matrix(chain, Q, **kw),
        "mass_matrix_derivatives": lambda **kw: hd.chains.mass_matrix_derivatives(chain, Q, **kw),
        "coriolis_matrix": lambda **kw: hd.coriolis_matrix(chain, Q, V, **kw),
        "gravity_forces": lambda **kw: hd.gravity_forces(chain, Q, **kw),
        "dynamics_terms": lambda **kw: np.concatenate(
            [x.reshape(len(Q), -1) for x in hd.dynamics_terms(chain, Q, V, **kw)], axis=-1),
        "inverse_dynamics": lambda **kw: hd.inverse_dynamics(chain, Q, V, A, **kw),
    }


@pytest.mark.parametrize("batch", [1, 5, 37])
def test_threaded_results_equal_single_threaded_bit_for_bit(systems, batch):
    rng = np.random.default_rng(batch)
    for chain in systems:
        Q, V, A = (rng.uniform(-1, 1, (batch, chain.n)) for _ in range(3))
        for name, fn in _calls(chain, Q, V, A).items():
            ref = fn()
            for threads in (1, 2, 3):
                np.testing.assert_array_equal(fn(threads=threads), ref, err_msg=f"{name}, threads={threads}")


def test_threaded_batch_keeps_its_shape_and_reports_non_finite_states(systems):
    chain = systems[1]
    rng = np.random.default_rng(0)
    Q = rng.uniform(-1, 1, (3, 4, chain.n))
    np.testing.assert_array_equal(hd.mass_matrix(chain, Q, threads=2), hd.mass_matrix(chain, Q))
    Q[2, 3, 0] = np.nan  # in the second chunk: its status must reach the caller
    with pytest.raises(hd.InputError, match="theta: expected finite values"):
        hd.forward_kinematics(chain, Q, threads=2)
    with pytest.raises(hd.InputError, match="theta, dtheta: expected finite values"):
        hd.coriolis_matrix(chain, Q, Q, threads=2)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_threads_are_named(systems, bad):
    Q = np.zeros((4, systems[0].n))
    with pytest.raises(hd.InputError, match="threads: expected a positive int or None, got"):
        hd.forward_kinematics(systems[0], Q, threads=bad)
    with pytest.raises(hd.InputError, match="threads: expected a positive int or None, got"):
        hd.mass_matrix(systems[0], Q, threads=bad)
