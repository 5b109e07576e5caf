"""Hands with fingertip geometry for grasp synthesis: the chains of a hand in its palm frame, a sphere at every
fingertip (centre at the tool frame's origin), joint limits, and the points that stand for the links and the palm
when the hand must not sink into the object.

Ready-made: :func:`allegro` (four fingers, 16 joints, limits and tip radii from its URDF), :func:`trifinger`
(three ``finger_edu`` fingers on fixed bases, 9 joints) and :func:`planar_two_finger` (two 2R fingers in the
palm's xy plane). :func:`hand_from_urdf_tips` builds the same for any URDF hand from its tip frames, reading the
joint limits and the fingertip spheres of the URDF's collision geometry.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_path, as_positive, as_scalar
from ..chains import (
    ALLEGRO_FINGERS,
    ALLEGRO_RIGHT_TIPS,
    Chain,
    ChainSet,
    allegro_hand_urdf,
    chain_from_urdf,
    finger_edu_urdf,
    hand_from_urdf,
    place_chain,
    planar_chain,
)
from ..errors import InputError, ShapeError
from ..lie import exp_so3, make_se3

__all__ = ["SynthesisHand", "allegro", "hand_from_urdf_tips", "planar_two_finger", "trifinger"]


def _readonly(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class SynthesisHand:
    r"""A hand for :func:`~handdyn.synthesis.synthesize_grasps`: fingers, fingertip spheres, joint limits.

    Parameters
    ----------
    fingers : ChainSet or sequence of Chain
        One chain per finger, all with the palm *p* as base frame; the tool frame's origin of finger *i* is the
        centre of its fingertip sphere.
    tip_radius : float or array-like (k,)
        Fingertip sphere radii in metres (> 0).
    lower, upper : array-like (N,), optional
        Joint limits (default ±π).
    palm_points : array-like (P, 3), optional
        Points of the palm (palm frame) the object must keep ``palm_radius`` away from.
    palm_radius : float
    name : str

    Attributes
    ----------
    k, n : int
        Fingers and joints.
    """

    fingers: ChainSet
    tip_radius: FloatArray
    lower: FloatArray
    upper: FloatArray
    palm_points: FloatArray = field(default_factory=lambda: _readonly(np.zeros((0, 3))))
    palm_radius: float = 0.0
    name: str = ""

    def __init__(self, fingers: ChainSet | Sequence[Chain], tip_radius: ArrayLike | None,
                 lower: ArrayLike | None = None, upper: ArrayLike | None = None, *,
                 palm_points: ArrayLike | None = None, palm_radius: float = 0.0, name: str = "") -> None:
        fset = fingers if isinstance(fingers, ChainSet) else ChainSet(list(fingers))
        k, n = fset.k, fset.n
        if tip_radius is None:
            raise InputError("tip_radius: a hand for grasp synthesis needs the radius of every fingertip sphere "
                             f"(a float or shape ({k},)), got None")
        r = np.broadcast_to(np.asarray(tip_radius, dtype=float), (k,)) if np.ndim(tip_radius) == 0 else \
            as_array(tip_radius, "tip_radius", (k,), batch=False)
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"tip_radius: expected radii > 0 in metres, one per finger ({k}), got {r}")
        lo = np.full(n, -np.pi) if lower is None else as_array(lower, "lower", (n,), batch=False)
        hi = np.full(n, np.pi) if upper is None else as_array(upper, "upper", (n,), batch=False)
        if np.any(~np.isfinite(lo)) or np.any(~np.isfinite(hi)) or np.any(hi <= lo):
            raise InputError(f"lower, upper: expected finite joint limits with lower < upper, got {lo} and {hi}")
        pp = np.zeros((0, 3)) if palm_points is None else as_array(palm_points, "palm_points", (None, 3), batch=False)
        if not np.isfinite(palm_radius) or palm_radius < 0:
            raise InputError(f"palm_radius: expected a radius >= 0 in metres, got {palm_radius!r}")
        object.__setattr__(self, "fingers", fset)
        object.__setattr__(self, "tip_radius", _readonly(r))
        object.__setattr__(self, "lower", _readonly(lo))
        object.__setattr__(self, "upper", _readonly(hi))
        object.__setattr__(self, "palm_points", _readonly(pp))
        object.__setattr__(self, "palm_radius", float(palm_radius))
        object.__setattr__(self, "name", str(name or fset.name))

    @property
    def k(self) -> int:
        return self.fingers.k

    @property
    def n(self) -> int:
        return self.fingers.n

    @property
    def chains(self) -> tuple[Chain, ...]:
        return tuple(self.fingers.chains)

    def __repr__(self) -> str:
        return f"<SynthesisHand {self.name!r}: {self.k} fingers, {self.n} joints, tip radii {list(self.tip_radius)}>"


def _urdf_tree(path: Path) -> tuple[dict[str, ET.Element], dict[str, ET.Element]]:
    root = ET.parse(path).getroot()
    links = {el.get("name", ""): el for el in root.findall("link")}
    joints = {el.get("name", ""): el for el in root.findall("joint")}
    return links, joints


def _tip_sphere_radius(links: dict[str, ET.Element], joints: dict[str, ET.Element], tip: str) -> float | None:
    """The radius of the collision sphere at the origin of link ``tip`` (or of the link a fixed joint ``tip`` leads
    to), None when there is none."""
    if tip in joints:
        child = joints[tip].find("child")
        tip = "" if child is None else child.get("link", "")
    link = links.get(tip)
    if link is None:
        return None
    for col in link.findall("collision"):
        sph = col.find("geometry/sphere")
        org = col.find("origin")
        xyz = np.zeros(3) if org is None else np.array([float(v) for v in org.get("xyz", "0 0 0").split()])
        if sph is not None and float(np.linalg.norm(xyz)) < 1e-9:
            return float(sph.get("radius", "nan"))
    return None


def _joint_limits(joints: dict[str, ET.Element], names: Sequence[str]) -> tuple[FloatArray, FloatArray]:
    lo, hi = [], []
    for name in names:
        el = joints.get(name)
        lim = None if el is None else el.find("limit")
        if (el is not None and el.get("type") == "continuous") or lim is None:
            lo.append(-np.pi)
            hi.append(np.pi)
        else:
            lo.append(float(lim.get("lower", "-3.141592653589793")))
            hi.append(float(lim.get("upper", "3.141592653589793")))
    return np.array(lo), np.array(hi)


def hand_from_urdf_tips(
    urdf_path: str | Path,
    tips: Sequence[str],
    base: str | None = None,
    *,
    tip_radius: ArrayLike | None = None,
    names: Sequence[str] | None = None,
    g_pb: ArrayLike | None = None,
    name: str = "",
) -> SynthesisHand:
    """A :class:`SynthesisHand` from a URDF: one finger per tip frame (:func:`handdyn.hand_from_urdf`), the joint
    limits of the URDF, and each fingertip's sphere from the collision geometry of its tip link (a ``<sphere>``
    at the link origin), unless ``tip_radius`` is given.

    Raises
    ------
    InputError
        If a tip has no collision sphere and ``tip_radius`` is not given.
    """
    path = as_path(urdf_path, "urdf_path", exists=True, kind="URDF file")
    if isinstance(tips, (str, bytes)) or not hasattr(tips, "__len__"):
        raise InputError(f"tips: expected a sequence of tip frame names, got {type(tips).__name__}")
    bad = [t for t in tips if not isinstance(t, str)]
    if bad:
        raise InputError(f"tips: expected tip frame names (str), got {bad[0]!r}")
    if tip_radius is not None:
        tip_radius = as_positive(tip_radius, "tip_radius", (len(tips),) if np.ndim(tip_radius) else (),
                                 what="fingertip radii")
    links, joints = _urdf_tree(path)
    chains = hand_from_urdf(path, tips, base, names=names, g_pb=g_pb)
    if tip_radius is None:
        radii = [_tip_sphere_radius(links, joints, t) for t in tips]
        missing = [t for t, r in zip(tips, radii) if r is None]
        if missing:
            raise InputError(f"tip_radius: the URDF has no collision sphere at the tips {missing}; give tip_radius= "
                             "(the fingertip radii in metres)")
        tip_radius = np.array(radii, dtype=float)
    names_all = [jn for c in chains for jn in c.joint_names]
    lo, hi = _joint_limits(joints, names_all)
    return SynthesisHand(chains, tip_radius, lo, hi, name=name or path.stem)


def _box_surface_points(centre: FloatArray, size: FloatArray, per_axis: int = 3) -> FloatArray:
    """A grid of points on the surface of a box (centre, full side lengths)."""
    u = np.linspace(-0.5, 0.5, per_axis)
    g = np.stack(np.meshgrid(u, u, u, indexing="ij"), axis=-1).reshape(-1, 3)
    on = np.any(np.abs(np.abs(g) - 0.5) < 1e-12, axis=1)
    return centre + g[on] * size


def allegro(side: str = "right") -> SynthesisHand:
    """The Allegro hand: fingers of :func:`handdyn.allegro_hand`, 16 joint limits and the 12 mm fingertip spheres
    of its URDF, and the surface of its palm's collision box (a 3×3×3 grid, 26 points) that the object keeps
    clear of."""
    path = allegro_hand_urdf(side)
    links, _ = _urdf_tree(path)
    hand = hand_from_urdf_tips(path, ALLEGRO_RIGHT_TIPS, names=ALLEGRO_FINGERS, name=f"allegro_{side}")
    palm = links.get("palm_link")
    col = None if palm is None else palm.find("collision")
    if col is None:  # pragma: no cover - the shipped URDF has it
        return hand
    org = col.find("origin")
    box = col.find("geometry/box")
    centre = np.array([float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()])
    size = np.array([float(v) for v in (box.get("size", "0 0 0") if box is not None else "0 0 0").split()])
    return SynthesisHand(hand.fingers, hand.tip_radius, hand.lower, hand.upper,
                         palm_points=_box_surface_points(centre, size), palm_radius=0.0, name=hand.name)


def trifinger(tip_radius: float = 0.01) -> SynthesisHand:
    """The TriFinger hand of :func:`handdyn.systems.trifinger_fingers` (fixed bases 120° apart, 9 joints), joint
    limits of ``finger_edu``'s URDF; its tip link has no collision sphere, so ``tip_radius`` (default 10 mm)."""
    tip_radius = as_scalar(tip_radius, "tip_radius", positive=True)
    path = finger_edu_urdf()
    _, joints = _urdf_tree(path)
    f = chain_from_urdf(path, tip="finger_tip_link")
    chains = [place_chain(f, make_se3(exp_so3([0.0, 0.0, 2 * np.pi * i / 3]), [0.0, 0.0, 0.0])) for i in range(3)]
    lo, hi = _joint_limits(joints, list(f.joint_names) * 3)
    return SynthesisHand(chains, tip_radius, lo, hi, name="trifinger")


def planar_two_finger(link_lengths: ArrayLike = (0.1, 0.08), spacing: float = 0.12,
                      tip_radius: float = 0.01) -> SynthesisHand:
    """Two planar 2R fingers in the palm's xy plane, bases at x = ±spacing/2, reaching along +y; joint limits
    ±150°."""
    ls = as_array(link_lengths, "link_lengths", (2,), batch=False, finite=True)
    spacing = as_scalar(spacing, "spacing", positive=True)
    tip_radius = as_scalar(tip_radius, "tip_radius", positive=True)
    if np.any(ls <= 0):
        raise ShapeError(f"link_lengths: expected two positive lengths, got {ls}")
    chains = []
    for sgn in (-1.0, 1.0):
        c = planar_chain(list(ls), [0.05, 0.04], name=f"finger_{'left' if sgn < 0 else 'right'}")
        # planar_chain reaches along x: turn it to reach along +y and put its base at x = sgn * spacing / 2
        chains.append(place_chain(c, make_se3(exp_so3([0.0, 0.0, np.pi / 2]), [sgn * spacing / 2, 0.0, 0.0])))
    lim = np.radians(150.0)
    return SynthesisHand(chains, tip_radius, np.full(4, -lim), np.full(4, lim), name="planar_two_finger")


def __dir__() -> list[str]:
    return list(__all__)
