"""Grasp synthesis (issue 14): every returned grasp is re-checked here independently of the synthesis code —
fingertip positions from Pinocchio, distances from closed-form geometry written in this file, joint limits from the
URDF read by Pinocchio, the exact quality from ``hd.force_closure`` on Contact objects built from the returned
frames."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

import handdyn as hd
from handdyn import synthesis as sy
from handdyn.errors import InputError

TOL = 1e-3  # m: the acceptance tolerance of synthesize_grasps (penetration and fingertip gap)


@pytest.fixture(scope="module")
def allegro() -> sy.SynthesisHand:
    return sy.allegro()


@pytest.fixture(scope="module")
def box_grasps(allegro: sy.SynthesisHand) -> sy.GraspSet:
    return sy.synthesize_grasps(allegro, hd.shapes.Box([0.06, 0.06, 0.08]), 48, seed=3, mu=0.5, batch=24)


def _box_sd(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance of points to a box centred at the origin (the textbook closed form)."""
    q = np.abs(p) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def test_allegro_hand_model_from_its_urdf(allegro: sy.SynthesisHand) -> None:
    text = hd.chains.allegro_hand_urdf().read_text()
    radii = [float(r) for r in re.findall(r'<sphere radius="([0-9.]+)"', text)]
    assert allegro.k == 4 and allegro.n == 16
    assert np.allclose(allegro.tip_radius, radii[:4]) and np.allclose(allegro.tip_radius, 0.012)
    model = pin.buildModelFromUrdf(str(hd.chains.allegro_hand_urdf()))
    names = [jn for c in allegro.chains for jn in c.joint_names]
    lo = [model.lowerPositionLimit[model.joints[model.getJointId(n)].idx_q] for n in names]
    hi = [model.upperPositionLimit[model.joints[model.getJointId(n)].idx_q] for n in names]
    assert np.allclose(allegro.lower, lo) and np.allclose(allegro.upper, hi)
    assert allegro.palm_points.shape == (26, 3)


def test_trifinger_and_planar_hands() -> None:
    tri = sy.trifinger()
    assert (tri.k, tri.n) == (3, 9) and np.all(tri.upper > tri.lower)
    two = sy.planar_two_finger()
    assert (two.k, two.n) == (2, 4)
    tips = hd.forward_kinematics(two.fingers, np.zeros(4))[:, :3, 3]
    assert np.allclose(tips[:, 2], 0.0) and np.allclose(tips[:, 1], 0.18)  # reaching along +y, in the plane


def test_every_returned_grasp_checks_out(allegro: sy.SynthesisHand, box_grasps: sy.GraspSet) -> None:
    gs = box_grasps
    assert len(gs) > 0, gs.reason
    half = np.array([0.03, 0.03, 0.04])
    model = allegro.chains[0].pinocchio
    assert model is not None
    for b in range(len(gs)):
        th = allegro.fingers.split(gs.theta[b])
        tips = np.array([hd.forward_kinematics(c, t, backend="pinocchio")[:3, 3] for c, t in zip(allegro.chains, th)])
        g_op = hd.inv_se3(gs.g_po[b])
        tips_o = tips @ g_op[:3, :3].T + g_op[:3, 3]
        d = _box_sd(tips_o, half) - 0.012
        assert np.allclose(d, gs.tip_distance[b], atol=1e-12)  # the same closed form, to rounding
        assert np.all(np.abs(d) < TOL)
        assert gs.penetration[b] < TOL and np.all(gs.joint_slack[b] >= 0)
        assert np.all(gs.theta[b] >= allegro.lower) and np.all(gs.theta[b] <= allegro.upper)
        # contact points on the surface, z the inward normal (the box's face normal, negated)
        pts = gs.g_oc[b, :, :3, 3]
        assert np.allclose(_box_sd(pts, half), 0.0, atol=1e-12)
        assert np.allclose(np.linalg.norm(tips_o - pts, axis=1), 0.012 + d, atol=1e-9)
        z = gs.g_oc[b, :, :3, 2]
        assert np.allclose(z, (pts - tips_o) / np.linalg.norm(pts - tips_o, axis=1, keepdims=True), atol=1e-6)
        # g_tc: the same contact in the fingertip frames
        g_pt = np.stack([hd.forward_kinematics(c, t) for c, t in zip(allegro.chains, th)])
        assert np.allclose(g_pt @ gs.g_tc[b], gs.g_po[b] @ gs.g_oc[b], atol=1e-12)
        # the exact verdict: hd.force_closure on Contact objects from the returned frames
        r = hd.force_closure([hd.Contact(g, "point", mu=0.5) for g in gs.g_oc[b]])
        assert r.is_force_closure and gs.is_force_closure[b]
        assert abs(r.quality - gs.quality[b]) < 1e-7  # batched interior point vs Clarabel: a few 1e-9 (its docstring)
        # ε on inscribed pyramids is a lower bound: 0 for a grasp closed only thanks to the round cones
        assert gs.epsilon[b] >= 0 and np.isfinite(gs.cond_J_h[b]) and gs.cond_J_h[b] >= 1
        assert gs.epsilon[b] == pytest.approx(hd.ferrari_canny([hd.Contact(g, "point", mu=0.5) for g in gs.g_oc[b]]))
    assert np.mean(gs.epsilon > 0) > 0.5


def test_deterministic_for_a_seed(allegro: sy.SynthesisHand) -> None:
    shape = hd.shapes.Sphere(0.04)
    a = sy.synthesize_grasps(allegro, shape, 8, seed=11, epsilon=False, keep="all")
    b = sy.synthesize_grasps(allegro, shape, 8, seed=11, epsilon=False, keep="all")
    c = sy.synthesize_grasps(allegro, shape, 8, seed=12, epsilon=False, keep="all")
    assert np.array_equal(a.theta, b.theta) and np.array_equal(a.g_po, b.g_po)
    assert not np.allclose(a.theta, c.theta)
    assert len(a) == 8 and a.attempts == 8


def test_parquet_round_trip(box_grasps: sy.GraspSet, tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = box_grasps.to_parquet(tmp_path / "grasps.parquet")
    back = sy.read_parquet(p)
    for f in sy._graspset.ARRAY_FIELDS:
        a, b = getattr(box_grasps, f), getattr(back, f)
        assert a.shape == b.shape and a.dtype.kind == b.dtype.kind, f
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f
    assert back.metadata() == box_grasps.metadata()
    empty = box_grasps[np.zeros(0, dtype=int)]
    assert len(sy.read_parquet(empty.to_parquet(tmp_path / "empty.parquet"))) == 0


def test_best_orders_by_quality(box_grasps: sy.GraspSet) -> None:
    best = box_grasps.best(3)
    assert len(best) == min(3, len(box_grasps))
    assert best.quality[0] == box_grasps.quality.max() and np.all(np.diff(best.quality) <= 0)


def test_cylinder_and_mesh(allegro: sy.SynthesisHand) -> None:
    for shape in (hd.shapes.Cylinder(0.03, 0.1), hd.shapes.Mesh.from_trimesh(hd.shapes.Box([0.05, 0.07, 0.06])
                                                                             .to_trimesh())):
        gs = sy.synthesize_grasps(allegro, shape, 16, seed=1, epsilon=False)
        assert len(gs) > 0, gs.reason
        g_op = hd.inv_se3(gs.g_po)
        tips = hd.forward_kinematics(allegro.fingers, gs.theta)[:, :, :3, 3]
        tips_o = np.einsum("bij,bkj->bki", g_op[:, :3, :3], tips) + g_op[:, None, :3, 3]
        d = shape.signed_distance(tips_o) - 0.012
        assert np.all(np.abs(d) < TOL)


def test_bad_input(allegro: sy.SynthesisHand) -> None:
    box = hd.shapes.Box([0.06, 0.06, 0.08])
    with pytest.raises(InputError, match="mu: expected a friction coefficient > 0"):
        sy.synthesize_grasps(allegro, box, 4, mu=0.0)
    with pytest.raises(InputError, match="mu: expected a friction coefficient > 0"):
        sy.synthesize_grasps(allegro, box, 4, mu=-1)
    with pytest.raises(InputError, match="n: expected a number of candidate grasps >= 1"):
        sy.synthesize_grasps(allegro, box, 0)
    with pytest.raises(InputError, match="tip_radius: the hand has no fingertip radii"):
        sy.synthesize_grasps(hd.allegro_hand(), box, 4)
    with pytest.raises(InputError, match="tip_radius: expected radii > 0"):
        sy.SynthesisHand(hd.allegro_hand(), 0.0)
    with pytest.raises(InputError, match="cannot reach around it"):
        sy.synthesize_grasps(allegro, hd.shapes.Sphere(0.5), 4)
    with pytest.raises(InputError, match="cannot reach the object at this pose"):
        sy.synthesize_grasps(allegro, box, 4, g_po=hd.make_se3(np.eye(3), [1.0, 0.0, 0.0]))
    with pytest.raises(InputError, match="contact_model"):
        sy.synthesize_grasps(allegro, box, 4, contact_model="rigid")
    with pytest.raises(InputError, match="gamma"):
        sy.synthesize_grasps(allegro, box, 4, contact_model="soft")
    with pytest.raises(InputError, match=r"shape: expected a handdyn\.shapes shape"):
        sy.synthesize_grasps(allegro, "box", 4)
    import trimesh

    open_box = trimesh.creation.box([0.05, 0.05, 0.05])
    open_box.update_faces(np.arange(len(open_box.faces)) > 0)  # drop a triangle: no longer watertight
    with pytest.raises(InputError, match="watertight"):
        hd.shapes.Mesh.from_trimesh(open_box)


def test_no_grasp_found_is_a_result(allegro: sy.SynthesisHand) -> None:
    still = sy.DescentOptions(iterations=0, anneal_iterations=0, polish_iterations=0)  # no descent at all
    gs = sy.synthesize_grasps(allegro, hd.shapes.Box([0.06, 0.06, 0.08]), 4, seed=0, options=still)
    assert len(gs) == 0 and gs.attempts == 4
    assert gs.reason.startswith("no grasp found")
