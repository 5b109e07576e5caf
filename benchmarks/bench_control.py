"""Grasp control (issue 7): one control tick — state in, torques out: the hand dynamics, the object-space law and
the internal-force cone program (warm-started) — for the Allegro hand with four soft fingers and for the TriFinger
three-finger hand, against MuJoCo's mj_step of the same hand and object in one run. Targets: <= 150 us per tick for
the Allegro hand (>= 6 kHz) and <= 15x mj_step. Issue 11: the redundant tick (the Allegro hand's index, middle and
thumb with point contacts, J_h 9x12) <= 1.5x the square-J_h tick of the same three fingers with soft contacts
(J_h 12x12), side by side.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import handdyn as hd
from _timing import fmt_time, per_call, table

TITLE = "Grasp control: one control tick against mj_step (issue 7)"


def _case(name: str, hand: hd.HandObjectSystem, g: np.ndarray, theta: np.ndarray) -> tuple[list[str], float, float]:
    import mujoco

    rng = np.random.default_rng(1)
    V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
    J = hd.hand_jacobian(hand, theta, g)
    dtheta = np.linalg.pinv(J) @ hand.G.T @ V  # = J_h⁻¹GᵀV for a square J_h
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.0, theta0=theta, g_po0=g)
    g_d = g @ hd.exp_se3(np.array([0.001, 0.0, 0.001, 0.0, 0.0, 0.01]))
    V_d, dV_d = np.zeros(6), np.zeros(6)
    ctrl.torques(theta, dtheta, g, V, g_d, V_d, dV_d, check=False)

    def tick() -> None:
        ctrl.torques(theta, dtheta, g, V, g_d, V_d, dV_d, check=False)

    t_tick = per_call(tick)
    # MuJoCo: the same fingers and object; the contacts as connect equalities (MuJoCo has no soft-finger one)
    plant = hd.mujoco_plant(hand.fingers, body=hand.body, object_size=[0.05, 0.05, 0.05], g_po=g, g_oc=hand.g_oc,
                            g_tc=hand.g_tc, constraint="connect", contact=False, gravity=hand.gravity)
    plant.set_state(theta, dtheta, g, V)
    m, d = plant.model, plant.data
    qpos0, qvel0 = d.qpos.copy(), d.qvel.copy()

    def step() -> None:
        mujoco.mj_step(m, d)
        d.qpos[:] = qpos0
        d.qvel[:] = qvel0

    t_step = per_call(step)
    return [name, fmt_time(t_tick), f"{1 / t_tick / 1e3:.1f} kHz", fmt_time(t_step), f"{t_tick / t_step:.1f}x",
            f"{ctrl._qp.cold_solves}/{ctrl._qp.solves}"], t_tick, t_step


def _allegro3(model: str) -> tuple[hd.HandObjectSystem, np.ndarray, np.ndarray]:
    """The Allegro hand's index, middle and thumb holding an object with point or soft contacts."""
    fingers = [0, 1, 3]
    f = hd.allegro_hand()
    theta = np.concatenate([hd.systems.ALLEGRO_GRASP_THETA[4 * i:4 * i + 4] for i in fingers])
    kw = {"mu": 1.0, "gamma": 0.01} if model == "soft" else {"mu": 1.0}
    hand, g = hd.HandObjectSystem.from_fingertips([f[i] for i in fingers], theta, 0.1,
                                                  np.diag([1e-4, 1.2e-4, 0.8e-4]), model=model, **kw)
    return hand, g, theta


def run() -> str:
    allegro, ga = hd.systems.allegro_grasp()
    tri, gt = hd.systems.trifinger_grasp()
    r1, ta, sa = _case("Allegro, 4 soft fingers (16 joints)", allegro, ga, hd.systems.ALLEGRO_GRASP_THETA)
    r2, _tt, _st = _case("TriFinger, 3 point contacts (9 joints)", tri, gt, hd.systems.TRIFINGER_THETA)
    h3s, g3s, t3 = _allegro3("soft")
    h3p, g3p, _ = _allegro3("point")
    r3, t_sq, _ = _case("Allegro 3 fingers, soft contacts (J_h 12x12, square)", h3s, g3s, t3)
    r4, t_red, _ = _case("Allegro 3 fingers, point contacts (J_h 9x12, redundant)", h3p, g3p, t3)
    ok = ta <= 150e-6 and ta / sa <= 15.0
    ratio = t_red / t_sq
    return "\n".join([
        table(["hand", "control tick", "rate", "mj_step (same hand and object)", "tick / mj_step",
               "cold cone solves"], [r1, r2, r3, r4]),
        "",
        f"Targets (Allegro): <= 150 us per tick and <= 15x mj_step — {'met' if ok else 'NOT met'} "
        f"({fmt_time(ta)}, {ta / sa:.1f}x).",
        "",
        f"Target (issue 11): the redundant tick (J_h 9x12) <= 1.5x the square tick of the same fingers (J_h 12x12) — "
        f"{'met' if ratio <= 1.5 else 'NOT met'} ({fmt_time(t_red)} / {fmt_time(t_sq)} = {ratio:.2f}x). The redundant "
        "tick is one compiled call (J_h, J_h⁺ from the Cholesky factors of the fingers' blocks of J_hJ_hᵀ, the "
        "consistent θ̇, J̇_hθ̇, the fingers' terms and the manipulability gradient of the posture task) plus the same "
        "object law and cone program; both ticks include the per-tick cond(J_h) check (exact, finger blocks).",
        "",
        "A tick is GraspController.torques: the compiled hand dynamics (J_h, its LU, X, Ẋ, M~, C~, N~), the SE(3) "
        "errors, the object-space law, the contact forces from the cone program (warm-started active-set Newton "
        "steps on its KKT equations, exact to 1e-11; Clarabel only when the active set changes beyond two "
        "corrections) and the fingers' inverse dynamics. MuJoCo's step includes its constraint solver for the four "
        "contacts (as connects).",
    ])


if __name__ == "__main__":
    print(run())
