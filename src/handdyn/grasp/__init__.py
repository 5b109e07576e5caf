"""Chapter 5 of MLS: contact models and friction cones, the grasp map and the hand Jacobian, force closure
(exact cone program, hull cross-check, Ferrari–Canny ε), internal and optimal contact forces, and the warm-started
cone QP of a control loop.

Every conic program of the package (Clarabel, the compiled batched SOCP, the warm-started active-set cone QP) is
solved through the private ``grasp._conic``.
"""

from ._conic._warm_qp import WarmConeQP
from ._closure import (
    MARGIN_TOL,
    ForceClosureResult,
    HullResult,
    characteristic_length,
    ferrari_canny,
    force_closure,
    force_closure_hull,
    force_closure_quality,
    primitive_wrenches,
)
from ._cones import CONTACT_MODELS, FrictionCone
from ._frame import contact_frame
from ._contacts import (
    Contact,
    cone_margins,
    friction_cone,
    in_friction_cones,
    wrench_basis,
    as_contacts,
)
from ._forces import (
    ContactForceSolver,
    controllable_internal_forces,
    internal_force_basis,
    max_margin_internal_force,
    optimal_contact_forces,
)
from ._map import (
    GraspProperties,
    contact_frames,
    contact_jacobian,
    grasp_map,
    grasp_properties,
    hand_jacobian_from_chains,
)

__all__ = [
    "CONTACT_MODELS",
    "MARGIN_TOL",
    "Contact",
    "ContactForceSolver",
    "ForceClosureResult",
    "FrictionCone",
    "GraspProperties",
    "HullResult",
    "WarmConeQP",
    "as_contacts",
    "characteristic_length",
    "cone_margins",
    "contact_frame",
    "contact_frames",
    "contact_jacobian",
    "controllable_internal_forces",
    "ferrari_canny",
    "force_closure",
    "force_closure_hull",
    "force_closure_quality",
    "friction_cone",
    "grasp_map",
    "grasp_properties",
    "hand_jacobian_from_chains",
    "in_friction_cones",
    "internal_force_basis",
    "max_margin_internal_force",
    "optimal_contact_forces",
    "primitive_wrenches",
    "wrench_basis",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
