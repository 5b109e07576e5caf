"""``handdyn simulate``: run a scene's controller on its plant and write the run folder through
:func:`handdyn.report.write_run` (the format of ``tools/runformat.md``)."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray, as_scalar, check_instance
from ..chains import ChainSet, forward_kinematics, kinetic_energy, kinetic_energy_chain, link_poses, potential_energy
from ._errors import SceneError
from ._grasp import lift
from ._plants import Stop, run_finger, run_handdyn, run_mujoco, run_system
from ._scene import Scene

__all__ = ["RunResult", "simulate_scene", "write_analysis_html"]


@dataclass(frozen=True)
class RunResult:
    """What :func:`simulate_scene` produced: the folder (None if not written) and the six parts written to it."""

    path: Path | None
    scene: dict[str, Any]
    meta: dict[str, Any]
    series: dict[str, FloatArray]
    events: list[dict[str, Any]]
    summary: dict[str, Any]
    geometry: dict[str, Any]

    @property
    def complete(self) -> bool:
        return bool(self.meta["complete"])

    @property
    def failed(self) -> bool:
        """The run ended early (failure, drop) or had cone violations: ``handdyn simulate`` exits with 4."""
        return any(e["kind"] in ("failed", "singular", "dropped", "unstable", "cone_violation") for e in self.events)


@contextmanager
def _ctrl_c(stop: Stop) -> Iterator[None]:
    """While running: Ctrl-C requests a stop (the loops end at the next tick) instead of raising."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        stop.requested = True

    old = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _joint_points(chain: Any, theta: FloatArray) -> FloatArray:
    """Base, each joint and the tip of a chain at every θ (T, n) as points (T, n + 2, 3) in the palm frame.

    Joint i's point is where its axis passes nearest its link's frame at θ = 0, carried by the link's motion (a
    point on the axis of joint i moves with link i − 1 and is fixed by joint i itself)."""
    g0 = link_poses(chain, np.zeros(chain.n))
    pts0 = []
    for i in range(chain.n):
        v, w = chain.twists[i, :3], chain.twists[i, 3:]
        c = g0[i, :3, 3]
        if np.linalg.norm(w) > 1e-12:
            q = np.cross(w, v) / (w @ w)  # the axis: q + s w
            c = q + ((c - q) @ w) / (w @ w) * w
        pts0.append(c)
    P0 = np.linalg.inv(g0) @ np.append(np.array(pts0), np.ones((chain.n, 1)), axis=1)[..., None]  # in link frames
    G = link_poses(chain, theta)  # (T, n, 4, 4)
    joints = (G @ P0)[..., :3, 0]
    tip = forward_kinematics(chain, theta)[..., :3, 3]
    return np.concatenate([joints[:, :1], joints, tip[:, None]], axis=1)


def _geometry_series(scene: Scene, series: dict[str, FloatArray]) -> None:
    """link_origins (T, k, L, 3), tips (T, k, 3), g_pc (T, k, 4, 4) and energy (T,) of a grasp run."""
    th = series["theta"]
    T = len(th)
    offs = np.concatenate([[0], np.cumsum([f.n for f in scene.fingers])])
    L = max(f.n for f in scene.fingers) + 2
    links = np.zeros((T, len(scene.fingers), L, 3))
    for i, f in enumerate(scene.fingers):
        P = _joint_points(f, th[:, offs[i]:offs[i + 1]]) if T else np.zeros((0, f.n + 2, 3))
        links[:, i, : P.shape[1]] = P
        links[:, i, P.shape[1]:] = P[:, -1:] if T else 0.0
    series["link_origins"] = links
    series["tips"] = links[:, :, -1]
    fset = ChainSet(scene.fingers, gravity=scene.gravity)
    if scene.hand is not None and "g_po" in series:
        g_oc = np.array([lift(c.g_oc) for c in scene.hand.contacts])
        series["g_pc"] = series["g_po"][:, None] @ g_oc[None]
        obj = scene.obj
        assert obj is not None
        from ..chains import RigidBody

        E_obj = kinetic_energy(RigidBody(obj.mass, obj.inertia), series["Vb_po"]) - obj.mass * (
            series["g_po"][:, :3, 3] @ scene.gravity)
    else:
        E_obj = np.zeros(T)
    if T:
        series["energy"] = kinetic_energy_chain(fset, th, series["dtheta"]) + potential_energy(fset, th) + E_obj


def _summary(scene: Scene, series: dict[str, FloatArray], events: list[dict[str, Any]]) -> dict[str, Any]:
    t = series["t"]
    after = t >= 0
    out: dict[str, Any] = {"ticks": len(t), "t_end": float(t[-1]) if len(t) else 0.0,
                           "events": {k: sum(e["kind"] == k for e in events) for k in {e["kind"] for e in events}},
                           "dropped": any(e["kind"] == "dropped" for e in events)}

    def rms(x: FloatArray) -> float:
        return float(np.sqrt(np.mean(x[after] ** 2))) if x[after].size else float("nan")

    for key, name in (("pos_err", "rms_position_error"), ("rot_err", "rms_rotation_error"),
                      ("joint_err", "rms_joint_error")):
        if key in series:
            out[name] = rms(series[key])
            out["max_" + name[4:]] = float(series[key][after].max()) if series[key][after].size else None
    if "cone_margin" in series and series["cone_margin"].size:
        m = series["cone_margin"][after]
        out["min_cone_margin"] = float(np.nanmin(np.where(np.isnan(m), -np.inf, m))) if m.size else None
    if "slip" in series and series["slip"].size:
        out["max_slip"] = series["slip"][after].max(axis=0).tolist()
    for key in ("drift", "energy"):
        if key in series and series[key].size:
            out[f"max_{key}" if key == "drift" else "energy_change"] = (
                float(np.abs(series[key]).max()) if key == "drift" else float(series[key][-1] - series[key][0]))
    if "tensions" in series and series["tensions"].size:
        out["min_tension"] = float(series["tensions"].min())
    return out


def _geometry(scene: Scene) -> dict[str, Any]:
    k = len(scene.contacts)
    return {"object": scene.obj.geometry() if scene.obj is not None else None,
            "tip_radius": scene.tip_radius.tolist() if len(scene.tip_radius) else [0.0] * k,
            "mu": [c.mu for c in scene.contacts], "contact_models": [c.model for c in scene.contacts],
            "finger_names": [f.name for f in scene.fingers], "planar": scene.planar, "units": "SI (m, kg, s, N)"}


def simulate_scene(scene: Scene, *, plant: str | None = None, duration: float | None = None,
                   step: float | None = None, out: str | Path | None = None,
                   progress: Callable[[float], None] | None = None) -> RunResult:
    """Run the scene's controller on its plant and write the run folder to ``out`` (if given).

    Parameters
    ----------
    scene : Scene
    plant : {"handdyn", "mujoco"}, optional
        Overrides ``simulation.plant``: the exact constrained system or MuJoCo with frictional contacts.
    duration, step : float, optional
        Seconds (override the file's).
    out : path, optional
        The run folder (written by :func:`handdyn.report.write_run`).
    progress : callable, optional
        Called with the simulated time after every tick.

    Ctrl-C during the run ends it at the next tick; the folder is still written, with ``meta["complete"]`` false.
    """
    check_instance(scene, Scene, "scene")
    sim = scene.spec.simulation
    plant = plant or sim.plant
    dur = as_scalar(duration, "duration", positive=True) if duration is not None else float(sim.duration)
    dt = as_scalar(step, "step", positive=True) if step is not None else float(sim.step)
    if not (np.isfinite(dur) and dur > 0 and np.isfinite(dt) and 0 < dt <= dur):
        raise SceneError(scene.file, "simulation", "0 < step <= duration (s)", f"step {dt}, duration {dur}")
    if scene.kind == "contacts":
        raise SceneError(scene.file, "hand", "a hand to simulate (this scene has contacts but no fingers)", "none")
    if plant == "mujoco" and scene.kind != "grasp":
        raise SceneError(scene.file, "simulation.plant", "'handdyn' for a scene without a grasped object", "'mujoco'")
    stop = Stop()
    tick = progress or (lambda t: None)
    t0 = time.perf_counter()
    with _ctrl_c(stop):
        if scene.kind == "system":
            series, events = run_system(scene, dur, dt, tick, stop)
        elif scene.kind == "finger":
            series, events = run_finger(scene, dur, dt, tick, stop)
        elif plant == "mujoco":
            series, events, _ = run_mujoco(scene, dur, dt, tick, stop)
        else:
            series, events = run_handdyn(scene, dur, dt, tick, stop)
    wall = time.perf_counter() - t0
    if scene.kind in ("grasp", "finger"):
        _geometry_series(scene, series)
    complete = not stop.requested and not any(e["kind"] == "interrupted" for e in events)
    from ..report import versions

    meta = {"versions": versions(), "seed": sim.seed, "plant": plant, "step": dt, "duration": dur,
            "wall_time": wall, "complete": complete, "scene": scene.name, "scene_file": scene.file}
    data = scene.data
    data["simulation"] = {**data["simulation"], "plant": plant, "duration": dur, "step": dt}
    summary = _summary(scene, series, events)
    geometry = _geometry(scene)
    path = None
    if out is not None:
        from ..report import write_run

        path = write_run(out, scene=data, meta=meta, series=series, events=events, summary=summary,
                         geometry=geometry)
    return RunResult(path, data, meta, series, events, summary, geometry)


def write_analysis_html(scene: Scene, result: dict[str, Any], path: str | Path) -> Path:
    """The static drawing of a scene's grasp (``handdyn analyze SCENE --html``): the hand at its grasp posture, the
    object, the contact frames, the minimum contact forces that hold the object against gravity with their friction
    cones, and the analysis's verdicts as tables, drawn by :func:`handdyn.report.grasp_html`."""
    from .. import report

    check_instance(scene, Scene, "scene")
    check_instance(result, dict, "result")
    if scene.hand is None:
        raise SceneError(scene.file, "hand", "a hand holding an object to draw", "none")
    frame = report.grasp_frame(scene.hand, scene.theta0, scene.g_po0)
    grasp = result.get("grasp", {})
    f = grasp.get("min_contact_forces", {}).get("f") if isinstance(grasp.get("min_contact_forces"), dict) else None
    fc = grasp.get("force_closure", {})
    rows = [["force closure", str(fc.get("is_force_closure"))], ["quality", fc.get("quality")],
            ["Ferrari–Canny ε", grasp.get("ferrari_canny")],
            ["findings", "; ".join(str(x) for x in result.get("findings", [])) or "none"]]
    hand = result.get("hand", {})
    rows += [[k.replace("_", " "), str(hand[k])] for k in ("redundant", "manipulable", "K_h_dim", "H_dim") if k in hand]
    tables = [{"title": "grasp analysis (SI units)", "rows": [[str(a), b if isinstance(b, int | float) else str(b)]
                                                             for a, b in rows]}]
    return report.write_grasp_html(path, _geometry(scene), frame, title=f"{scene.name}: grasp", f=f, tables=tables)
