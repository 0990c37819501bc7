"""Newton's method on a residual with a sparse Jacobian; knows nothing about belts.

Three refinements over the textbook iteration:

- ``branches``: for piecewise-smooth residuals (contact on/off, stick/slip) the caller can
  name the branch every switching point is on.  Each pass of Newton then runs with the
  branches frozen (a smooth system, quadratic convergence); if the converged state lies on
  other branches, they are updated and Newton runs again, at most ``max_passes`` times (a
  primal-dual active-set strategy).  A point still switching after that sits at a kink of a
  continuous law, where either branch gives nearly the same force; the last pass is kept.

- ``max_jacobians``: after that many Jacobian updates in one solve the last factorisation is
  kept (a chord iteration).  Piecewise-smooth laws (contact on/off, stick/slip) can make full
  Newton cycle between branches; a frozen matrix turns the iteration into a contraction.
- ``reuse``: a caller that solves many similar systems (time steps) passes the factorisation
  of the previous solve back in (``lu``); it is refreshed only when the iteration contracts
  slowly (ratio of successive updates above ``refresh_ratio``).
"""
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
    max_jacobians: int = 25
    reuse: bool = False
    refresh_ratio: float = 0.2
    max_passes: int = 4

    def __post_init__(self):
        if not (self.tol > 0 and self.residual_tol > 0 and self.max_iterations >= 1
                and self.max_jacobians >= 1 and 0 < self.refresh_ratio < 1
                and self.max_passes >= 1):
            raise ValueError("Newton tolerances must be positive, max_iterations, "
                             "max_jacobians and max_passes >= 1, 0 < refresh_ratio < 1")


@dataclass
class NewtonResult:
    x: np.ndarray
    converged: bool
    iterations: int
    residual: float            # max |R| at the start of the last iteration
    reason: str = ""
    lu: object = None          # the factorisation last used (for ``reuse``)
    jacobians: int = 0
    passes: int = 1            # active-set passes (with ``branches``)
    settled: bool = True       # the branches of the result are those it was solved with
    active: object = None      # the branches of the last pass


def factorize(J):
    """Sparse LU factors of J, or a SolverError that says the matrix is singular."""
    try:
        lu = spla.splu(J.tocsc())
    except RuntimeError as err:                                   # "Factor is exactly singular"
        raise SolverError(f"the tangent matrix is singular ({err}): is the belt held against "
                          "rigid-body motion, and is the state not at a critical point?") from None
    return lu


def newton(evaluate, x0, settings=NewtonSettings(), scale=1.0, force_scale=0.0, lu=None,
           branches=None, active=None):
    """Solve R(x) = 0 from x0; ``evaluate(x, jacobian)`` returns (R, J or None).

    ``scale`` (scalar or per-unknown) sets the size of an acceptable update.  ``lu`` is a
    factorisation to start from (only used with ``settings.reuse``).  With ``branches(x)``
    (an array naming the branch of each switching point, or None) ``evaluate`` is called as
    ``evaluate(x, jacobian, active)`` with the frozen branches.  The result says whether it
    converged and why not; raises only for a singular system.  ``branches(x, previous)``
    gets the branches a pass was solved with, so that a switch can depend on where a point
    came from (a slipping point whose slip reverses sticks first).  ``active`` is a first
    guess of the branches (default: those at x0).
    """
    if branches is not None and active is None:
        active = branches(np.asarray(x0, dtype=float), None)
    if active is None:
        return _newton(lambda x, jac: evaluate(x, jac, None) if branches else evaluate(x, jac),
                       x0, settings, scale, force_scale, lu)
    iterations, jacobians, x = 0, 0, x0
    result = None
    for k in range(1, settings.max_passes + 1):
        result = _newton(lambda y, jac: evaluate(y, jac, active), x, settings, scale,
                         force_scale, lu)
        iterations += result.iterations
        jacobians += result.jacobians
        result.iterations, result.jacobians, result.passes = iterations, jacobians, k
        result.active = active
        if not result.converged:
            return result
        found = branches(result.x, active)
        if np.array_equal(found, active):
            return result
        active, x, lu = found, result.x, result.lu
    result.settled = False
    return result


def _newton(evaluate, x0, settings, scale, force_scale, lu):
    x = np.array(x0, dtype=float)
    if not settings.reuse:
        lu = None
    R, J = evaluate(x, lu is None)
    r = float(np.max(np.abs(R), initial=0.0))
    if force_scale > 0.0 and r <= settings.residual_tol * force_scale:
        return NewtonResult(x, True, 0, r, lu=lu)
    jacobians, previous = 0, None
    for k in range(1, settings.max_iterations + 1):
        if not np.all(np.isfinite(R)):
            return NewtonResult(x, False, k - 1, np.inf, "the residual is not finite",
                                jacobians=jacobians)
        if J is not None:
            lu = factorize(J)
            jacobians += 1
        dx = lu.solve(-R)
        if not np.all(np.isfinite(dx)):
            return NewtonResult(x, False, k, np.inf, "the Newton update is not finite",
                                jacobians=jacobians)
        x += dx
        size = float(np.max(np.abs(dx) / scale, initial=0.0))
        if size <= settings.tol:
            return NewtonResult(x, True, k, r, lu=lu, jacobians=jacobians)
        slow = previous is not None and size > settings.refresh_ratio * previous
        refresh = jacobians < settings.max_jacobians and (not settings.reuse or slow)
        previous = size
        R, J = evaluate(x, refresh)
        r = float(np.max(np.abs(R), initial=0.0))
    return NewtonResult(x, False, settings.max_iterations, r,
                        f"no convergence in {settings.max_iterations} Newton iterations",
                        jacobians=jacobians)
