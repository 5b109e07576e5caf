"""MLS §6.1: constrained Lagrangian systems (Pfaffian constraints, multipliers, Lagrange–d'Alembert), numeric
core and simulation. The SymPy layer, :mod:`handdyn.constrained.symbolic`, is imported on first use.
"""

from __future__ import annotations

from ._kkt import (
    KKTSolution,
    RankDeficientWarning,
    constrained_accelerations,
    constrained_dynamics,
    constraint_forces,
    multipliers,
    solve_constrained,
)
from ._reduce import ReducedSystem, project, reduce_system, reduced_accelerations
from ._system import ConstrainedSystem, ConstrainedTerms, constrained_terms, constraint_residuals, mechanical_energy
from ._integrate import ADAPTIVE_METHODS, Integration, integrate
from ._simulation import SimulationResult, simulate

__all__ = [
    "ADAPTIVE_METHODS",
    "ConstrainedSystem",
    "ConstrainedTerms",
    "Integration",
    "KKTSolution",
    "RankDeficientWarning",
    "ReducedSystem",
    "SimulationResult",
    "constrained_accelerations",
    "constrained_dynamics",
    "constrained_terms",
    "constraint_forces",
    "constraint_residuals",
    "integrate",
    "mechanical_energy",
    "multipliers",
    "project",
    "reduce_system",
    "reduced_accelerations",
    "simulate",
    "solve_constrained",
]


def __getattr__(name: str) -> object:
    # ``handdyn.constrained.symbolic`` on first use: SymPy is not imported with the numeric core.
    if name == "symbolic":
        import importlib

        return importlib.import_module(".symbolic", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    # the public names and the lazily imported ``symbolic``, not the private modules' helpers
    return [*__all__, "symbolic"]
