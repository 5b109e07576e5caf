"""MuJoCo validation of synthesized grasps (issue 14): a handful of grasps, short runs (the full rates are in
benchmarks/bench_synthesis.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import handdyn as hd
from handdyn import synthesis as sy
from handdyn.synthesis import _validate

REASONS = ("slip", "lost contact", "penetration", "unstable")


@pytest.fixture(scope="module")
def hand() -> sy.SynthesisHand:
    return sy.allegro()


@pytest.fixture(scope="module")
def grasps(hand: sy.SynthesisHand) -> sy.GraspSet:
    gs = sy.synthesize_grasps(hand, hd.shapes.Box([0.06, 0.06, 0.08]), 24, seed=0, mu=0.5, epsilon=False)
    assert len(gs) >= 4, gs.reason
    return gs[:4]


def test_instability_flag_is_mujocos() -> None:
    assert _validate._BADQACC == int(mujoco.mjtWarning.mjWARN_BADQACC)


def test_squeezed_grasps_hold_and_unsqueezed_ones_fall(hand: sy.SynthesisHand, grasps: sy.GraspSet) -> None:
    held = sy.validate_grasps(hand, grasps, duration=0.4)
    assert held.translation.shape == (4, 6) and len(held.reason) == 4
    assert held.success_rate >= 0.5, held.reason  # the benchmark measures ~85 % on boxes over 1 s
    for ok, why, T, R in zip(held.success, held.reason, held.translation, held.rotation):
        if ok:
            assert why == "" and np.all(T < 0.02) and np.all(R < np.radians(15))
        else:
            assert why.split(" (")[0] in REASONS
    # the same grasps with no squeeze: nothing but the posture PD holds the object, gravity pulls it out
    loose = sy.validate_grasps(hand, grasps, duration=0.4, squeeze=0.0, Kp=0.0)
    assert loose.success_rate < held.success_rate
    assert not np.any(loose.success)


def test_cylinder_geometry_reaches_mujoco(hand: sy.SynthesisHand) -> None:
    gs = sy.synthesize_grasps(hand, hd.shapes.Cylinder(0.03, 0.1), 16, seed=2, epsilon=False)
    assert len(gs) > 0, gs.reason
    body = _validate._object_body(gs.shape, 0.1)
    plant = _validate._plant(hand, gs.shape, body, gs.g_po[0], gs.theta[0], gs.mu, {})
    geom = plant.model.geom("object_geom")
    assert int(geom.type[0]) == int(mujoco.mjtGeom.mjGEOM_CYLINDER)
    assert np.allclose(geom.size[:2], [0.03, 0.05])
    # the fingertip spheres touch the cylinder where the synthesis put them: MuJoCo's distances are ~0
    plant.forward()
    d = plant.data
    dists = [d.contact[j].dist for j in range(d.ncon)]
    assert all(abs(x) < 1e-3 for x in dists)


def test_bad_input(hand: sy.SynthesisHand, grasps: sy.GraspSet) -> None:
    with pytest.raises(hd.InputError, match="hand: expected a SynthesisHand"):
        sy.validate_grasps(hd.allegro_hand(), grasps)  # type: ignore[arg-type]
    with pytest.raises(hd.InputError, match="mass: expected a mass > 0"):
        sy.validate_grasps(hand, grasps, mass=0.0)
    with pytest.raises(hd.InputError, match="joints"):
        sy.validate_grasps(sy.trifinger(), grasps)
