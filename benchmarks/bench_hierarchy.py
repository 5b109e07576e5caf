"""The hierarchy of robots (MLS §6.5.2, issue 15): the attached node's terms M̃, C̃, Ñ of the Allegro hand holding an
object with four soft-finger contacts, built as a robot tree (``hd.hand_robot``), against one
``hd.grasp_dynamics`` call on the same hand and state (the same formula without the tree), side by side.

Run alone with ``python benchmarks/bench_hierarchy.py``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import handdyn as hd
from _timing import fmt_time, per_call, table

TITLE = "Robot trees (MLS 6.5.2): the attached hand's terms against grasp_dynamics"

THETA = np.array([0.1, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, -0.1, 0.6, 0.6, 0.6, 1.2, 0.3, 0.4, 0.6])


def _side_by_side(*fns, rounds: int = 5) -> list[float]:  # type: ignore[no-untyped-def]
    """per_call of each function in turn, ``rounds`` times; the best of each (the machine is shared)."""
    best = [float("inf")] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            best[i] = min(best[i], per_call(fn, min_time=0.1))
    return best


def run() -> str:
    load = os.getloadavg()[0]
    hand, g = hd.HandObjectSystem.from_fingertips(hd.allegro_hand(), THETA, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                                  model="soft", mu=1.0, gamma=0.01)
    rng = np.random.default_rng(0)
    V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
    dtheta = hd.hand_state_from_object(hand, THETA, g, V)
    robot = hd.hand_robot(hand)
    generic = hd.hand_robot(hand, fast_terms=False)
    s = robot.state_down([THETA, g], V)
    err = float(np.abs(s.M - hd.grasp_dynamics(hand, THETA, g, V).M_t).max())
    t_down, t_up, t_gd, t_gen = _side_by_side(
        lambda: robot.state_down([THETA, g], V).terms,
        lambda: robot.state_up([(THETA, dtheta), g]).terms,
        lambda: hd.grasp_dynamics(hand, THETA, g, V),
        lambda: generic.state_down([THETA, g], V).terms,
    )
    rows = [
        ["`hand_robot(hand).state_down([theta, g], V).terms` (velocity given at the root)", fmt_time(t_down),
         f"{t_down / t_gd:.2f}×"],
        ["`hand_robot(hand).state_up([(theta, dtheta), g]).terms` (measured finger velocities)", fmt_time(t_up),
         f"{t_up / t_gd:.2f}×"],
        ["`hand_robot(hand, fast_terms=False)` going down (the tree's generic attach formula)", fmt_time(t_gen),
         f"{t_gen / t_gd:.2f}×"],
        ["`hd.grasp_dynamics(hand, theta, g, V)` (the peer)", fmt_time(t_gd), "1×"],
    ]
    r = t_down / t_gd
    return "\n".join([
        table(["Allegro hand, 4 soft-finger contacts (16 joints), one call", "time", "ratio"], rows),
        "",
        f"M̃ of the tree equals grasp_dynamics' to {err:.0e}. Load average at the start (2 cores, shared): "
        f"{load:.1f}; the four rows are measured side by side, the best of 5 rounds.",
        "",
        f"Target (issue 15): the attached terms ≤ 1.5× `grasp_dynamics` for the hand as an attached robot: "
        f"**{r:.2f}×, {'met' if r <= 1.5 else 'NOT met'}** (going down: one `grasp_dynamics` call gives J, X, Ẋ and "
        "every node's terms; the rest is the tree's own work per call: checking θ, g and V, building the four node "
        f"states). Going up ({t_up / t_gd:.2f}×) needs J_h before the velocity V = G⁺ᵀJ_hθ̇ is known, so the kernel "
        "runs twice (at rest for J_h, then with V for the terms): ≥ 2× by construction.",
    ])


if __name__ == "__main__":
    print(run())
