"""The Allegro hand on MuJoCo with every contact model, and runs that never fail silently (issue 11, items 2 and 4).

Scenes: ``hd.systems.allegro_ball_scene`` (a 4 cm, 100 g ball at the contacts the fingertips of
``ALLEGRO_GRASP_THETA`` point at) and ``hd.systems.allegro_box_scene`` (a 100 g box between the fingers and the thumb,
turned 20° about x), soft fingers (MuJoCo condim 4 with torsional friction γ = 1 cm, the model's γ) or point contacts
(condim 3). The controller is method 1 (Kp = 400, Kv = 40, margin 0.3, 1 N squeeze: without a squeeze the
minimum-norm forces leave the upper fingers unloaded and they lift off during settling).

MuJoCo's forces are checked against the MLS cones, torsion included for soft fingers, and against MuJoCo's own
elliptic condim-4 cone f_n² ≥ (‖f_t‖/μ)² + (f_4/γ)², which lies inside the MLS soft-finger cone (a product of a disc
and an interval): both hold for every logged force.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import handdyn as hd

GAINS = dict(Kp=400.0, Kv=40.0, margin=0.3, squeeze=1.0)
FOUR = ("index", "middle", "ring", "thumb")
THREE = ("index", "middle", "thumb")


def _scene(obj: str, fingers: tuple[str, ...], contact: str) -> hd.systems.GraspScene:
    make = hd.systems.allegro_ball_scene if obj == "ball" else hd.systems.allegro_box_scene
    return make(fingers=fingers, contact=contact)


@functools.cache
def _hold(obj: str, fingers: tuple[str, ...], contact: str) -> hd.mujoco.GraspRun:
    """0.1 s of settling and 0.2 s holding the start pose."""
    scene = _scene(obj, fingers, contact)
    ctrl = scene.controller(**GAINS)
    traj = hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.0])
    return hd.run_grasp(scene.plant, ctrl, traj, 0.2, tips=scene.tips, settle=0.1)


SQUARE = [("ball", FOUR), ("box", FOUR), ("ball", THREE), ("box", THREE)]


@pytest.mark.parametrize(("obj", "fingers"), SQUARE)
def test_scenes_are_consistent_grasps(obj: str, fingers: tuple[str, ...]) -> None:
    """Soft fingers make J_h square (16 × 16, 12 × 12) and well conditioned (< 1e3); point contacts make the hand
    redundant (12 × 16, 9 × 12); both are force-closure. The fingertip spheres touch the object: MuJoCo reports one
    contact per finger at the initial state, sunk by the scenes' 1e-5 m (1e-9: MuJoCo's collision distance)."""
    for contact, rows in (("soft", 4), ("point", 3)):
        scene = _scene(obj, fingers, contact)
        k = len(fingers)
        assert (scene.hand.m, scene.hand.n) == (rows * k, 4 * k)
        assert hd.grasp.force_closure(scene.hand.contacts).is_force_closure
        if contact == "soft":
            assert hd.hand.hand_jacobian_condition(scene.hand, scene.theta0, scene.g_po0).cond < 1e3
        c = scene.plant.finger_contacts()
        assert np.all(c.active) and np.all(c.n_contacts == 1)
        np.testing.assert_allclose(c.gap, -1e-5, atol=1e-9)
        assert scene.plant.model.geom_condim[scene.plant.tip_geoms].tolist() == [4 if contact == "soft" else 3] * k


@pytest.mark.parametrize(("obj", "fingers"), SQUARE)
def test_soft_fingers_hold_with_forces_in_their_cones(obj: str, fingers: tuple[str, ...]) -> None:
    """Soft fingers run through run_grasp (they crashed: the force log assumed 3 components) and hold the object
    still: no event, position error < 0.5 mm, slip < 1 mm; MuJoCo's forces have 4 components per contact, a real
    torsion (> 1e-4 N m at some contact), and every one is inside its MLS cone with torsion (margin ≥ 0) and inside
    MuJoCo's elliptic cone (1e-9 N: the solver tolerance)."""
    run = _hold(obj, fingers, "soft")
    assert run.held and not run.events, run.events[:3]
    assert run.position_error.max() < 0.5e-3 and np.all(run.max_slip < 1e-3)
    k = len(fingers)
    f = run.f_mujoco.reshape(-1, k, 4)
    assert np.abs(f[..., 3]).max() > 1e-4
    assert run.margin_mujoco.min() >= 0.0, run.margin_mujoco.min()
    mu, gamma = 1.0, 0.01
    ellipse = f[..., 2] ** 2 - (np.hypot(f[..., 0], f[..., 1]) / mu) ** 2 - (f[..., 3] / gamma) ** 2
    assert ellipse.min() > -1e-9, ellipse.min()
    assert run.min_margin > 0.25  # the controller's margin 0.3, less MuJoCo's soft-contact drift
    np.testing.assert_allclose(run.f_predicted, run.f_mujoco, atol=0.05)  # the model predicts MuJoCo's forces


# ------------------------------------------------------------------------------------------ moving the object
#: The issue's motion, 1 cm and 10° over 1 s, per object in a direction in which the rolling fingertips of both
#: grasps stay far from a singular J_h (cond J_h ≤ 400 all along, see
#: test_the_rolling_kinematics_decide_which_motions_are_feasible) and, but for one joint (below), inside the URDF's
#: joint limits: the ball 1 cm along palm −y while turning −10° about palm x, the box 1 cm along +y while turning
#: −10° about y.
MOVE = {"ball": dict(displacement=[0.0, -0.01, 0.0], angle=np.radians(-10.0), axis=[1.0, 0.0, 0.0]),
        "box": dict(displacement=[0.0, 0.01, 0.0], angle=np.radians(-10.0), axis=[0.0, 1.0, 0.0])}
MOVES = [("ball", FOUR, "soft"), ("box", FOUR, "soft"), ("ball", THREE, "point"), ("box", THREE, "point")]


@functools.cache
def _move(obj: str, fingers: tuple[str, ...], contact: str) -> tuple[hd.systems.GraspScene, hd.mujoco.GraspRun]:
    """0.2 s of settling, the 1 s motion, 0.2 s holding its end."""
    scene = _scene(obj, fingers, contact)
    m = MOVE[obj]
    traj = hd.object_trajectory(scene.g_po0, 1.0, m["displacement"], m["angle"], m["axis"])
    run = hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 1.2, tips=scene.tips, settle=0.2)
    return scene, run


def _rolling_condition(scene: hd.systems.GraspScene, displacement: list[float], angle: float, axis: list[float],
                       stop: float = 1e4, dt: float = 2e-3, until: float = 1.0) -> float:
    """The largest cond J_h along the ideal rolling kinematics of a 1 s motion (no MuJoCo): the object follows the
    trajectory exactly, the fingers θ̇ = J_h⁺GᵀV^b_d (minimum norm for a redundant hand) with the contact frames
    re-estimated from the fingertip geometry at every step, as run_grasp's estimator does. Stops past ``stop``."""
    ctrl = scene.controller(**GAINS, allow_singular=True)
    traj = hd.object_trajectory(scene.g_po0, 1.0, displacement, angle, axis)
    t = np.arange(0.0, until + dt / 2, dt)
    g_d, V_d, _ = traj(t)
    theta, worst = scene.theta0.copy(), 0.0
    for g, V in zip(g_d, V_d):
        g_oc, g_tc, _ = scene.tips.frames(scene.hand.fingers, theta, g)
        ctrl.update_contacts(np.asarray(g_oc), g_tc, check=False)
        J = hd.hand.hand_jacobian(ctrl.hand, theta, g, contacts=ctrl.grasp)
        worst = max(worst, float(np.linalg.cond(J)))
        if worst > stop:
            break
        theta = theta + dt * np.linalg.pinv(J) @ (ctrl.grasp.G.T @ V)
    return worst


def test_the_rolling_kinematics_decide_which_motions_are_feasible() -> None:
    """Why 1 cm up and 10° about x fails on MuJoCo (the strict xfail below) while the motion of MOVE holds: the
    fingertip spheres roll on the object, and the Allegro hand's 4-joint fingers cannot choose how (a soft finger's
    4 × 4 block of J_h fixes θ̇ entirely, rolling included). Along the ideal rolling kinematics alone, without
    MuJoCo, the soft 4-finger ball grasp's J_h passes cond 1e4 during 1 cm up / 10° about x (the thumb's contact
    rolls ~7 mm over its 12 mm tip in 0.3 s; MuJoCo's failed run drifts exactly as these kinematics, 0.115 rad of
    thumb at 0.2 s in both: not creep), while along MOVE it stays below 500 for all four grasps."""
    scene = _scene("ball", FOUR, "soft")
    assert _rolling_condition(scene, [0.0, 0.0, 0.01], np.radians(10.0), [1.0, 0.0, 0.0]) > 1e4
    # Three point contacts (J_h 9 × 12, minimum-norm θ̇): cond 14 at the start, 27 at 0.3 s, then a sharp peak at
    # ~0.35 s where the thumb passes through a singular posture (its second joint through 0, its 3 × 4 block's
    # smallest singular value ~4e-5): > 1e3 with 0.5 ms steps (5e3; 9e3 with 0.1 ms steps; coarser steps jump over
    # the narrow peak, 2 ms steps see only ~150).
    point = _scene("ball", THREE, "point")
    assert _rolling_condition(point, [0.0, 0.0, 0.01], np.radians(10.0), [1.0, 0.0, 0.0], dt=5e-4, until=0.4) > 1e3
    for obj, fingers, contact in MOVES:
        m = MOVE[obj]
        c = _rolling_condition(_scene(obj, fingers, contact), m["displacement"], m["angle"], m["axis"])
        assert c < 500, (obj, contact, c)


@pytest.mark.slow
@pytest.mark.parametrize(("obj", "fingers", "contact"), MOVES)
def test_the_allegro_hand_moves_the_object(obj: str, fingers: tuple[str, ...], contact: str) -> None:
    """The issue's target, for four soft fingers (square J_h 16 × 16, the square law) and three point-contact
    fingers (J_h 9 × 12, the redundant law with its null-space posture task), on the ball and on the box: the
    object moves 1 cm and 10° over 1 s (MOVE) with RMS position error < 0.5 mm, orientation < 0.5°, slip < 1 mm
    at every contact, every MuJoCo contact force inside its cone (margin ≥ 0, torsion included for soft fingers;
    MuJoCo's elliptic cone to 1e-9 N, its solver tolerance), no event (no lost contact), not dropped; and it
    really moved: the final pose is 1 cm and 10° from the start (to 0.5 mm and 0.5°)."""
    scene, run = _move(obj, fingers, contact)
    k = len(fingers)
    assert (scene.hand.m < scene.hand.n) == (contact == "point")
    assert run.held and not run.events, run.events[:3]
    assert run.rms_position < 0.5e-3 and np.degrees(run.rms_orientation) < 0.5
    assert np.all(run.max_slip < 1e-3), run.max_slip
    assert run.min_margin >= 0.0, run.min_margin
    if contact == "soft":
        f = run.f_mujoco.reshape(-1, k, 4)
        ellipse = f[..., 2] ** 2 - np.hypot(f[..., 0], f[..., 1]) ** 2 - (f[..., 3] / 0.01) ** 2  # μ = 1, γ = 1 cm
        assert ellipse.min() > -1e-9, ellipse.min()
    g0, g1 = scene.g_po0, run.g_po[-1]
    assert np.linalg.norm(g1[:3, 3] - g0[:3, 3]) == pytest.approx(0.01, abs=0.5e-3)
    turn = np.degrees(np.arccos(np.clip(0.5 * (np.trace(g0[:3, :3].T @ g1[:3, :3]) - 1.0), -1.0, 1.0)))
    assert turn == pytest.approx(10.0, abs=0.5)
    # The plant has no joint limits; the URDF's (hd.synthesis.allegro()) hold along the run, except for the soft
    # 4-finger ball grasp, whose middle finger's distal joint goes 0.11 rad below its limit (-0.227 rad): no
    # motion that a sweep of 36 found well conditioned for that grasp keeps every joint inside (this one is the best).
    limits = hd.synthesis.allegro()
    idx = np.concatenate([np.arange(4 * i, 4 * i + 4) for i in map(hd.chains.ALLEGRO_FINGERS.index, fingers)])
    excess = float(np.maximum(limits.lower[idx] - run.theta, run.theta - limits.upper[idx]).max())
    assert excess < (0.12 if (obj, contact) == ("ball", "soft") else 0.0), excess


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="1 cm up and 10° about x: the fingertips' rolling kinematics (not MuJoCo's "
                   "creep) drive the soft 4-finger ball grasp through a singular J_h (cond 400 -> 1e3 at 0.2 s, "
                   "> 1e4 by 0.3 s; test_the_rolling_kinematics_decide_which_motions_are_feasible) and the "
                   "contacts are lost at 0.22 s; a 4-joint finger cannot choose how its tip rolls")
def test_four_soft_fingers_move_the_ball_up() -> None:
    """1 cm up and 10° about x over 1 s, RMS position < 0.5 mm, orientation < 0.5°, held."""
    scene = _scene("ball", FOUR, "soft")
    ctrl = scene.controller(**GAINS)
    traj = hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.01], np.radians(10), [1.0, 0.0, 0.0])
    run = hd.run_grasp(scene.plant, ctrl, traj, 1.2, tips=scene.tips, settle=0.2)
    assert run.held and run.rms_position < 0.5e-3 and np.degrees(run.rms_orientation) < 0.5


@functools.cache
def _point_ball_up() -> hd.mujoco.GraspRun:
    """Three point-contact fingers, the ball 1 cm up while turning 10° about x (0.2 s settling, 1.2 s asked)."""
    scene = _scene("ball", THREE, "point")
    traj = hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.01], np.radians(10), [1.0, 0.0, 0.0])
    return hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 1.2, tips=scene.tips, settle=0.2)


@pytest.mark.slow
def test_three_point_contacts_lose_the_ball_up_at_the_thumbs_singular_posture() -> None:
    """Why three point-contact fingers (the redundant law) lose the ball 0.34 s into 1 cm up / 10° about x, although
    cond J_h is only 27 at 0.3 s: the minimum-norm rolling kinematics drive the thumb into a singular posture at
    ~0.35 s (test_the_rolling_kinematics_decide_which_motions_are_feasible: cond > 1e3, the thumb's block), and cond
    J_h rises like 1/(t_s − t) in the last 50 ms, so that the joint rates θ̇ = J_h⁺GᵀV^b blow up (the thumb at
    > 4 rad/s while the ball moves at < 2 cm/s) and the thumb's contact is lost first, just before the peak.
    Not friction, torque or a collision: until 0.335 s every MuJoCo force is inside its cone with margin > 0.25
    (the controller's 0.3), the torques stay below 0.25 N m, the tracking error below 0.05 mm, and only the
    fingertip spheres collide with the ball (the links' capsules have contype = conaffinity = 0). The null-space
    posture task cannot steer clear: one internal motion per finger (the tip pivoting about its contact), and a
    manipulability gain of 20 or 100 (default 1) still loses the ball at 0.35-0.37 s."""
    run = _point_ball_up()
    assert run.failed and run.failure is not None and 0.33 < run.failure.time < 0.37, run.failure
    lost = [e for e in run.events if e.kind == "lost contact"]
    assert lost and lost[0].message.startswith("finger 2 ") and 0.33 < lost[0].time < 0.345  # the thumb first
    ok = run.t < 0.335
    assert np.all(run.active[ok]) and np.nanmin(run.margin_mujoco[ok]) > 0.25
    assert np.abs(run.tau[ok]).max() < 0.25 and run.position_error[ok].max() < 0.05e-3
    cond = run.cond[ok & np.isfinite(run.cond)]
    assert cond[0] < 15 and cond.max() > 40  # 14 at the start, past 40 by 0.33 s (60 at 0.336, 86 at 0.34)
    assert np.abs(run.dtheta[ok, 8:]).max() > 4.0 and np.linalg.norm(run.Vb_po[ok, :3], axis=1).max() < 0.02
    scene = _scene("ball", THREE, "point")
    geoms = scene.plant.model.geom_contype > 0
    assert sorted(np.flatnonzero(geoms).tolist()) == sorted(scene.plant.tip_geoms.tolist() + [scene.plant.object_geom])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="1 cm up and 10° about x: the minimum-norm rolling kinematics of the 3 "
                   "point-contact ball grasp drive the thumb through a singular posture at ~0.35 s (cond J_h 27 at "
                   "0.3 s, > 1e3 at the peak); the thumb's contact is lost at 0.34 s "
                   "(test_three_point_contacts_lose_the_ball_up_at_the_thumbs_singular_posture)")
def test_three_point_contacts_move_the_ball_up() -> None:
    """1 cm up and 10° about x over 1 s with the redundant law, RMS position < 0.5 mm, orientation < 0.5°, held."""
    run = _point_ball_up()
    assert run.held and run.rms_position < 0.5e-3 and np.degrees(run.rms_orientation) < 0.5


# ------------------------------------------------------------------------------------------ failing loudly
def test_a_singular_grasp_fails_at_once_naming_the_finger() -> None:
    """Soft fingers on an untilted box: an Allegro finger cannot turn about a vertical normal and move sideways
    at once (its 4 × 4 block of J_h is singular, cond ~ 1e17): the run fails at the first tick as singular, naming
    the finger, with the last good state, and no NaN summary is reported as held."""
    scene = hd.systems.allegro_box_scene(fingers=FOUR, contact="soft", tilt_deg=0.0)
    ctrl = scene.controller(**GAINS)
    run = hd.run_grasp(scene.plant, ctrl, hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.0]), 0.1,
                       tips=scene.tips, settle=0.05)
    assert run.failed and not run.held and run.t.size == 0
    assert run.failure is not None and run.failure.time == pytest.approx(-0.05)
    assert "singular: cond J_h" in run.failure.message and "finger" in run.failure.message
    assert "near a singular posture" in run.failure.message
    s = run.summary()
    assert s["failed"] and not s["held"] and s["failure_reason"] == run.failure.message
    np.testing.assert_allclose(s["last_good_state"]["theta"], scene.theta0, atol=1e-12)
    assert np.isnan(s["rms_position"])


def test_ill_conditioning_is_reported_before_the_failure() -> None:
    """With the warning level below the grasp's cond J_h (~400) an "ill-conditioned" event is logged once and the
    run goes on; with the limit below it the run fails as singular."""
    scene = _scene("ball", THREE, "soft")
    traj = hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.0])
    run = hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 0.05, tips=scene.tips, settle=0.02,
                       cond_warning=100.0, cond_limit=1e6)
    assert run.held and [e.kind for e in run.events] == ["ill-conditioned"]
    assert run.summary()["max_cond"] == pytest.approx(381, rel=0.05)
    scene.reset()
    run = hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 0.05, tips=scene.tips, settle=0.02,
                       cond_warning=100.0, cond_limit=200.0)
    assert run.failed and run.failure is not None and "> 200" in run.failure.message
    with pytest.raises(hd.InputError, match="cond_warning, cond_limit: expected 1 <= cond_warning <= cond_limit"):
        hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 0.05, tips=scene.tips, cond_warning=10.0,
                     cond_limit=5.0)


def test_an_exploding_plant_is_failed_and_dropped() -> None:
    """A torque bias of 1e6 N m blows MuJoCo up: the run ends as failed (unstable or non-finite state) and counts as
    dropped, with the last good state finite."""
    scene = _scene("ball", THREE, "soft")
    traj = hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.0])
    run = hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 0.1, tips=scene.tips, settle=0.0,
                       torque_bias=lambda t, th, g: np.full(12, 1e6 if t > 0.02 else 0.0))
    assert run.failed and run.dropped and not run.held
    assert run.failure is not None and run.failure.state is not None
    assert run.failure.message.split(":")[0] in ("unstable", "non-finite", "lost contact")
    assert np.all(np.isfinite(run.failure.state["theta"]))


def test_controller_errors_end_the_run_with_their_reason() -> None:
    """A handdyn error raised by the controller ends the run as failed with its message, not an exception."""
    scene = _scene("ball", THREE, "soft")

    class Broken(hd.GraspController):
        def torques(self, *args: object, **kw: object) -> np.ndarray:
            if self._tick >= 5:
                raise hd.InfeasibleError("no contact forces for this wrench")
            return super().torques(*args, **kw)  # type: ignore[arg-type]

    ctrl = Broken(scene.hand, **GAINS)  # type: ignore[arg-type]
    run = hd.run_grasp(scene.plant, ctrl, hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.0]), 0.1,
                       tips=scene.tips, settle=0.0)
    assert run.failed and not run.dropped and run.t.size == 5
    assert run.failure is not None and "InfeasibleError: no contact forces for this wrench" in run.failure.message


def test_bad_scene_input() -> None:
    with pytest.raises(hd.InputError, match="fingers: expected distinct names among"):
        hd.systems.allegro_ball_scene(fingers=("index", "pinky"))
    with pytest.raises(hd.InputError, match="contact: expected 'point' \\(condim 3\\) or 'soft' \\(condim 4\\)"):
        hd.systems.allegro_ball_scene(contact="rigid")
    with pytest.raises(hd.InputError, match="gamma: soft fingers need a torsional friction coefficient > 0"):
        hd.systems.allegro_box_scene(gamma=0.0)
    for bad in (-0.01, float("nan"), float("inf")):  # point contacts ignore γ but still refuse a bad one
        for make in (hd.systems.allegro_ball_scene, hd.systems.allegro_box_scene, hd.systems.trifinger_box_scene,
                     hd.systems.trifinger_ball_scene):
            with pytest.raises(hd.InputError, match="gamma: expected a torsional friction coefficient >= 0"):
                make(contact="point", gamma=bad)


def test_scene_file_with_soft_fingers_on_mujoco() -> None:
    """The built-in scene allegro-ball-mujoco.toml (soft fingers, plant = "mujoco"): the scene layer builds MuJoCo's
    condim-4 contacts with the contacts' γ as torsional friction, and ``simulate_scene`` holds the ball with no
    event and MuJoCo's forces inside their cones (margin > 0.25: the controller's 0.3 less the soft contacts')."""
    from handdyn import scene as S

    sc = S.load_scene(S.builtin_scenes()["allegro-ball-mujoco"])
    assert {c.model for c in sc.contacts} == {"soft"}
    r = S.simulate_scene(sc, duration=0.1)
    assert not r.events and not r.summary["dropped"], r.events[:3]
    assert r.summary["min_cone_margin"] > 0.25 and r.summary["max_position_error"] < 0.5e-3


@pytest.mark.parametrize("make", [hd.systems.trifinger_box_scene, hd.systems.trifinger_ball_scene])
def test_trifinger_soft_fingers_are_controlled_as_point_contacts(make: object) -> None:
    """TriFinger with soft fingers: a soft-finger J_h is 12 × 9 (a 3-joint finger with a point tip cannot command a
    torsion) and the controller refuses it; the scene's model keeps point contacts (9 × 9) while MuJoCo applies
    condim 4, and run_grasp holds the object with MuJoCo's torsion inside γ f_n (the cone margins include it:
    margin > 0.25, the controller's 0.3 less the soft contacts' drift)."""
    scene = make(contact="soft")  # type: ignore[operator]
    assert (scene.hand.m, scene.hand.n) == (9, 9) and {c.model for c in scene.hand.contacts} == {"point"}
    assert scene.plant.model.geom_condim[scene.plant.tip_geoms].tolist() == [4, 4, 4]
    soft = scene.hand.with_contacts([hd.Contact(c.g_oc, "soft", c.mu, 0.01) for c in scene.hand.contacts],
                                    g_tc=scene.hand.g_tc)
    with pytest.raises(hd.SingularConfigurationError, match="J_h is 12x9: more contact constraints than joints"):
        hd.GraspController(soft, **GAINS)
    with pytest.raises(hd.InputError, match="a point-contact scene has no torsional friction"):
        hd.systems.trifinger_box_scene().controller(**GAINS, model="soft")
    traj = hd.object_trajectory(scene.g_po0, 1.0, [0.0, 0.0, 0.0])
    run = hd.run_grasp(scene.plant, scene.controller(**GAINS), traj, 0.2, tips=scene.tips, settle=0.1)
    assert run.held and not run.events, run.events[:3]
    assert run.rms_position < 0.05e-3 and np.all(run.max_slip < 1e-3)
    assert run.min_margin > 0.25
    c = scene.plant.finger_contacts()
    assert np.all(np.abs(c.torsion) > 1e-7)  # a torsion the model does not command (condim 3: exactly 0; a hold
    # turns nothing, so it is small, ~1e-5 N m)
    assert np.all(np.abs(c.torsion) <= 0.01 * c.force_c[:, 2] + 1e-9)
