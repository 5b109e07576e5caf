"""The scene loader: every built-in scene builds the library's own objects; bad files give one-line SceneErrors
naming the file and the field; a fuzz of mutated built-in scenes raises nothing but SceneError."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import handdyn as hd
from handdyn.scene import SceneError, builtin_scenes, load_scene, scene_from_dict

BUILTIN = builtin_scenes()


def _raw(name: str) -> dict[str, Any]:
    return tomllib.loads(BUILTIN[name].read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_every_builtin_scene_loads(name: str) -> None:
    s = load_scene(name)
    assert s.name == name
    assert s.kind in ("grasp", "contacts", "finger", "system")
    if s.kind == "grasp":
        assert s.hand is not None
        # a consistent grasp: the fingertips sit on their contacts (HandObjectSystem's own tolerance, 1e-6 m)
        assert np.abs(hd.hand.grasp_residual(s.hand, s.theta0, s.g_po0)).max() < 1e-6


def test_three_soft_fingers_box_is_the_library_grasp() -> None:
    s, ref = load_scene("three-soft-fingers-box"), hd.systems.three_soft_finger_grasp()
    for a, b in zip(s.contacts, ref.contacts, strict=True):
        np.testing.assert_allclose(a.g_oc, b.g_oc, atol=1e-15)  # the same numbers, written in the file
        assert (a.model, a.mu, a.gamma) == (b.model, b.mu, b.gamma)
    np.testing.assert_allclose(s.g_po0, ref.g_po, atol=0)
    np.testing.assert_allclose(s.gravity_wrench(), ref.gravity_wrench(), atol=1e-15)
    np.testing.assert_allclose(s.obj.inertia, ref.rotational_inertia, rtol=1e-14)


@pytest.mark.parametrize(("name", "builder"), [("trifinger-cube", "trifinger_box_scene"),
                                               ("trifinger-ball", "trifinger_ball_scene"),
                                               ("planar-two-finger-box", "planar_box_scene")])
def test_mujoco_scene_layouts_are_the_librarys(name: str, builder: str) -> None:
    """The built-in TriFinger and planar scenes are the MuJoCo scenes' grasps: same posture (the loader's inverse
    kinematics from the file's bases reaches the library's IK to 1e-9 rad) and the same contact points."""
    from handdyn.scene._library import mujoco_scene

    s, ref = load_scene(name), mujoco_scene(builder)()
    np.testing.assert_allclose(s.theta0, ref.theta0, atol=1e-9)
    for a, b in zip(s.hand.contacts, ref.hand.contacts, strict=True):
        np.testing.assert_allclose(a.g_oc[..., -1], b.g_oc[..., -1], atol=1e-9)


def test_scara_box_is_the_library_grasp() -> None:
    s, ref = load_scene("scara-box"), hd.systems.scara_two_finger_grasp()
    np.testing.assert_allclose(s.theta0, np.concatenate(ref.theta), atol=1e-9)
    for a, b in zip(s.contacts, ref.contacts, strict=True):
        np.testing.assert_allclose(a.g_oc, b.g_oc, atol=1e-15)


def _bad(raw: dict[str, Any], tmp_path: Path) -> str:
    p = tmp_path / "bad.toml"
    import tomli_w

    p.write_text(tomli_w.dumps(raw), encoding="utf-8")
    with pytest.raises(SceneError) as info:
        load_scene(p)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(p))  # one line, naming the file
    return msg


def test_missing_field(tmp_path: Path) -> None:
    raw = _raw("three-soft-fingers-box")
    del raw["object"]["size"]
    assert "object.size: expected this field (required)" in _bad(raw, tmp_path)


def test_wrong_type(tmp_path: Path) -> None:
    raw = _raw("three-soft-fingers-box")
    raw["contacts"][2]["mu"] = "slippery"
    msg = _bad(raw, tmp_path)
    assert "contacts[2].mu: expected a valid number" in msg and "'slippery'" in msg


def test_unknown_contact_model(tmp_path: Path) -> None:
    raw = _raw("three-soft-fingers-box")
    raw["contacts"][1]["model"] = "sticky"
    msg = _bad(raw, tmp_path)
    assert "contacts[1].model: expected 'frictionless', 'point', 'soft' or 'rigid', got 'sticky'" in msg


def test_negative_mass_and_friction(tmp_path: Path) -> None:
    raw = _raw("trifinger-cube")
    raw["object"]["mass"] = -0.1
    assert "object.mass: expected greater than 0, got -0.1" in _bad(raw, tmp_path)
    raw = _raw("trifinger-cube")
    raw["contacts"][0]["mu"] = -1.0
    assert "contacts[0].mu: expected greater than or equal to 0, got -1.0" in _bad(raw, tmp_path)


def test_inertia_not_positive_definite(tmp_path: Path) -> None:
    raw = _raw("three-soft-fingers-box")
    raw["object"]["inertia"] = [1e-4, 1e-4, -1e-5]
    assert "object.inertia: expected a positive definite inertia" in _bad(raw, tmp_path)
    raw["object"]["inertia"] = [1e-4, 1e-4, 5e-4]
    assert "I1 + I2 >= I3" in _bad(raw, tmp_path)


def test_urdf_not_found_and_bad_frame(tmp_path: Path) -> None:
    raw = {"name": "u", "hand": {"type": "urdf", "fingers": [{"urdf": "nowhere.urdf", "tip": "tip"}]}}
    assert "hand.fingers[0].urdf: expected an existing URDF file" in _bad(raw, tmp_path)
    raw["hand"]["fingers"][0]["urdf"] = str(hd.chains.finger_edu_urdf())
    raw["hand"]["fingers"][0]["tip"] = "no_such_link"
    assert "hand.fingers[0].tip: expected links of" in _bad(raw, tmp_path)


def test_contact_off_the_object(tmp_path: Path) -> None:
    raw = _raw("three-soft-fingers-box")
    raw["contacts"][1]["point"] = [0.05, 0.0]  # the face is 6 cm wide: |y| <= 0.03
    assert "contacts[1].point: expected |y| <= 0.03 m (on the face +x), got [0.05, 0.0]" in _bad(raw, tmp_path)
    raw = _raw("three-soft-fingers-box")
    del raw["contacts"][0]["face"], raw["contacts"][0]["point"]
    raw["contacts"][0]["position"], raw["contacts"][0]["normal"] = [-0.045, 0.0, 0.0], [1.0, 0.0, 0.0]
    assert "contacts[0].position: expected a point on the object's surface, got [-0.045, 0.0, 0.0], 5 mm outside" \
        in _bad(raw, tmp_path)


def test_unreachable_grasp_says_by_how_much(tmp_path: Path) -> None:
    raw = _raw("planar-two-finger-box")
    raw["object"]["pose"]["xyz"] = [0.0, 0.2, 0.0]  # 20 cm up: the 11 cm fingers cannot reach it
    msg = _bad(raw, tmp_path)
    assert "contacts[0]: expected a contact finger 0 can reach (unreachable grasp), got its fingertip gets no " \
           "closer than" in msg and " mm" in msg


def test_unknown_scene_and_bad_toml(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="expected a scene file or a built-in scene name"):
        load_scene("no-such-scene")
    p = tmp_path / "broken.toml"
    p.write_text("name = \n", encoding="utf-8")
    with pytest.raises(SceneError, match=r"broken\.toml: expected a TOML file"):
        load_scene(p)


# ------------------------------------------------------------------------------------------ fuzz
def _paths(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _paths(v, (*prefix, i))
    return out


VALUES = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=5), st.lists(st.floats(-1, 1), max_size=7), st.just({}), st.just("-x"))
LIGHT = [n for n in sorted(BUILTIN) if n not in ("allegro-sphere",)]  # the Allegro's URDF costs 0.1 s a draw


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(LIGHT), data=st.data())
def test_fuzz_mutated_builtin_scenes_raise_only_scene_errors(name: str, data: st.DataObject) -> None:
    raw = copy.deepcopy(_raw(name))
    for _ in range(data.draw(st.integers(1, 3))):
        paths = _paths(raw)
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        parent = raw
        for key in path[:-1]:
            parent = parent[key]
        if data.draw(st.booleans()) and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = data.draw(VALUES)
    try:
        scene_from_dict(raw, file="fuzz.toml", base=BUILTIN[name].parent)
    except SceneError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz.toml")
