"""threads=N of tendon_tensions (issue 15): the same bits as one thread for every method and fast path (each
posture is solved by the same arithmetic whatever chunk it lands in), and the error of an infeasible posture in a
later chunk names its index in the whole batch."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd


@pytest.mark.parametrize("method", ["min_norm", "min_max", "internal"])
def test_threaded_tensions_equal_single_threaded_bit_for_bit(method):
    rng = np.random.default_rng(3)
    finger = hd.systems.planar_tendon_finger()
    th = np.stack([rng.uniform(0.05, 1.5, 41), rng.uniform(-0.8, 1.2, 41)], axis=-1)
    tau = rng.uniform(-0.1, 0.1, (41, 2))
    nets = [(finger.network, th), (hd.tendons.two_n_network(rng.uniform(0.005, 0.015, 4)), None)]
    for net, t in nets:
        tq = tau if t is not None else rng.uniform(-0.1, 0.1, (41, net.n_joints))
        ref = hd.tendon_tensions(net, t, tq, f_min=1.0, method=method)
        for threads in (1, 2, 3):
            np.testing.assert_array_equal(hd.tendon_tensions(net, t, tq, f_min=1.0, method=method, threads=threads),
                                          ref)
        # the generic solvers too (one posture at a time)
        ref = hd.tendon_tensions(net, t, tq, f_min=1.0, method=method, solver="generic")
        np.testing.assert_array_equal(
            hd.tendon_tensions(net, t, tq, f_min=1.0, method=method, solver="generic", threads=2), ref)


def test_threaded_infeasible_posture_is_named_by_its_batch_index():
    net = hd.tendons.n_plus_one_network([0.01, 0.01])
    tau = np.zeros((6, 2))
    tau[4] = [5.0, 5.0]  # beyond f_max = 1: infeasible, in the second of two chunks
    with pytest.raises(hd.InfeasibleError, match=r"at batch index \(4,\)") as one:
        hd.tendon_tensions(net, None, tau, f_min=0.0, f_max=1.0)
    with pytest.raises(hd.InfeasibleError) as two:
        hd.tendon_tensions(net, None, tau, f_min=0.0, f_max=1.0, threads=2)
    assert str(two.value) == str(one.value)


def test_bad_threads_are_named():
    net = hd.tendons.n_plus_one_network([0.01, 0.01])
    with pytest.raises(hd.InputError, match="threads: expected a positive int or None, got 0"):
        hd.tendon_tensions(net, None, np.zeros((4, 2)), threads=0)
