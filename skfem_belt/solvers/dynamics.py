"""Implicit time integration with Newton iterations and step-size control.

The problem is anything with ``evaluate(q, v, a, t, coefficients=(cK, cC, cM), jacobian=True,
active=None)`` returning the residual and cK dR/dq + cC dR/dv + cM dR/da (or None), plus
``dof_scale`` and ``force_scale`` for Newton's convergence test; optionally ``branches(q, v, a,
t)`` for piecewise-smooth problems (see ``newton``).  The time loop knows nothing about belts:
the scheme (``schemes.Scheme``) says how a step is formed, the step-size controller (the
protocol ``StepSizeController``; ``StepControl`` by default) how long the next one is and
whether a step stands, the ``observer`` what is recorded (``history.HistoryObserver`` keeps
rows in memory).  Kept apart as in diffrax (solver, step-size controller, saved output);
``integrate`` returns a ``Solution``: the last step and the ``Stats`` of the run.

NaN or Inf stops a run at once (``NonFiniteState``), where a failed Newton solve only
shortens the step: a Newton iterate that leaves the region where the model is finite is a
step too long, but a non-finite state, or a residual or tangent that is not finite at the
start of a step (the state extrapolated to its end, ``Scheme.predict``), is met again by every
shorter step.
"""
import time
from dataclasses import dataclass, field, fields
from typing import Protocol

import numpy as np

from .newton import NewtonResult, NewtonSettings, SolverError, Work, newton
from .schemes import BackwardEuler

NEWTON_FAILED = "newton"          # why an attempt was rejected: Newton did not converge,
UNSETTLED = "unsettled"           # or the branches of a piecewise-smooth law did not settle,
TIME_ERROR = "time_error"         # or the step's time error estimate is above the tolerance


class NonFiniteState(SolverError):
    """NaN or Inf in a state, or in the residual or tangent there: the run cannot go on.

    ``what`` is "position", "velocity", "acceleration", "residual" or "tangent" (rows);
    ``dofs`` the indices of the problem's unknowns where it appeared; ``t`` the time and
    ``step`` the index of the step that met it (0: the start); ``state`` the (q, v, a, t)
    evaluated, for a caller that finds which part of the problem is not finite; ``last`` as
    in ``SolverError``."""

    def __init__(self, what, dofs, t, state, step, last=None):
        shown = ", ".join(str(i) for i in dofs[:8]) + (", ..." if len(dofs) > 8 else "")
        super().__init__(f"the {what} is not finite at t = {t:.6g} s (step {step}), at "
                         f"unknown{'s' if len(dofs) > 1 else ''} {shown}", last=last)
        self.what, self.dofs, self.t, self.step, self.state = what, dofs, t, step, state


def non_finite(problem, q, v, a, t, coefficients=(1.0, 1.0, 1.0)):
    """(what, indices) of the first of q, v, a, the residual and the tangent's rows at that
    state that holds a NaN or Inf (see ``NonFiniteState``), or None if all are finite."""
    for what, x in (("position", q), ("velocity", v), ("acceleration", a)):
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            return what, bad
    R, J = problem.evaluate(q, v, a, t, coefficients=coefficients, jacobian=True)
    bad = np.flatnonzero(~np.isfinite(R))
    if bad.size:
        return "residual", bad
    rows = np.repeat(np.arange(J.shape[0]), np.diff(J.indptr))[~np.isfinite(J.data)]
    return ("tangent", np.unique(rows)) if rows.size else None


@dataclass
class Step:
    """One accepted step: the state at its end, its length ``h``, what its solve did, the
    sizes of its Newton updates (max |dx_i| / scale_i, one per iteration) and the estimate
    of its local time-discretisation error: ``error`` in q's own units (``Scheme.local_error``)
    and ``time_error``, its max |error_i| / scale_i (the scale of Newton's updates); ``active``
    the branches its piecewise-smooth law was solved on (None for a smooth problem), with
    which the next step starts; ``control`` the step-size controller's state after it
    (``StepSizeController.state``), from which a run that stopped here continues."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    h: float
    index: int
    work: Work = field(default_factory=Work)
    updates: list = field(default_factory=list)
    error: np.ndarray = None
    time_error: float = 0.0
    active: np.ndarray = None
    control: dict = None
    start: tuple = None
    stage: tuple = None

    @property
    def iterations(self):
        return self.work.iterations


class StepSizeController(Protocol):
    """How long the steps are.  A controller may keep state: ``first_step()`` starts a run.
    One that can be resumed also has ``state(h)``, what it needs to go on after an accepted
    step (h: the step it proposed next), and ``first_step(state)`` continues from that, so
    that a resumed run takes the steps the uninterrupted one would have taken.

    The loop asks ``reason_to_reject`` about every step whose Newton solve converged (a time
    error controller refuses a step whose error estimate is too large); a rejected attempt,
    for that reason or the solver's (``NEWTON_FAILED``, ``UNSETTLED``), goes to ``reject``
    with the length that failed, an accepted step to ``accept`` with the step size proposed
    last (the step taken, ``step.h``, is shorter where it lands on a stop).  The run stops
    when ``reject`` proposes less than ``dt_min``.
    """

    dt_min: float

    def first_step(self) -> float: ...

    def reason_to_reject(self, step: Step) -> str: ...

    def accept(self, h: float, step: Step) -> float: ...

    def reject(self, h: float, reason: str) -> float: ...


@dataclass
class StepControl:
    """Step sizes [s]: start with ``dt``, shrink by ``shrink`` when a step fails (Newton does
    not converge, or the branches of a piecewise-smooth law do not settle), grow by ``grow``
    after ``patience`` consecutive steps that succeeded; always within [dt_min, dt_max].
    A ``StepSizeController`` that accepts every converged step."""

    dt: float
    dt_min: float = None
    dt_max: float = None
    shrink: float = 0.5
    grow: float = 2.0
    patience: int = 4
    _streak: int = field(default=0, init=False, repr=False, compare=False)

    def __post_init__(self):
        if not self.dt > 0.0:
            raise ValueError(f"the time step dt must be positive, got {self.dt}")
        self.dt_min = self.dt * 1e-4 if self.dt_min is None else self.dt_min
        self.dt_max = self.dt if self.dt_max is None else self.dt_max
        if not 0.0 < self.dt_min <= self.dt <= self.dt_max:
            raise ValueError(f"time steps must satisfy 0 < dt_min <= dt <= dt_max (got "
                             f"{self.dt_min}, {self.dt}, {self.dt_max})")
        if not (0.0 < self.shrink < 1.0 and self.grow >= 1.0):
            raise ValueError("step control needs 0 < shrink < 1 and grow >= 1")

    def first_step(self, state=None):
        if state is None:
            self._streak = 0
            return self.dt
        self._streak = int(state["streak"])
        return min(max(float(state["h"]), self.dt_min), self.dt_max)

    def state(self, h):
        """The step proposed next and the streak of steps that succeeded (numbers only, for
        state.npz)."""
        return {"h": h, "streak": self._streak}

    def reason_to_reject(self, step):
        return ""

    def accept(self, h, step):
        self._streak += 1
        if self._streak < self.patience:
            return h
        self._streak = 0
        return min(h * self.grow, self.dt_max)

    def reject(self, h, reason):
        self._streak = 0
        return h * self.shrink


@dataclass
class TimeErrorControl(StepControl):
    """Steps whose ``Step.time_error`` (the scaled local error estimate) stays below
    ``tolerance``: a longer one is rejected, and the next step is sized for the tolerance,
    h (safety tolerance / error)^(1/3) (the local error of the second-order schemes goes with
    h^3), by a factor between ``shrink`` and ``grow``.  Newton failures shrink as in
    ``StepControl``.  ``dt`` is the first step, ``dt_max`` (default 100 dt) the longest."""

    tolerance: float = None
    safety: float = 0.8
    _error: float = field(default=0.0, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.dt_max is None:
            self.dt_max = 100.0 * self.dt
        super().__post_init__()
        if not (self.tolerance is not None and self.tolerance > 0.0):
            raise ValueError(f"the time tolerance must be positive, got {self.tolerance}")

    def _sized(self, h, error):
        factor = self.safety * (self.tolerance / error) ** (1.0 / 3.0) if error > 0 else self.grow
        return min(h * min(max(factor, self.shrink), self.grow), self.dt_max)

    def reason_to_reject(self, step):
        self._error = step.time_error
        return TIME_ERROR if step.time_error > self.tolerance else ""

    def accept(self, h, step):
        # sized from the step taken: a step cut short to land on a stop says less of h
        return max(self._sized(step.h, step.time_error), h if step.h < h else 0.0)

    def reject(self, h, reason):
        return self._sized(h, self._error) if reason == TIME_ERROR else h * self.shrink


@dataclass
class Stats:
    """What an integration did and cost.  ``work`` sums every Newton solve, rejected attempts
    included, and the accelerations solved for at the start and after kinks;
    ``observer_time`` is the time spent in the observer (output); ``wall_time`` is the whole
    call, so what the other times leave of it is the loop's own overhead."""

    steps: int = 0
    rejections: dict = field(default_factory=dict)    # reason -> rejected attempts
    work: Work = field(default_factory=Work)
    observer_time: float = 0.0
    wall_time: float = 0.0

    @property
    def rejected_steps(self):
        return sum(self.rejections.values())

    def summary(self):
        """The stats as summary.json has them (times in s)."""
        w = self.work
        return {"steps": self.steps, "rejected_steps": self.rejected_steps,
                "rejections": dict(self.rejections), "newton_iterations": w.iterations,
                "evaluations": w.evaluations, "jacobians": w.jacobians,
                "factorizations": w.factorizations, "solves": w.solves,
                "assembly_time_s": w.assembly_time, "factorization_time_s": w.factorization_time,
                "solve_time_s": w.solve_time, "observer_time_s": self.observer_time,
                "wall_time_s": self.wall_time}


@dataclass
class Solution(Step):
    """The last accepted step of an integration, with the run's ``stats``."""

    stats: Stats = field(default_factory=Stats)

    @classmethod
    def of(cls, step, stats):
        return cls(**{f.name: getattr(step, f.name) for f in fields(Step)}, stats=stats)


def initial_acceleration(problem, q, v, t, work=None, step=0):
    """a from the equations of motion just after t, where the motion starts or restarts
    (rates of prescribed functions are those just after it; the equations are linear in the
    acceleration); the costs are booked into ``work`` if given.  Raises ``NonFiniteState`` (of
    ``step``) if q, v, the residual or the mass matrix there is not finite."""
    work = Work() if work is None else work
    zero, after = np.zeros_like(q), float(np.nextafter(t, np.inf))
    R, M = work.evaluate(problem.evaluate, q, v, zero, after, coefficients=(0.0, 0.0, 1.0))
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(M.data))
            and np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        what, dofs = non_finite(problem, q, v, zero, after, (0.0, 0.0, 1.0))
        raise NonFiniteState(what, dofs, t, (q, v, zero, after), step)
    return work.solve(work.factorize(M), -R)


def integrate(problem, q0, v0, t0, t_end, scheme, control, settings=NewtonSettings(),
              observer=None, a0=None, stops=(), save_at=(), progress=None, progress_every=2.0,
              stats=None, active0=None, control_state=None):
    """Integrate from t0 to t_end; calls ``observer(step)`` after each accepted ``Step``.

    ``control`` is a ``StepSizeController`` (``StepControl``).  ``stops`` are kinks of
    prescribed functions: the steps land on them and the scheme's acceleration restarts there
    from the equations just after the kink; if the step after a kink fails, or its estimated
    error is larger than the unknowns' scale (``Step.time_error`` > 1), it is taken again, and
    until one stands, by backward Euler (``schemes.BackwardEuler``).
    ``save_at`` are further times to land on (outputs at fixed times), without a restart.
    Returns a ``Solution``.  Raises a ``SolverError`` whose ``last`` is the ``Solution`` up to
    the last accepted step if the step size would have to fall below ``control.dt_min``.
    ``stats``: a new ``Stats`` to count into, for a caller that wants the counts even when an
    observer raises (the run stopped from outside).  ``a0``, ``active0`` and ``control_state``
    continue a run: the scheme's acceleration, the branches of its last step and the step-size
    controller's state after it (``Step.a``, ``Step.active``, ``Step.control``).  Raises a
    ``NonFiniteState`` (a ``SolverError``, with ``last``) at the first NaN or Inf.
    """
    if not t_end > t0:
        raise ValueError(f"t_end must be after the start time {t0}, got {t_end}")
    start = time.perf_counter()
    stats = Stats() if stats is None else stats
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    a = (initial_acceleration(problem, q, v, t0, stats.work) if a0 is None
         else np.array(a0, dtype=float))
    t, index = t0, 0
    h = control.first_step() if control_state is None else control.first_step(control_state)
    resumable = hasattr(control, "state")
    factors = None                      # (scheme, step size, LU) kept for settings.reuse
    active = active0                    # branches of the last step (piecewise-smooth problems)
    kinks = set(s for s in stops if t0 < s < t_end)
    after_kink = a0 is not None and any(abs(s - t0) <= 1e-12 * max(1.0, abs(t0)) for s in stops)
    impulsive = False                   # the step after the kink is taken by backward Euler
    stops = sorted(kinks | set(s for s in save_at if t0 < s < t_end)) + [t_end]
    last = Step(t, q, v, a, 0.0, 0)
    reported = start
    while t < t_end - 1e-12 * max(1.0, abs(t_end)):
        next_stop = next(s for s in stops if s > t + 1e-12 * max(1.0, abs(t)))
        step = min(h, next_stop - t)
        if next_stop - (t + step) < 1e-3 * step:      # do not leave a sliver before a stop
            step = next_stop - t
        landed = step == next_stop - t
        ends = next_stop if landed else t + step
        taken = RESTART if impulsive else scheme
        try:
            result, factors, candidate, reason = _attempt(
                problem, taken, settings, q, v, a, t, step, ends, index, factors, active, stats)
        except NonFiniteState as err:
            stats.wall_time = time.perf_counter() - start
            err.last = Solution.of(last, stats)
            raise
        if not reason:
            reason = control.reason_to_reject(candidate)
        if not reason and after_kink and not impulsive and candidate.time_error > 1.0:
            reason = TIME_ERROR             # an error above the scale of the unknowns themselves
        if reason:
            stats.rejections[reason] = stats.rejections.get(reason, 0) + 1
            if after_kink and not impulsive:
                # the acceleration just after a kink may be an impulse of microseconds (a
                # prescribed velocity that jumps against a stiff damper such as sticking
                # contact), which the scheme takes for the whole step: the same step again
                # by backward Euler, which does not use that acceleration
                impulsive = True
                continue
            h = control.reject(step, reason)
            if h < control.dt_min:
                stats.wall_time = time.perf_counter() - start
                raise SolverError(f"time step fell below dt_min = {control.dt_min:g} s at "
                                  f"t = {t:.6g} s ({result.reason or reason})",
                                  last=Solution.of(last, stats))
            continue
        active = candidate.active = result.active
        after_kink, impulsive = landed and next_stop in kinks, False
        if after_kink:
            # a prescribed function has a kink here: restart the scheme's acceleration from
            # the equations of motion just after it (the next piece's rates), or the old
            # piece's rate would cost an O(dt) error
            try:
                candidate.a = initial_acceleration(problem, candidate.q, candidate.v,
                                                   candidate.t, stats.work, candidate.index)
            except NonFiniteState as err:
                err.last = Solution.of(last, stats)
                raise
        last, index = candidate, candidate.index
        t, q, v, a = last.t, last.q, last.v, last.a
        stats.steps += 1
        h = control.accept(h, last)
        last.control = control.state(h) if resumable else None
        observed = time.perf_counter()
        try:
            if observer is not None:
                observer(last)
        finally:                        # an observer may stop the run by raising
            now = time.perf_counter()
            stats.observer_time += now - observed
            stats.wall_time = now - start
        if progress is not None and time.perf_counter() - reported > progress_every:
            reported = time.perf_counter()
            progress(f"t = {t:.6g} s of {t_end:g} s, step {index}, dt = {step:.3g} s, "
                     f"{last.iterations} Newton iterations, {reported - start:.1f} s wall")
    stats.wall_time = time.perf_counter() - start
    return Solution.of(last, stats)


RESTART = BackwardEuler()


def _attempt(problem, scheme, settings, q, v, a, t, h, ends, index, factors, active, stats):
    """One try of the step from (q, v, a) at t to ``ends`` (= t + h, or the stop it lands on):
    (the Newton result, the factors to keep for ``settings.reuse``, the ``Step`` or None, the
    reason it failed or "").  Raises ``NonFiniteState`` if it failed where the step starts."""
    lu = factors[2] if factors is not None and factors[:2] == (scheme, h) else None
    result = _step(problem, scheme, settings, q, v, a, t, h, lu, active)
    stats.work += result.work
    kept = (scheme, h, result.lu) if result.converged and result.lu is not None else None
    if not result.converged:
        found = _not_finite_at_start(problem, scheme, q, v, a, t, h)
        if found is not None:
            raise NonFiniteState(*found, index + 1)
        return result, kept, None, NEWTON_FAILED
    if not result.settled:
        # the branches of a piecewise-smooth law did not settle, so the state would break
        # the law; a shorter step changes less at once
        return result, kept, None, UNSETTLED
    v_new, a_new = scheme.rates(result.x, q, v, a, h)
    error = scheme.local_error(a_new, a, h)
    step = Step(ends, result.x, v_new, a_new, h, index + 1, result.work, result.updates, error,
                float(np.max(np.abs(error) / problem.dof_scale, initial=0.0)),
                active=result.active, start=(q, v, a, t),
                stage=scheme.stage(result.x, v_new, a_new, q, v, a, t, h))
    return result, kept, step, ""


def _not_finite_at_start(problem, scheme, q, v, a, t, h):
    """(what, indices, time, stage) if the state, or the residual or tangent where the step
    of length h from it starts (``Scheme.predict``, at the scheme's stage), is not finite;
    else None."""
    q_new = scheme.predict(q, v, a, h)
    stage = scheme.stage(q_new, *scheme.rates(q_new, q, v, a, h), q, v, a, t, h)
    found = non_finite(problem, *stage, scheme.coefficients(h))
    return None if found is None else (*found, stage[3], stage)


def _step(problem, scheme, settings, q, v, a, t, h, lu=None, active=None):
    coefficients = cK, cC, cM = scheme.coefficients(h)
    work = Work()
    # the stage is affine in q_{n+1}, with the slopes (cK, cC, cM) of the Jacobian: from
    # its value at q_{n+1} = q_n, one multiply-add per vector and evaluation (on 10^4
    # elements the scheme's own rates and stage cost 1.3 ms of a 31 ms iteration)
    _, v_start, a_start, t_stage = scheme.stage(q, *scheme.rates(q, q, v, a, h), q, v, a, t, h)

    def stage(q_new):
        change = q_new - q
        return q + cK * change, v_start + cC * change, a_start + cM * change, t_stage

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
                      problem.force_scale, lu, branches if switching else None, active, work)
    except SolverError as err:            # a singular matrix at this step size: try smaller
        return NewtonResult(q, False, work.iterations, np.inf, str(err), work=work)
