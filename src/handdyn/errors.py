"""The exceptions handdyn raises.

A small hierarchy in one module (the pattern of mink and qpsolvers): every error is a :class:`HanddynError`,
and each also derives from the built-in exception a caller would expect (``ValueError`` for bad input,
``ArithmeticError`` for singular configurations), so that ``except ValueError`` keeps working.

Messages name the argument, the expected shape or range and what was given.
"""

from __future__ import annotations

__all__ = [
    "ConstraintViolationError",
    "FrictionConeViolation",
    "HanddynError",
    "InfeasibleError",
    "InputError",
    "NotForceClosureError",
    "RankDeficientError",
    "ShapeError",
    "SingularConfigurationError",
    "SolverError",
    "UnknownFrameError",
]


class HanddynError(Exception):
    """Base class of every error raised by handdyn."""


class InputError(HanddynError, ValueError):
    """An argument is out of its documented range or of the wrong kind."""


class ShapeError(InputError):
    """An array argument has the wrong shape."""


class UnknownFrameError(InputError, KeyError):
    """A frame or joint name does not exist in a model (URDF, MuJoCo)."""

    def __str__(self) -> str:  # KeyError would print the message with quotes around it
        return str(self.args[0]) if self.args else ""


class SingularConfigurationError(HanddynError, ArithmeticError):
    """A matrix that the formula inverts is singular at this configuration (J_h, A M^-1 A^T, P K, ...)."""


class RankDeficientError(SingularConfigurationError):
    """A set of constraints, or a coupling matrix, loses rank."""


class ConstraintViolationError(HanddynError, ValueError):
    """A state does not satisfy the constraints it is claimed to satisfy (an inconsistent grasp, h(q) != 0)."""


class InfeasibleError(HanddynError, ArithmeticError):
    """An optimisation problem (contact forces, tendon tensions) has no solution.

    ``direction`` carries a certificate of infeasibility when the solver supplies one.
    """

    def __init__(self, message: str, direction: object | None = None) -> None:
        super().__init__(message)
        self.direction = direction


class NotForceClosureError(InfeasibleError):
    """A grasp or a tendon network is not force-closure where the computation needs it to be."""


class FrictionConeViolation(HanddynError, ArithmeticError):
    """A contact force leaves its friction cone (the contact would slip or open)."""


class SolverError(HanddynError, RuntimeError):
    """A numerical solver failed for a reason other than infeasibility."""


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
