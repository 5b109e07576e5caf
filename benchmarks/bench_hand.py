"""Hand dynamics (issue 6): one evaluation of the object-space dynamics M~, C~, N~ for the Allegro hand holding an
object with four soft-finger contacts, against Pinocchio's computeAllTerms on the same 16-joint hand and MuJoCo's
mj_forward on the same hand and object (the contacts as four `connect` equalities: MuJoCo has no soft-finger
constraint); and one step of the full constrained simulation against mj_step. Targets: M~, C~, N~ in <= 40 us and
<= 7x computeAllTerms; a simulation step <= 5x mj_step. Issue 15: the reduced dynamics of the same hand with four
point contacts (J_h 12x16, redundant: four internal motions), hd.redundant_dynamics, <= 3x grasp_dynamics, side by
side.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import handdyn as hd
from _timing import fmt_time, per_call, table

TITLE = "Hand dynamics: object-space M~, C~, N~ and a simulation step (issue 6)"

THETA = np.array([0.1, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, -0.1, 0.6, 0.6, 0.6, 1.2, 0.3, 0.4, 0.6])


def run() -> str:
    import mujoco
    import pinocchio as pin

    fingers = hd.allegro_hand()
    hand, g = hd.HandObjectSystem.from_fingertips(fingers, THETA, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                                  model="soft", mu=1.0, gamma=0.01)
    rng = np.random.default_rng(0)
    V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
    dtheta = hd.hand_state_from_object(hand, THETA, g, V)
    tau = rng.normal(size=16) * 0.02
    # Pinocchio: the full 16-joint hand model, joints in Pinocchio's order
    model = pin.buildModelFromUrdf(str(hd.chains.allegro_hand_urdf()))
    data = model.createData()
    perm = [model.joints[model.getJointId(nm)].idx_v for nm in hand.fingers.joint_names]
    q, v = np.zeros(16), np.zeros(16)
    q[perm], v[perm] = THETA, dtheta
    # MuJoCo: the same fingers and object, contacts as connects
    plant = hd.mujoco_plant(hand.fingers, body=hand.body, object_size=[0.05, 0.05, 0.05], g_po=g, g_oc=hand.g_oc,
                            g_tc=hand.g_tc, constraint="connect", contact=False, gravity=hand.gravity,
                            integrator="Euler")
    plant.set_state(THETA, dtheta, g, V)
    plant.set_torques(tau)
    m, d = plant.model, plant.data

    t_ours = per_call(lambda: hd.object_dynamics(hand, THETA, g, V))
    t_nocheck = per_call(lambda: hd.grasp_dynamics(hand, THETA, g, V, check=False))
    t_pin = per_call(lambda: pin.computeAllTerms(model, data, q, v))
    t_fwd = per_call(lambda: mujoco.mj_forward(m, d))
    t_step = per_call(lambda: hd.step_grasp(hand, THETA, dtheta, g, V, tau, 1e-3))
    t_fast = per_call(lambda: hd.step_grasp(hand, THETA, dtheta, g, V, tau, 1e-3, check=False))
    qpos0, qvel0 = d.qpos.copy(), d.qvel.copy()

    def mj_step() -> None:
        mujoco.mj_step(m, d)
        d.qpos[:] = qpos0  # stay at the benchmark state
        d.qvel[:] = qvel0

    t_mjstep = per_call(mj_step)
    # the redundant hand: the same fingers with point contacts, coordinates built once (as along a trajectory)
    hp, gp = hd.HandObjectSystem.from_fingertips(fingers, THETA, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                                 model="point", mu=1.0)
    cs = hd.grasp_coordinates(hp, THETA, gp)
    w, vN = rng.normal(size=cs.p) * 0.05, rng.normal(size=cs.r) * 0.3
    t_red = per_call(lambda: hd.redundant_dynamics(hp, THETA, gp, w, vN, coords=cs))
    t_mls = per_call(lambda: hd.redundant_dynamics(hp, THETA, gp, w, vN, coords=cs, method="mls"), min_time=0.05,
                     repeats=3)
    r1, r2, r2f = t_ours / t_pin, t_step / t_mjstep, t_fast / t_mjstep
    rows = [
        ["hd.object_dynamics (M~, C~, N~, consistency checks)", fmt_time(t_ours), f"{r1:.1f}x",
         f"{t_ours / t_fwd:.1f}x"],
        ["hd.grasp_dynamics(check=False) (all terms, J_h LU, X, dX)", fmt_time(t_nocheck), f"{t_nocheck / t_pin:.1f}x",
         f"{t_nocheck / t_fwd:.1f}x"],
        ["Pinocchio computeAllTerms (hand only)", fmt_time(t_pin), "1x", ""],
        ["MuJoCo mj_forward (hand, object, 4 connects)", fmt_time(t_fwd), "", "1x"],
    ]
    rows2 = [
        ["hd.step_grasp (full constrained system, semi-implicit Euler, Baumgarte)", fmt_time(t_step), f"{r2:.1f}x"],
        ["hd.step_grasp(check=False) (an inner loop that validated once)", fmt_time(t_fast), f"{r2f:.1f}x"],
        ["MuJoCo mj_step (Euler, 1 ms)", fmt_time(t_mjstep), "1x"],
    ]
    rows3 = [
        ["hd.redundant_dynamics (compiled, J_h of full row rank)", fmt_time(t_red), f"{t_red / t_ours:.1f}x"],
        ["hd.redundant_dynamics(method='mls') (NumPy: SVDs, the extended Jacobian)", fmt_time(t_mls),
         f"{t_mls / t_ours:.1f}x"],
        ["hd.object_dynamics, the soft-contact hand above (J_h 16x16)", fmt_time(t_ours), "1x"],
    ]
    r3 = t_red / t_ours
    ok1 = t_ours <= 40e-6 and r1 <= 7.0
    ok2 = r2 <= 5.0
    ok2f = r2f <= 5.0
    return "\n".join([
        "Allegro hand (16 joints) holding a 0.2 kg object with four soft-finger contacts (J_h 16x16).",
        "",
        table(["evaluation", "time", "/ computeAllTerms", "/ mj_forward"], rows),
        "",
        table(["one simulation step", "time", "/ mj_step"], rows2),
        "",
        "The same hand with four point contacts (J_h 12x16, redundant), reduced dynamics of MLS 6.3 in (w, v_N):",
        "",
        table(["evaluation", "time", "/ object_dynamics"], rows3),
        "",
        f"Target (issue 15): redundant_dynamics <= 3x grasp_dynamics on the same hand — "
        f"{'met' if r3 <= 3.0 else 'NOT met'} ({r3:.1f}x). One compiled call (J_h⁺ from the fingers' Cholesky "
        "blocks, the projected null-space basis and its exact derivative, X̄, dX̄, the finger and object terms, "
        "M̃, C̃, Ñ); a nonmanipulable grasp or a rank change takes the NumPy path (SVDs).",
        "",
        f"Targets: M~, C~, N~ <= 40 us and <= 7x computeAllTerms — {'met' if ok1 else 'NOT met'} "
        f"({fmt_time(t_ours)}, {r1:.1f}x); a step <= 5x mj_step — {'met' if ok2 else 'NOT met'} ({r2:.1f}x; "
        f"unchecked inner-loop step {'met' if ok2f else 'NOT met'}, {r2f:.1f}x). A step is one compiled call (the "
        "full KKT system, the semi-implicit Euler update, the pose exponential, the finiteness of the new state); "
        "the checked step adds the validation of its six arguments (types, shapes, the rigid-motion test of g_po).",
        "",
        "Pinocchio's computeAllTerms evaluates the hand alone (M, C, g, Jacobians; no object, no constraint); "
        "mj_forward and mj_step include the object and the constraint solver (4 connects, 12 rows; MuJoCo has no "
        "soft-finger equality, handdyn's system has 16 constraint rows).",
    ])


if __name__ == "__main__":
    print(run())
