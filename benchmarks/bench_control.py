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

_PARTS: dict[str, float] = {}


def _breakdown(ctrl: hd.GraspController, theta: np.ndarray, dtheta: np.ndarray, g: np.ndarray, V: np.ndarray,
               g_d: np.ndarray) -> dict[str, float]:
    """The parts of one compiled tick, each timed alone: the terms kernel (hand dynamics, cond J_h, errors, law,
    finger inverse dynamics), the internal-force program (the warm cone QP) and the torques kernel."""
    from handdyn import _compiled as _k

    b = ctrl._tick_buffers
    z = np.zeros(6)

    def terms() -> None:
        _k.grasp_tick_terms(b.chains, b.pack, theta, dtheta, g, g, V, g_d, z, z, b.keep, b.Kp, b.Kv, True, False,
                            True, 1e-9, b.work, b.piv)

    W = b.W.copy()
    f = ctrl._internal(W, None, None)
    return {"terms": per_call(terms), "program": per_call(lambda: ctrl._internal(W, None, None)),
            "torques": per_call(lambda: _k.grasp_tick_torques(b.work, b.piv, f, b.N, b.d, b.k))}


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
    if ctrl._tick_buffers is not None and name.startswith("Allegro, 4"):
        _PARTS.update(_breakdown(ctrl, theta, dtheta, g, V, g_d))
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
    ok15 = ta <= 35e-6 and ta / sa <= 4.5
    ratio = t_red / t_sq
    parts = sum(_PARTS.values()) if _PARTS else float("nan")
    bound = (f"The Allegro tick's parts, each timed alone: the terms kernel {fmt_time(_PARTS['terms'])}, the "
             f"internal-force program {fmt_time(_PARTS['program'])}, the torques kernel "
             f"{fmt_time(_PARTS['torques'])}: {fmt_time(parts)} of the {fmt_time(ta)} tick; the rest "
             f"({fmt_time(max(ta - parts, 0.0))}) is the interpreter's share (argument checks of the seven inputs, "
             "the copies of the outputs, the method dispatch). The terms kernel is bounded by the hand dynamics "
             "(hd.grasp_dynamics' compiled terms) and the program by the warm active-set cone QP "
             "(hd.grasp.WarmConeQP: one compiled call, the warm state's copies, the tolerance and the Newton steps; "
             "its Python wrapper was as costly as the Newton steps before)." if _PARTS else "")
    return "\n".join([
        table(["hand", "control tick", "rate", "mj_step (same hand and object)", "tick / mj_step",
               "cold cone solves"], [r1, r2, r3, r4]),
        "",
        f"Targets (Allegro): <= 150 us per tick and <= 15x mj_step — {'met' if ok else 'NOT met'} "
        f"({fmt_time(ta)}, {ta / sa:.1f}x).",
        "",
        f"Targets (issue 15, Allegro): <= 35 us per tick and <= 4.5x mj_step — {'met' if ok15 else 'NOT met'} "
        f"({fmt_time(ta)}, {ta / sa:.1f}x). {bound}",
        "",
        f"Target (issue 11): the redundant tick (J_h 9x12) <= 1.5x the square tick of the same fingers (J_h 12x12) — "
        f"{'met' if ratio <= 1.5 else 'NOT met'} ({fmt_time(t_red)} / {fmt_time(t_sq)} = {ratio:.2f}x). The redundant "
        "tick is two compiled calls around the same cone program, as the square one: the first has J_h, J_h⁺ from "
        "the Cholesky factors of the fingers' blocks of J_hJ_hᵀ, the consistent θ̇, J̇_hθ̇, the fingers' terms, "
        "cond J_h, the SE(3) errors, the object law, the null-space posture task (nominal posture, manipulability "
        "gradient) and the fingers' inverse dynamics, the second τ = J_hᵀf + ... and the predicted contact forces; "
        "both ticks include the per-tick cond(J_h) check (exact, finger blocks).",
        "",
        "A tick is GraspController.torques; for a square J_h it is two compiled calls around the cone program: "
        "the hand dynamics (J_h, its LU, X, Ẋ, M~, C~, N~), cond J_h from the fingers' blocks, the rigid-motion "
        "check of g_d, the SE(3) errors, the object-space law and the fingers' inverse dynamics in one, the "
        "torques and predicted contact forces in the other; the contact forces from the cone program (warm-started "
        "active-set Newton steps on its KKT equations, exact to 1e-11; Clarabel only when the active set changes "
        "beyond two corrections). MuJoCo's step includes its constraint solver for the four "
        "contacts (as connects).",
    ])


if __name__ == "__main__":
    print(run())
