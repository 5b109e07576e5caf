"""The scene loader answers its shape questions through handdyn.shapes: an outward contact normal is refused by
name, a mesh object must be watertight and is recentred on its centre of mass, and a built-in scene's contact frames
are hd.contact_frame's."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import handdyn as hd
from handdyn.scene import SceneError, builtin_scenes, scene_from_dict

L_BLOCK = Path(__file__).parent / "data" / "l_block.obj"


def _raw(name: str) -> dict[str, Any]:
    return tomllib.loads(builtin_scenes()[name].read_text(encoding="utf-8"))


def _contacts_only(obj: dict[str, Any], contacts: list[dict[str, Any]]) -> dict[str, Any]:
    return {"name": "shapes", "object": obj, "contacts": contacts}


def test_an_outward_contact_normal_is_a_scene_error() -> None:
    box = {"shape": "box", "size": [0.1, 0.1, 0.1], "mass": 0.1}
    good = [{"position": [0.05, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0], "mu": 0.5},
            {"position": [-0.05, 0.0, 0.0], "normal": [1.0, 0.0, 0.0], "mu": 0.5}]
    s = scene_from_dict(_contacts_only(box, good))
    np.testing.assert_allclose(s.contacts[0].g_oc, hd.contact_frame([0.05, 0.0, 0.0], [-1.0, 0.0, 0.0]), atol=1e-15)
    bad = [dict(good[0], normal=[1.0, 0.0, 0.0]), good[1]]
    with pytest.raises(SceneError, match=r"contacts\[0\]\.normal: expected a normal pointing into the object"):
        scene_from_dict(_contacts_only(box, bad))


def test_a_builtin_scenes_frames_are_contact_frames() -> None:
    s = scene_from_dict(_raw("trifinger-ball"))
    for c in s.contacts:
        g = c.g_oc
        # z the inward normal of the ball (towards its centre) and the frame rebuilt from it and its x axis
        np.testing.assert_allclose(g[:3, 2], -g[:3, 3] / np.linalg.norm(g[:3, 3]), atol=1e-12)
        np.testing.assert_allclose(g, hd.contact_frame(g[:3, 3], g[:3, 2], g[:3, 0]), atol=1e-12)


def test_a_mesh_object_is_recentred_and_must_be_closed(tmp_path: Path) -> None:
    obj = {"shape": "mesh", "file": str(L_BLOCK), "scale": 0.01, "density": 1000.0}
    m = hd.shapes.Mesh.from_file(L_BLOCK, scale=0.01)
    top = np.array([0.005, 0.005, 0.01]) - m.offset  # on the corner cube's top face, in the recentred frame
    s = scene_from_dict(_contacts_only(obj, [{"position": top.tolist(), "normal": [0.0, 0.0, -1.0], "mu": 0.5}]))
    np.testing.assert_allclose(s.obj.mass, 1000.0 * m.volume, rtol=1e-12)  # type: ignore[union-attr]
    np.testing.assert_allclose(s.obj.inertia, 1000.0 * m.volume * m.unit_inertia(), rtol=1e-12)  # type: ignore
    lines = L_BLOCK.read_text().splitlines()
    open_mesh = tmp_path / "open.obj"
    open_mesh.write_text("\n".join(lines[:-1]))  # drop the last face
    with pytest.raises(SceneError, match=r"object\.file: expected a closed \(watertight\) triangle mesh"):
        scene_from_dict(_contacts_only(dict(obj, file=str(open_mesh)),
                                       [{"position": top.tolist(), "normal": [0.0, 0.0, -1.0], "mu": 0.5}]))
