"""Implicit time integration with Newton iterations and step-size control.

The problem is anything with ``evaluate(q, v, a, t, coefficients=(cK, cC, cM), jacobian=True,
active=None)`` returning the residual and cK dR/dq + cC dR/dv + cM dR/da (or None), plus
``dof_scale`` and ``force_scale`` for Newton's convergence test; optionally ``branches(q, v, a,
t)`` for piecewise-smooth problems (see ``newton``).  The time loop knows nothing about belts: the scheme (``schemes.Scheme``)
says how a step is formed, the ``StepControl`` how long the next one is, the ``observer`` what
is recorded.  Kept apart as in diffrax (solver, step-size controller, saved output).
"""
import time
from dataclasses import dataclass

import numpy as np

from .newton import NewtonResult, NewtonSettings, SolverError, factorize, newton


@dataclass(frozen=True)
class StepControl:
    """Step sizes [s]: start with ``dt``, halve (``shrink``) when a step fails (Newton does not
    converge, or the branches of a piecewise-smooth law do not settle), grow by ``grow`` after
    ``patience`` consecutive steps that succeeded; always within [dt_min, dt_max]."""

    dt: float
    dt_min: float = None
    dt_max: float = None
    shrink: float = 0.5
    grow: float = 2.0
    patience: int = 4

    def __post_init__(self):
        if not self.dt > 0.0:
            raise ValueError(f"the time step dt must be positive, got {self.dt}")
        object.__setattr__(self, "dt_min", self.dt * 1e-4 if self.dt_min is None else self.dt_min)
        object.__setattr__(self, "dt_max", self.dt if self.dt_max is None else self.dt_max)
        if not 0.0 < self.dt_min <= self.dt <= self.dt_max:
            raise ValueError(f"time steps must satisfy 0 < dt_min <= dt <= dt_max (got "
                             f"{self.dt_min}, {self.dt}, {self.dt_max})")
        if not (0.0 < self.shrink < 1.0 and self.grow >= 1.0):
            raise ValueError("step control needs 0 < shrink < 1 and grow >= 1")


@dataclass
class Step:
    """One accepted step: the state at its end and how it was reached."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    h: float
    iterations: int
    index: int


def initial_acceleration(problem, q, v, t):
    """a_0 from the equations of motion at t_0 (they are linear in the acceleration)."""
    zero = np.zeros_like(q)
    R, M = problem.evaluate(q, v, zero, t, coefficients=(0.0, 0.0, 1.0))
    return factorize(M).solve(-R)


def integrate(problem, q0, v0, t0, t_end, scheme, control, settings=NewtonSettings(),
              observer=None, a0=None, stops=(), save_at=(), progress=None, progress_every=2.0):
    """Integrate from t0 to t_end; calls ``observer(step)`` after each accepted step.

    ``stops`` are kinks of prescribed functions: the steps land on them and the scheme's
    acceleration restarts there.  ``save_at`` are further times to land on (outputs at fixed
    times), without a restart.  Raises a
    ``SolverError`` whose ``last`` is the last accepted ``Step`` if the step size would have to
    fall below ``control.dt_min``.  Returns the final ``Step``.
    """
    if not t_end > t0:
        raise ValueError(f"t_end must be after the start time {t0}, got {t_end}")
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    # the motion starts at t0: rates of prescribed functions are those just after it
    a = (initial_acceleration(problem, q, v, float(np.nextafter(t0, np.inf))) if a0 is None
         else np.array(a0, dtype=float))
    t, h, streak, index = t0, control.dt, 0, 0
    factors = None                      # (step size, LU) kept for settings.reuse
    active = None                       # branches of the last step (piecewise-smooth problems)
    kinks = set(s for s in stops if t0 < s < t_end)
    stops = sorted(kinks | set(s for s in save_at if t0 < s < t_end)) + [t_end]
    last = Step(t, q, v, a, 0.0, 0, 0)
    wall, reported = time.perf_counter(), time.perf_counter()
    while t < t_end - 1e-12 * max(1.0, abs(t_end)):
        next_stop = next(s for s in stops if s > t + 1e-12 * max(1.0, abs(t)))
        step = min(h, next_stop - t)
        if next_stop - (t + step) < 1e-3 * step:      # do not leave a sliver before a stop
            step = next_stop - t
        lu = factors[1] if factors is not None and factors[0] == step else None
        result = _step(problem, scheme, settings, q, v, a, t, step, lu, active)
        factors = (step, result.lu) if result.converged and result.lu is not None else None
        if result.converged and not result.settled:
            # the branches of a piecewise-smooth law did not settle, so the state would break
            # the law; a shorter step changes less at once
            result.converged = False
        if not result.converged:
            h = step * control.shrink
            streak = 0
            if h < control.dt_min:
                raise SolverError(f"time step fell below dt_min = {control.dt_min:g} s at "
                                  f"t = {t:.6g} s ({result.reason})", last=last)
            continue
        q_new, active = result.x, result.active
        v_new, a_new = scheme.rates(q_new, q, v, a, step)
        landed = step == next_stop - t
        t, q, v, a = (next_stop if landed else t + step), q_new, v_new, a_new
        if landed and next_stop in kinks:
            # a prescribed function has a kink here: restart the scheme's acceleration from
            # the equations of motion just after it (the next piece's rates), or the old
            # piece's rate would cost an O(dt) error
            a = initial_acceleration(problem, q, v, float(np.nextafter(t, np.inf)))
        index += 1
        last = Step(t, q, v, a, step, result.iterations, index)
        if observer is not None:
            observer(last)
        streak += 1
        if streak >= control.patience:
            h, streak = min(h * control.grow, control.dt_max), 0
        if progress is not None and time.perf_counter() - reported > progress_every:
            reported = time.perf_counter()
            progress(f"t = {t:.6g} s of {t_end:g} s, step {index}, dt = {step:.3g} s, "
                     f"{result.iterations} Newton iterations, {reported - wall:.1f} s wall")
    return last


def _step(problem, scheme, settings, q, v, a, t, h, lu=None, active=None):
    coefficients = scheme.coefficients(h)

    def stage(q_new):
        v_new, a_new = scheme.rates(q_new, q, v, a, h)
        return scheme.stage(q_new, v_new, a_new, q, v, a, t, h)

    def evaluate(q_new, jacobian, active=None):
        qs, vs, as_, ts = stage(q_new)
        frozen = {} if active is None else {"active": active}
        return problem.evaluate(qs, vs, as_, ts, coefficients=coefficients, jacobian=jacobian,
                                **frozen)

    def branches(q_new, previous):
        return problem.branches(*stage(q_new), previous=previous)

    switching = hasattr(problem, "branches")
    try:
        return newton(evaluate, scheme.predict(q, v, a, h), settings, problem.dof_scale,
                      problem.force_scale, lu, branches if switching else None, active)
    except SolverError as err:            # a singular matrix at this step size: try smaller
        return NewtonResult(q, False, 0, np.inf, str(err))
