"""Newton's method on a residual with a sparse Jacobian; knows nothing about belts."""
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla


class SolverError(RuntimeError):
    """A solver could not continue; ``last`` holds what was computed so far (solver-specific)."""

    def __init__(self, message, last=None):
        super().__init__(message)
        self.last = last


@dataclass(frozen=True)
class NewtonSettings:
    """Convergence: the last update is negligible, max |dx_i| / scale_i <= ``tol``.

    With the consistent tangent Newton converges quadratically, so the update of a step
    bounds the error of the iterate it started from, and the new iterate is far more accurate
    still.  A residual test would need a force scale that survives round-off in the inertia
    terms (they grow like 1/dt^2), which the update test does not.  A start that is already
    in equilibrium (max |R| <= ``residual_tol`` times the caller's force scale) returns at once.
    """

    tol: float = 1e-10
    residual_tol: float = 1e-10
    max_iterations: int = 25

    def __post_init__(self):
        if not (self.tol > 0 and self.residual_tol > 0 and self.max_iterations >= 1):
            raise ValueError("Newton tolerances must be positive and max_iterations >= 1")


@dataclass
class NewtonResult:
    x: np.ndarray
    converged: bool
    iterations: int
    residual: float            # max |R| at the start of the last iteration
    reason: str = ""


def factorize(J):
    """Sparse LU factors of J, or a SolverError that says the matrix is singular."""
    try:
        lu = spla.splu(J.tocsc())
    except RuntimeError as err:                                   # "Factor is exactly singular"
        raise SolverError(f"the tangent matrix is singular ({err}): is the belt held against "
                          "rigid-body motion, and is the state not at a critical point?") from None
    return lu


def newton(evaluate, x0, settings=NewtonSettings(), scale=1.0, force_scale=0.0):
    """Solve R(x) = 0 from x0; ``evaluate(x)`` returns (R, J).

    ``scale`` (scalar or per-unknown) sets the size of an acceptable update; the result says
    whether it converged and why not (never raises for non-convergence, only for a singular
    or non-finite system).
    """
    x = np.array(x0, dtype=float)
    R, J = evaluate(x)
    r = float(np.max(np.abs(R), initial=0.0))
    if force_scale > 0.0 and r <= settings.residual_tol * force_scale:
        return NewtonResult(x, True, 0, r)
    for k in range(1, settings.max_iterations + 1):
        if not np.all(np.isfinite(R)):
            return NewtonResult(x, False, k - 1, np.inf, "the residual is not finite")
        dx = factorize(J).solve(-R)
        if not np.all(np.isfinite(dx)):
            return NewtonResult(x, False, k, np.inf, "the Newton update is not finite")
        x += dx
        if np.max(np.abs(dx) / scale, initial=0.0) <= settings.tol:
            return NewtonResult(x, True, k, r)
        R, J = evaluate(x)
        r = float(np.max(np.abs(R), initial=0.0))
    return NewtonResult(x, False, settings.max_iterations, r,
                        f"no convergence in {settings.max_iterations} Newton iterations")
