"""Fingers from the scene's hand (built-in robots, URDF chains, POE twists) and the grasp posture's inverse
kinematics (damped least squares on the fingertip positions)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import chains as hc
from .. import systems
from .._validation import FloatArray
from ..errors import HanddynError
from ._errors import SceneError
from ._geometry import pose_matrix

__all__ = ["build_fingers", "check_inertia", "reach"]

_PLANAR_THETA = (0.450780708386, 1.620817047489, 2.690811945704, -1.620817047489)
_SCARA_THETA = (0.221314442113, 1.570796326795, -1.792110768908, 0.03)


def _robot(name: str) -> tuple[list[Any], list[FloatArray], FloatArray]:
    """Chains, their default bases and the nominal posture. The Allegro's chains come mounted on the palm by its
    URDF (its bases move them from there); the others' are placed at their bases."""
    eye = np.eye(4)
    if name == "allegro":
        ch = list(hc.allegro_hand())
        return ch, [eye] * 4, np.array(systems.ALLEGRO_GRASP_THETA)
    if name == "trifinger":
        f = hc.chain_from_urdf(hc.finger_edu_urdf(), tip="finger_tip_link")
        ch = systems.trifinger_fingers()
        return [f] * 3, [c.g_st0 @ np.linalg.inv(f.g_st0) for c in ch], np.array(systems.TRIFINGER_THETA)
    if name == "planar-two-finger":
        ch = [hc.planar_chain((0.06, 0.05), (0.05, 0.03), name=f"{s} finger") for s in ("left", "right")]
        bases = []
        for x in (-0.06, 0.06):
            g = np.eye(4)
            g[:3, 3] = (x, -0.02, 0.0)
            bases.append(g)
        return ch, bases, np.array(_PLANAR_THETA)
    if name == "scara-pair":
        ch = [systems.scara_finger(name=f"scara {i + 1}") for i in range(2)]
        g1, g2 = np.eye(4), np.eye(4)
        g1[:3, 3] = (-0.09, -0.05, 0.0)
        g2[:3, :3] = np.diag([-1.0, -1.0, 1.0])
        g2[:3, 3] = (0.09, 0.05, 0.0)
        return ch, [g1, g2], np.array(_SCARA_THETA * 2)
    finger = systems.planar_tendon_finger()
    return [finger.chain], [eye], np.array([0.4, 0.2])


def _urdf_fingers(spec: Any, base: Path, file: str) -> list[Any]:
    out = []
    for i, f in enumerate(spec.fingers):
        path = base / f.urdf
        where = f"hand.fingers[{i}]"
        if not path.is_file():
            raise SceneError(file, f"{where}.urdf", "an existing URDF file", f"{str(path)!r} (not found)")
        try:
            ch = hc.chain_from_urdf(path, tip=f.tip, base=f.base, name=f.name or f.tip)
        except (HanddynError, ValueError, KeyError, RuntimeError) as exc:
            raise SceneError(file, f"{where}.tip", f"links of {f.urdf} (base {f.base!r}, tip {f.tip!r})",
                             f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None
        out.append(hc.place_chain(ch, pose_matrix(f.pose)))
    return out


def _inertia(v: Any) -> FloatArray:
    I = np.asarray(v, dtype=float)
    return np.diag(I) if I.shape == (3,) else I


def _poe_fingers(spec: Any, file: str) -> list[Any]:
    out = []
    for i, f in enumerate(spec.fingers):
        n = len(f.twists)
        if len(f.links) != n:
            raise SceneError(file, f"hand.fingers[{i}].links", f"one link per joint ({n})", str(len(f.links)))
        frames = np.array([pose_matrix(lk.frame) for lk in f.links])
        inertias = []
        for j, lk in enumerate(f.links):
            I = _inertia(lk.inertia)
            _check_inertia(I, file, f"hand.fingers[{i}].links[{j}].inertia")
            inertias.append(hc.generalized_inertia(lk.mass, I))
        try:
            ch = hc.Chain(np.array(f.twists, dtype=float), pose_matrix(f.tool), frames, np.array(inertias),
                          name=f.name or f"finger {i}")
        except HanddynError as exc:
            raise SceneError(file, f"hand.fingers[{i}]", "a valid POE chain", str(exc)) from None
        out.append(hc.place_chain(ch, pose_matrix(f.base)))
    return out


def _check_inertia(I: FloatArray, file: str, field: str) -> None:
    """Symmetric, positive definite and satisfying the triangle inequality of principal moments."""
    if I.shape != (3, 3) or not np.all(np.isfinite(I)):
        raise SceneError(file, field, "3 principal moments or a 3×3 matrix (kg m²)", str(I.tolist()))
    if not np.allclose(I, I.T, rtol=1e-9, atol=1e-15):
        raise SceneError(file, field, "a symmetric inertia matrix", str(I.tolist()))
    ev = np.linalg.eigvalsh(I)
    if ev[0] <= 0:
        raise SceneError(file, field, "a positive definite inertia (all principal moments > 0, kg m²)",
                         f"principal moments {np.round(ev, 12).tolist()}")
    if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
        raise SceneError(file, field, "principal moments with I1 + I2 >= I3 (a real body's)",
                         f"{np.round(ev, 12).tolist()}")


def build_fingers(spec: Any, base: Path, file: str) -> tuple[list[Any], FloatArray]:
    """The finger chains in the palm frame and the nominal posture (from ``theta`` or the robot's)."""
    if spec.type == "robot":
        chains, bases, nominal = _robot(spec.robot)
        if spec.bases is not None:
            if len(spec.bases) != len(chains):
                raise SceneError(file, "hand.bases", f"one base pose per finger ({len(chains)})", str(len(spec.bases)))
            bases = [pose_matrix(b) for b in spec.bases]
        chains = [hc.place_chain(c, b) for c, b in zip(chains, bases)]
    elif spec.type == "urdf":
        chains, nominal = _urdf_fingers(spec, base, file), None
    else:
        chains, nominal = _poe_fingers(spec, file), None
    n = sum(c.n for c in chains)
    if spec.theta is not None:
        if len(spec.theta) != n:
            raise SceneError(file, "hand.theta", f"{n} joint values (the fingers' joints)", str(len(spec.theta)))
        nominal = np.array(spec.theta, dtype=float)
    return chains, np.zeros(n) if nominal is None else nominal


def check_inertia(I: FloatArray, file: str, field: str) -> None:
    """Raise a SceneError unless I is a physical rotational inertia (symmetric, PD, triangle inequality)."""
    _check_inertia(I, file, field)


def reach(chain: Any, target: FloatArray, theta0: FloatArray, iterations: int = 200) -> tuple[FloatArray, float]:
    """Joint angles bringing the tool point nearest ``target`` (damped least squares) and the distance left."""
    th = np.array(theta0, dtype=float)
    lam = 1e-6
    best = (np.inf, th.copy())
    for _ in range(iterations):
        g = hc.forward_kinematics(chain, th)
        err = target - g[:3, 3]
        d = float(np.linalg.norm(err))
        if d < best[0]:
            best = (d, th.copy())
        if d < 1e-13:
            break
        Js = hc.spatial_jacobian(chain, th)
        p = g[:3, 3]
        Jp = Js[:3] + np.cross(Js[3:].T, p).T  # velocity of the tool point: v + ω × p
        step = Jp.T @ np.linalg.solve(Jp @ Jp.T + lam * np.eye(3), err)
        if np.linalg.norm(step) > 0.3:
            step *= 0.3 / np.linalg.norm(step)
        th = th + step
    return best[1], best[0]
