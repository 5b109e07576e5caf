"""The compiled reduced dynamics of a redundant, manipulable grasp (MLS 6.3; J_h of full row rank, issue 15) against
the NumPy path of the same formulas (SVD pseudo-inverses, Golub–Pereyra derivatives; itself tested against the full
constrained system in test_redundant.py), field by field at random states, for the Allegro hand with four and with
three point contacts; coordinates built at a reference state and used off it (projected bases)."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn.hand import _redundant_dynamics as RD

THETA = hd.systems.ALLEGRO_GRASP_THETA


def _hand(fingers: list[int], theta: np.ndarray) -> tuple[hd.HandObjectSystem, np.ndarray]:
    f = hd.allegro_hand()
    return hd.HandObjectSystem.from_fingertips([f[i] for i in fingers], theta, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                               model="point", mu=1.0)


@pytest.mark.parametrize("fingers", [[0, 1, 2, 3], [0, 1, 3]])
def test_compiled_equals_numpy(fingers: list[int], monkeypatch: pytest.MonkeyPatch) -> None:
    """Every field equal to 1e-11 relative (rounding of different summation orders and of the two pseudo-inverses,
    amplified by cond J_h ~ 10-30), at the reference state of the coordinates and at states reached by an internal
    motion off it (K_h = (I − J_h⁺J_h)K₀ no longer orthonormal)."""
    rng = np.random.default_rng(len(fingers))
    th0 = np.concatenate([THETA[4 * i:4 * i + 4] for i in fingers])
    hand, g = _hand(fingers, th0)
    cs = hd.grasp_coordinates(hand, th0, g)
    states = [th0] + [th0 + 0.05 * hd.hand.hand_null_space(hand, th0, g) @ rng.normal(size=cs.r) for _ in range(2)]
    for th in states:
        hand_k, g_k = hd.HandObjectSystem.from_fingertips(hand.fingers, th, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                                          model="point", mu=1.0)
        w, vN = rng.normal(size=cs.p) * 0.05, rng.normal(size=cs.r) * 0.3
        fast = RD._dynamics(hand_k, th, g_k, w, vN, cs, "general", True)
        with monkeypatch.context() as mp:
            mp.setattr(RD, "_dynamics_compiled", lambda *a: None)
            slow = RD._dynamics(hand_k, th, g_k, w, vN, cs, "general", True)
        for name in fast._fields:
            x, y = np.asarray(getattr(fast, name), dtype=float), np.asarray(getattr(slow, name), dtype=float)
            assert np.abs(x - y).max(initial=0.0) <= 1e-11 * max(1.0, np.abs(y).max(initial=0.0)), name


def test_compiled_path_validates_like_the_numpy_path() -> None:
    """Bad input is refused by name on the compiled path too: an inconsistent grasp, a pose outside SE(3), NaN."""
    th0 = np.concatenate([THETA[4 * i:4 * i + 4] for i in (0, 1, 3)])
    hand, g = _hand([0, 1, 3], th0)
    cs = hd.grasp_coordinates(hand, th0, g)
    w, vN = np.zeros(cs.p), np.zeros(cs.r)
    with pytest.raises(hd.ConstraintViolationError, match="not a consistent grasp"):
        hd.redundant_dynamics(hand, th0 + 0.1, g, w, vN, coords=cs)
    bad = g.copy()
    bad[:3, :3] *= 1.1
    with pytest.raises(hd.InputError, match="g_po"):
        hd.redundant_dynamics(hand, th0, bad, w, vN, coords=cs)
    with pytest.raises(hd.InputError, match="v_N: expected finite values"):
        hd.redundant_dynamics(hand, th0, g, w, np.full(cs.r, np.nan), coords=cs)
