"""Fingertip placement on shapes (hd.hand.place_fingertips): every returned grasp is re-checked independently of the
placement code (forward kinematics, the shapes' closed-form distances, grasp_residual, force_closure, the URDF's
joint limits); the failures say why (unreachable, joint limits, no force closure); contact normals that point out
of the object are refused."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handdyn as hd
from handdyn.hand import ContactNormalWarning, check_contact_normals, fingertip_ik, joint_limits, place_fingertips

ALLEGRO_THETA = np.array(hd.systems.ALLEGRO_GRASP_THETA)
G_BALL = hd.make_se3(np.eye(3), [0.10, 0.01, 0.03])  # where the allegro-sphere scene holds its ball
TIP = 0.012  # m: the Allegro's fingertip spheres (its URDF's collision geometry)


def _latlon(lat: float, lon: float) -> np.ndarray:
    la, lo = np.radians(lat), np.radians(lon)
    return np.array([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])


ALLEGRO_TARGETS = 0.04 * np.array([_latlon(36.26, 99.54), _latlon(72.27, -127.66), _latlon(27.63, -96.79),
                                   _latlon(-53.39, 77.08)])  # the allegro-sphere scene's contacts


def _recheck(pl: hd.hand.FingertipPlacement, fingers: list[hd.Chain], shape: hd.shapes.Shape, radius: float) -> None:
    """What a user would check of a placement, from the fingers' kinematics and the shape, not from the placement."""
    hand = pl.hand
    assert pl.ok and pl.reason == "" and hand is not None
    tips = hd.forward_kinematics(hd.ChainSet(fingers), pl.theta)[:, :3, 3]
    c_o = (hd.inv_se3(pl.g_po) @ np.c_[tips, np.ones(len(tips))].T).T[:, :3]
    np.testing.assert_allclose(shape.signed_distance(c_o), radius, atol=1e-6)  # touching, tol = 1 µm
    np.testing.assert_allclose(hd.hand.grasp_residual(hand, pl.theta, pl.g_po), 0.0, atol=1e-6)
    lim = joint_limits(fingers)
    assert np.all(pl.theta >= lim[:, 0] - 1e-12) and np.all(pl.theta <= lim[:, 1] + 1e-12)
    # the contact frames: on the surface, z the inward normal (the closed form's), right-handed
    z = hand.g_oc[:, :3, 2]
    np.testing.assert_allclose(shape.signed_distance(hand.g_oc[:, :3, 3]), 0.0, atol=1e-12)
    # the IK stops within 1e-9 m of the target centre: the normal seen from the centre turns by at most
    # 1e-9 m / r = 1e-7 rad (a fingertip of radius r on an edge) from the contact's
    np.testing.assert_allclose(-z, shape.normal(c_o), atol=1e-6)
    np.testing.assert_allclose(np.linalg.det(hand.g_oc[:, :3, :3]), 1.0, atol=1e-12)
    fc = hd.force_closure(hand.contacts)
    assert fc.is_force_closure == pl.closure.is_force_closure
    np.testing.assert_allclose(fc.quality, pl.closure.quality, rtol=1e-9)


def test_trifinger_on_a_ball_at_chosen_points() -> None:
    fingers = hd.systems.trifinger_fingers()
    ball, g_po = hd.shapes.Sphere(0.04), hd.make_se3(np.eye(3), [0.0, 0.0, 0.05])
    targets = 0.04 * np.array([[0.0, -1.0, 0.3], [0.87, 0.5, 0.3], [-0.87, 0.5, 0.3]])
    pl = place_fingertips(fingers, ball, g_po, targets, tip_radius=0.0095, mu=0.8, mass=0.1)
    _recheck(pl, fingers, ball, 0.0095)
    np.testing.assert_allclose(pl.points, ball.closest_point(targets).point, atol=1e-15)  # projected onto it
    assert pl.hand is not None and pl.hand.body.mass == 0.1 and pl.closure.is_force_closure


@pytest.mark.parametrize("shape", [hd.shapes.Sphere(0.04), hd.shapes.Box([0.07, 0.07, 0.07]),
                                   hd.shapes.Cylinder(0.035, 0.1), hd.shapes.Capsule(0.03, 0.04)],
                         ids=["sphere", "box", "cylinder", "capsule"])
def test_allegro_closes_onto_shapes(shape: hd.shapes.Shape) -> None:
    """Without targets, each fingertip closes onto the nearest surface from the nominal posture: four soft
    fingers, then three point-contact fingers (index, middle, thumb)."""
    fingers = hd.allegro_hand()
    pl = place_fingertips(fingers, shape, G_BALL, tip_radius=TIP, contact_model="soft", mu=1.0, gamma=0.01,
                          density=500.0, theta0=ALLEGRO_THETA)
    _recheck(pl, fingers, shape, TIP)
    np.testing.assert_allclose(pl.hand.body.mass, 500.0 * shape.volume, rtol=1e-12)  # type: ignore[union-attr]
    three = [fingers[0], fingers[1], fingers[3]]
    pl3 = place_fingertips(three, shape, G_BALL, tip_radius=TIP, mu=1.0, mass=0.1,
                           theta0=np.r_[ALLEGRO_THETA[:8], ALLEGRO_THETA[12:]])
    _recheck(pl3, three, shape, TIP)
    assert pl3.hand is not None and hd.hand_jacobian(pl3.hand, pl3.theta, pl3.g_po).shape == (9, 12)


def test_allegro_on_the_scene_contacts_and_a_mesh() -> None:
    fingers = hd.allegro_hand()
    ball = hd.shapes.Sphere(0.04)
    pl = place_fingertips(fingers, ball, G_BALL, ALLEGRO_TARGETS, tip_radius=TIP, contact_model="soft", mu=1.0,
                          gamma=0.01, mass=0.2, theta0=ALLEGRO_THETA)
    _recheck(pl, fingers, ball, TIP)
    mesh = hd.shapes.Mesh.from_trimesh(hd.shapes.Box([0.07, 0.07, 0.07]).to_trimesh())  # any shape with queries
    plm = place_fingertips(fingers, mesh, G_BALL, tip_radius=TIP, mu=1.0, mass=0.2, theta0=ALLEGRO_THETA)
    _recheck(plm, fingers, mesh, TIP)


def test_the_reasons_why_not() -> None:
    fingers = hd.systems.trifinger_fingers()
    ball = hd.shapes.Sphere(0.04)
    targets = 0.04 * np.array([[0.0, -1.0, 0.3], [0.87, 0.5, 0.3], [-0.87, 0.5, 0.3]])
    far = hd.make_se3(np.eye(3), [0.0, 0.0, 1.0])
    with pytest.raises(hd.InfeasibleError, match=r"unreachable: finger 0 \(finger_tip_link\)'s fingertip gets no "
                                                 r"closer than \d+(\.\d+)? mm"):
        place_fingertips(fingers, ball, far, targets, tip_radius=0.0095, mu=0.8, mass=0.1)
    near = hd.make_se3(np.eye(3), [0.0, 0.0, 0.05])
    tight = joint_limits(fingers).copy()
    tight[:, 1] = np.minimum(tight[:, 1], 0.05)
    tight[:, 0] = np.maximum(tight[:, 0], -0.05)
    pl = place_fingertips(fingers, ball, near, targets, tip_radius=0.0095, mu=0.8, mass=0.1, joint_limits=tight,
                          raise_on_failure=False)
    assert not pl.ok and pl.hand is None and pl.reason.startswith("joint limits: finger 0")
    assert "outside [-0.050, 0.050]" in pl.reason
    with pytest.raises(hd.NotForceClosureError, match="no force closure"):  # frictionless fingers cannot hold it
        place_fingertips(fingers, ball, near, targets, tip_radius=0.0095, contact_model="frictionless", mass=0.1)
    pl = place_fingertips(fingers, ball, near, targets, tip_radius=0.0095, contact_model="frictionless", mass=0.1,
                          require_force_closure=False)
    assert pl.ok and pl.hand is not None and not pl.closure.is_force_closure


def test_bad_input_is_named() -> None:
    fingers = hd.systems.trifinger_fingers()
    ball, g = hd.shapes.Sphere(0.04), np.eye(4)
    with pytest.raises(hd.InputError, match="tip_radius: expected fingertip radii >= 0"):
        place_fingertips(fingers, ball, g, tip_radius=-0.01, mu=0.8, mass=0.1)
    with pytest.raises(hd.InputError, match=r"shape: expected a handdyn\.shapes shape"):
        place_fingertips(fingers, "ball", g, tip_radius=0.01, mu=0.8, mass=0.1)  # type: ignore[arg-type]
    with pytest.raises(hd.ShapeError, match="targets"):
        place_fingertips(fingers, ball, g, np.zeros((2, 3)), tip_radius=0.01, mu=0.8, mass=0.1)
    with pytest.raises(hd.InputError, match="density, mass: give exactly one"):
        place_fingertips(fingers, ball, g, tip_radius=0.01, mu=0.8)
    with pytest.raises(hd.InputError, match="fingers: expected a ChainSet or a sequence of Chain"):
        place_fingertips([], ball, g, tip_radius=0.01, mu=0.8, mass=0.1)
    with pytest.raises(hd.InputError, match="joint_limits: expected"):
        fingertip_ik(fingers, np.zeros((3, 3)), joint_limits=np.tile([1.0, -1.0], (9, 1)))


def test_joint_limits_come_from_the_urdf() -> None:
    lim = joint_limits(hd.allegro_hand())
    assert lim.shape == (16, 2)
    np.testing.assert_allclose(lim[:4], [[-0.47, 0.47], [-0.196, 1.61], [-0.174, 1.709], [-0.227, 1.618]])  # URDF
    planar = hd.planar_chain((0.1, 0.1), (1.0, 1.0))  # a chain without a URDF has no limits
    assert np.all(np.isinf(joint_limits([planar])))


@settings(max_examples=15)
@given(st.integers(0, 2**31))
def test_ik_reaches_postures_the_fingers_can_take(seed: int) -> None:
    """Targets made by forward kinematics at a random posture within the limits are reached within 1e-9 m. The
    TriFinger's limits cut its joint space into pieces, and postures near them need more random starts than the
    default 8 (1 in 150 missed with 8; none of 300 with 24)."""
    fingers = hd.systems.trifinger_fingers()
    lim = joint_limits(fingers)
    rng = np.random.default_rng(seed)
    theta = rng.uniform(lim[:, 0], lim[:, 1])
    targets = hd.forward_kinematics(hd.ChainSet(fingers), theta)[:, :3, 3]
    th, dist = fingertip_ik(fingers, targets, joint_limits=lim, tol=1e-10, n_starts=24)
    assert dist.max() < 1e-9
    np.testing.assert_allclose(hd.forward_kinematics(hd.ChainSet(fingers), th)[:, :3, 3], targets, atol=1e-9)
    assert np.all(th >= lim[:, 0]) and np.all(th <= lim[:, 1])


# ------------------------------------------------------------------ contact normals against the shape
def test_outward_normals_are_an_error_and_tilted_ones_a_warning() -> None:
    box = hd.shapes.Box([0.1, 0.1, 0.1])
    q, n = box.closest_point(np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]]))
    good = hd.contact_frame(q, n, outward=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(check_contact_normals(good, box), 0.0, atol=1e-6)
    bad = hd.contact_frame(q, n)  # the outward normal given where the inward one is expected
    cs = [hd.Contact(g, "point", mu=0.5, name=f"finger {i}") for i, g in enumerate(bad)]
    with pytest.raises(hd.InputError, match=r"contacts\[0\] \(finger 0\): expected a contact normal \(z axis\) "
                                            r"pointing into the object, got one 180.0° .* points out of the box"):
        check_contact_normals(cs, box)
    tilt = hd.contact_frame(q, -n + [[0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])
    with pytest.warns(ContactNormalWarning, match=r"contacts\[0\] .*26.6° from the box's inward normal"):
        check_contact_normals(tilt, box)
    off = hd.contact_frame(q + [0.001, 0.0, 0.0], -n)
    with pytest.warns(ContactNormalWarning, match="the contact point is 1 mm from the box's surface"):
        check_contact_normals(off, box)


def test_an_edge_contact_bisecting_the_faces_is_accepted() -> None:
    """On an edge every direction of the normal cone is a valid normal: the bisector draws no warning."""
    box = hd.shapes.Box([0.1, 0.1, 0.1])
    g = hd.contact_frame([0.05, 0.05, 0.0], [-1.0, -1.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(check_contact_normals([g], box), 0.0, atol=1e-6)


def test_planar_contacts_are_checked_on_their_y_axis() -> None:
    box = hd.shapes.Box([0.1, 0.1, 0.1])
    inward = hd.Contact(np.array([[0.0, -1.0, 0.05], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), "point", mu=0.5)  # y = −x
    np.testing.assert_allclose(check_contact_normals([inward], box), 0.0, atol=1e-6)
    outward = hd.Contact(np.array([[0.0, 1.0, 0.05], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), "point", mu=0.5)
    with pytest.raises(hd.InputError, match="points out of the box"):
        check_contact_normals([outward], box)
