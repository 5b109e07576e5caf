"""More valid calls for the registry (issue 13 follow-up): the names that were PENDING in registry.py.

Imported at the end of registry.py (it adds to the same :data:`ENTRIES`); the slow callables get tiny calls (few
samples, 0.01 s durations) so the harness stays fast.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import handdyn as hd

from .registry import E, _w
from .world import World

S, SH, T, K, Y = hd.systems, hd.shapes, hd.tendons, hd.control, hd.control.hierarchy

_TET_V = 0.05 * np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
_TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


# ---------------------------------------------------------------------------------------------------- methods
def _four_bar_velocity(w: World) -> Any:
    fb = S.four_bar()
    return _w(fb.velocity, q=fb.assemble(np.array(0.3)), dtheta1=np.array(0.5))


E("systems.FourBar.velocity", _four_bar_velocity, kinds={"dtheta1": "scalar_array"})


def _tet_file() -> str:
    import tempfile

    import trimesh

    path = tempfile.gettempdir() + "/handdyn-bad-input-tet.stl"
    trimesh.Trimesh(_TET_V, _TET_F).export(path)
    return path


E("shapes.Mesh.from_file", lambda w: _w(SH.Mesh.from_file, path=_tet_file(), scale=1.0),
  kinds={"path": "path", "scale": "positive"})
E("shapes.Mesh.from_trimesh", lambda w: _w(SH.Mesh.from_trimesh, mesh=__import__("trimesh").Trimesh(_TET_V, _TET_F)),
  kinds={"mesh": "any_model"})
E("tendons.TendonNetwork.from_callables",
  lambda w: (lambda n: _w(T.TendonNetwork.from_callables, h=n.h_fn, jacobian=n.jacobian_fn, n_joints=2,
                          n_tendons=3))(T.n_plus_one_network([0.01, 0.008])),
  kinds={"h": "callable", "jacobian": "callable", "n_joints": "count", "n_tendons": "count"})


def _from_sympy(w: World) -> Any:
    import sympy as sp

    t1, t2 = sp.symbols("theta1 theta2")
    return _w(T.TendonNetwork.from_sympy, h_exprs=[0.01 * t1, -0.01 * t1 + 0.008 * t2, -0.008 * t2],
              theta_symbols=[t1, t2], stiffness=np.full(3, 100.0))


E("tendons.TendonNetwork.from_sympy", _from_sympy,
  kinds={"h_exprs": "models", "theta_symbols": "counted_models", "stiffness": "array"})
E("control.GraspController.update_contacts",
  lambda w: _w(K.GraspController(w.hand, 10.0, 5.0).update_contacts, contacts=list(w.hand.contacts)),
  kinds={"contacts": "counted_models"})
def _hier_forces(w: World) -> Any:
    robot = Y.hand_robot(w.hand)
    return _w(Y.HierarchicalController(robot).forces, state=robot.state_up([(w.th, w.dth), None]), t=0.0)


E("control.hierarchy.HierarchicalController.forces", _hier_forces, kinds={"state": "model", "t": "scalar"})


# ---------------------------------------------------------------------------------------------------- symbolic
def _sym() -> Any:
    return hd.constrained.symbolic


_RANK = hd.errors.RankDeficientError
_QS = {"q": "counted_models", "dq": "counted_models"}
_LQ = {"L": None, **_QS}  # any SymPy expression (a symbol's name too) is a valid Lagrangian


def _pend(w: World, fn: str, **extra: Any) -> Any:
    m = hd.systems.planar_pendulum_symbolic()
    return _w(getattr(_sym(), fn), L=m.L, q=m.q, dq=m.dq, **extra)


def _knife(fn: str) -> Any:
    m = hd.systems.knife_edge_symbolic()
    return _w(getattr(_sym(), fn), L=m.L, q=m.q, dq=m.dq, A=m.A, independent=[m.q[0], m.q[2]])


def _pend_params() -> dict[str, float]:
    return {"m": 1.0, "g": 9.81, "l": 1.0}


E("constrained.symbolic.constrained_equations",
  lambda w: _pend(w, "constrained_equations", A=hd.systems.planar_pendulum_symbolic().A),
  kinds={**_LQ, "A": "sym_A"}, allow={("A", "dependent_rows"): _RANK, ("A", "zero_rows"): _RANK})
E("constrained.symbolic.numeric_system",
  lambda w: _pend(w, "numeric_system", A=hd.systems.planar_pendulum_symbolic().A, params=_pend_params()),
  # dependent rows are valid here: the numeric solvers report them at run time, or take dependent='lstsq'
  kinds={**_LQ, "A": "sym_matrix", "params": "any_model"})
E("constrained.symbolic.lagrange_dalembert", lambda w: _knife("lagrange_dalembert"),
  kinds={**_LQ, "A": "sym_A", "independent": "counted_models"},
  allow={("A", "dependent_rows"): _RANK, ("A", "zero_rows"): _RANK})
E("constrained.symbolic.spurious_terms", lambda w: _knife("spurious_terms"),
  kinds={**_LQ, "A": "sym_A", "independent": "counted_models"},
  allow={("A", "dependent_rows"): _RANK, ("A", "zero_rows"): _RANK})


def _pend_qa(fn: str, with_dq: bool = True) -> Any:
    m = hd.systems.planar_pendulum_symbolic()
    return _w(getattr(_sym(), fn), A=m.A, q=m.q, **({"dq": m.dq} if with_dq else {}))


E("constrained.symbolic.constraint_dot", lambda w: _pend_qa("constraint_dot"), kinds={"A": "sym_matrix", **_QS})
E("constrained.symbolic.is_holonomic", lambda w: _pend_qa("is_holonomic", False),
  kinds={"A": "sym_matrix", "q": "counted_models"})
E("constrained.symbolic.holonomic_constraint", lambda w: _pend_qa("holonomic_constraint", False),
  kinds={"A": "sym_matrix", "q": "counted_models"})


def _pfaffian(w: World) -> Any:
    m = hd.systems.planar_pendulum_symbolic()
    x, y = m.q
    return _w(_sym().pfaffian, constraints=[x * m.dq[0] + y * m.dq[1]], q=m.q, dq=m.dq)


E("constrained.symbolic.pfaffian", _pfaffian, kinds={"constraints": "sym_matrix", **_QS})


def _christoffel(w: World) -> Any:
    import sympy as sp

    m = hd.systems.planar_pendulum_symbolic()
    return _w(_sym().christoffel_coriolis, M=sp.diag(sp.Symbol("m"), sp.Symbol("m")), q=m.q, dq=m.dq)


E("constrained.symbolic.christoffel_coriolis", _christoffel, kinds={"M": "sym_matrix", **_QS})


def _system_from_terms(w: World) -> Any:
    import sympy as sp

    m = hd.systems.planar_pendulum_symbolic()
    ms, g = sp.symbols("m g")
    return _w(_sym().system_from_terms, M=sp.diag(ms, ms), C=sp.zeros(2, 2), N=sp.Matrix([0, ms * g]), q=m.q,
              dq=m.dq, A=m.A, params=_pend_params())


E("constrained.symbolic.system_from_terms", _system_from_terms,
  kinds={"M": "sym_matrix", "C": "sym_matrix", "N": "sym_matrix", "A": "sym_matrix", **_QS, "params": "any_model"})
E("constrained.symbolic.combine_trig",
  lambda w: _w(_sym().combine_trig, expr=__import__("sympy").sin(__import__("sympy").Symbol("x")) ** 2),
  kinds={"expr": "sym_expr"})
E("constrained.symbolic.is_zero",
  lambda w: _w(_sym().is_zero, expr=__import__("sympy").Symbol("x") * 0, probes=3, digits=30, seed=1),
  kinds={"expr": "sym_expr", "probes": "count", "digits": "count", "seed": "int"})


def _generate(w: World) -> Any:
    import sympy as sp

    x, y = sp.symbols("x y")
    return _w(_sym().generate, expr=sp.Matrix([x * y, x + y]), args=[[x, y]], backend="python")


E("constrained.symbolic.generate", _generate, kinds={"expr": "sym_expr", "args": "models"})
E("constrained.symbolic.planar_chain_equations", lambda w: _w(_sym().planar_chain_equations, lengths=2),
  kinds={"lengths": "count"})


def _rigid_body_equations(w: World) -> Any:
    import sympy as sp

    th, dth = sp.symbols("theta dtheta")
    body = _sym().Body(1, [sp.cos(th), sp.sin(th)], inertia=0.1, angle=th)
    return _w(_sym().rigid_body_equations, q=[th], dq=[dth], bodies=[body])


E("constrained.symbolic.rigid_body_equations", _rigid_body_equations,
  kinds={"q": "counted_models", "dq": "counted_models", "bodies": "models"})


# ---------------------------------------------------------------------------------------------------- synthesis
Z = hd.synthesis
_SPHERE = SH.Sphere(0.03)


def _two_finger() -> Any:
    return Z.planar_two_finger(np.array([0.1, 0.08]), 0.12, 0.01)


def _grasps() -> Any:
    """Four candidates of the planar two-finger hand on a sphere (kept all: the harness needs records, not quality)."""
    return Z.synthesize_grasps(_two_finger(), _SPHERE, 4, seed=0, batch=4, keep="all")


def _parquet() -> str:
    import tempfile

    path = tempfile.gettempdir() + "/handdyn-bad-input-grasps.parquet"
    _grasps().to_parquet(path)
    return path


_DESCENT_FLOATS = ("w_fc", "damping", "max_translation", "max_rotation", "max_joint_step", "anneal_joint",
                   "anneal_translation")
E("synthesis.DescentOptions", lambda w: _w(Z.DescentOptions, iterations=25, w_fc=0.02, damping=1e-6,
                                          max_translation=0.01, max_rotation=0.2, max_joint_step=0.2,
                                          anneal_iterations=8, anneal_joint=0.15, anneal_translation=0.005,
                                          polish_iterations=8),
  kinds={"iterations": "int", "anneal_iterations": "int", "polish_iterations": "int",
         **{k: "positive" for k in _DESCENT_FLOATS}})
E("synthesis.SurfaceProxy", lambda w: _w(Z.SurfaceProxy, shape=_SPHERE, samples=200, seed=0, cell=0.0025, margin=0.025),
  kinds={"shape": "model", "samples": "count", "seed": "int", "cell": "positive", "margin": "positive"})
E("synthesis.allegro", lambda w: _w(Z.allegro, side="right"), kinds={"side": "choice"})
E("synthesis.as_synthesis_hand", lambda w: _w(Z.as_synthesis_hand, fingers=hd.systems.trifinger_fingers(),
                                              tip_radius=0.01),
  kinds={"fingers": "models", "tip_radius": "positive"})
E("synthesis.contact_frames_from_normals",
  lambda w: _w(Z.contact_frames_from_normals, points=np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]]),
               inward=np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])))
E("synthesis.read_parquet", lambda w: _w(Z.read_parquet, path=_parquet()), kinds={"path": "path"})
E("synthesis.grasp_system", lambda w: _w(Z.grasp_system, hand=_two_finger(), grasps=_grasps(), index=0, mass=0.1),
  kinds={"hand": "model", "grasps": "model", "index": "int", "mass": "positive"})
E("synthesis.synthesize_grasps", lambda w: _w(Z.synthesize_grasps, fingers=_two_finger(), shape=_SPHERE, n=4, seed=0,
                                              batch=4, keep="all", mu=0.5),
  kinds={"fingers": "any_model", "shape": "model", "n": "count", "batch": "count", "keep": "choice",
         "mu": "positive"})


def _evaluate(w: World) -> Any:
    gs = _grasps()
    return _w(Z.evaluate_grasps, hand=_two_finger(), shape=_SPHERE, g_po=gs.g_po, theta=gs.theta, mu=0.5)


E("synthesis.evaluate_grasps", _evaluate, kinds={"hand": "model", "shape": "model", "g_po": "se3", "mu": "positive"})


# ---------------------------------------------------------------------------------------------------- report, scene
R, SC = hd.report, hd.scene


def _tmp(name: str) -> str:
    import tempfile

    return tempfile.gettempdir() + "/" + name


def _grasp_view(w: World) -> tuple[dict[str, Any], dict[str, Any]]:
    geometry = R.geometry_from_hand(w.hand, {"shape": "sphere", "radius": 0.06}, 0.01)
    return geometry, R.grasp_frame(w.hand, w.th, w.g_po)


E("report.grasp_html", lambda w: (lambda gf: _w(R.grasp_html, geometry=gf[0], frame=gf[1], f=np.zeros(9)))(
    _grasp_view(w)), kinds={"geometry": "any_model", "frame": "any_model"})
E("report.write_grasp_html", lambda w: (lambda gf: _w(R.write_grasp_html, path=_tmp("handdyn-bad-input-grasp.html"),
                                                      geometry=gf[0], frame=gf[1]))(_grasp_view(w)),
  kinds={"path": "out_path", "geometry": "any_model", "frame": "any_model"})
E("scene.synthesis_hand_and_shape", lambda w: _w(SC.synthesis_hand_and_shape, scene=SC.load_scene("allegro-sphere")),
  kinds={"scene": "model"})


def _analysis_html(w: World) -> Any:
    scene = SC.load_scene("trifinger-ball")
    return _w(SC.write_analysis_html, scene=scene, result=SC.analyze(scene), path=_tmp("handdyn-bad-input-an.html"))


E("scene.write_analysis_html", _analysis_html, kinds={"scene": "model", "result": "any_model", "path": "out_path"})


# ---------------------------------------------------------------------------------------------------- mujoco runs
J = hd.mujoco


def _run_args(w: World) -> dict[str, Any]:
    sc = w.scene
    return {"plant": sc.plant, "controller": sc.controller(10.0, 5.0, margin=0.1), "duration": 0.01, "tips": sc.tips,
            "trajectory": J.object_trajectory(sc.g_po0, 0.01, np.zeros(2)), "settle": 0.0}


E("mujoco.run_grasp", lambda w: _w(J.run_grasp, **_run_args(w)),
  kinds={"plant": "model", "controller": "model", "trajectory": "callable", "duration": "positive", "tips": "model",
         "settle": "nonnegative"})


def _grasp_run(w: World) -> Any:
    return J.run_grasp(**_run_args(w))


E("report.events_from_grasp_run", lambda w: _w(R.events_from_grasp_run, run=_grasp_run(w)), kinds={"run": "model"})
E("report.series_from_grasp_run", lambda w: _w(R.series_from_grasp_run, run=_grasp_run(w), hand=w.scene.hand,
                                               tips=w.scene.tips), kinds={"run": "model", "hand": "model",
                                                                          "tips": "model"})
E("report.save_grasp_run", lambda w: _w(R.save_grasp_run, out_dir=_tmp("handdyn-bad-input-run"), run=_grasp_run(w),
                                        hand=w.scene.hand, tips=w.scene.tips),
  kinds={"out_dir": "out_path", "run": "model", "hand": "model", "tips": "model"})
E("report.trifinger_cube_run", lambda w: _w(R.trifinger_cube_run, out_dir=_tmp("handdyn-bad-input-cube"),
                                            duration=0.01, settle=0.0, move_time=0.01, margin=0.3),
  kinds={"out_dir": "out_path", "duration": "positive", "settle": "nonnegative", "move_time": "positive",
         "margin": "nonnegative"})


# ---------------------------------------------------------------------------------------------------- Allegro
# tips: fewer tips are valid (a smaller hand), so "models", not "counted_models"
E("synthesis.hand_from_urdf_tips",
  lambda w: _w(Z.hand_from_urdf_tips, urdf_path=hd.chains.allegro_hand_urdf(), tips=list(hd.chains.ALLEGRO_RIGHT_TIPS),
               tip_radius=0.012), kinds={"urdf_path": "path", "tips": "models", "tip_radius": "positive"},
  verify=False)
for _f in ("allegro_ball_scene", "allegro_box_scene"):
    E(f"systems.{_f}", lambda w, _f=_f: _w(getattr(S, _f), mass=0.1, mu=1.0, gamma=0.01, tip_radius=0.012,
                                           timestep=0.001),
      kinds={k: "positive" for k in ("mass", "mu", "gamma", "tip_radius", "timestep")}, verify=False)


# ---------------------------------------------------------------------------------------------------- run folders
def _run_folder(w: World) -> Any:
    """A tiny run folder (0.01 s of the planar ball scene) read back as a report.Run."""
    out = R.save_grasp_run(_tmp("handdyn-bad-input-run"), _grasp_run(w), w.scene.hand, w.scene.tips)
    return R.read_run(out)


E("report.contact_force_parts", lambda w: _w(R.contact_force_parts, run=_run_folder(w)), kinds={"run": "model"})
E("report.plots_figure", lambda w: _w(R.plots_figure, run=_run_folder(w), max_points=100),
  kinds={"run": "model", "max_points": "count"})


def _write_run(w: World) -> Any:
    return _w(R.write_run, out_dir=_tmp("handdyn-bad-input-written"), scene={"name": "tiny"}, meta={"seed": 0},
              series={"t": np.arange(3.0), "theta": np.ones((3, 2))},
              events=[{"t": 0.0, "kind": "start", "contact": None, "message": ""}], summary={"ok": True},
              geometry={"shape": "sphere", "radius": 0.03})


E("report.write_run", _write_run, kinds={"out_dir": "out_path", "scene": "any_model", "meta": "any_model",
                                         "series": "any_model", "events": "models", "summary": "any_model",
                                         "geometry": "any_model"})


def _dataset_dir() -> str:
    import tempfile

    return tempfile.mkdtemp(prefix="handdyn-bad-input-dataset-")


def _dataset() -> str:
    """A four-candidate dataset of the planar two-finger hand, one shard, in-process (no Ray)."""
    out = _dataset_dir()
    Z.synthesize_dataset(_two_finger(), _SPHERE, 4, out, shard_size=4, progress=False, keep="all")
    return out


E("synthesis.synthesize_dataset",
  lambda w: _w(Z.synthesize_dataset, hand=_two_finger(), shape=_SPHERE, n=4, out=_dataset_dir(), shard_size=4,
               seed=0, workers=1, progress=False),
  kinds={"hand": "model", "shape": "model", "n": "count", "out": "out_path", "shard_size": "count", "seed": "int",
         "workers": "count", "progress": None})
E("synthesis.read_dataset", lambda w: _w(Z.read_dataset, path=_dataset()), kinds={"path": "path"})


# ---------------------------------------------------------------------------------------------------- placement
_BALL4 = SH.Sphere(0.04)
_TARGETS = 0.04 * np.array([[0.0, -1.0, 0.3], [0.87, 0.5, 0.3], [-0.87, 0.5, 0.3]])
E("hand.place_fingertips",
  lambda w: _w(hd.hand.place_fingertips, fingers=hd.systems.trifinger_fingers(), shape=_BALL4,
               g_po=hd.make_se3(np.eye(3), [0.0, 0.0, 0.05]), targets=_TARGETS, tip_radius=0.0095, mu=0.8, mass=0.1),
  kinds={"fingers": "any_model", "shape": "model", "g_po": "se3", "tip_radius": "nonnegative",  # 0: point tips
         "mu": "positive", "mass": "positive"})
