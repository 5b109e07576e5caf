r"""MJCF from POE chains: :func:`mjcf_chain` writes the body tree of a :class:`~handdyn.Chain`, :func:`mjcf_hand` a
whole hand (chains under one palm body, a free or planar object, contact geoms and optional contact-as-constraint
equalities). Text only: nothing here imports MuJoCo.

Conventions verified by the tests (``tests/mujoco/test_mujoco_bridge.py``)
--------------------------------------------------------------------------
*Chains.* Link *i* is a body at :math:`g_{l_{i-1}l_i}(0) = g_{sl_{i-1}}(0)^{-1}g_{sl_i}(0)` in its parent (the palm
for i = 1), with its joint axis from :math:`\mathrm{Ad}^{-1}_{g_{sl_i}(0)}\xi_i`. MuJoCo then places the body at
:math:`g_{sl_{i-1}}(\theta)\,g_{l_{i-1}l_i}(0)\,e^{\hat\xi^{l}_i\theta_i}`, which equals MLS (4.14)
:math:`e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_i\theta_i}g_{sl_i}(0)`. MuJoCo's ``qpos``/``qvel`` of the finger
joints are θ and θ̇ in handdyn's stacked order (index maps ``finger_qpos``, ``finger_dof``); ``mj_fullM`` is M(θ)
and ``qfrc_bias`` is C(θ, θ̇)θ̇ + N(θ) (gravity; damping is in ``qfrc_passive``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_se3
from ..chains import Chain, ChainSet, RigidBody, rigid_body_parameters
from ..errors import InputError, ShapeError
from ..lie import adjoint, inv_se3
from ._conventions import _planar_coordinates, _planar_pose, rotation_to_quat

__all__ = ["mjcf_chain", "mjcf_hand"]

_AXIS_TOL = 1e-9  # a twist is taken as revolute/prismatic with a unit axis when it is so to this tolerance


def _f(x: ArrayLike) -> str:
    """Numbers as MJCF text with full round-trip precision."""
    return " ".join(repr(float(v)) for v in np.ravel(x))


def _posquat(g: FloatArray) -> str:
    return f'pos="{_f(g[:3, 3])}" quat="{_f(rotation_to_quat(g[:3, :3]))}"'


def _solattrs(solref: ArrayLike | None, solimp: ArrayLike | None, what: str) -> str:
    out = ""
    if solref is not None:
        r = as_array(solref, f"{what}solref", (2,), batch=False)
        check_finite(r, f"{what}solref")
        out += f' solref="{_f(r)}"'
    if solimp is not None:
        s = np.asarray(solimp, dtype=float).ravel()
        if s.size not in (3, 5) or not np.all(np.isfinite(s)):
            raise ShapeError(f"{what}solimp: expected 3 or 5 finite numbers (d0, dwidth, width[, mid, power]), got {s}")
        if not (0 < s[0] < 1 and 0 < s[1] < 1):
            raise InputError(f"{what}solimp: the impedances d0, dwidth must lie in (0, 1), got {s[:2]}")
        out += f' solimp="{_f(s)}"'
    return out


def _joint_axis(chain: Chain, i: int, g_sl0: FloatArray) -> tuple[str, FloatArray, FloatArray]:
    """Type, axis and position (in the link frame) of joint i; raises for twists MuJoCo cannot represent."""
    xi = adjoint(inv_se3(g_sl0)) @ chain.twists[i]
    v, w = xi[:3], xi[3:]
    nw = float(np.linalg.norm(w))
    if nw > _AXIS_TOL:
        if abs(nw - 1.0) > _AXIS_TOL:
            raise InputError(
                f"chain {chain.name!r}: twists[{i}] has |omega| = {nw:.6g}; a MuJoCo hinge turns by its joint angle, "
                "so the twist must have a unit axis (scale theta instead)"
            )
        pitch = float(w @ v)
        if abs(pitch) > _AXIS_TOL * max(1.0, float(np.linalg.norm(v))):
            raise InputError(
                f"chain {chain.name!r}: twists[{i}] is helical (pitch {pitch:.6g}); MuJoCo joints are revolute or "
                "prismatic only"
            )
        return "hinge", w, np.cross(w, v)  # the point of the axis nearest the link origin
    nv = float(np.linalg.norm(v))
    if abs(nv - 1.0) > _AXIS_TOL:
        raise InputError(f"chain {chain.name!r}: twists[{i}] is prismatic with |v| = {nv:.6g}; expected a unit axis")
    return "slide", v, np.zeros(3)


def _chain_options(chain: Chain, damping: ArrayLike | None, armature: float, friction: ArrayLike,
                   condim: int) -> tuple[FloatArray, FloatArray]:
    """The checked joint damping (n,) (default the chain's own) and contact friction (3,) of :func:`mjcf_chain`."""
    damp = chain.damping if damping is None else as_array(damping, "damping", (chain.n,), batch=False)
    if np.any(damp < 0) or not np.all(np.isfinite(damp)):
        raise InputError(f"damping: expected finite values >= 0, got {damp}")
    if not np.isfinite(armature) or armature < 0:
        raise InputError(f"armature: expected a number >= 0, got {armature!r}")
    fr = as_array(friction, "friction", (3,), batch=False)
    if np.any(fr < 0) or not np.all(np.isfinite(fr)):
        raise InputError(f"friction: expected 3 finite values >= 0 (sliding, torsional, rolling), got {fr}")
    if condim not in (1, 3, 4, 6):
        raise InputError(f"condim: expected 1, 3, 4 or 6, got {condim!r}")
    return damp, fr


def _link_end(chain: Chain, i: int) -> FloatArray:
    """Where link i's capsule ends, in its frame: on the next joint's axis (its origin for a slide), or the tool."""
    g_sl0 = chain.link_frames[i]
    if i + 1 < chain.n:
        k2, _, p2 = _joint_axis(chain, i + 1, chain.link_frames[i + 1])
        nxt = inv_se3(g_sl0) @ chain.link_frames[i + 1]
        return nxt[:3, :3] @ (p2 if k2 == "hinge" else np.zeros(3)) + nxt[:3, 3]
    return (inv_se3(g_sl0) @ chain.g_st0)[:3, 3]


def _link_lines(chain: Chain, i: int, prefix: str, parent: FloatArray, damping: float, armature: float,
                link_radius: float | None, rgba: str) -> list[str]:
    """The opening ``<body>`` of link i (in its parent's frame ``parent`` = g_sl_{i-1}(0)) with its joint, inertial
    and optional capsule."""
    g_sl0 = chain.link_frames[i]
    kind, axis, pos = _joint_axis(chain, i, g_sl0)
    m, com, I_c = rigid_body_parameters(chain.link_inertias[i], f"link_inertias[{i}]")
    if m <= 0 or float(np.linalg.eigvalsh(I_c).min()) <= 0:
        raise InputError(
            f"chain {chain.name!r}: link {i + 1} has mass {m:g} and inertia eigenvalues "
            f"{np.linalg.eigvalsh(I_c)}; MuJoCo needs a positive mass and inertia on every moving body"
        )
    ind = "  " * i
    full = (I_c[0, 0], I_c[1, 1], I_c[2, 2], I_c[0, 1], I_c[0, 2], I_c[1, 2])
    lines = [
        f'{ind}<body name="{prefix}link{i + 1}" {_posquat(inv_se3(parent) @ g_sl0)}>',
        f'{ind}  <joint name="{prefix}j{i}" type="{kind}" axis="{_f(axis)}" pos="{_f(pos)}" '
        f'damping="{_f(damping)}" armature="{_f(armature)}" limited="false"/>',
        f'{ind}  <inertial pos="{_f(com)}" mass="{_f(m)}" fullinertia="{_f(full)}"/>',
    ]
    if link_radius is not None:
        start = pos if kind == "hinge" else np.zeros(3)
        end = _link_end(chain, i)
        if float(np.linalg.norm(end - start)) > 1e-9:
            lines.append(
                f'{ind}  <geom name="{prefix}capsule{i + 1}" type="capsule" size="{_f(link_radius)}" '
                f'fromto="{_f(np.concatenate([start, end]))}" contype="0" conaffinity="0" group="1" '
                f'rgba="{rgba}"/>'
            )
    return lines


def _contact_site(prefix: str, ind: str, g_lt: FloatArray, g_tc: ArrayLike) -> str:
    """The finger-side contact site at g_lt g_tc in the last link's frame."""
    tc = as_array(g_tc, "g_tc", (4, 4), batch=False)
    check_se3(tc, "g_tc")
    return f'{ind}<site name="{prefix}contact" {_posquat(g_lt @ tc)} size="0.002"/>'


def _tip_sphere(prefix: str, ind: str, g_lt: FloatArray, tip_radius: float, tip_offset: ArrayLike | None,
                contact_attrs: str) -> str:
    """The fingertip collision sphere at the tool frame (plus ``tip_offset`` in it), in the last link's frame."""
    if not np.isfinite(tip_radius) or tip_radius <= 0:
        raise InputError(f"tip_radius: expected a positive number, got {tip_radius!r}")
    off = np.zeros(3) if tip_offset is None else as_array(tip_offset, "tip_offset", (3,), batch=False)
    centre = g_lt[:3, :3] @ off + g_lt[:3, 3]
    return (f'{ind}<geom name="{prefix}tip" type="sphere" size="{_f(tip_radius)}" pos="{_f(centre)}" '
            f'{contact_attrs} rgba="0.9 0.5 0.3 1"/>')


def mjcf_chain(
    chain: Chain,
    prefix: str,
    *,
    g_tc: ArrayLike | None = None,
    tip_radius: float | None = None,
    tip_offset: ArrayLike | None = None,
    link_radius: float | None = None,
    friction: ArrayLike = (1.0, 0.005, 0.0001),
    condim: int = 3,
    solref: ArrayLike | None = None,
    solimp: ArrayLike | None = None,
    damping: ArrayLike | None = None,
    armature: float = 0.0,
    contype: int = 1,
    conaffinity: int = 2,
    rgba: str = "0.7 0.7 0.75 1",
) -> str:
    r"""The MJCF body tree of an open chain, to be placed inside a body whose frame is the chain's base frame.

    Link *i* becomes the body ``{prefix}link{i+1}`` at :math:`g_{sl_{i-1}}(0)^{-1}g_{sl_i}(0)` in its parent, with
    a hinge (revolute twist, ‖ω‖ = 1, zero pitch) or slide (prismatic twist, ‖v‖ = 1) joint ``{prefix}j{i}`` whose
    axis and position are those of :math:`\mathrm{Ad}^{-1}_{g_{sl_i}(0)}\xi_i`, and an ``inertial`` with the link's
    mass, centre of mass and full inertia about it (:func:`handdyn.rigid_body_parameters`). The last link carries
    the site ``{prefix}tool`` at the tool frame :math:`g_{sl_n}(0)^{-1}g_{st}(0)` and, with ``g_tc``, the site
    ``{prefix}contact`` at the contact frame :math:`g_{st}(0)\,g_{tc}` of the finger side.

    Parameters
    ----------
    chain : Chain
    prefix : str
        Prefix of every name (e.g. ``"f0_"``).
    g_tc : array-like, shape (4, 4), optional
        Contact frame in the tool frame.
    tip_radius : float, optional
        Adds the collision sphere ``{prefix}tip`` of this radius at the tool frame (plus ``tip_offset``, in the
        tool frame), with ``friction`` (sliding, torsional, rolling), ``condim`` and contact ``solref``/``solimp``.
    link_radius : float, optional
        Adds capsules (for looks, no collisions) from each joint to the next, and to the tool frame.
    damping : array-like, shape (n,), optional
        Joint damping (default: the chain's own, ``chain.damping``, so that MuJoCo's dynamics is handdyn's).
    armature : float
        Rotor inertia added to every joint's diagonal of M (default 0, as in handdyn).
    contype, conaffinity : int
        Collision bit masks of the tip sphere (the default 1/2 with an object of 2/1 lets fingers touch the object
        and not each other).

    Returns
    -------
    str
        MJCF text of nested ``<body>`` elements.

    Raises
    ------
    InputError
        A helical or non-unit twist, or a massless link (MuJoCo needs mass and inertia on every moving body).
    """
    if not isinstance(chain, Chain):
        raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
    n = chain.n
    damp, fr = _chain_options(chain, damping, armature, friction, condim)
    sol = _solattrs(solref, solimp, "")
    lines: list[str] = []
    parent = np.eye(4)
    for i in range(n):
        lines += _link_lines(chain, i, prefix, parent, damp[i], armature, link_radius, rgba)
        parent = chain.link_frames[i]
    ind = "  " * (n - 1) + "  "
    g_lt = inv_se3(parent) @ chain.g_st0
    lines.append(f'{ind}<site name="{prefix}tool" {_posquat(g_lt)} size="0.002"/>')
    if g_tc is not None:
        lines.append(_contact_site(prefix, ind, g_lt, g_tc))
    if tip_radius is not None:
        attrs = f'friction="{_f(fr)}" condim="{condim}" contype="{contype}" conaffinity="{conaffinity}"{sol}'
        lines.append(_tip_sphere(prefix, ind, g_lt, tip_radius, tip_offset, attrs))
    for i in reversed(range(n)):
        lines.append("  " * i + "</body>")
    return "\n".join(lines)


def _as_chains(fingers: Chain | ChainSet | Sequence[Chain]) -> ChainSet:
    if isinstance(fingers, ChainSet):
        return fingers
    if isinstance(fingers, Chain):
        return ChainSet([fingers])
    if isinstance(fingers, (str, bytes)) or not isinstance(fingers, Sequence):
        raise InputError(f"fingers: expected a Chain, a ChainSet or a sequence of Chain, got {type(fingers).__name__}")
    bad = [i for i, c in enumerate(fingers) if not isinstance(c, Chain)]
    if bad or not fingers:
        raise InputError(f"fingers: expected a non-empty sequence of Chain, got {fingers!r}"[:200])
    return ChainSet(list(fingers))


def _per_finger(x: Any, k: int, name: str) -> list[Any]:
    """``x`` given once for all fingers or as a sequence of k values."""
    if x is None or isinstance(x, int | float):
        return [x] * k
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return [float(a)] * k
    if a.shape[0] != k:
        raise ShapeError(f"{name}: expected one value per finger ({k}), got shape {a.shape}")
    return list(a)


def _body_args(
    body: RigidBody | None, mass: float | None, inertia: ArrayLike | None, shape: str, size: ArrayLike | float | None
) -> tuple[RigidBody, str, FloatArray]:
    if shape not in ("box", "sphere"):
        raise InputError(f"object_shape: expected 'box' or 'sphere', got {shape!r}")
    if size is None:
        raise InputError("object_size: needed with an object (box side lengths (3,), or sphere radius)")
    sz = np.atleast_1d(np.asarray(size, dtype=float))
    if shape == "box" and sz.shape != (3,):
        raise ShapeError(f"object_size: a box needs its three side lengths, got shape {sz.shape}")
    if shape == "sphere" and sz.shape != (1,):
        raise ShapeError(f"object_size: a sphere needs its radius, got shape {sz.shape}")
    if np.any(sz <= 0) or not np.all(np.isfinite(sz)):
        raise InputError(f"object_size: expected positive sizes, got {sz}")
    if body is None:
        if mass is None:
            raise InputError("body: give a RigidBody, or mass= (with inertia=, or the solid shape's inertia)")
        if inertia is not None:
            body = RigidBody(mass, inertia)
        elif shape == "box":
            body = RigidBody.box(mass, sz)
        else:
            body = RigidBody.sphere(mass, float(sz[0]))
    elif not isinstance(body, RigidBody):
        raise InputError(f"body: expected a handdyn.RigidBody, got {type(body).__name__}")
    return body, shape, sz



def _check_options(integrator: str, cone: str, timestep: float, impratio: float, constraint: str | None,
                   object_joint: str) -> None:
    """The option values :func:`mjcf_hand` accepts."""
    if integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
        raise InputError(f"integrator: expected 'Euler', 'RK4', 'implicit' or 'implicitfast', got {integrator!r}")
    if cone not in ("pyramidal", "elliptic"):
        raise InputError(f"cone: expected 'pyramidal' or 'elliptic', got {cone!r}")
    if not np.isfinite(timestep) or timestep <= 0:
        raise InputError(f"timestep: expected a positive number, got {timestep!r}")
    if not np.isfinite(impratio) or impratio < 1:
        raise InputError(f"impratio: expected a number >= 1, got {impratio!r}")
    if constraint not in (None, "connect", "weld"):
        raise InputError(f"constraint: expected None, 'connect' or 'weld', got {constraint!r}")
    if object_joint not in ("free", "planar"):
        raise InputError(f"object_joint: expected 'free' or 'planar', got {object_joint!r}")
    if object_joint == "planar" and constraint is not None:
        raise InputError("constraint: contact constraints are implemented for a free object only (object_joint='free')")


def _contact_frames(k: int, g_oc: ArrayLike | None, g_tc: ArrayLike | None, constraint: str | None,
                    has_object: bool) -> tuple[FloatArray | None, FloatArray | None]:
    """The checked contact frames (k, 4, 4) on the object and in the tool frames (identity for a constraint)."""
    if constraint is not None and not has_object:
        raise InputError("constraint: contact constraints need an object (body= or mass=)")
    if g_oc is not None and not has_object:
        raise InputError("g_oc: contact frames on the object need an object (body= or mass=)")
    oc = None if g_oc is None else as_array(g_oc, "g_oc", (k, 4, 4), batch=False)
    if oc is not None:
        check_se3(oc, "g_oc")
    if constraint is not None and oc is None:
        raise InputError("g_oc: a contact constraint needs the contact frames on the object, shape (k, 4, 4)")
    tc = None if g_tc is None else as_array(g_tc, "g_tc", (k, 4, 4), batch=False)
    if tc is not None:
        check_se3(tc, "g_tc")
    if tc is None and constraint is not None:
        tc = np.tile(np.eye(4), (k, 1, 1))
    return oc, tc


def _header_lines(g_wp: FloatArray, gravity: FloatArray, timestep: float, integrator: str, cone: str,
                  impratio: float, noslip_iterations: int, iterations: int, tolerance: float,
                  contact: bool) -> list[str]:
    """The document up to the opening palm body: compiler, options (gravity rotated into the world frame)."""
    return [
        '<mujoco model="handdyn">',
        '  <compiler angle="radian" inertiafromgeom="false" boundmass="0" boundinertia="0" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}" gravity="{_f(g_wp[:3, :3] @ gravity)}" '
        f'cone="{cone}" impratio="{_f(impratio)}" noslip_iterations="{int(noslip_iterations)}" '
        f'iterations="{int(iterations)}" tolerance="{_f(tolerance)}" jacobian="dense">',
        f'    <flag contact="{"enable" if contact else "disable"}"/>',
        "  </option>",
        "  <worldbody>",
        f'    <body name="palm" {_posquat(g_wp)}>',
    ]


def _object_joints(g_po: ArrayLike | None, object_joint: str) -> tuple[FloatArray, list[str]]:
    """The object's initial pose in the palm frame (4, 4) and its joint elements (free, or planar slides + hinge)."""
    if object_joint == "planar":
        gpo = _planar_pose(np.eye(3) if g_po is None else g_po, "g_po")
        x0, y0, phi0 = _planar_coordinates(gpo)
        ax, ay = gpo[:3, 0], gpo[:3, 1]  # the palm's x and y axes in the body frame: rows of R0 = R0ᵀ e_x, e_y
        return gpo, [
            f'      <joint name="object_x" type="slide" axis="{_f([ax[0], ay[0], 0.0])}" ref="{_f(x0)}" '
            'limited="false" damping="0" armature="0"/>',
            f'      <joint name="object_y" type="slide" axis="{_f([ax[1], ay[1], 0.0])}" ref="{_f(y0)}" '
            'limited="false" damping="0" armature="0"/>',
            f'      <joint name="object_rz" type="hinge" axis="0 0 1" pos="0 0 0" ref="{_f(phi0)}" '
            'limited="false" damping="0" armature="0"/>',
        ]
    gpo = np.eye(4) if g_po is None else as_array(g_po, "g_po", (4, 4), batch=False)
    check_se3(gpo, "g_po")
    return gpo, ['      <freejoint name="object_free"/>']


def _object_lines(obj: RigidBody, shape: str, sz: FloatArray, g_wp: FloatArray, gpo: FloatArray, joints: list[str],
                  oc: FloatArray | None, geom_attrs: str) -> list[str]:
    """The object body at g_wp g_po with its joints, inertial, geom and contact sites."""
    I = obj.inertia
    full = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
    gsize = _f(sz / 2) if shape == "box" else _f(sz)
    lines = [f'    <body name="object" {_posquat(g_wp @ gpo)}>', *joints]
    lines += [
        f'      <inertial pos="0 0 0" mass="{_f(obj.mass)}" fullinertia="{_f(full)}"/>',
        f'      <geom name="object_geom" type="{shape}" size="{gsize}" {geom_attrs} rgba="0.3 0.5 0.8 0.6"/>',
    ]
    if oc is not None:
        lines += [f'      <site name="object_contact{i}" {_posquat(oc[i])} size="0.002"/>' for i in range(len(oc))]
    lines.append("    </body>")
    return lines


def _equality_lines(constraint: str, prefixes: Sequence[str], eq_solref: ArrayLike, eq_solimp: ArrayLike,
                    weld_torquescale: float) -> list[str]:
    """The contact equalities between each finger's and the object's contact sites."""
    sol = _solattrs(eq_solref, eq_solimp, "eq_")
    lines = ["  <equality>"]
    for i, p in enumerate(prefixes):
        extra = f' torquescale="{_f(weld_torquescale)}"' if constraint == "weld" else ""
        lines.append(f'    <{constraint} name="contact{i}" site1="{p}contact" site2="object_contact{i}"{sol}{extra}/>')
    lines.append("  </equality>")
    return lines


def mjcf_hand(
    fingers: Chain | ChainSet | Sequence[Chain],
    *,
    palm_pose: ArrayLike | None = None,
    body: RigidBody | None = None,
    mass: float | None = None,
    inertia: ArrayLike | None = None,
    object_shape: str = "box",
    object_size: ArrayLike | float | None = None,
    g_po: ArrayLike | None = None,
    object_joint: str = "free",
    g_oc: ArrayLike | None = None,
    g_tc: ArrayLike | None = None,
    constraint: str | None = None,
    eq_solref: ArrayLike = (0.002, 1.0),
    eq_solimp: ArrayLike = (0.9999, 0.9999, 0.001, 0.5, 2.0),
    weld_torquescale: float = 1.0,
    tip_radius: ArrayLike | float | None = None,
    tip_offset: ArrayLike | None = None,
    link_radius: float | None = None,
    friction: ArrayLike = (1.0, 0.005, 0.0001),
    object_friction: ArrayLike | None = None,
    condim: int = 3,
    solref: ArrayLike | None = (0.005, 1.0),
    solimp: ArrayLike | None = None,
    self_contact: bool = False,
    contact: bool = True,
    damping: ArrayLike | None = None,
    armature: float = 0.0,
    timestep: float = 1e-3,
    integrator: str = "implicitfast",
    gravity: ArrayLike | None = None,
    cone: str = "elliptic",
    impratio: float = 10.0,
    noslip_iterations: int = 0,
    iterations: int = 100,
    tolerance: float = 1e-10,
    prefixes: Sequence[str] | None = None,
) -> str:
    r"""MJCF of a hand (chains under one palm body) with an optional free object and contact constraints.

    Parameters
    ----------
    fingers : Chain, ChainSet or sequence of Chain
        All with the palm *p* as base frame; finger *i*'s bodies are written by :func:`mjcf_chain` with prefix
        ``prefixes[i]`` (default ``"f{i}_"``).
    palm_pose : array-like, shape (4, 4), optional
        g_wp, the palm in MuJoCo's world (default identity).
    body, mass, inertia : optional
        The object (frame at its centre of mass): a :class:`~handdyn.RigidBody`, or ``mass`` with ``inertia`` (about
        the centre of mass, body axes) or with the solid shape's inertia. No object without either.
    object_shape, object_size : str, array-like
        ``"box"`` with side lengths (3,) (full lengths, as :meth:`RigidBody.box`) or ``"sphere"`` with a radius;
        the geom ``object_geom`` (contype 2, conaffinity 1, ``object_friction``, default ``friction``).
    g_po : array-like, shape (4, 4), optional
        Initial object pose in the palm frame (the free joint's ``qpos0``); default identity. With
        ``object_joint="planar"`` also an SE(2) pose (3, 3); a (4, 4) pose must then turn about the palm's z axis
        only (its height is the plane of motion).
    object_joint : {"free", "planar"}
        The object's joints: a free joint, or slide x, slide y and hinge z in the palm frame (``object_x``,
        ``object_y``, ``object_rz``), for planar grasps, whose two point contacts leave the rotation about the line
        through the contacts free in 3D. Planar ``qpos`` = (x, y, φ) of :math:`g_{po} = [R(φ), (x, y)]` (the slides'
        ``ref`` values make the initial pose ``qpos0``), ``qvel`` = (ẋ, ẏ, φ̇) (see :class:`MujocoPlant`).
    g_oc : array-like, shape (k, 4, 4), optional
        Contact frames on the object (z = inward normal): sites ``object_contact{i}``.
    g_tc : array-like, shape (k, 4, 4), optional
        Contact frames in the tool frames (finger side): sites ``f{i}_contact``; default identity when
        ``constraint`` is given.
    constraint : {None, "connect", "weld"}
        Contact as an equality constraint between the finger and object contact sites: ``connect`` makes the two
        points coincide (3 rows), ``weld`` the two frames (6 rows; give g_tc so that the frames coincide at the
        grasp), with ``eq_solref``/``eq_solimp`` (stiff defaults: 2 ms time constant, impedance 0.9999, the
        largest MuJoCo allows).
    tip_radius : float or (k,), optional
        Fingertip collision spheres (see :func:`mjcf_chain`), with ``friction`` (sliding μ, torsional γ in metres,
        rolling), ``condim`` (1 frictionless, 3 point contact with friction, 4 soft finger), and the contact
        ``solref``/``solimp`` (also on the object geom; default solref (0.005, 1): a 5 ms time constant, and
        MuJoCo's solimp). MuJoCo's default 20 ms time constant lets a held object creep by millimetres.
    link_radius : float, optional
        Capsules along the links, for looks.
    self_contact : bool
        Let finger geoms collide with each other (default: only with the object; MuJoCo never collides a body
        with its parent).
    contact : bool
        ``False`` disables all collisions (``<flag contact="disable"/>``), e.g. for contact-as-constraint models.
    damping, armature
        Joint damping (default each chain's own) and armature (default 0).
    timestep, integrator, gravity, cone, impratio, noslip_iterations, iterations, tolerance
        MuJoCo options (defaults: 1 ms, implicitfast, elliptic cones, impratio 10 (stiffer friction than normal
        response, as issue 7's grasps need), no noslip, 100 iterations, tolerance 1e-10); ``gravity`` is in the
        palm frame (default: the fingers' gravity), written rotated into the world frame. Jacobians are dense
        (``efc_J`` is read as a dense matrix).

    Returns
    -------
    str
        A complete MJCF document.
    """
    fset = _as_chains(fingers)
    k = fset.k
    pref = [f"f{i}_" for i in range(k)] if prefixes is None else list(prefixes)
    if len(pref) != k or len(set(pref)) != k:
        raise InputError(f"prefixes: expected {k} distinct prefixes, got {pref!r}")
    g_wp = np.eye(4) if palm_pose is None else as_array(palm_pose, "palm_pose", (4, 4), batch=False)
    check_se3(g_wp, "palm_pose")
    _check_options(integrator, cone, timestep, impratio, constraint, object_joint)
    grav_p = fset.gravity if gravity is None else as_array(gravity, "gravity", (3,), batch=False)
    check_finite(grav_p, "gravity")
    has_object = body is not None or mass is not None
    oc, tc = _contact_frames(k, g_oc, g_tc, constraint, has_object)
    radii = _per_finger(tip_radius, k, "tip_radius")
    damp_all = None
    if damping is not None:
        damp_all = np.broadcast_to(np.asarray(damping, dtype=float), (fset.n,)) if np.ndim(damping) == 0 else \
            as_array(damping, "damping", (fset.n,), batch=False)
    fr = as_array(friction, "friction", (3,), batch=False)
    ofr = fr if object_friction is None else as_array(object_friction, "object_friction", (3,), batch=False)
    if np.any(ofr < 0) or not np.all(np.isfinite(ofr)):
        raise InputError(f"object_friction: expected 3 finite values >= 0 (sliding, torsional, rolling), got {ofr}")
    lines = _header_lines(g_wp, grav_p, timestep, integrator, cone, impratio, noslip_iterations, iterations,
                          tolerance, contact)
    for i, c in enumerate(fset.chains):
        text = mjcf_chain(
            c,
            pref[i],
            g_tc=None if tc is None else tc[i],
            tip_radius=radii[i],
            tip_offset=tip_offset,
            link_radius=link_radius,
            friction=fr,
            condim=condim,
            solref=solref,
            solimp=solimp,
            damping=None if damp_all is None else damp_all[fset.slices()[i]],
            armature=armature,
            conaffinity=3 if self_contact else 2,
        )
        lines += ["      " + ln for ln in text.splitlines()]
    lines.append("    </body>")
    if has_object:
        obj, shape, sz = _body_args(body, mass, inertia, object_shape, object_size)
        gpo, joints = _object_joints(g_po, object_joint)
        attrs = f'friction="{_f(ofr)}" condim="{condim}" contype="2" conaffinity="1"{_solattrs(solref, solimp, "")}'
        lines += _object_lines(obj, shape, sz, g_wp, gpo, joints, oc, attrs)
    lines.append("  </worldbody>")
    if constraint is not None:
        lines += _equality_lines(constraint, pref, eq_solref, eq_solimp, weld_torquescale)
    lines.append("</mujoco>")
    return "\n".join(lines)
