"""Newton's method on a residual with a sparse Jacobian; knows nothing about belts.

Three refinements over the textbook iteration:

- ``branches``: for piecewise-smooth residuals (contact on/off, stick/slip) the caller can
  name the branch every switching point is on.  Each pass of Newton then runs with the
  branches frozen (a smooth system, quadratic convergence); if the converged state lies on
  other branches, they are updated and Newton runs again, at most ``max_passes`` times (a
  primal-dual active-set strategy).  If the branches still change after that (points at
  the kinks of a continuous law pushing each other across), a semi-smooth Newton iteration
  on the law itself finishes the solve, with a backtracking line search (Deuflhard's
  restricted monotonicity test on the Newton correction) against the cycling that plain
  semi-smooth Newton is prone to.

- ``max_jacobians``: after that many Jacobian updates in one solve the last factorisation is
  kept (a chord iteration).  Piecewise-smooth laws (contact on/off, stick/slip) can make full
  Newton cycle between branches; a frozen matrix turns the iteration into a contraction.
- ``reuse``: a caller that solves many similar systems (time steps) passes the factorisation
  of the previous solve back in (``lu``); it is refreshed only when the iteration contracts
  slowly (ratio of successive updates above ``refresh_ratio``).

Every solve books what it did into a ``Work`` (iterations, evaluations, factorisations,
solves and the time in each), so that callers can sum costs without instrumenting the solver.
"""
import time
from dataclasses import dataclass, field, fields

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
    accurate still.  After the first update (no rate yet), and after every full step of the
    semi-smooth finish, the simplified Newton correction, the next update with the last
    factors, bounds it too: below ``tol`` the solve ends with it, without factorising again.
    A residual test would need a force scale that survives round-off in the inertia terms
    (they grow like 1/dt^2), which the update test does not.  A start that is already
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
class Work:
    """What solves did and what it cost: counts, and wall times [s] in the caller's callbacks
    (``assembly_time``: residuals, Jacobians and branches), in factorisations and in solves.

    The solvers book into it as they go (``evaluate``, ``factorize``, ``solve``), so a solve
    that stops with an exception has booked what it did; ``+=`` adds another's.
    """

    iterations: int = 0
    evaluations: int = 0       # residual evaluations, with or without a Jacobian
    jacobians: int = 0         # evaluations that returned a Jacobian
    factorizations: int = 0
    solves: int = 0
    assembly_time: float = 0.0
    factorization_time: float = 0.0
    solve_time: float = 0.0

    def __iadd__(self, other):
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))
        return self

    def evaluate(self, evaluate, *args, **kwargs):
        """``evaluate(*args, **kwargs)`` -> (R, J or None), booked as assembly."""
        start = time.perf_counter()
        R, J = evaluate(*args, **kwargs)
        self.assembly_time += time.perf_counter() - start
        self.evaluations += 1
        self.jacobians += J is not None
        return R, J

    def branches(self, branches, *args):
        """``branches(*args)``, booked as assembly (it evaluates the problem's laws)."""
        start = time.perf_counter()
        found = branches(*args)
        self.assembly_time += time.perf_counter() - start
        return found

    def factorize(self, J):
        start = time.perf_counter()
        try:
            return factorize(J)
        finally:
            self.factorizations += 1
            self.factorization_time += time.perf_counter() - start

    def solve(self, lu, b):
        start = time.perf_counter()
        x = lu.solve(b)
        self.solves += 1
        self.solve_time += time.perf_counter() - start
        return x


@dataclass
class NewtonResult:
    x: np.ndarray
    converged: bool
    iterations: int            # of this solve (``work`` may be shared with other solves)
    residual: float            # max |R| at the start of the last iteration
    reason: str = ""
    lu: object = None          # the factorisation last used (for ``reuse``)
    work: Work = field(default_factory=Work)
    updates: list = field(default_factory=list)   # max |dx_i| / scale_i of each iteration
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
    # a model's matrices share its pattern's index arrays, which never change: the same
    # objects are the same pattern (comparing them costs 0.1 ms on 10^4 elements)
    same = cached is not None and cached[0] is J.indptr and cached[1] is J.indices
    if not same and (cached is None or not (np.array_equal(cached[2], J.indptr)
                                            and np.array_equal(cached[3], J.indices))):
        if len(_SOLVERS) > 32:
            _SOLVERS.clear()
        cached = _SOLVERS[key] = (J.indptr, J.indices, J.indptr.copy(), J.indices.copy(),
                                  solver_for(J.indptr, J.indices, J.shape[0]))
    solver = cached[4]
    try:
        factors = solver.factor(J.data)
    except SingularMatrix as err:
        raise SolverError(f"the tangent matrix is singular ({err}): is the belt held against "
                          "rigid-body motion, and is the state not at a critical point?") from None
    return factors


def newton(evaluate, x0, settings=NewtonSettings(), scale=1.0, force_scale=0.0, lu=None,
           branches=None, active=None, work=None):
    """Solve R(x) = 0 from x0; ``evaluate(x, jacobian)`` returns (R, J or None).

    ``scale`` (scalar or per-unknown) sets the size of an acceptable update.  ``lu`` is a
    factorisation to start from (only used with ``settings.reuse``).  With ``branches(x)``
    (an array naming the branch of each switching point, or None) ``evaluate`` is called as
    ``evaluate(x, jacobian, active)`` with the frozen branches.  The result says whether it
    converged and why not; raises only for a singular system.  ``branches(x, previous)``
    gets the branches a pass was solved with, so that a switch can depend on where a point
    came from (a slipping point whose slip reverses sticks first).  ``active`` is a first
    guess of the branches (default: those at x0).  The costs are booked into ``work`` (a
    new ``Work`` by default), which the result carries.
    """
    work = Work() if work is None else work
    if branches is not None and active is None:
        active = work.branches(branches, np.asarray(x0, dtype=float), None)
    if active is None:
        return _newton(lambda x, jac: evaluate(x, jac, None) if branches else evaluate(x, jac),
                       x0, settings, scale, force_scale, lu, work)
    iterations, updates, x = 0, [], x0
    result = None
    for k in range(1, settings.max_passes + 1):
        result = _newton(lambda y, jac: evaluate(y, jac, active), x, settings, scale,
                         force_scale, lu, work)
        iterations += result.iterations
        updates += result.updates
        result.iterations, result.updates, result.passes = iterations, updates, k
        result.active = active
        if not result.converged:
            return result
        found = work.branches(branches, result.x, active)
        if np.allclose(found, active, rtol=0.0, atol=settings.branch_tol):
            return result
        active, x, lu = found, result.x, result.lu
    final = semismooth(lambda y, jac: evaluate(y, jac, None), result.x, settings, scale,
                       work=work)
    final.iterations += iterations
    final.updates = updates + final.updates
    final.passes = settings.max_passes + 1
    if final.converged:
        final.active = work.branches(branches, final.x, None)
        return final
    # the last pass solved its branches exactly; the points still switching sit at kinks of
    # a continuous law: keep it, and say how far it is from the law
    result.iterations, result.updates = final.iterations, final.updates
    result.settled = False
    R = work.evaluate(evaluate, result.x, False, None)[0]
    result.law_residual = float(np.max(np.abs(R), initial=0.0))
    result.reason = (f"branches unsettled after {settings.max_passes} passes (residual of the "
                     f"law {result.law_residual:.3g})")
    return result


def _size(update, scale):
    """max |update_i| / scale_i: what the convergence test measures."""
    return float(np.max(np.abs(update) / scale, initial=0.0))


def _converged(size, previous, tol):
    """Is the error left after an update of ``size`` (after one of ``previous``) below tol?

    With contraction rate rho = size / previous it is about size rho / (1 - rho) (quadratic
    convergence: rho -> 0; a chord: rho constant)."""
    rate = size / previous if previous else 1.0
    return size <= tol or (rate < 0.5 and size * rate / (1.0 - rate) <= tol)


# an update this many times the unknowns' scale (belt lengths, unit slopes) says nothing about
# the solution: the matrix was singular to working precision, its LU's pivots rounded off zero
# (a belt free to translate moved 4.5e15 m and "converged" in its own rounding)
UNBOUNDED = 1e6


def _unusable(size):
    """Why an update of ``size`` (max |dx_i| / scale_i) cannot be used, or ""."""
    if not np.isfinite(size):
        return "the Newton update is not finite"
    if size > UNBOUNDED:
        return (f"the Newton update is {size:.3g} times the unknowns' scale: the tangent matrix "
                "is singular to working precision (is the belt held against rigid-body "
                "motion, and is the state not at a critical point?)")
    return ""


def _norm(R):
    """|R|_2 without BLAS: a multithreaded BLAS wakes its threads for a long dot product,
    which on a loaded machine costs milliseconds (8 ms for 40,000 terms on two shared cores,
    1,000 times the arithmetic)."""
    return float(np.sqrt(np.einsum("i,i->", R, R)))


def semismooth(evaluate, x0, settings=NewtonSettings(), scale=1.0, backtracks=12, work=None):
    """Newton on a piecewise-smooth residual, globalised by a backtracking line search;
    ``evaluate(x, jacobian)`` returns (R, J).  The finisher of ``newton``, and a solver of
    its own from a start near the solution.  Costs are booked into ``work`` as in ``newton``.

    The line search is Deuflhard's restricted monotonicity test: a trial x + s dx stands if
    the simplified Newton correction there, -J(x)^-1 R(x + s dx) with the factors at hand, is
    smaller than (1 - s/4) dx in the unknowns' scale.  It measures progress in the unknowns,
    as the convergence test does, where |R| would weigh forces, moments and the inertia's
    1/h^2 against each other.  After a full step the correction is the next update with the
    old factors: when it passes the convergence test, the solve ends without a new one."""
    work, sizes = Work() if work is None else work, []

    def result(x, converged, k, residual, reason="", lu=None):
        return NewtonResult(x, converged, k, residual, reason, lu, work, sizes)

    x = np.array(x0, dtype=float)
    R, J = work.evaluate(evaluate, x, True)
    norm = _norm(R)
    previous = None                    # size of the last update if it was a full step
    full_steps = True                  # was the last step of the line search a full one?
    for k in range(1, settings.max_iterations + 1):
        work.iterations += 1
        lu = work.factorize(J)
        dx = work.solve(lu, -R)
        size = _size(dx, scale)
        unusable = _unusable(size)
        if unusable:
            return result(x, False, k, np.inf, unusable)
        sizes.append(size)
        if _converged(size, previous, settings.tol):
            return result(x + dx, True, k, norm, lu=lu)
        progress = _norm(dx / scale)
        # the trials of the line search need only the residual; the Jacobian is evaluated at
        # the point accepted (with the first trial when the last full step was accepted, as
        # full steps then tend to be accepted again)
        step, fallback = 1.0, None
        for _ in range(backtracks):
            R_new, J_new = work.evaluate(evaluate, x + step * dx, full_steps and step == 1.0)
            new_norm = _norm(R_new)
            if np.isfinite(new_norm):
                correction = work.solve(lu, -R_new)
                if _norm(correction / scale) <= (1.0 - 0.25 * step) * progress:
                    break
                if fallback is None and new_norm <= (1.0 - 1e-4 * step) * norm:
                    fallback = step, R_new, J_new, correction, new_norm
            step *= 0.5
        else:
            # near a kink of the law the correction may not shrink along dx while |R| does:
            # the first trial that decreased |R| stands
            if fallback is None:
                return result(x, False, k, norm, "the line search found no decrease of the "
                              "Newton correction or the residual")
            step, R_new, J_new, correction, new_norm = fallback
        x = x + step * dx
        full_steps = step == 1.0
        if full_steps:
            corrected = _size(correction, scale)
            if corrected <= settings.tol:
                sizes.append(corrected)
                return result(x + correction, True, k, new_norm, lu=lu)
        previous = size if full_steps else None     # a damped step says nothing of the rate
        R, J, norm = R_new, J_new, new_norm
        if J is None:
            R, J = work.evaluate(evaluate, x, True)
    return result(x, False, settings.max_iterations, norm,
                  f"no convergence in {settings.max_iterations} semi-smooth Newton iterations")


def _newton(evaluate, x0, settings, scale, force_scale, lu, work):
    sizes = []

    def result(x, converged, k, residual, reason="", lu=None):
        return NewtonResult(x, converged, k, residual, reason, lu, work, sizes)

    x = np.array(x0, dtype=float)
    if not settings.reuse:
        lu = None
    R, J = work.evaluate(evaluate, x, lu is None)
    r = float(np.max(np.abs(R), initial=0.0))
    if force_scale > 0.0 and r <= settings.residual_tol * force_scale:
        return result(x, True, 0, r, lu=lu)
    updates, previous = 0, None        # Jacobian updates of this solve (``max_jacobians``)
    for k in range(1, settings.max_iterations + 1):
        if not np.all(np.isfinite(R)):
            return result(x, False, k - 1, np.inf, "the residual is not finite")
        if k == 2:
            # after the first update there is no rate to estimate the error from: the
            # simplified Newton correction (the first factors at the new iterate) bounds it,
            # and if it is below the tolerance the solve ends without a second factorisation
            correction = work.solve(lu, -R)
            corrected = _size(correction, scale)
            if corrected <= settings.tol:
                sizes.append(corrected)
                return result(x + correction, True, k - 1, r, lu=lu)
        work.iterations += 1
        if J is not None:
            lu = work.factorize(J)
            updates += 1
        dx = work.solve(lu, -R)
        size = _size(dx, scale)
        unusable = _unusable(size)
        if unusable:
            return result(x, False, k, np.inf, unusable)
        x += dx
        sizes.append(size)
        if _converged(size, previous, settings.tol):
            return result(x, True, k, r, lu=lu)
        slow = previous is not None and size > settings.refresh_ratio * previous
        refresh = updates < settings.max_jacobians and (not settings.reuse or slow)
        previous = size
        R, J = work.evaluate(evaluate, x, refresh)
        r = float(np.max(np.abs(R), initial=0.0))
    return result(x, False, settings.max_iterations, r,
                  f"no convergence in {settings.max_iterations} Newton iterations")
