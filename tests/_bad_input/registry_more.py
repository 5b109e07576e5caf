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
