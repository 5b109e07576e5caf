r"""The packed data the kernels take: a chain set (:class:`ChainPack`, built once per chain and cached on it as
``Chain.packed`` / ``ChainSet.packed``) and a hand's object and contacts (:class:`GraspPack`, assembled per call
from the hand's fields, a handful of references), named tuples of NumPy arrays.

The hand kernels (:mod:`.hand`) take both packs as the *plain* tuples of their fields, ``tuple(pack)``: Numba's
dispatcher types a plain tuple of arrays in C but a named tuple through Python (about 1 µs a call). They name the
fields again with ``ChainPack(*chains)`` / ``GraspPack(*grasp)``, which costs nothing compiled (and accept the named
tuple itself too, as a second, slower-to-call specialisation). The chain kernels (:mod:`.kinematics`,
:mod:`.dynamics`), whose single-state calls take a few µs, take only the fields they need, as separate arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

#: Columns of a row of :attr:`ChainPack.rows`.
W = 20


class ChainPack(NamedTuple):
    r"""One or several open chains (the fingers of a hand) packed for the kernels; chain c owns the joints (rows)
    ``offsets[c]:offsets[c + 1]``. Built by :func:`chain_pack` / :func:`stack_packs`; every array read-only.

    Fields
    ------
    rows : ndarray, shape (N, 20), float64
        One row per joint i, in the base frame *s* at θ = 0: the joint twist ξ_i = (v, ω) (columns 0:6), the mass
        m_i of link i (6), its centre of mass p_i (7:10), its rotational inertia about the centre of mass in base
        axes (10:19, row-major) and the joint kind (19: 1 a revolute joint with a unit axis and zero pitch, 2 a
        prismatic one with a unit direction, 0 any other twist). A link that moves rigidly with
        e^{ξ1θ1}···e^{ξiθi} = (R, t) has its centre of mass at R p_i + t and rotational inertia R I_i Rᵀ, so its
        spatial inertia is 𝓜^s = [[m I, −ĥ], [ĥ, J]], h = m p (first moment), J = I_c + m(|p|² I − p pᵀ); composite
        inertias are sums of (m, h, J).
    offsets : ndarray, shape (k + 1,), int64
        Chain c has the joints offsets[c]:offsets[c + 1] (offsets[0] = 0, offsets[k] = N).
    g_st0 : ndarray, shape (k, 4, 4)
        Tool frame g_st(0) of each chain.
    link_frames : ndarray, shape (N, 4, 4)
        Link frames g_sl_i(0), rows of all chains.
    gravity : ndarray, shape (3,)
        Gravitational acceleration in *s*.
    damping : ndarray, shape (N,)
        Viscous joint damping b_i (the kernels of the hand add b_i θ̇_i to N_f; the chain kernels leave it out).
    """

    rows: np.ndarray
    offsets: np.ndarray
    g_st0: np.ndarray
    link_frames: np.ndarray
    gravity: np.ndarray
    damping: np.ndarray


class GraspPack(NamedTuple):
    r"""The object and the contacts of a hand–object system packed for the hand kernels (see
    :mod:`handdyn.hand`); contact i is made by finger i and owns the constraint rows
    ``row_offsets[i]:row_offsets[i + 1]``. With k contacts, m constraint rows and d object velocities (6, planar 3).
    The hand passes the plain tuple of these fields, in this order (``handdyn.hand``'s ``_grasp_pack``).

    Fields
    ------
    row_offsets : ndarray, shape (k + 1,), int64
        Contact i has the constraint rows row_offsets[i]:row_offsets[i + 1] (row_offsets[k] = m).
    comp : ndarray, shape (m,), int64
        The twist component (0..5, of (v, ω) in the contact frame) that constraint row r keeps.
    g_oc : ndarray, shape (k, 4, 4)
        Contact frames in the object frame, g_oc_i (planar ones lifted to SE(3)).
    g_tc : ndarray, shape (k, 4, 4)
        Contact frames in the fingertip frames, g_t_ic_i (the finger-side contact point is the origin of
        g_pt_i(θ) g_t_ic_i).
    G : ndarray, shape (d, m)
        The grasp map.
    mass : float
        Object mass.
    inertia : ndarray, shape (3, 3)
        Object rotational inertia about its centre of mass (the object frame's origin), object axes.
    planar : bool
        Planar system (object pose (3, 3), body twist (v_x, v_y, ω)).
    atol : float
        Distance within which the contact points of finger and object must agree.
    """

    row_offsets: np.ndarray
    comp: np.ndarray
    g_oc: np.ndarray
    g_tc: np.ndarray
    G: np.ndarray
    mass: float
    inertia: np.ndarray
    planar: bool
    atol: float


def _frozen(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """A read-only C-contiguous copy."""
    a = np.array(a, dtype=dtype, order="C")
    a.setflags(write=False)
    return a


def pack_rows(twists: np.ndarray, link_frames: np.ndarray, link_masses: np.ndarray, link_coms: np.ndarray,
              link_Ic: np.ndarray) -> np.ndarray:
    """The rows (n, W) of one chain (see :class:`ChainPack`): twists (n, 6), link frames g_sl(0) (n, 4, 4), masses
    (n,), centres of mass in the link frames (n, 3), rotational inertias about the centre of mass in link axes
    (n, 3, 3)."""
    n = twists.shape[0]
    out = np.zeros((n, W))
    out[:, 0:6] = twists
    out[:, 6] = link_masses
    R = link_frames[:, :3, :3]
    out[:, 7:10] = np.einsum("nij,nj->ni", R, link_coms) + link_frames[:, :3, 3]
    out[:, 10:19] = (R @ link_Ic @ np.swapaxes(R, 1, 2)).reshape(n, 9)
    w = np.linalg.norm(twists[:, 3:], axis=1)
    v = np.linalg.norm(twists[:, :3], axis=1)
    pitch = np.abs(np.einsum("ni,ni->n", twists[:, :3], twists[:, 3:]))
    out[:, 19] = np.where((np.abs(w - 1.0) < 1e-12) & (pitch < 1e-12), 1.0,
                          np.where((w == 0.0) & (np.abs(v - 1.0) < 1e-12), 2.0, 0.0))
    return out


def chain_pack(rows: np.ndarray, g_st0: np.ndarray, link_frames: np.ndarray, gravity: np.ndarray,
               damping: np.ndarray) -> ChainPack:
    """The pack of one chain: its rows (:func:`pack_rows`), tool frame (4, 4), link frames, gravity and damping."""
    n = rows.shape[0]
    return ChainPack(_frozen(rows), _frozen(np.array([0, n]), np.int64), _frozen(np.asarray(g_st0)[None]),
                     _frozen(link_frames), _frozen(gravity), _frozen(damping))


def stack_packs(packs: Sequence[ChainPack], gravity: np.ndarray) -> ChainPack:
    """The pack of several chains with a common base frame, in order, under one gravity vector."""
    counts = [p.rows.shape[0] for p in packs]
    offsets = np.concatenate([[0], np.cumsum(counts)])
    return ChainPack(_frozen(np.concatenate([p.rows for p in packs])), _frozen(offsets, np.int64),
                     _frozen(np.concatenate([p.g_st0 for p in packs])),
                     _frozen(np.concatenate([p.link_frames for p in packs])), _frozen(gravity),
                     _frozen(np.concatenate([p.damping for p in packs])))

