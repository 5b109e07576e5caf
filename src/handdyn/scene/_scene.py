"""Reading a scene file: TOML, the schema, physical checks, and the :class:`Scene` holding the library objects."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .. import systems
from .._validation import FloatArray, as_path
from ..errors import HanddynError, InputError
from ..hand import HandObjectSystem
from ..tendons import TendonNetwork
from ._errors import SceneError
from ._grasp import ObjectModel, build_contacts, build_hand, build_object, planar_pose
from ._hand import build_fingers
from ._schema import SceneSpec
from ._trajectory import Trajectory, joint_trajectory, object_trajectory

__all__ = ["BUILTIN_DIR", "Scene", "builtin_scenes", "load_scene", "scene_from_dict", "scene_path"]

#: The folder of the built-in scene files (``handdyn scenes`` lists them).
BUILTIN_DIR = Path(__file__).resolve().parent / "scenes"


def builtin_scenes() -> dict[str, Path]:
    """The built-in scenes by name (``handdyn scenes``), each a TOML file of the package."""
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.toml"))}


def scene_path(name_or_path: str | Path) -> Path:
    """A scene file's path: an existing file, or the name of a built-in scene."""
    return _scene_path(name_or_path, "name_or_path")


def _scene_path(name_or_path: str | Path, arg: str) -> Path:
    p = as_path(name_or_path, arg)
    if p.is_file():
        return p
    found = builtin_scenes().get(str(name_or_path))
    if found is None:
        names = ", ".join(builtin_scenes())
        raise SceneError(str(name_or_path), arg, f"a scene file or a built-in scene name ({names})",
                         "no such file or scene")
    return found


@dataclass(frozen=True, eq=False)
class Scene:
    """A loaded scene: the spec as validated and the library objects it describes.

    Attributes
    ----------
    name, description, file : str
    spec : SceneSpec
        The validated file (pydantic model); ``data`` is its normalised dict (every default filled in).
    kind : str
        ``"grasp"`` (a hand holding an object), ``"contacts"`` (an object and its contacts, no fingers),
        ``"finger"`` (a hand without object, e.g. the tendon finger) or ``"system"`` (a constrained system).
    planar : bool
    gravity : ndarray (3,)
    fingers : list of Chain
    theta0 : ndarray (N,)
        The grasp posture (fingertips on their contacts).
    obj : ObjectModel or None
    contacts : tuple of Contact
    hand : HandObjectSystem or None
    g_po0 : ndarray (4, 4) or (3, 3)
        The object's initial pose (planar: SE(2)).
    tip_radius : ndarray (k,)
    network : TendonNetwork or None
    system : ConstrainedSystem or None (with ``q0``, ``dq0``)
    trajectory : callable
        ``t`` ↦ desired object pose, twist, acceleration (or joint angles, velocities, accelerations).
    """

    name: str
    description: str
    file: str
    spec: SceneSpec
    kind: str
    planar: bool
    gravity: FloatArray
    fingers: list[Any] = field(default_factory=list)
    theta0: FloatArray = field(default_factory=lambda: np.zeros(0))
    obj: ObjectModel | None = None
    contacts: tuple[Any, ...] = ()
    hand: HandObjectSystem | None = None
    g_po0: FloatArray = field(default_factory=lambda: np.eye(4))
    tip_radius: FloatArray = field(default_factory=lambda: np.zeros(0))
    network: TendonNetwork | None = None
    system: Any = None
    q0: FloatArray = field(default_factory=lambda: np.zeros(0))
    dq0: FloatArray = field(default_factory=lambda: np.zeros(0))
    trajectory: Trajectory | None = None

    @property
    def data(self) -> dict[str, Any]:
        """The normalised scene (every default filled in), as written to a run folder's ``scene.toml``."""
        return _drop_none(self.spec.model_dump(mode="json"))

    def gravity_wrench(self) -> FloatArray:
        """The wrench of gravity on the object in its body frame, (Rᵀ m g, 0) (planar (3,))."""
        if self.obj is None:
            raise SceneError(self.file, "object", "an object", "none")
        R = self.obj.g_po[:3, :3]
        f = R.T @ (self.obj.mass * self.gravity)
        return np.array([f[0], f[1], 0.0]) if self.planar else np.concatenate([f, np.zeros(3)])

    def __repr__(self) -> str:
        return f"<Scene {self.name!r} ({self.kind}) from {self.file}>"


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d


def _field_path(loc: tuple[Any, ...]) -> str:
    """``('contacts', 2, 'mu')`` → ``contacts[2].mu``; union tags (``hand.urdf``) dropped."""
    out = ""
    prev: Any = None
    for part in loc:
        if prev in ("hand", "object", "controller") and isinstance(part, str) and out.count(".") == 0 \
                and part in ("robot", "urdf", "poe", "box", "sphere", "cylinder", "mesh", "grasp",
                             "computed-torque"):
            prev = part
            continue
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
        prev = part
    return out


def _expected(err: Any) -> str:
    msg = str(err.get("msg", ""))
    kind = err.get("type", "")
    if kind == "missing":
        return "this field (required)"
    if kind == "extra_forbidden":
        return "no such field (unknown key)"
    for prefix in ("Input should be ", "Value error, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    return msg


def _from_validation(exc: ValidationError, file: str) -> SceneError:
    err = exc.errors(include_url=False)[0]
    got = "" if err.get("type") == "missing" else repr(err.get("input"))
    if len(got) > 80:
        got = got[:77] + "..."
    if err.get("type") == "value_error" or str(err.get("msg", "")).startswith("Value error"):
        got = ""
    more = f" (and {len(exc.errors()) - 1} more)" if len(exc.errors()) > 1 else ""
    return SceneError(file, _field_path(tuple(err["loc"])) or "(top level)", _expected(err) + more, got)


def load_scene(path: str | Path) -> Scene:
    """Read, validate and build a scene file (or a built-in scene by name, ``hd.load_scene("pendulum")``).

    Raises
    ------
    SceneError
        One line: the file, the field path, what was expected and what was given.
    """
    p = _scene_path(path, "path")
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(p), "", "a TOML file", str(exc)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(str(p), "", "a readable UTF-8 file", str(exc)) from None
    return scene_from_dict(raw, file=str(p), base=p.parent)


def scene_from_dict(raw: dict[str, Any], *, file: str = "<dict>", base: Path | None = None) -> Scene:
    """A :class:`Scene` from the parsed TOML (relative paths resolved against ``base``)."""
    if not isinstance(raw, dict):
        raise InputError(f"raw: expected the dict of a parsed scene file, got {type(raw).__name__}")
    try:
        spec = SceneSpec.model_validate(raw)
    except ValidationError as exc:
        raise _from_validation(exc, file) from None
    try:
        return _build(spec, file, base or Path.cwd())
    except SceneError:
        raise
    except Exception as exc:  # anything the library refuses: one line, never a traceback
        msg = str(exc).splitlines()[0] if str(exc) else ""
        raise SceneError(file, "", "a scene the library can build", f"{type(exc).__name__}: {msg}") from None


def _tips(spec: SceneSpec, k: int, file: str) -> FloatArray:
    r = spec.hand.tip_radius if spec.hand is not None else 0.0
    if isinstance(r, list):
        if len(r) != k:
            raise SceneError(file, "hand.tip_radius", f"one radius per finger ({k})", str(len(r)))
        return np.array(r, dtype=float)
    return np.full(k, float(r))


def _build(spec: SceneSpec, file: str, base: Path) -> Scene:
    grav = np.array(spec.gravity, dtype=float)
    common = dict(name=spec.name, description=spec.description, file=file, spec=spec, planar=spec.planar,
                  gravity=grav)
    if spec.system is not None:
        return _build_system(spec, common, file)
    fingers, theta = build_fingers(spec.hand, base, file) if spec.hand is not None else ([], np.zeros(0))
    tips = _tips(spec, len(fingers), file)
    if spec.object is None:
        network = _network(spec, fingers, file)
        traj = joint_trajectory(spec.trajectory, theta)
        return Scene(kind="finger", fingers=fingers, theta0=theta, tip_radius=tips, network=network,
                     trajectory=traj, **common)  # type: ignore[arg-type]
    if not spec.contacts:
        raise SceneError(file, "contacts", "at least one contact on the object", "none")
    centre = None
    if fingers and any(c.at is not None for c in spec.contacts):
        from ..chains import forward_kinematics

        offs = np.concatenate([[0], np.cumsum([f.n for f in fingers])])
        pts = [forward_kinematics(f, theta[offs[i]:offs[i + 1]])[:3, 3] for i, f in enumerate(fingers)]
        centre = np.mean(pts, axis=0)
    obj = build_object(spec.object, spec.planar, base, file, centre)
    depth = spec.hand.tip_depth if spec.hand is not None else 0.0
    contacts, theta, g_tc = build_contacts(spec.contacts, obj, fingers or None, theta, tips, depth, spec.planar,
                                           file)
    g_po = planar_pose(obj.g_po) if spec.planar else obj.g_po
    traj = object_trajectory(spec.trajectory, obj.g_po, spec.planar)
    if not fingers:
        return Scene(kind="contacts", obj=obj, contacts=contacts, g_po0=g_po, trajectory=traj,
                     **common)  # type: ignore[arg-type]
    hand = build_hand(fingers, contacts, obj, g_tc, grav, theta, spec.planar, spec.name, file)
    return Scene(kind="grasp", fingers=fingers, theta0=theta, obj=obj, contacts=contacts, hand=hand, g_po0=g_po,
                 tip_radius=tips, network=_network(spec, fingers, file), trajectory=traj,
                 **common)  # type: ignore[arg-type]


def _network(spec: SceneSpec, fingers: list[Any], file: str) -> TendonNetwork | None:
    t = spec.tendons
    if t is None:
        return None
    n = sum(f.n for f in fingers)
    if t.network == "mls-6.4":
        net = systems.planar_tendon_finger().network
    else:
        assert t.tendons is not None
        for i, td in enumerate(t.tendons):
            if len(td.radii) != n:
                raise SceneError(file, f"tendons.tendons[{i}].radii", f"{n} pulley radii (one per joint)",
                                 str(len(td.radii)))
        net = TendonNetwork.from_pulleys([td.radii for td in t.tendons], [td.length for td in t.tendons])
    if net.n_joints != n:
        raise SceneError(file, "tendons", f"a network over the hand's {n} joints", f"{net.n_joints} joints")
    return net


_SYSTEMS = {"pendulum": "planar_pendulum", "four-bar": "four_bar", "rolling-disk": "rolling_disk",
            "knife-edge": "knife_edge"}


def _build_system(spec: SceneSpec, common: dict[str, Any], file: str) -> Scene:
    s = spec.system
    assert s is not None
    ctor = getattr(systems, _SYSTEMS[s.name])
    for key, val in s.params.items():
        vals = val if isinstance(val, list) else [val]
        if key != "g" and any(x <= 0 for x in vals):
            raise SceneError(file, f"system.params.{key}", "positive values (masses, lengths, inertias)", repr(val))
    try:
        system = ctor(**s.params)
    except TypeError as exc:
        raise SceneError(file, "system.params", f"parameters of {_SYSTEMS[s.name]}", str(exc)) from None
    except HanddynError as exc:
        raise SceneError(file, "system.params", "physical parameters", str(exc)) from None
    q0, dq0 = np.array(s.q0, dtype=float), np.array(s.dq0, dtype=float)
    for key, arr in (("q0", q0), ("dq0", dq0)):
        if arr.shape != (system.n,):
            raise SceneError(file, f"system.{key}", f"{system.n} values", str(arr.size))
    A = np.asarray(system.constraint(q0))
    if np.abs(A @ dq0).max() > 1e-8:
        raise SceneError(file, "system.dq0", "a velocity satisfying the constraints A(q0) dq0 = 0",
                         f"|A dq0| = {np.abs(A @ dq0).max():.3g}")
    if system.holonomic is not None and np.abs(np.asarray(system.holonomic(q0))).max() > 1e-8:
        raise SceneError(file, "system.q0", "a configuration satisfying the constraints h(q0) = 0",
                         f"|h(q0)| = {np.abs(np.asarray(system.holonomic(q0))).max():.3g}")
    return Scene(kind="system", system=system, q0=q0, dq0=dq0, **common)  # type: ignore[arg-type]
