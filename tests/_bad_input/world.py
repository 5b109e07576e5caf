"""Valid arguments for the registry: the ready systems of :mod:`handdyn.systems`, built once, on first use."""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

import handdyn as hd


class World:
    """Consistent valid arguments (a finger with its θ, a grasp with its θ and g_po, a constrained system with (q, q̇),
    a tendon finger, a MuJoCo plant), each built once."""

    # ------------------------------------------------------------------ lie
    @cached_property
    def g(self) -> np.ndarray:
        return hd.exp_twist(hd.revolute_twist([0.0, 0.6, 0.8], [0.1, 0.2, 0.3]), 0.7)

    @cached_property
    def g2(self) -> np.ndarray:
        c, s = np.cos(0.4), np.sin(0.4)
        return np.array([[c, -s, 0.1], [s, c, 0.2], [0.0, 0.0, 1.0]])

    xi = np.array([0.1, -0.2, 0.3, 0.4, 0.1, -0.3])
    R = property(lambda self: self.g[:3, :3].copy())

    # ------------------------------------------------------------------ chains
    @cached_property
    def finger(self) -> hd.Chain:
        return hd.allegro_hand()[0]

    @cached_property
    def fingers(self) -> hd.ChainSet:
        return hd.ChainSet(hd.allegro_hand()[:2])

    theta = np.array([0.1, 0.4, 0.3, 0.2])
    dtheta = np.array([0.2, -0.1, 0.3, 0.1])

    @cached_property
    def body(self) -> hd.RigidBody:
        return hd.RigidBody(0.3, np.diag([1e-3, 2e-3, 3e-3]))

    @cached_property
    def planar(self) -> hd.Chain:
        return hd.planar_chain([1.0, 0.8], [1.0, 0.5])

    # ------------------------------------------------------------------ constrained
    @cached_property
    def pendulum(self) -> Any:
        return hd.systems.planar_pendulum()

    q = np.array([np.sin(0.3), -np.cos(0.3)])
    dq = np.array([np.cos(0.3), np.sin(0.3)]) * 0.5

    @cached_property
    def reduced(self) -> Any:
        return hd.constrained.reduce_system(hd.systems.knife_edge(), [0, 2])

    # ------------------------------------------------------------------ grasp
    @cached_property
    def grasp(self) -> Any:
        return hd.systems.three_soft_finger_grasp()

    @cached_property
    def contacts(self) -> tuple[Any, ...]:
        return tuple(self.grasp.contacts)

    @cached_property
    def scara(self) -> Any:
        return hd.systems.scara_two_finger_grasp()

    # ------------------------------------------------------------------ hand
    @cached_property
    def tri(self) -> tuple[Any, np.ndarray]:
        return hd.systems.trifinger_grasp()

    @property
    def hand(self) -> Any:
        return self.tri[0]

    @property
    def th(self) -> np.ndarray:
        return np.array(hd.systems.TRIFINGER_THETA, dtype=float)

    @property
    def dth(self) -> np.ndarray:
        return np.zeros(self.hand.n)

    @property
    def g_po(self) -> np.ndarray:
        return self.tri[1].copy()

    @property
    def V0(self) -> np.ndarray:
        return np.zeros(6)

    @property
    def tau(self) -> np.ndarray:
        return np.zeros(self.hand.n)

    @cached_property
    def writer(self) -> Any:
        return hd.systems.planar_writer()

    @cached_property
    def allegro4(self) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, Any]:
        """The Allegro hand with four point contacts (J_h 12x16: redundant, manipulable): (hand, θ, g_po, w, v_N,
        coords) at rest."""
        th = np.array(hd.systems.ALLEGRO_GRASP_THETA, dtype=float)
        hand, g = hd.HandObjectSystem.from_fingertips(hd.allegro_hand(), th, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                                      model="point", mu=1.0)
        cs = hd.hand.grasp_coordinates(hand, th, g)
        w, v_N = hd.hand.redundant_coordinates(hand, th, g, np.zeros(16), np.zeros(6), coords=cs)
        return hand, th, g, w, v_N

    # ------------------------------------------------------------------ tendons
    @cached_property
    def tfinger(self) -> Any:
        return hd.systems.planar_tendon_finger()

    @cached_property
    def efinger(self) -> Any:
        return hd.systems.elastic_tendon_finger()

    # ------------------------------------------------------------------ control
    @cached_property
    def controller(self) -> Any:
        return hd.GraspController(self.hand, 10.0, 5.0)

    # ------------------------------------------------------------------ MuJoCo
    @cached_property
    def scene(self) -> Any:
        return hd.systems.planar_ball_scene()


WORLD = World()

