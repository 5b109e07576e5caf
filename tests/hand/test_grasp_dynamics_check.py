"""grasp_dynamics when the compiled grasp check and the NumPy check disagree (rounding at the 1e-9 / atol limit).

The kernel stops at its check (status 3: pose not in SE(3) to 1e-9; status 4: contact points apart by more than atol)
before it fills its outputs; the slower NumPy check then decides. Where the NumPy check passes, the state is accepted
and the terms must be computed, not returned as the kernel left them. The disagreement happens only by rounding at
the limit, so the kernel's verdict is forced here by wrapping it; the reference is the same kernel run without its
check (the numbers at an accepted state do not depend on the check).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import handdyn as hd
from handdyn import _compiled
from handdyn import hand as H

from .test_hand import TRI_THETA, trifinger_hand


def _forced(status: int) -> Any:
    real = _compiled.hand_terms
    calls: list[bool] = []

    def fake(chains, grasp, theta, g4, g_obj, V, sing_tol, check, out):  # type: ignore[no-untyped-def]
        calls.append(bool(check))
        if check:
            for a in out:  # what an unfilled output holds: garbage (NaN here, so that it cannot pass)
                a.fill(-1 if a.dtype.kind == "i" else np.nan)
            return status
        return real(chains, grasp, theta, g4, g_obj, V, sing_tol, check, out)

    return fake, calls


@pytest.mark.parametrize("status", [3, 4])
def test_kernel_check_failed_numpy_check_passed_recomputes(monkeypatch: pytest.MonkeyPatch, status: int) -> None:
    hand, g = trifinger_hand()
    V = np.array([0.01, -0.02, 0.005, 0.1, -0.2, 0.3])
    ref = H.grasp_dynamics(hand, TRI_THETA, g, V, check=False)
    fake, calls = _forced(status)
    monkeypatch.setattr(_compiled, "hand_terms", fake)
    gd = H.grasp_dynamics(hand, TRI_THETA, g, V)
    assert calls == [True, False]  # the checked call, then the recomputation without the kernel's check
    for x, y, name in zip(gd, ref, gd._fields):
        if isinstance(y, np.ndarray):
            assert np.all(np.isfinite(x)), name
            np.testing.assert_array_equal(x, y, err_msg=name)  # same kernel, same inputs: bit for bit
    np.testing.assert_array_equal(gd.lu[0], ref.lu[0])
    np.testing.assert_array_equal(gd.lu[1], ref.lu[1])
    # and what the public functions built on it return is finite
    tau = np.linspace(-0.1, 0.1, 9)
    assert np.all(np.isfinite(H.object_acceleration(hand, TRI_THETA, g, V, tau)))


def test_kernel_check_failed_numpy_check_failed_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    """A state both checks refuse still raises the detailed message (no recomputation)."""
    hand, g = trifinger_hand()
    g_bad = g.copy()
    g_bad[0, 3] += 10 * hand.atol + 1e-3
    fake, calls = _forced(4)
    monkeypatch.setattr(_compiled, "hand_terms", fake)
    with pytest.raises(hd.errors.ConstraintViolationError, match="not a consistent grasp"):
        H.grasp_dynamics(hand, TRI_THETA, g_bad, np.zeros(6))
    assert calls == [True]
