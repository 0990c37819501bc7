"""Static equilibrium by Newton's method with adaptive load stepping.

The model's loads and prescribed support displacements are scaled by a load factor that goes
from 0 to 1.  A load step whose Newton iteration fails is halved; if it gets smaller than
``min_step`` the solve stops with a ``SolverError`` that carries the last converged state.

NaN or Inf stops the solve at once (``NonFiniteLoadStep``), as in the time integrator
(``dynamics.NonFiniteState``): when a failed step's start, the state extrapolated to its load
factor, has a residual or tangent that is not finite, the model is not finite on its load
path there, and halving the step down to ``min_step`` would only close in on that load to
fail the same way.  A Newton iterate that leaves the region where the model is finite is a
step too long, and is halved.
"""
from dataclasses import dataclass, field

import numpy as np

from .dynamics import non_finite
from .newton import NewtonResult, NewtonSettings, SolverError, newton


class NonFiniteLoadStep(SolverError):
    """NaN or Inf in the steady equations at the start of a load step: the solve cannot go on.

    ``what`` is "position" (the unknowns), "residual" or "tangent" (rows); ``dofs`` the
    indices of the unknowns where it appeared; ``load`` the load factor; ``state`` (q, v, a,
    t) and ``conditions`` what was evaluated (``model.state``), for a caller that names the
    DOFs and finds the terms that are not finite there; ``last`` the ``LoadPath`` solved."""

    def __init__(self, what, dofs, load, state, conditions, last):
        shown = ", ".join(str(i) for i in dofs[:8]) + (", ..." if len(dofs) > 8 else "")
        super().__init__(f"the {what} is not finite at load factor {load:.6g}, at "
                         f"unknown{'s' if len(dofs) > 1 else ''} {shown}", last=last)
        self.what, self.dofs, self.load = what, dofs, load
        self.state, self.conditions = state, conditions


class _SteadyEvaluation:
    """The steady equations at rest in the calling convention of ``dynamics.non_finite``."""

    def __init__(self, problem):
        self.problem = problem

    def evaluate(self, q, v, a, t, coefficients=None, jacobian=True):
        return self.problem.equations(q, jacobian)


@dataclass
class Path:
    """Converged states along a continuation parameter (load factor, speed)."""

    parameters: list = field(default_factory=list)
    states: list = field(default_factory=list)
    iterations: list = field(default_factory=list)

    def append(self, parameter, q, iterations):
        self.parameters.append(float(parameter))
        self.states.append(q.copy())
        self.iterations.append(int(iterations))

    @property
    def final(self):
        return self.states[-1]

    @property
    def newton_iterations(self):
        return int(sum(self.iterations))


class LoadPath(Path):
    """Converged states along the load path; ``load`` are the load factors."""

    @property
    def load(self):
        return self.parameters


def solve_static(model, load_steps=10, q0=None, settings=NewtonSettings(), min_step=1e-4,
                 v0=None, speed=0.0, progress=None, on_step=None):
    """Equilibrium of ``model`` at load factor 1, reached in ``load_steps`` (adaptive) steps.

    The model is evaluated steady (``model.steady``) with prescribed speeds scaled by
    ``speed`` (0: statics); ``v0`` solves the stationary equations (eq 31) at that transport
    speed instead.  ``on_step(load, q)`` is called after each converged step (monitoring,
    stability checks).  Returns a ``LoadPath``.
    """
    if int(load_steps) != load_steps or load_steps < 1:
        raise ValueError(f"load_steps must be a positive whole number, got {load_steps!r}")
    q = model.initial() if q0 is None else np.array(q0, dtype=float)
    path = LoadPath()
    path.append(0.0, q, 0)
    scale = model.dof_scale
    force_scale = model.force_scale
    step = 1.0 / load_steps
    conditions = model.conditions(v0=v0, speed=speed)
    load, previous, singular = 0.0, None, None
    while load < 1.0 - 1e-12:
        target = load + step
        target = 1.0 if target > 1.0 - 1e-9 * step else target
        guess = q if previous is None else (
            q + (q - previous[1]) * (target - load) / (load - previous[0]))
        problem = model.steady(conditions.replace(load=target))
        unsolvable = None
        try:
            result = newton(problem.equations, guess, settings, scale, force_scale,
                            branches=problem.branches)
        except SolverError as err:
            result, unsolvable = NewtonResult(guess, False, 0, np.inf, str(err)), err
        if not result.converged:
            _stop_if_not_finite(problem, guess, target, path)
            if unsolvable is not None:
                if len(path.states) == 1:      # singular from the start: a structure not held
                    raise SolverError(f"static solve stopped at load factor {target:.6g}: "
                                      f"{unsolvable}; last converged load factor {load:.6g}",
                                      last=path) from None
                # singular at an iterate of a later step (a belt that Newton lifted off every
                # pulley floats): a shorter step starts closer
                singular = singular or f"at load factor {target:.6g}: {unsolvable}"
            step *= 0.5
            if step < min_step:
                also = f"; on the way the tangent was singular {singular}" if singular else ""
                raise SolverError(f"static solve failed at load factor {target:.6g} "
                                  f"({result.reason}); last converged load factor {load:.6g}"
                                  f"{also}", last=path)
            continue
        previous = (load, q)
        load, q = target, result.x
        path.append(load, q, result.iterations)
        if progress is not None:
            progress(f"load {load:.4f}: {result.iterations} Newton iterations")
        if on_step is not None:
            on_step(load, q)
        if result.iterations <= 3:
            step = min(2.0 * step, 1.0 / load_steps)
    return path


def _stop_if_not_finite(problem, guess, load, path):
    """Raise ``NonFiniteLoadStep`` if the unknowns ``guess`` of a load step to ``load``, the
    steady residual there or its tangent hold a NaN or Inf (see the module docstring)."""
    rest = np.zeros_like(guess)
    with np.errstate(all="ignore"):
        found = non_finite(_SteadyEvaluation(problem), guess, rest, rest, None)
    if found is not None:
        what, dofs = found
        raise NonFiniteLoadStep(what, dofs, load, (*problem.split(guess), None, None),
                                problem.conditions, path)
