"""Closed-loop grasp control on MuJoCo, a plant with real contacts and friction (issue 7, deliverable 6).

Two scenes (``planar_box_scene``: two planar 2R fingers, a 100 g box on planar joints; ``trifinger_box_scene``:
three TriFinger fingers, one opposing two, a 100 g box on a free joint), fingertip spheres with point contacts with
friction μ = 1: condim 3, elliptic cones, impratio 10, solref (5 ms, 1), solimp (0.99, 0.999), 1 ms steps, gravity.
The controller (``hd.GraspController``, object-space computed torque, Kp = 400, Kv = 40: ω = 20 rad/s, ζ = 1) sees
only θ, θ̇, g_po, V^b_po (and, for method 2, MuJoCo's contact forces) and re-estimates the contact frames from the
fingertip and box geometry every tick. After 0.3 s of settling under the controller holding still, the box moves
2 cm up and 2 cm sideways while turning 15° (planar: about z; TriFinger: about (1, 1, 1)/√3) along a 2 s
minimum-jerk trajectory, and is held for 0.5 s. Everything is measured from the start of the trajectory.

"Internal-force regulation" is method 1's cone program with a margin of 0.3 (no squeeze reference: the program
alone chooses the internal force). "Without regulation" is the printed law without its internal-force term,
τ = J_hᵀG⁺F (+ the fingers' dynamics), i.e. f_N = 0 (method 2 with f_d = 0 and no feedback); and, less drastic,
the cone program with margin 0 (the contact forces just inside the cones, no reserve).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import handdyn as hd
from handdyn import hand as H
from handdyn._validation import check_se3

SETTLE, T, HOLD = 0.3, 2.0, 0.5
GAINS = dict(Kp=400.0, Kv=40.0)
MARGIN = 0.3
ALPHA = 20.0
AXES = {"planar": None, "trifinger": np.ones(3) / np.sqrt(3.0)}


def _scene(name: str, **options: object) -> hd.systems.GraspScene:
    make = hd.systems.planar_box_scene if name == "planar" else hd.systems.trifinger_box_scene
    return make(**options)  # type: ignore


def _trajectory(name: str, scene: hd.systems.GraspScene) -> hd.mujoco._runner.Trajectory:
    if name == "planar":  # up is +y in the planar scene's palm frame
        return hd.object_trajectory(scene.g_po0, T, [0.02, 0.02], np.radians(15))
    return hd.object_trajectory(scene.g_po0, T, [0.0, 0.02, 0.02], np.radians(15), AXES[name])


def _internal_bias(ctrl: hd.GraspController) -> object:
    """An unmodelled loss of 40 % of the commanded squeeze: τ_b = −0.4 J_hᵀ f_d at the current contacts."""

    def bias(t: float, theta: np.ndarray, g_po: np.ndarray) -> np.ndarray:
        return H.hand_jacobian(ctrl.hand, theta, g_po, contacts=ctrl.grasp).T @ (-0.4 * ctrl.commanded_internal_force)

    return bias


@functools.cache
def _run(name: str, variant: str) -> hd.mujoco.GraspRun:
    """One closed-loop run, cached for the tests that look at it."""
    options = (
        dict(solimp=(0.9, 0.95, 0.001, 0.5, 2.0), solref=(0.02, 1.0), impratio=1.0)
        if variant == "mujoco defaults"
        else {}
    )
    scene = _scene(name, **options)
    kw: dict[str, object] = {}
    if variant in ("regulated", "frozen", "mujoco defaults"):
        ctrl = scene.controller(margin=MARGIN, squeeze=0.0, **GAINS)
        kw["update_contacts"] = variant != "frozen"
    elif variant == "no margin":
        ctrl = scene.controller(margin=0.0, squeeze=0.0, **GAINS)
    elif variant == "f_N = 0":
        ctrl = scene.controller(method="feedback", f_d=np.zeros(scene.hand.m), **GAINS)
        kw["measured_forces"] = False
    elif variant in ("method 2", "method 2 open loop"):
        ctrl = scene.controller(method="feedback", squeeze=2.0, alpha=ALPHA, **GAINS)
        kw["torque_bias"] = _internal_bias(ctrl)
        kw["measured_forces"] = variant == "method 2"
    else:  # pragma: no cover
        raise ValueError(variant)
    return hd.run_grasp(scene.plant, ctrl, _trajectory(name, scene), T + HOLD, tips=scene.tips, settle=SETTLE, **kw)  # type: ignore[arg-type]


SCENES = ["planar", "trifinger"]


# ------------------------------------------------------------------------------------------ geometry
@pytest.mark.parametrize("name", SCENES)
def test_contact_frames_against_mujoco(name: str) -> None:
    """The contact frames estimated from the geometry agree with MuJoCo's collision detection at the settled
    grasp: the same inward normal (1e-9: a sphere on a face) and a contact point half the penetration apart along
    it (MuJoCo puts its point midway between the surfaces; 1e-9 m); g_pt g_tc = g_po g_oc (1e-12)."""
    scene = _scene(name)
    ctrl = scene.controller(margin=MARGIN, **GAINS)
    hd.run_grasp(scene.plant, ctrl, _trajectory(name, scene), 0.05, tips=scene.tips, settle=0.1)
    plant = scene.plant
    plant.forward()
    theta, _, g_po, _ = plant.state()
    g_oc, g_tc, gap = scene.tips.frames(plant.fingers, theta, g_po)
    c = plant.finger_contacts()
    assert np.all(c.active) and np.all(c.n_contacts == 1)
    R_pc = scene.tips.contact_rotations(g_po)
    normal = R_pc[:, :, 1] if scene.tips.planar else R_pc[:, :, 2]
    np.testing.assert_allclose(c.frame[:, :, 2], normal, atol=1e-9)
    g4 = hd.lie.lift_se2(g_po) if scene.tips.planar else g_po
    g_oc4 = np.array([hd.lie.lift_se2(g) for g in g_oc]) if scene.tips.planar else g_oc
    g_pc = g4 @ g_oc4
    np.testing.assert_allclose(c.gap, gap, atol=1e-9)
    np.testing.assert_allclose(c.point, g_pc[:, :3, 3] - 0.5 * gap[:, None] * normal, atol=1e-9)  # gap < 0
    g_pt = hd.forward_kinematics(plant.fingers, theta).reshape(-1, 4, 4)
    np.testing.assert_allclose(g_pt @ g_tc, g_pc, atol=1e-12)
    scene.reset()  # back to the grasp posture at rest
    theta, dtheta, g_po, V = plant.state()
    np.testing.assert_allclose(theta, scene.theta0, atol=1e-15)
    np.testing.assert_allclose(g_po, scene.g_po0, atol=1e-15)
    assert not np.any(dtheta) and not np.any(V) and plant.time == 0.0


# ------------------------------------------------------------------------------------------ acceptance
@pytest.mark.parametrize("name", SCENES)
def test_tracking(name: str) -> None:
    """RMS position error < 0.5 mm and RMS orientation error < 0.5° over the trajectory and the hold, the box never
    dropped, no infeasible cone program and no lost contact."""
    run = _run(name, "regulated")
    assert not run.dropped and run.t[-1] >= T + HOLD - 2e-3
    assert run.rms_position < 0.5e-3, run.rms_position
    assert np.degrees(run.rms_orientation) < 0.5, np.degrees(run.rms_orientation)
    assert run.position_error[run.after].max() < 0.5e-3  # not only in the mean
    assert not run.events, run.events[:3]


@pytest.mark.parametrize("name", SCENES)
def test_no_slip(name: str) -> None:
    """The slip at every contact, the path length ∫‖v_t‖dt of the finger's material point against the object's at
    MuJoCo's contact point, stays below 1 mm (the fingertips roll: their contact points travel millimetres over
    the faces, which is not slip)."""
    run = _run(name, "regulated")
    assert np.all(run.max_slip < 1e-3), run.max_slip
    rolled = np.linalg.norm(run.contact_points[-1] - run.contact_points[0], axis=-1)
    assert rolled.max() > 2e-3  # the contacts did move on the box (2 to 6 mm): the frames had to follow


@pytest.mark.parametrize("name", SCENES)
def test_mujoco_forces_inside_their_cones(name: str) -> None:
    """At every tick after settling every finger touches the box and MuJoCo's own contact force lies inside its
    friction cone, ‖f_t‖ ≤ μ f_n, in fact with the commanded margin 0.3 (less 0.01): the cone program keeps the
    predicted forces on the shrunk cone ‖f_t‖ = 0.7 μ f_n when friction is needed, and MuJoCo's forces are
    within 1e-3 N of them (next test)."""
    run = _run(name, "regulated")
    after = run.after
    assert np.all(run.active[after])
    assert np.all(run.margin_mujoco[after] > 0)
    assert run.min_margin > MARGIN - 0.01, run.min_margin
    assert run.min_predicted_margin > MARGIN - 1e-6  # the cone program's own constraint (solver tolerance)


@pytest.mark.parametrize("name", SCENES)
def test_predicted_forces_match_mujoco(name: str) -> None:
    """The controller's predicted contact forces (ctrl.contact_forces: the model's forces under the tick's torques)
    against MuJoCo's (mj_contactForce of the step taken with those torques, in the same MLS contact frames):
    every component at every tick after settling within 0.05 N (reached: below 1e-3 N)."""
    run = _run(name, "regulated")
    assert run.max_force_error < 0.05, run.max_force_error
    assert run.max_force_error < 1e-3  # what is reached, to notice a regression


@pytest.mark.parametrize("name", SCENES)
def test_without_internal_force_the_box_drops(name: str) -> None:
    """τ = J_hᵀG⁺F plus the fingers' dynamics, no internal force: G⁺F asks friction to carry the weight with no
    normal force, and the box falls out of the hand while the controller is still holding it still (within 0.1 s
    of the start of settling)."""
    run = _run(name, "f_N = 0")
    assert run.dropped and run.drop_time is not None
    assert run.drop_time < -SETTLE + 0.1
    assert any(e.kind == "lost contact" for e in run.events)


@pytest.mark.parametrize("name", SCENES)
def test_without_margin_the_box_slips(name: str) -> None:
    """The cone program with margin 0 (forces on the cones' boundary whenever friction is needed): the slightest
    disturbance leaves the cones, the box slips more than 1 mm and falls during the trajectory."""
    run = _run(name, "no margin")
    assert np.any(run.slip.max(axis=0) > 1e-3), run.slip.max(axis=0)  # 21 mm (planar), 27 mm (TriFinger)
    assert run.dropped or np.any(run.slip.max(axis=0) > 1e-2)  # and both fall (planar at 1.4 s, TriFinger 2.3 s)


@pytest.mark.parametrize("name", SCENES)
def test_frozen_contacts_lose_the_object_pose(name: str) -> None:
    """Contact frames frozen at their first position (no update_contacts). Departure from the issue's text, which
    expects the object to be dropped within a second: with fingertip spheres on the flat faces of a box the
    normals do not change in the object frame as the tips roll, so the frozen frames still point the forces the
    right way and the box is held (no slip, cones respected); only the contact points are off, by the 0.6–6 mm the
    tips roll, and the unmodelled moment of the contact forces about the true points turns the box away: the RMS
    orientation error is several times the 0.5° of the acceptance runs (which update the contacts)."""
    frozen, live = _run(name, "frozen"), _run(name, "regulated")
    assert np.degrees(frozen.rms_orientation) > 0.5, np.degrees(frozen.rms_orientation)  # fails the 0.5°
    assert frozen.rms_orientation > 100 * live.rms_orientation
    assert not frozen.dropped  # what happens instead of the drop the issue expects (reported to the lead)


@pytest.mark.parametrize("name", SCENES)
def test_method_2_converges_to_the_commanded_internal_force(name: str) -> None:
    """Method 2 (integral force feedback on MuJoCo's measured contact forces, α = 20/s) against an unmodelled loss
    of 40 % of the squeeze (a torque bias −0.4 J_hᵀf_d): the measured internal force P_N f converges to the
    commanded f_d at the rate the integral sets, e_{k+1} = (1 − α dt) e_k (fitted rate within 5 % of
    −ln(1 − α dt)/dt), and stays within 1 % of |f_d| through the trajectory; without the feedback it stays 40 % off.
    The run meets the acceptance numbers too."""
    run, open_loop = _run(name, "method 2"), _run(name, "method 2 open loop")
    err = np.linalg.norm(run.internal_force - run.internal_command, axis=1)
    size = np.linalg.norm(run.internal_command, axis=1)
    window = (run.t > -SETTLE + 0.02) & (run.t < -SETTLE + 0.12)
    rate = -np.polyfit(run.t[window], np.log(err[window]), 1)[0]
    expected = -np.log(1 - ALPHA * 1e-3) / 1e-3
    assert abs(rate - expected) < 0.05 * expected, rate
    assert np.all(err[run.after] < 1e-2 * size[run.after])
    err_open = np.linalg.norm(open_loop.internal_force - open_loop.internal_command, axis=1)
    np.testing.assert_allclose(err_open[open_loop.after] / size[open_loop.after], 0.4, atol=0.02)
    assert run.rms_position < 0.5e-3 and np.degrees(run.rms_orientation) < 0.5
    assert np.all(run.max_slip < 1e-3) and not run.dropped and run.min_margin > 0


def test_mujoco_defaults_let_the_box_creep() -> None:
    """Why the scenes set MuJoCo's contact options: with MuJoCo's defaults (solref 20 ms, impratio 1, solimp
    (0.9, 0.95)) the same regulated controller, whose predicted forces keep the margin 0.3, lets the box creep by
    millimetres (MuJoCo's friction is a soft constraint: it slides at a speed proportional to the friction force)."""
    run = _run("planar", "mujoco defaults")
    assert np.any(run.slip.max(axis=0) > 1e-3) or run.dropped


# ------------------------------------------------------------------------------------------ bad input
def test_bad_input() -> None:
    planar, tri = _scene("planar"), _scene("trifinger")
    ctrl = planar.controller(**GAINS)
    traj = _trajectory("planar", planar)
    with pytest.raises(hd.InputError, match="tips: expected 2 planar fingertips for the controller's hand, got 3"):
        hd.run_grasp(planar.plant, ctrl, traj, 0.1, tips=tri.tips)
    with pytest.raises(hd.InputError, match="plant: expected 2 fingers with 4 joints, got 3 and 9"):
        hd.run_grasp(tri.plant, ctrl, traj, 0.1, tips=planar.tips)
    with pytest.raises(hd.InputError, match="duration: expected a positive number of seconds, got -1"):
        hd.run_grasp(planar.plant, ctrl, traj, -1, tips=planar.tips)
    with pytest.raises(hd.ShapeError, match=r"torque_bias: expected shape \(4,\), got \(3,\)"):
        hd.run_grasp(planar.plant, ctrl, traj, 0.1, tips=planar.tips, torque_bias=np.zeros(3))
    with pytest.raises(hd.InputError, match="faces: expected names like '\\+x' or '-y', got 'x'"):
        hd.mujoco.BoxFingertips([0.1, 0.1, 0.1], ["x"], 0.01)
    with pytest.raises(hd.InputError, match="faces: a planar box has no face '\\+z'"):
        hd.mujoco.BoxFingertips([0.1, 0.1], ["+z"], 0.01)
    with pytest.raises(hd.InputError, match="radii: expected positive sphere radii"):
        hd.mujoco.BoxFingertips([0.1, 0.1, 0.1], ["+x"], -0.01)
    with pytest.raises(hd.InputError, match="axis: expected a unit vector"):
        hd.object_trajectory(tri.g_po0, 1.0, [0.0, 0.0, 0.01], 0.1, [0.0, 0.0, 2.0])


# ------------------------------------------------------------------------------------------ a curved object
# The same hands holding a solid 100 g ball instead of a box (hd.systems.planar_ball_scene: the planar scene's two 2R
# fingers, ball radius 3 cm, tips 8 mm; hd.systems.trifinger_ball_scene: three TriFinger fingers 120° apart on a 3.5 cm
# ball, tips 1 cm), same contact options (μ = 1), same gains and the same trajectory as above. On a ball the
# contact normal at the point a fingertip touches turns in the object frame as the tip rolls (by r/(R + r) times
# the tip's rotation relative to the ball), so frames frozen at their first position point the forces the wrong
# way, which on a box's flat face cannot happen.
BALLS = ["planar ball", "trifinger ball"]


def _ball_scene(name: str) -> hd.systems.GraspScene:
    return hd.systems.planar_ball_scene() if name == "planar ball" else hd.systems.trifinger_ball_scene()


@functools.cache
def _ball_run(name: str, margin: float, update: bool, lift_only: bool = False) -> hd.mujoco.GraspRun:
    scene = _ball_scene(name)
    if lift_only:  # 2 cm straight up, no turn (planar)
        traj = hd.object_trajectory(scene.g_po0, T, [0.0, 0.02], 0.0)
    else:
        traj = _trajectory("planar" if name == "planar ball" else "trifinger", scene)
    ctrl = scene.controller(margin=margin, squeeze=0.0, **GAINS)
    return hd.run_grasp(scene.plant, ctrl, traj, T + HOLD, tips=scene.tips, settle=SETTLE, update_contacts=update)


@functools.cache
def _box_lift_frozen() -> hd.mujoco.GraspRun:
    scene = hd.systems.planar_box_scene()
    ctrl = scene.controller(margin=MARGIN, squeeze=0.0, **GAINS)
    return hd.run_grasp(
        scene.plant,
        ctrl,
        hd.object_trajectory(scene.g_po0, T, [0.0, 0.02], 0.0),
        T + HOLD,
        tips=scene.tips,
        settle=SETTLE,
        update_contacts=False,
    )


def _normal_turn(run: hd.mujoco.GraspRun) -> np.ndarray:
    """(T, k) angle (deg) between each estimated contact normal and the first one, in the object frame: the angle
    by which frames frozen at their first position are off."""
    u = run.contact_points / np.linalg.norm(run.contact_points, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.einsum("tki,ki->tk", u, u[0]), -1.0, 1.0)))


def test_sphere_fingertips_geometry(rng: np.random.Generator) -> None:
    """At random finger postures and ball poses: the contact point is on the ball on the line of centres, the
    frame's z (planar: y) axis is the inward normal, the frames are rigid motions, the finger-side frame is the
    object-side frame seen from the tool (1e-12: rounding of 4x4 products), and the gap is the distance between
    the spheres' surfaces."""
    for scene in (hd.systems.planar_ball_scene(), hd.systems.trifinger_ball_scene()):
        tips = scene.tips
        fingers = scene.hand.fingers
        for _ in range(5):
            theta = scene.theta0 + 0.05 * rng.normal(size=scene.hand.n)
            if tips.planar:
                phi = rng.uniform(-1, 1)
                g_po = np.array(
                    [
                        [np.cos(phi), -np.sin(phi), 0.01 * rng.normal()],
                        [np.sin(phi), np.cos(phi), 0.05 + 0.01 * rng.normal()],
                        [0.0, 0.0, 1.0],
                    ]
                )
            else:
                g_po = hd.make_se3(hd.exp_so3(rng.normal(size=3)), [0.0, 0.0, 0.05] + 0.01 * rng.normal(size=3))
            g_oc, g_tc, gap = tips.frames(fingers, theta, g_po)
            g4 = hd.lie.lift_se2(g_po) if tips.planar else g_po
            g_oc4 = np.array([hd.lie.lift_se2(g) for g in g_oc]) if tips.planar else g_oc
            for g in g_oc4:
                check_se3(g, "g_oc")
            _, c = tips.centres(fingers, theta)
            c_o = (np.linalg.inv(g4) @ np.column_stack([c, np.ones(len(c))]).T).T[:, :3]
            p = g_oc4[:, :3, 3]
            normal = g_oc4[:, :3, 1] if tips.planar else g_oc4[:, :3, 2]
            np.testing.assert_allclose(np.linalg.norm(p, axis=1), tips.radius, atol=1e-15)
            np.testing.assert_allclose(normal, -p / tips.radius, atol=1e-15)
            np.testing.assert_allclose(np.cross(p, c_o), 0.0, atol=1e-15)  # on the line of centres
            np.testing.assert_allclose(gap, np.linalg.norm(c_o, axis=1) - tips.radius - tips.radii, atol=1e-15)
            g_pt = hd.forward_kinematics(fingers, theta).reshape(-1, 4, 4)
            np.testing.assert_allclose(g_pt @ g_tc, g4 @ g_oc4, atol=1e-12)


@pytest.mark.parametrize("name", BALLS)
def test_sphere_contact_frames_against_mujoco(name: str) -> None:
    """The ball-contact frames estimated from the geometry against MuJoCo's sphere–sphere collision at the settled
    grasp: the same inward normal (1e-9), the same gap (1e-9 m) and MuJoCo's point half the gap away along the
    normal (MuJoCo puts it midway between the surfaces; ours is on the ball)."""
    scene = _ball_scene(name)
    ctrl = scene.controller(margin=MARGIN, **GAINS)
    traj = _trajectory("planar" if name == "planar ball" else "trifinger", scene)
    hd.run_grasp(scene.plant, ctrl, traj, 0.1, tips=scene.tips, settle=0.1)
    plant = scene.plant
    plant.forward()
    theta, _, g_po, _ = plant.state()
    g_oc, _, gap = scene.tips.frames(plant.fingers, theta, g_po)
    c = plant.finger_contacts()
    assert np.all(c.active) and np.all(c.n_contacts == 1)
    g4 = hd.lie.lift_se2(g_po) if scene.tips.planar else g_po
    g_oc4 = np.array([hd.lie.lift_se2(g) for g in g_oc]) if scene.tips.planar else g_oc
    g_pc = g4 @ g_oc4
    normal = g_pc[:, :3, 1] if scene.tips.planar else g_pc[:, :3, 2]
    np.testing.assert_allclose(c.frame[:, :, 2], normal, atol=1e-9)
    np.testing.assert_allclose(c.gap, gap, atol=1e-9)
    np.testing.assert_allclose(c.point, g_pc[:, :3, 3] - 0.5 * gap[:, None] * normal, atol=1e-9)


@pytest.mark.parametrize("name", BALLS)
def test_ball_tracking_with_contacts_re_estimated(name: str) -> None:
    """The issue's acceptance numbers on a ball, contacts re-estimated every tick (margin 0.3): RMS position
    < 0.5 mm, orientation < 0.5°, slip < 1 mm at every contact, never dropped, no events, MuJoCo's forces inside
    their cones with the commanded margin (less 0.01) and within 1e-3 N of the predicted ones (reached: ~1e-4).
    The normals did turn in the object frame as the tips rolled (planar 9°, TriFinger 2.5°)."""
    run = _ball_run(name, MARGIN, True)
    assert not run.dropped and run.t[-1] >= T + HOLD - 2e-3
    assert run.rms_position < 0.5e-3 and run.position_error[run.after].max() < 0.5e-3, run.rms_position
    assert np.degrees(run.rms_orientation) < 0.5, np.degrees(run.rms_orientation)
    assert np.all(run.max_slip < 1e-3), run.max_slip
    assert not run.events, run.events[:3]
    assert np.all(run.active[run.after]) and run.min_margin > MARGIN - 0.01, run.min_margin
    assert run.max_force_error < 1e-3, run.max_force_error
    assert _normal_turn(run).max() > (5.0 if name == "planar ball" else 2.0)


def test_frozen_normals_tilt_on_a_ball_not_on_a_box() -> None:
    """The mechanism, in its clean form: a pure 2 cm lift (no turn, no sideways motion: both tips roll up the ball
    alike and the moment errors of the two contacts cancel), contacts frozen at their first position, margin 0.3.
    The controller keeps its forces on its own shrunk cones, ‖f_t‖ = 0.7 μ f_n about the frozen normals, which the
    rolling has tilted by δ (3.5° at the end) away from the true ones, so against the true cones the force's
    angle is atan(0.7 μ) + δ and the true margin 1 − tan(atan(0.7 μ) + δ)/μ. MuJoCo's margins follow that law
    (to 0.015: the frozen finger Jacobians are off too) and fall from 0.3 to 0.2; on the box, whose normals do
    not turn, the same run keeps them at 0.3 (less 0.015)."""
    run = _ball_run("planar ball", MARGIN, False, lift_only=True)
    a = run.after
    delta = np.radians(_normal_turn(run))
    law = 1.0 - np.tan(np.arctan(1.0 - MARGIN) + delta)  # μ = 1
    np.testing.assert_allclose(run.margin_mujoco[a], law[a], atol=0.015)
    assert np.degrees(delta[a]).max() > 3.0 and run.min_margin < 0.21
    assert not run.dropped and np.all(run.max_slip < 1e-3)  # 0.1 of margin is left: held
    box = _box_lift_frozen()
    assert box.min_margin > MARGIN - 0.015, box.min_margin


@pytest.mark.parametrize("name", BALLS)
def test_frozen_contacts_on_a_ball(name: str) -> None:
    """The issue's trajectory with contacts frozen at their first position, margin 0.3: the ball is held, but the
    frozen normals and moment arms are off by what the tips rolled, the object turns away (RMS orientation error
    above the 0.5° acceptance bound, > 100x the re-estimated run's) and MuJoCo's forces lose part of their cone
    margin (planar: 0.3 -> 0.2). Departure from the issue, which expects a drop within a second: with a margin of
    0.3 the frozen frames are not off by enough (next test)."""
    frozen, live = _ball_run(name, MARGIN, False), _ball_run(name, MARGIN, True)
    assert np.degrees(frozen.rms_orientation) > 0.5, np.degrees(frozen.rms_orientation)
    assert frozen.rms_orientation > 100 * live.rms_orientation
    assert frozen.min_margin < MARGIN - 0.015
    assert not frozen.dropped  # what happens instead of the drop (reported)


def test_frozen_contacts_drop_the_ball_with_the_default_margin() -> None:
    """With the controller's default margin 0.1 (3° of friction-angle reserve at μ = 1) the planar ball is held
    within the acceptance numbers when the contacts are re-estimated, and dropped during the motion when they are
    frozen: MuJoCo's force at a contact leaves its cone, the finger slips and loses the ball, which falls (the
    position error passes 5 mm). Departure from the issue's "within a second": this happens 1.7–1.9 s after the
    start of the motion, not within the first second."""
    live, frozen = _ball_run("planar ball", 0.1, True), _ball_run("planar ball", 0.1, False)
    assert not live.dropped and live.rms_position < 0.5e-3 and np.degrees(live.rms_orientation) < 0.5
    assert np.all(live.max_slip < 1e-3) and live.min_margin > 0.09 and not live.events
    assert frozen.dropped and frozen.drop_time is not None and frozen.drop_time < T, frozen.drop_time
    slipped = frozen.t[np.nanmin(np.where(np.isnan(frozen.margin_mujoco), -np.inf, frozen.margin_mujoco), axis=1) < 0]
    assert slipped.size and 1.0 < slipped[0] < frozen.drop_time  # the cone was left first (at 1.67 s)
    assert any(e.kind == "lost contact" for e in frozen.events)


def test_frozen_contacts_why_the_ball_drops() -> None:
    """Why the frozen run of the previous test drops the ball. Up to the slip, MuJoCo's contact forces are, within
    2e-3 N (reached: 1e-4), those of handdyn's rigid-contact model with the true contacts (re-estimated from the
    logged state) under the logged torques (hd.contact_forces): an independent check that the plant is the
    model with the right contacts. The frozen controller's prediction is not: it put the left contact where it
    was, 9° (4.6 mm) below where the tip has rolled to, so the moment its forces exert on the ball is not the one
    it planned; the ball turns away (2° by 1.6 s) and the true grasp, under the same torques, needs more friction
    at the right finger: there MuJoCo's force leans 4° further out than predicted, more than the 3° the margin
    0.1 holds in reserve (atan 1 − atan 0.9), and leaves the cone."""
    run = _ball_run("planar ball", 0.1, False)
    scene = hd.systems.planar_ball_scene()
    fingers, base = scene.hand.fingers, scene.hand
    onset = run.t[np.nanmin(np.where(np.isnan(run.margin_mujoco), -np.inf, run.margin_mujoco), axis=1) < 0][0]
    ticks = np.flatnonzero((run.t >= 0) & (run.t < onset - 0.02))[::100]
    lean = []
    for j in ticks:
        th, g_po = run.theta[j], run.g_po[j]
        g_oc, g_tc, _ = scene.tips.frames(fingers, th, g_po)
        true = H.HandObjectSystem(
            fingers,
            [c.with_frame(g) for c, g in zip(base.contacts, g_oc)],
            base.body.mass,
            base.body.inertia,
            g_tc=g_tc,
            gravity=base.gravity,
        )
        f_true = H.contact_forces(true, th, g_po, run.Vb_po[j], run.tau[j])
        np.testing.assert_allclose(run.f_mujoco[j], f_true, rtol=0, atol=2e-3)
        # the angle of each force from its true normal: MuJoCo's against the controller's prediction (its frozen
        # frames turned with the ball, R_po R_oc(0)), both in the plane
        R_po = g_po[:2, :2]
        n = R_po @ g_oc[:, :2, 1].T  # true inward normals (2, k)
        f_mj = np.array([R_po @ g_oc[i, :2, :2] @ run.f_mujoco[j, 2 * i : 2 * i + 2] for i in range(2)])
        f_pr = np.array(
            [R_po @ base.contacts[i].g_oc[:2, :2] @ run.f_predicted[j, 2 * i : 2 * i + 2] for i in range(2)]
        )
        ang = [
            np.degrees(np.arccos(np.clip(f @ n[:, i] / np.linalg.norm(f), -1, 1)))
            for f, i in ((f_mj[1], 1), (f_pr[1], 1))
        ]
        lean.append(ang[0] - ang[1])
    assert max(lean) > np.degrees(np.arctan(1.0) - np.arctan(0.9))  # more than the margin's reserve
    turned = _normal_turn(run)[ticks[-1]]
    assert turned[0] > 8.0 and turned[1] < 2.0  # the left contact rolled, the right one hardly
    assert np.degrees(run.orientation_error[ticks[-1]]) > 1.5


def test_ball_bad_input() -> None:
    with pytest.raises(hd.InputError, match=r"radius: expected a positive ball radius, got -0\.01"):
        hd.mujoco.SphereFingertips(-0.01, 0.01, k=2)
    with pytest.raises(hd.InputError, match="radii: expected positive sphere radii"):
        hd.mujoco.SphereFingertips(0.03, [0.01, 0.0])
    with pytest.raises(hd.ShapeError, match=r"radii: expected a number or shape \(3,\), got shape \(2,\)"):
        hd.mujoco.SphereFingertips(0.03, [0.01, 0.01], k=3)
    with pytest.raises(hd.InputError, match="k: expected the number of fingers"):
        hd.mujoco.SphereFingertips(0.03, 0.01)
    with pytest.raises(hd.InputError, match="tangents: expected nonzero reference directions"):
        hd.mujoco.SphereFingertips(0.03, 0.01, k=1, tangents=[0.0, 0.0, 0.0])
    with pytest.raises(hd.InputError, match="radius: expected a positive ball radius"):
        hd.systems.planar_ball_scene(radius=0.0)
    scene = hd.systems.trifinger_ball_scene()
    fingers, theta = scene.hand.fingers, scene.theta0
    up = hd.mujoco.SphereFingertips(scene.tips.radius, 0.01, k=3, tangents=[1.0, 0.0, 0.0])  # finger 0 sits on +x
    with pytest.raises(hd.SingularConfigurationError, match="normal of contact 0 is parallel to its tangent"):
        up.frames(fingers, theta, scene.g_po0)
    _, c = scene.tips.centres(fingers, theta)
    with pytest.raises(hd.SingularConfigurationError, match="a fingertip centre is at the ball's centre"):
        scene.tips.frames(fingers, theta, hd.make_se3(np.eye(3), c[1]))
    planar = hd.systems.planar_box_scene()
    with pytest.raises(hd.InputError, match="tips: expected 2 planar fingertips for the controller's hand, got 3"):
        hd.run_grasp(planar.plant, planar.controller(**GAINS), _trajectory("planar", planar), 0.1, tips=scene.tips)
