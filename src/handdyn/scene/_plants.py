"""The loops ``handdyn simulate`` runs, each a thin driver of library calls: the grasp controller on the exact
constrained system (:func:`handdyn.step_grasp`) or on MuJoCo (:func:`handdyn.run_grasp`), computed torque through
a tendon drive (:func:`handdyn.constrained.integrate`), and a constrained system (:func:`handdyn.simulate`).

Each returns ``(series, events)`` with the time series of the run-folder contract computed so far; a stop request
(Ctrl-C) ends the loop at the current tick with what was logged."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import mujoco as hm
from .._validation import FloatArray
from ..chains import ChainSet, RigidBody
from ..constrained import integrate, simulate
from ..control import GraspController, TendonDrive, computed_torque
from ..errors import HanddynError
from ..grasp import cone_margins
from ..hand import grasp_residual, hand_state_from_object, step_grasp
from ..lie import lift_se2
from ..tendons import tendon_forward_dynamics
from ._errors import SceneError
from ._grasp import lift
from ._scene import Scene

__all__ = ["Progress", "Stop", "grasp_controller", "run_finger", "run_handdyn", "run_mujoco", "run_system"]

# N: a model force this far outside its cone counts as a violation; an unloaded contact of the cone program's
# solution sits on the cone's apex, within its solver tolerance (~1e-8 N), which is no violation.
CONE_TOL = 1e-6
Progress = Callable[[float], None]  # called with the simulated time after each tick (or chunk)


class Stop:
    """A stop request (set by the Ctrl-C handler), checked by the loops every tick."""

    def __init__(self) -> None:
        self.requested = False


class _Interrupted(HanddynError):
    """Raised inside :func:`handdyn.run_grasp`'s loop to end it early: run_grasp records it and returns the ticks
    so far."""


def grasp_controller(scene: Scene, cls: type[GraspController] = GraspController) -> GraspController:
    """The scene's grasp controller (:class:`handdyn.GraspController` with the file's gains and options)."""
    c = scene.spec.controller
    if c is None or c.kind != "grasp":
        raise SceneError(scene.file, "controller", "a [controller] with kind = 'grasp' to simulate a grasp",
                         "none" if c is None else repr(c.kind))
    if scene.hand is None:
        raise SceneError(scene.file, "hand", "a hand holding the object", "none")
    return cls(scene.hand, c.Kp, c.Kv, margin=c.margin, squeeze=c.squeeze,
               method="optimize" if c.method == 1 else "feedback", alpha=c.alpha, max_normal=c.max_normal)


def _errors(g: FloatArray, g_d: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Position errors (m) and rotation angles (rad) between poses (T, 4, 4), shapes (T,)."""
    pos = np.linalg.norm(g[:, :3, 3] - g_d[:, :3, 3], axis=-1)
    Re = np.swapaxes(g_d[:, :3, :3], -1, -2) @ g[:, :3, :3]
    s = 0.5 * np.linalg.norm(np.stack([Re[:, 2, 1] - Re[:, 1, 2], Re[:, 0, 2] - Re[:, 2, 0], Re[:, 1, 0] - Re[:, 0, 1]],
                                      axis=-1), axis=-1)
    return pos, np.arctan2(s, 0.5 * (np.trace(Re, axis1=-2, axis2=-1) - 1.0))


def run_handdyn(scene: Scene, duration: float, dt: float, progress: Progress, stop: Stop
                ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The grasp controller on the exact hand–object system, one :func:`handdyn.step_grasp` per tick (the loop of
    ``docs/tutorial_control.md``), measured joint angles with the scene's noise."""
    hand = scene.hand
    assert hand is not None and scene.trajectory is not None
    th, g, V = scene.theta0.copy(), scene.g_po0.copy(), np.zeros(hand.dim)
    try:
        ctrl = grasp_controller(scene)
        dth = hand_state_from_object(hand, th, g, V)
    except HanddynError as exc:  # e.g. a singular J_h: the controller cannot run, a finding
        return _empty(hand), [{"t": 0.0, "kind": "singular" if "singular" in str(exc).lower() else "failed",
                               "contact": None, "message": f"{type(exc).__name__}: {exc}"}]
    sim = scene.spec.simulation
    rng = np.random.default_rng(sim.seed)
    n_ticks = round(duration / dt)
    t: FloatArray = np.arange(n_ticks, dtype=np.float64) * dt
    g_d, V_d, dV_d = scene.trajectory(t)
    N, m = hand.n, hand.m
    # preallocated per-tick logs (the pose as the hand takes it, lifted after the run); derived series after the run
    log = {"theta": np.zeros((n_ticks, N)), "dtheta": np.zeros((n_ticks, N)), "tau": np.zeros((n_ticks, N)),
           "g_po": np.zeros((n_ticks, *hand.pose_shape)), "Vb_po": np.zeros((n_ticks, hand.dim)),
           "f_model": np.zeros((n_ticks, m))}
    L_th, L_dth, L_tau, L_g, L_V, L_f = log.values()
    events: list[dict[str, Any]] = []
    n_ev, last = 0, n_ticks
    noise = sim.noise if sim.noise > 0 else 0.0
    t_next = (t + dt).tolist()
    for j in range(n_ticks):
        if stop.requested:
            last = j
            events.append({"t": float(t[j]), "kind": "interrupted", "contact": None, "message": "stopped (Ctrl-C)"})
            break
        th_meas = th + rng.normal(0.0, noise, N) if noise else th
        try:
            tau = ctrl.torques(th_meas, dth, g, V, g_d[j], V_d[j], dV_d[j], check=False)
            # the first step validates the state; the next ones take its own outputs (step_grasp's check=False)
            th1, dth1, g1, V1, f = step_grasp(hand, th, dth, g, V, tau, dt, check=j == 0)
        except HanddynError as exc:
            last = j
            kind = "singular" if "singular" in type(exc).__name__.lower() else "failed"
            events.append({"t": float(t[j]), "kind": kind, "contact": None, "message": f"{type(exc).__name__}: {exc}"})
            break
        if len(ctrl.events) != n_ev:
            for ev in ctrl.events[n_ev:]:
                events.append({"t": float(t[j]), "kind": ev.kind, "contact": None, "message": ev.message})
            n_ev = len(ctrl.events)
        L_th[j], L_dth[j], L_tau[j], L_g[j], L_V[j], L_f[j] = th, dth, tau, g, V, f
        th, dth, g, V = th1, dth1, g1, V1
        progress(t_next[j])
    series = {k: v[:last] for k, v in log.items()}
    series["t"] = t[:last]
    poses = series["g_po"]
    if scene.planar:
        series["g_po"] = lift_se2(poses)
        V6 = np.zeros((last, 6))
        V6[:, [0, 1, 5]] = series["Vb_po"]
        series["Vb_po"] = V6
    series["g_d"] = lift_se2(g_d[:last]) if scene.planar else np.array(g_d[:last], dtype=float)
    _after_handdyn(hand, series, poses, events)
    return series, events


def _after_handdyn(hand: Any, series: dict[str, Any], poses: FloatArray, events: list[dict[str, Any]]) -> None:
    """Cone margins, violations (when they start), grasp drift and tracking errors of a handdyn run, batched."""
    T = len(series["t"])
    marg = np.asarray(cone_margins(hand.contacts, series["f_model"])).reshape(T, hand.k)
    series["cone_margin"] = marg
    outside = marg < -CONE_TOL
    for j, i in zip(*np.nonzero(outside & ~np.vstack([np.zeros((1, hand.k), bool), outside[:-1]]))):
        events.append({"t": float(series["t"][j]), "kind": "cone_violation", "contact": int(i),
                       "message": f"contact {i}: force outside its friction cone (margin {marg[j, i]:.3g} N)"})
    events.sort(key=lambda e: e["t"])
    # the grasp residual every 10th tick, one batched call (a forward kinematics per sample), held in between
    idx = np.arange(0, T, 10)
    drift = np.abs(grasp_residual(hand, series["theta"][idx], poses[idx])).max(axis=-1) if T else np.zeros(0)
    series["drift"] = drift[np.minimum(np.arange(T) // 10, len(idx) - 1)] if T else np.zeros(0)
    series["pos_err"], series["rot_err"] = _errors(series["g_po"], series["g_d"])


def _empty(hand: Any) -> dict[str, Any]:
    """The series of a run that did not start."""
    N, m, k = hand.n, hand.m, hand.k
    return {"t": np.zeros(0), "theta": np.zeros((0, N)), "dtheta": np.zeros((0, N)), "tau": np.zeros((0, N)),
            "g_po": np.zeros((0, 4, 4)), "Vb_po": np.zeros((0, 6)), "g_d": np.zeros((0, 4, 4)),
            "f_model": np.zeros((0, m)), "cone_margin": np.zeros((0, k)), "drift": np.zeros(0),
            "pos_err": np.zeros(0), "rot_err": np.zeros(0)}


def _plant(scene: Scene, dt: float) -> tuple[Any, Any]:
    """A MuJoCo plant of the scene and its fingertip geometry (:func:`handdyn.mujoco_plant`, Box/SphereFingertips):
    point contacts with friction (condim 3) or soft fingers (condim 4, MuJoCo's torsional friction = the contacts'
    γ), one μ (and γ) for all contacts."""
    obj, sim = scene.obj, scene.spec.simulation
    assert obj is not None and scene.hand is not None
    cs = scene.contacts
    why = []
    if obj.shape.kind not in ("box", "sphere"):
        why.append(f"a {obj.shape.kind} object (MuJoCo scenes take a box or a sphere)")
    models = {c.model for c in cs}
    soft = models == {"soft"}
    if models not in ({"point"}, {"soft"}):
        why.append("contacts other than all 'point' (MuJoCo's condim 3) or all 'soft' (condim 4, torsional friction)")
    if len({c.mu for c in cs}) > 1:
        why.append("different friction coefficients (the plant has one)")
    if soft and len({c.gamma for c in cs}) > 1:
        why.append("different torsional friction coefficients gamma (the plant has one)")
    if np.any(scene.tip_radius <= 0):
        why.append("fingertips without spheres (hand.tip_radius > 0)")
    if why:
        raise SceneError(scene.file, "simulation.plant", "a scene the MuJoCo plant can build", "; ".join(why))
    mj = sim.mujoco
    tips: Any
    fset = ChainSet(scene.fingers, gravity=scene.gravity)
    body = RigidBody(obj.mass, obj.inertia)
    radii = scene.tip_radius
    if obj.shape.kind == "box":
        half = obj.shape.size[:2] / 2 if scene.planar else obj.shape.size / 2
        faces = [_face_of(c, scene.planar) for c in cs]
        tips = hm.BoxFingertips(half, faces, radii)
        shape: dict[str, Any] = {"object_size": obj.shape.size}
    else:
        tips = hm.SphereFingertips(obj.shape.radius, radii, k=len(cs), planar=scene.planar)
        shape = {"object_shape": "sphere", "object_size": obj.shape.radius}
    if scene.planar:
        shape["object_joint"] = "planar"
    plant = hm.mujoco_plant(fset, theta=scene.theta0, body=body, g_po=scene.g_po0, tip_radius=float(radii[0]),
                            link_radius=mj.link_radius, friction=(cs[0].mu, cs[0].gamma if soft else 0.0, 0.0),
                            condim=4 if soft else 3, cone="elliptic",
                            impratio=mj.impratio, solref=mj.solref, solimp=mj.solimp, timestep=dt,
                            noslip_iterations=mj.noslip_iterations, **shape)
    return plant, tips


def _face_of(c: Any, planar: bool) -> str:
    """The box face a contact is on, from its inward normal."""
    n = c.g_oc[:2, 1] if planar else c.g_oc[:3, 2]
    a = int(np.argmax(np.abs(n)))
    return ("-" if n[a] > 0 else "+") + "xyz"[a]


def run_mujoco(scene: Scene, duration: float, dt: float, progress: Progress, stop: Stop
               ) -> tuple[dict[str, Any], list[dict[str, Any]], Any]:
    """The grasp controller on MuJoCo with real frictional contacts (:func:`handdyn.run_grasp`, after its settling
    phase); returns the series, the events and the plant's fingertip geometry."""
    plant, tips = _plant(scene, dt)
    mj = scene.spec.simulation.mujoco
    assert scene.trajectory is not None

    class _Ticking(GraspController):  # reports progress and ends the run on a stop request, inside run_grasp
        def torques(self, *args: Any, **kw: Any) -> FloatArray:
            if stop.requested:
                raise _Interrupted("stopped (Ctrl-C)")
            self._ticks = getattr(self, "_ticks", 0) + 1
            progress(self._ticks * dt - mj.settle)
            return super().torques(*args, **kw)

    ctrl = grasp_controller(scene, _Ticking)
    run = hm.run_grasp(plant, ctrl, scene.trajectory, duration, tips=tips, settle=mj.settle,
                       drop_distance=mj.drop_distance, name=scene.name)
    events = []
    for e in run.events:
        kind = {"lost contact": "contact_lost", "controller error": "failed"}.get(e.kind, e.kind)
        if "_Interrupted" in e.message:
            kind = "interrupted"
        contact = int(e.message.split()[1]) if kind == "contact_lost" else None
        events.append({"t": e.time, "kind": kind, "contact": contact, "message": e.message})
    V = run.Vb_po if not scene.planar else np.zeros((len(run.t), 6))
    if scene.planar:
        V[:, [0, 1, 5]] = run.Vb_po
    series = {"t": run.t, "theta": run.theta, "dtheta": run.dtheta, "tau": run.tau,
              "g_po": np.array([lift(g) for g in run.g_po]).reshape(-1, 4, 4), "Vb_po": V,
              "g_d": np.array([lift(g) for g in run.g_d]).reshape(-1, 4, 4), "pos_err": run.position_error,
              "rot_err": run.orientation_error, "f_model": run.f_predicted, "f_mujoco": run.f_mujoco,
              "cone_margin": run.margin_mujoco, "slip": run.slip, "drift": np.abs(run.gap).max(axis=1)
              if run.gap.size else np.zeros(0)}
    return series, events, tips


def run_finger(scene: Scene, duration: float, dt: float, progress: Progress, stop: Stop
               ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Joint-space computed torque (:func:`handdyn.computed_torque`) realised as tendon tensions
    (:class:`handdyn.TendonDrive`), the finger integrated by :func:`handdyn.constrained.integrate` (RK4 at the
    scene's step) in chunks of 0.1 s, so that a stop request ends it between chunks."""
    c, t_spec = scene.spec.controller, scene.spec.tendons
    if c is None or c.kind != "computed-torque":
        raise SceneError(scene.file, "controller", "kind = 'computed-torque' for a hand without object",
                         "none" if c is None else repr(c.kind))
    chain = ChainSet(scene.fingers, gravity=scene.gravity)
    net = scene.network
    assert net is not None or t_spec is None
    drive = TendonDrive(net, f_min=t_spec.f_min, f_max=t_spec.f_max) if net is not None and t_spec else None
    traj = scene.trajectory
    assert traj is not None
    N = chain.n

    def law(t: float, th: FloatArray, dth: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        q, dq, ddq = (a[0] for a in traj(np.array([t])))
        tau = computed_torque(chain, th, dth, q, dq, ddq, c.Kp, c.Kv)
        return (tau, None) if drive is None else (tau, drive.tensions(th, tau))

    def rhs(t: float, y: FloatArray) -> FloatArray:
        tau, f = law(t, y[:N], y[N:])
        if f is None or len(scene.fingers) != 1:
            from ..chains import forward_dynamics

            return np.concatenate([y[N:], forward_dynamics(chain, y[:N], y[N:], tau)])
        assert net is not None
        return np.concatenate([y[N:], tendon_forward_dynamics(scene.fingers[0], net, y[:N], y[N:], f)])

    t_all: FloatArray = np.arange(round(duration / dt) + 1, dtype=np.float64) * dt
    ys, y = [np.concatenate([scene.theta0, np.zeros(N)])], np.concatenate([scene.theta0, np.zeros(N)])
    events: list[dict[str, Any]] = []
    chunk = max(1, round(0.1 / dt))
    for a in range(0, len(t_all) - 1, chunk):
        if stop.requested:
            events.append({"t": float(t_all[a]), "kind": "interrupted", "contact": None, "message": "stopped"})
            break
        seg = t_all[a:a + chunk + 1]
        try:
            out = integrate(rhs, y, seg, method="rk4", dt=dt, who="handdyn simulate")
        except HanddynError as exc:
            events.append({"t": float(seg[0]), "kind": "failed", "contact": None, "message": str(exc)})
            break
        ys += list(out.y[1:])
        y = out.y[-1]
        progress(float(seg[-1]))
    Y = np.array(ys)
    t = t_all[: len(Y)]
    q_d = traj(t)[0]
    taus, tens = zip(*(law(float(ti), yi[:N], yi[N:]) for ti, yi in zip(t, Y)))
    series = {"t": t, "theta": Y[:, :N], "dtheta": Y[:, N:], "tau": np.array(taus), "theta_d": q_d,
              "joint_err": np.abs(Y[:, :N] - q_d).max(axis=1)}
    if drive is not None:
        series["tensions"] = np.array(tens)
    return series, events


def run_system(scene: Scene, duration: float, dt: float, progress: Progress, stop: Stop
               ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A constrained system (MLS 6.1) from its initial state, :func:`handdyn.simulate` (RK4 at the scene's step,
    Baumgarte stabilisation) in chunks of 0.1 s."""
    t_all: FloatArray = np.arange(round(duration / dt) + 1, dtype=np.float64) * dt
    q, dq = scene.q0.copy(), scene.dq0.copy()
    parts: dict[str, list[Any]] = {"t": [t_all[:1]], "q": [q[None]], "dq": [dq[None]]}
    extra: dict[str, list[Any]] = {"energy": [], "drift": [], "lam": []}
    events: list[dict[str, Any]] = []
    chunk = max(1, round(0.1 / dt))
    first = True
    for a in range(0, len(t_all) - 1, chunk):
        if stop.requested:
            events.append({"t": float(t_all[a]), "kind": "interrupted", "contact": None, "message": "stopped"})
            break
        seg = t_all[a:a + chunk + 1]
        try:
            r = simulate(scene.system, q, dq, float(seg[-1] - seg[0]), t_eval=seg - seg[0], method="rk4", dt=dt,
                         stabilization="baumgarte")
        except HanddynError as exc:
            events.append({"t": float(seg[0]), "kind": "failed", "contact": None, "message": str(exc)})
            break
        sl = slice(0 if first else 1, None)
        for key, val in (("energy", r.energy), ("drift", r.velocity_residual if r.position_residual is None
                                                 else r.position_residual), ("lam", r.lam)):
            if val is not None:
                extra[key].append(val[sl])
        parts["t"].append(seg[1:])
        parts["q"].append(r.q[1:])
        parts["dq"].append(r.dq[1:])
        q, dq, first = r.q[-1], r.dq[-1], False
        progress(float(seg[-1]))
    series = {k: np.concatenate(v) for k, v in parts.items()}
    T = len(series["t"])
    for key, chunks in extra.items():
        if chunks and len(np.concatenate(chunks)) == T:
            series["multipliers" if key == "lam" else key] = np.concatenate(chunks)
    return series, events
