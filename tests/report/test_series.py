"""A real MuJoCo run written as a run folder: its series against what nobody here wrote twice (the logged run
itself, forward kinematics, rigid links, the contact points the runner estimated)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import handdyn as hd
from handdyn import report


def test_folder_reads_back_with_numpy_alone(run_dir: Path) -> None:
    z = np.load(run_dir / "series.npz")
    t = z["t"]
    T = t.size
    assert T == 400 and np.allclose(np.diff(t), 1e-3)  # 0.1 s settling + 0.3 s at 1 ms
    for key, shape in (("theta", (T, 9)), ("tau", (T, 9)), ("g_po", (T, 4, 4)), ("Vb_po", (T, 6)),
                       ("f_model", (T, 9)), ("f_mujoco", (T, 9)), ("cone_margin", (T, 3)), ("slip", (T, 3)),
                       ("g_pc", (T, 3, 4, 4)), ("link_origins", (T, 3, 5, 3)), ("tips", (T, 3, 3)),
                       ("energy", (T,)), ("drift", (T,)), ("pos_err", (T,)), ("rot_err", (T,))):
        assert z[key].shape == shape, key
    meta = json.loads((run_dir / "meta.json").read_text())
    summary = json.loads((run_dir / "summary.json").read_text())
    assert meta["plant"] == "mujoco" and meta["complete"] and meta["step"] == 1e-3
    after = t >= 0
    # the summary's RMS tracking error is the series' own (no handdyn needed to recompute it)
    assert np.isclose(np.sqrt(np.mean(z["pos_err"][after] ** 2)), summary["rms_position"], rtol=1e-12)
    assert not summary["dropped"] and summary["min_margin"] > 0.29


def test_series_are_consistent_with_the_model(run_dir: Path) -> None:
    run = report.read_run(run_dir)
    s = run.series
    scene = hd.systems.trifinger_box_scene()
    fingers = scene.hand.fingers
    # fingertip centres: the tool points (the tips' offsets are zero) by forward kinematics
    tool = hd.forward_kinematics(fingers, s["theta"]).reshape(-1, 3, 4, 4)[..., :3, 3]
    np.testing.assert_allclose(s["tips"], tool, atol=1e-12)
    np.testing.assert_allclose(s["link_origins"][:, :, -1], tool, atol=1e-12)  # last point: the tip
    # rigid links: the distance between successive points is constant in time (to rounding, 1e-12 m)
    d = np.linalg.norm(np.diff(s["link_origins"], axis=2), axis=-1)
    np.testing.assert_allclose(d, np.broadcast_to(d[0], d.shape), atol=1e-12)
    assert np.all(d[0, :, 0] == 0)  # the base is the first joint's point
    assert np.all(d[0, :, 2:] > 0.15)  # the middle and lower links: 16 and 17 cm (joints 1 and 2 nearly meet)
    # contact frames: g_pc = g_po g_oc, the contact points on the faces the fingertips touch (within the 1 cm radius)
    gap = np.linalg.norm(s["g_pc"][..., :3, 3] - s["tips"], axis=-1)
    np.testing.assert_allclose(gap, 0.01, atol=2e-4)  # MuJoCo's soft contacts let the tips sink in by < 0.2 mm
    normal_into_object = s["g_pc"][..., :3, 2]
    to_centre = s["g_po"][:, None, :3, 3] - s["g_pc"][..., :3, 3]
    assert np.all(np.einsum("tki,tki->tk", normal_into_object, to_centre) > 0)
    np.testing.assert_allclose(s["g_pc"][..., :3, :3] @ np.swapaxes(s["g_pc"][..., :3, :3], -1, -2),
                               np.broadcast_to(np.eye(3), s["g_pc"].shape[:2] + (3, 3)), atol=1e-12)
    assert np.allclose(s["drift"], np.abs(s["gap"]).max(axis=1))


def test_energy_is_the_mechanical_energy(run_dir: Path) -> None:
    """Against a hand-written sum: ½ m |v|² + ½ ωᵀIω + m g z for the box, and the fingers' M, gravity terms."""
    s = report.read_run(run_dir).series
    scene = hd.systems.trifinger_box_scene()
    hand = scene.hand
    j = 150
    V, g = s["Vb_po"][j], s["g_po"][j]
    E_obj = 0.5 * hand.body.mass * V[:3] @ V[:3] + 0.5 * V[3:] @ hand.body.inertia @ V[3:]
    E_obj += hand.body.mass * 9.81 * g[2, 3]
    th, dth = s["theta"][j], s["dtheta"][j]
    M = hd.mass_matrix(hand.fingers, th)
    E_fingers = 0.5 * dth @ M @ dth + sum(hd.chains.potential_energy(c, t) for c, t in
                                          zip(hand.fingers.chains, hand.fingers.split(th)))
    assert np.isclose(s["energy"][j], E_obj + E_fingers, rtol=1e-10, atol=1e-12)


def test_events_and_geometry(run_dir: Path) -> None:
    run = report.read_run(run_dir)
    g = run.geometry
    assert g["object"] == {"shape": "box", "size": [0.06, 0.08, 0.06]}
    assert g["tip_radius"] == [0.01] * 3 and g["mu"] == [1.0] * 3 and g["contact_models"] == ["point"] * 3
    assert len(g["finger_names"]) == 3 and g["units"] == "SI (m, kg, s, N)"
    assert all(set(e) >= {"t", "kind", "contact", "message"} for e in run.events)
