"""The Allegro hand as four POE chains: M, C, N at a pose, and their agreement with Pinocchio's full model."""

from __future__ import annotations

from typing import TextIO

import numpy as np

TITLE = "Open chains: the Allegro hand split into fingers, POE dynamics against Pinocchio"


def run(out: TextIO) -> bool:
    import pinocchio as pin

    import handdyn as hd

    fingers = hd.allegro_hand()
    model = hd.chains.load_urdf_model(hd.chains.allegro_hand_urdf())
    data = model.createData()
    rng = np.random.default_rng(6)
    theta = [rng.uniform(0.1, 0.8, ch.n) for ch in fingers]
    dtheta = [rng.uniform(-1.0, 1.0, ch.n) for ch in fingers]
    # Pinocchio's full 16-joint model, joints looked up by name (its own order differs from the finger order).
    q = np.zeros(model.nq)
    v = np.zeros(model.nv)
    idx = {}
    for ch, t, dt in zip(fingers, theta, dtheta):
        ids = [model.joints[model.getJointId(nm)].idx_q for nm in ch.joint_names]
        idx[ch.name] = ids
        q[ids] = t
        v[ids] = dt
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    C_pin = pin.computeCoriolisMatrix(model, data, q, v)
    g_pin = pin.computeGeneralizedGravity(model, data, q)
    def fmt(a: np.ndarray) -> str:
        return np.array2string(np.asarray(a), formatter={"float_kind": lambda x: f"{x: .3e}"}, max_line_width=110)

    print(f"URDF: {hd.chains.allegro_hand_urdf()}", file=out)
    worst = 0.0
    for ch, t, dt in zip(fingers, theta, dtheta):
        M, C, N = hd.dynamics_terms(ch, t, dt)
        ids = idx[ch.name]
        errs = [
            np.abs(M - M_pin[np.ix_(ids, ids)]).max() / np.abs(M).max(),
            np.abs(C - C_pin[np.ix_(ids, ids)]).max() / max(np.abs(C).max(), 1e-300),
            np.abs(N - g_pin[ids]).max() / max(np.abs(N).max(), 1e-300),
        ]
        worst = max(worst, *errs)
        tip = hd.forward_kinematics(ch, t)[:3, 3]
        print(f"\nfinger {ch.name}: joints {list(ch.joint_names)}", file=out)
        print(f"  theta = {fmt(t)}", file=out)
        print(f"  fingertip position in the palm frame [m]: {fmt(tip)}", file=out)
        print(f"  M(theta) [kg m^2]:\n{fmt(M)}", file=out)
        print(f"  C(theta, dtheta) [kg m^2/s]:\n{fmt(C)}", file=out)
        print(f"  N(theta) (gravity) [N m]: {fmt(N)}", file=out)
        print(
            f"  relative difference to Pinocchio (crba, computeCoriolisMatrix, computeGeneralizedGravity): "
            f"M {errs[0]:.1e}, C {errs[1]:.1e}, N {errs[2]:.1e}",
            file=out,
        )
    ok = worst < 1e-9
    print(
        f"\nlargest relative difference to Pinocchio: {worst:.2e} ({'agree' if ok else 'DISAGREE'} to 1e-9)", file=out
    )
    return ok


__all__ = ["TITLE", "run"]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
