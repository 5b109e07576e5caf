"""From a scene to grasp synthesis and back (issue 14): the hand and object of a scene file as
:mod:`handdyn.synthesis` takes them, and the best synthesized grasp as a scene file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import shapes
from .._validation import check_instance
from ..errors import InputError
from ..synthesis import GraspSet, SynthesisHand, allegro, as_synthesis_hand, trifinger
from ._scene import Scene

__all__ = ["synthesis_hand_and_shape", "write_best_grasp_scene"]


def synthesis_hand_and_shape(scene: Scene) -> tuple[SynthesisHand, Any, float]:
    """The synthesis hand, the object's shape and its mass from a loaded grasp scene (its contacts are ignored):
    what ``handdyn synthesize SCENE`` synthesizes for.

    Parameters
    ----------
    scene : Scene
        A loaded scene with a hand (fingertip radii > 0) and an object (box, sphere, cylinder or mesh).

    Returns
    -------
    hand : SynthesisHand
        The Allegro or TriFinger hand of :mod:`handdyn.synthesis` (joint limits from their URDFs) when the scene
        names that robot with its default bases, else the scene's fingers with joint limits ±π.
    shape : handdyn.shapes shape
    mass : float
        The object's mass (kg), given or from its density and volume.

    Raises
    ------
    InputError
        A scene without hand and object, or with zero fingertip radii.
    """
    check_instance(scene, Scene, "scene")
    spec = scene.spec
    if spec.hand is None or spec.object is None or not scene.fingers:
        raise InputError(f"SCENE: {scene.file} has no hand and object to synthesize grasps for")
    radii = scene.tip_radius
    if radii.size == 0 or float(np.min(radii)) <= 0:
        raise InputError(f"SCENE: {scene.file}: hand.tip_radius is 0; grasp synthesis needs the fingertip radii (m)")
    if spec.hand.type == "robot" and spec.hand.robot == "allegro" and spec.hand.bases is None:
        hand = as_synthesis_hand(allegro(), radii)
    elif spec.hand.type == "robot" and spec.hand.robot == "trifinger" and spec.hand.bases is None:
        hand = as_synthesis_hand(trifinger(), radii)
    else:
        hand = SynthesisHand(scene.fingers, radii, name=scene.name)
    o = spec.object
    if o.shape == "box":
        shape: Any = shapes.Box(np.asarray(o.size, dtype=float))
    elif o.shape == "sphere":
        shape = shapes.Sphere(o.radius)
    elif o.shape == "cylinder":
        shape = shapes.Cylinder(o.radius, o.height)
    else:
        shape = shapes.Mesh.from_file(Path(scene.file).parent / o.file, scale=o.scale)
    if o.mass is None and o.density is None:
        raise InputError(f"SCENE: {scene.file}: object needs a mass or a density (kg or kg/m³), got neither")
    mass = float(o.mass) if o.mass is not None else float(o.density or 0.0) * float(shape.volume)
    return hand, shape, mass


def _rpy(R: Any) -> list[float]:
    """Roll, pitch, yaw of R = Rz(yaw) Ry(pitch) Rx(roll) (the scene files' convention)."""
    import math

    pitch = -math.asin(max(-1.0, min(1.0, float(R[2, 0]))))
    return [math.atan2(float(R[2, 1]), float(R[2, 2])), pitch, math.atan2(float(R[1, 0]), float(R[0, 0]))]


def write_best_grasp_scene(scene: Scene, grasps: GraspSet, path: str | Path) -> Path:
    """Write the best grasp of ``grasps`` (highest quality) as a scene file that ``analyze``, ``simulate`` and
    ``report`` take: ``scene`` with the grasp's posture, object pose and contacts (position, inward normal and x
    axis of each contact frame). What ``handdyn synthesize ... --best`` writes. When the grasp's hand Jacobian is
    not square (e.g. the Allegro hand's 16 joints on four point contacts, J_h 12 × 16) the scene's plant becomes
    MuJoCo, since the exact constrained plant needs a nonredundant hand (MLS §6.2; the redundant forms of §6.3
    are not a plant).

    Parameters
    ----------
    scene : Scene
        The scene the grasps were synthesized for (:func:`synthesis_hand_and_shape`).
    grasps : GraspSet
        At least one grasp.
    path : path
        The TOML file to write.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        An empty grasp set.
    """
    import tomli_w

    if len(grasps) == 0:
        raise InputError(f"grasps: expected at least one grasp, got an empty set ({grasps.reason or 'no reason'})")
    path = Path(path)
    data = dict(scene.data)
    best = grasps.best(1)
    g_po, g_oc, theta = best.g_po[0], best.g_oc[0], best.theta[0]
    data["name"] = f"{scene.name}-synthesized"
    data["description"] = (f"the best synthesized grasp of {scene.name} (quality {best.quality[0]:.4g}, "
                           f"{best.contact_model} contacts, mu {best.mu:g})")
    hand = dict(data["hand"])
    hand["theta"] = [float(x) for x in theta]
    hand["tip_depth"] = 0.0
    data["hand"] = hand
    obj = dict(data["object"])
    obj["pose"] = {"xyz": [float(x) for x in g_po[:3, 3]], "rpy": _rpy(g_po[:3, :3])}
    if obj.get("shape") == "mesh":
        obj["file"] = str((Path(scene.file).parent / obj["file"]).resolve())
    data["object"] = obj
    names = [c.name for c in scene.fingers]
    contacts = []
    for i in range(g_oc.shape[0]):
        c = {"name": names[i] if i < len(names) else f"finger {i}", "model": best.contact_model, "mu": best.mu,
             "position": [float(x) for x in g_oc[i, :3, 3]], "normal": [float(x) for x in g_oc[i, :3, 2]],
             "x_axis": [float(x) for x in g_oc[i, :3, 0]]}
        if best.contact_model == "soft":
            c["gamma"] = best.gamma
        contacts.append(c)
    data["contacts"] = contacts
    rows = {"point": 3, "soft": 4}.get(best.contact_model, 6) * g_oc.shape[0]
    if rows != theta.shape[0]:  # J_h not square: the exact plant cannot run a redundant hand (MLS 6.3), MuJoCo can
        data["simulation"] = {**dict(data.get("simulation", {})), "plant": "mujoco"}
    path.write_bytes(tomli_w.dumps(data).encode())
    return path


def __dir__() -> list[str]:
    return list(__all__)
