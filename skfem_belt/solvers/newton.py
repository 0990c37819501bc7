"""Newton's method on a residual with a sparse Jacobian; knows nothing about belts.

Three refinements over the textbook iteration:

- ``branches``: for piecewise-smooth residuals (contact on/off, stick/slip) the caller can
  name the branch every switching point is on.  Each pass of Newton then runs with the
  branches frozen (a smooth system, quadratic convergence); if the converged state lies on
  other branches, they are updated and Newton runs again, at most ``max_passes`` times (a
  primal-dual active-set strategy).  If the branches still change after that (points at
  the kinks of a continuous law pushing each other across), a semi-smooth Newton iteration
  on the law itself finishes the solve, with a backtracking line search on |R| against the
  cycling that plain semi-smooth Newton is prone to.

- ``max_jacobians``: after that many Jacobian updates in one solve the last factorisation is
  kept (a chord iteration).  Piecewise-smooth laws (contact on/off, stick/slip) can make full
  Newton cycle between branches; a frozen matrix turns the iteration into a contraction.
- ``reuse``: a caller that solves many similar systems (time steps) passes the factorisation
  of the previous solve back in (``lu``); it is refreshed only when the iteration contracts
  slowly (ratio of successive updates above ``refresh_ratio``).
"""
from dataclasses import dataclass

import numpy as np

from .linear import SingularMatrix, solver_for


class SolverError(RuntimeError):
    """A solver could not continue; ``last`` holds what was computed so far (solver-specific)."""

    def __init__(self, message, last=None):
        super().__init__(message)
        self.last = last


@dataclass(frozen=True)
class NewtonSettings:
    """Convergence: the error left in the unknowns, max |dx_i| / scale_i, is below ``tol``.

    The error left after an update is estimated from the last two updates (see ``_newton``):
    with the consistent tangent Newton converges quadratically, so once it contracts an
    update bounds the error of the iterate it started from, and the new iterate is far more
    accurate still.  A residual test would need a force scale that survives round-off in the inertia
    terms (they grow like 1/dt^2), which the update test does not.  A start that is already
    in equilibrium (max |R| <= ``residual_tol`` times the caller's force scale) returns at once.
    """

    tol: float = 1e-10
    residual_tol: float = 1e-10
    max_iterations: int = 25
    max_jacobians: int = 25
    reuse: bool = False
    refresh_ratio: float = 0.2
    max_passes: int = 3
    branch_tol: float = 1e-4   # branches are integers; continuous parts (slip directions) may
                               # change by this much and count as settled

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
    passes: int = 1            # active-set passes (with ``branches``); max_passes + 1 if the
    active: object = None      # semi-smooth iteration had to finish; the branches at the end
    settled: bool = True       # False: converged on frozen branches that the law would change
    law_residual: float = 0.0  # max |R| of the law itself at x when not settled


_SOLVERS = {}


def factorize(J):
    """LU factors of the CSR matrix J (an object with ``solve``), or a SolverError that says
    the matrix is singular.  The solver is chosen once per sparsity pattern
    (``linear.solver_for``: a bordered band where the pattern allows, else SuperLU)."""
    key = (J.shape, J.nnz, J.indptr.ctypes.data, J.indices.ctypes.data)
    cached = _SOLVERS.get(key)
    if cached is None or not (np.array_equal(cached[0], J.indptr)
                              and np.array_equal(cached[1], J.indices)):
        if len(_SOLVERS) > 32:
            _SOLVERS.clear()
        cached = _SOLVERS[key] = (J.indptr.copy(), J.indices.copy(),
                                  solver_for(J.indptr, J.indices, J.shape[0]))
    solver = cached[2]
    try:
        factors = solver.factor(J.data)
    except SingularMatrix as err:
        raise SolverError(f"the tangent matrix is singular ({err}): is the belt held against "
                          "rigid-body motion, and is the state not at a critical point?") from None
    return factors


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
        if np.allclose(found, active, rtol=0.0, atol=settings.branch_tol):
            return result
        active, x, lu = found, result.x, result.lu
    final = semismooth(lambda y, jac: evaluate(y, jac, None), result.x, settings, scale)
    final.iterations += iterations
    final.jacobians += jacobians
    final.passes = settings.max_passes + 1
    if final.converged:
        final.active = branches(final.x, None)
        return final
    # the last pass solved its branches exactly; the points still switching sit at kinks of
    # a continuous law: keep it, and say how far it is from the law
    result.iterations, result.jacobians = final.iterations, final.jacobians
    result.settled = False
    result.law_residual = float(np.max(np.abs(evaluate(result.x, False, None)[0]), initial=0.0))
    result.reason = (f"branches unsettled after {settings.max_passes} passes (residual of the "
                     f"law {result.law_residual:.3g})")
    return result


def _converged(size, previous, tol):
    """Is the error left after an update of ``size`` (after one of ``previous``) below tol?

    With contraction rate rho = size / previous it is about size rho / (1 - rho) (quadratic
    convergence: rho -> 0; a chord: rho constant)."""
    rate = size / previous if previous else 1.0
    return size <= tol or (rate < 0.5 and size * rate / (1.0 - rate) <= tol)


def semismooth(evaluate, x0, settings=NewtonSettings(), scale=1.0, backtracks=12):
    """Newton on a piecewise-smooth residual with a backtracking line search on |R|_2;
    ``evaluate(x, jacobian)`` returns (R, J).  The finisher of ``newton``, and a solver of
    its own from a start near the solution."""
    x = np.array(x0, dtype=float)
    R, J = evaluate(x, True)
    norm = float(np.linalg.norm(R))
    previous = None                    # size of the last update if it was a full step
    for k in range(1, settings.max_iterations + 1):
        lu = factorize(J)
        dx = lu.solve(-R)
        if not np.all(np.isfinite(dx)):
            return NewtonResult(x, False, k, np.inf, "the Newton update is not finite")
        size = float(np.max(np.abs(dx) / scale, initial=0.0))
        if _converged(size, previous, settings.tol):
            return NewtonResult(x + dx, True, k, norm, lu=lu, jacobians=k)
        step = 1.0
        for _ in range(backtracks):
            R_new, J_new = evaluate(x + step * dx, True)
            new_norm = float(np.linalg.norm(R_new))
            if np.isfinite(new_norm) and new_norm <= (1.0 - 1e-4 * step) * norm:
                break
            step *= 0.5
        else:
            return NewtonResult(x, False, k, norm, "the line search found no decrease of the "
                                "residual", jacobians=k)
        previous = size if step == 1.0 else None     # a damped step says nothing of the rate
        x, R, J, norm = x + step * dx, R_new, J_new, new_norm
    return NewtonResult(x, False, settings.max_iterations, norm,
                        f"no convergence in {settings.max_iterations} semi-smooth Newton "
                        "iterations", jacobians=settings.max_iterations)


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
        if _converged(size, previous, settings.tol):
            return NewtonResult(x, True, k, r, lu=lu, jacobians=jacobians)
        slow = previous is not None and size > settings.refresh_ratio * previous
        refresh = jacobians < settings.max_jacobians and (not settings.reuse or slow)
        previous = size
        R, J = evaluate(x, refresh)
        r = float(np.max(np.abs(R), initial=0.0))
    return NewtonResult(x, False, settings.max_iterations, r,
                        f"no convergence in {settings.max_iterations} Newton iterations",
                        jacobians=jacobians)
