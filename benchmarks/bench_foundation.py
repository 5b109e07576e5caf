"""Open-chain kinematics and dynamics: handdyn's POE model against Pinocchio on the Allegro hand.

One finger (4 joints) and the whole hand (16 joints: a ChainSet of the four fingers against Pinocchio's full URDF
model), for one state and for a batch of 10,000 states. Pinocchio's batch is a Python loop of its calls, the way a
Python user evaluates many states with it. Targets (issue 2): batched POE at least as fast per state as the
Pinocchio loop; one state within 10x of one Pinocchio call.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import handdyn as hd
from _timing import fmt_time, per_call, table

TITLE = "Open chains: POE model vs Pinocchio (issue 2)"
BATCH = 10_000
LOOP = 1_000  # Pinocchio loop length measured (per-state time is what is compared)


def _pin_setup():  # type: ignore[no-untyped-def]
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(hd.chains.allegro_hand_urdf()))
    return pin, model, model.createData()


def run() -> str:
    pin, model, data = _pin_setup()
    fingers = hd.allegro_hand()
    finger = fingers[0]
    hand = hd.ChainSet(fingers)
    b = finger.pinocchio
    assert b is not None
    fm, fd, fid = b.model, b.data, b.tip_frame
    tips = [model.getFrameId(t) for t in hd.chains.ALLEGRO_RIGHT_TIPS]
    rng = np.random.default_rng(0)

    rows_single = []
    rows_batch = []
    verdicts = []
    for label, sys_, pm, pd, n in (("one finger", finger, fm, fd, 4), ("whole hand", hand, model, data, 16)):
        q = rng.uniform(-1, 1, n)
        v = rng.uniform(-1, 1, n)
        Q = rng.uniform(-1, 1, (BATCH, n))
        V = rng.uniform(-1, 1, (BATCH, n))
        frames = [fid] if n == 4 else tips

        def pin_jac(qq: np.ndarray, pm=pm, pd=pd, frames=frames) -> None:  # type: ignore[no-untyped-def]
            pin.computeJointJacobians(pm, pd, qq)
            pin.updateFramePlacements(pm, pd)
            for f in frames:
                pin.getFrameJacobian(pm, pd, f, pin.LOCAL)

        cases: list[tuple[str, Callable[[], object], Callable[[], object], Callable[[], object],
                          Callable[[np.ndarray, np.ndarray], object]]] = [
            ("M (crba)", lambda s=sys_, q=q: hd.mass_matrix(s, q), lambda pm=pm, pd=pd, q=q: pin.crba(pm, pd, q),
             lambda s=sys_, Q=Q: hd.mass_matrix(s, Q), lambda qq, vv, pm=pm, pd=pd: pin.crba(pm, pd, qq)),
            ("C (computeCoriolisMatrix)", lambda s=sys_, q=q, v=v: hd.coriolis_matrix(s, q, v),
             lambda pm=pm, pd=pd, q=q, v=v: pin.computeCoriolisMatrix(pm, pd, q, v),
             lambda s=sys_, Q=Q, V=V: hd.coriolis_matrix(s, Q, V),
             lambda qq, vv, pm=pm, pd=pd: pin.computeCoriolisMatrix(pm, pd, qq, vv)),
            ("N (computeGeneralizedGravity)", lambda s=sys_, q=q: hd.gravity_forces(s, q),
             lambda pm=pm, pd=pd, q=q: pin.computeGeneralizedGravity(pm, pd, q),
             lambda s=sys_, Q=Q: hd.gravity_forces(s, Q),
             lambda qq, vv, pm=pm, pd=pd: pin.computeGeneralizedGravity(pm, pd, qq)),
            ("M, C, N together", lambda s=sys_, q=q, v=v: hd.dynamics_terms(s, q, v),
             lambda pm=pm, pd=pd, q=q, v=v: (pin.crba(pm, pd, q), pin.computeCoriolisMatrix(pm, pd, q, v),
                                             pin.computeGeneralizedGravity(pm, pd, q)),
             lambda s=sys_, Q=Q, V=V: hd.dynamics_terms(s, Q, V),
             lambda qq, vv, pm=pm, pd=pd: (pin.crba(pm, pd, qq), pin.computeCoriolisMatrix(pm, pd, qq, vv),
                                           pin.computeGeneralizedGravity(pm, pd, qq))),
            ("body Jacobian(s) (LOCAL)", lambda s=sys_, q=q: hd.body_jacobian(s, q), lambda q=q: pin_jac(q),
             lambda s=sys_, Q=Q: hd.body_jacobian(s, Q), lambda qq, vv: pin_jac(qq)),
        ]
        for name, ours1, theirs1, oursB, theirs_state in cases:
            t_ours, t_pin = per_call(ours1), per_call(theirs1)
            ratio = t_ours / t_pin
            rows_single.append([label, name, fmt_time(t_ours), fmt_time(t_pin), f"{ratio:.1f}x"])
            verdicts.append(("single", label, name, ratio, ratio <= 10.0))

            def loop(theirs_state=theirs_state, Q=Q, V=V) -> None:  # type: ignore[no-untyped-def]
                for i in range(LOOP):
                    theirs_state(Q[i], V[i])

            tb_ours = per_call(oursB, min_time=0.5, repeats=3) / BATCH
            tb_pin = per_call(loop, min_time=0.5, repeats=3) / LOOP
            rb = tb_pin / tb_ours
            rows_batch.append([label, name, fmt_time(tb_ours), fmt_time(tb_pin), f"{rb:.1f}x"])
            verdicts.append(("batch", label, name, rb, rb >= 1.0))

    ok_single = all(v[4] for v in verdicts if v[0] == "single")
    ok_batch = all(v[4] for v in verdicts if v[0] == "batch")
    out = [
        "One state: handdyn's public function (argument checks included) against one Pinocchio call "
        "(Pinocchio's Data reused). Ratio = handdyn time / Pinocchio time; target <= 10x.",
        "",
        table(["system", "quantity", "handdyn", "Pinocchio", "ratio"], rows_single),
        "",
        f"Batch of {BATCH:,} states: handdyn's batched call per state against a Python loop of Pinocchio calls per "
        "state. Ratio = loop time / handdyn time (higher is better); target >= 1x.",
        "",
        table(["system", "quantity", "handdyn per state", "Pinocchio loop per state", "speed-up"], rows_batch),
        "",
        f"Targets: single state within 10x — {'met' if ok_single else 'NOT met'}; batched at least as fast as the "
        f"loop — {'met' if ok_batch else 'NOT met'}.",
        "",
        "How: the POE kernels are compiled with Numba (handdyn._compiled), take all the chains of a ChainSet in one "
        "call, and use the closed-form composite-inertia expressions for M and ∂M/∂θ (see handdyn.chains).",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    print(run())
