"""Stationary states of an axially moving belt (eq 31) by continuation in the speed.

Starting from an equilibrium at some speed, the speed is increased in steps to the target; at
every converged state the lowest eigenvalue of the (symmetric part of the) tangent is tracked.
When it changes sign the belt has passed a critical (divergence) speed: the crossing is
located and the solve stops with a ``CriticalSpeed`` error that names it, instead of a Newton
loop that wanders off on an unstable branch.

The speed is either the transport speed v0 itself or, for a belt drive, a factor that scales
every prescribed speed at once (v0 and the driving pulleys' omega): ``parameter = "v0"`` or
``"speed"``; ``v0_final`` converts the factor to a transport speed in messages.
"""
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .newton import NewtonSettings, SolverError, newton, semismooth
from .statics import Path
from .stability import locate_crossing, lowest_eigenvalue


class CriticalSpeed(SolverError):
    """The tangent became singular at ``speed`` [m/s]; ``last`` is the path up to there."""

    def __init__(self, speed, last):
        super().__init__(f"critical transport speed reached at v0 = {speed:.6g} m/s: the "
                         "stationary state loses stability there (the tangent is singular)",
                         last=last)
        self.speed = speed


@dataclass
class SpeedPath(Path):
    """Stationary states along the speed; ``eigenvalues``: the tangent's lowest at each."""

    eigenvalues: list = field(default_factory=list)

    def append(self, v0, q, iterations, eigenvalue=np.nan):
        super().append(v0, q, iterations)
        self.eigenvalues.append(float(eigenvalue))

    @property
    def speeds(self):
        return self.parameters


def continue_in_speed(model, q0, v0_start, v0_end, steps, settings=NewtonSettings(), load=1.0,
                      stop_at_critical=True, progress=None, parameter="v0", v0_final=1.0,
                      torque=None):
    """Stationary states from ``v0_start`` (where q0 is an equilibrium) to ``v0_end``.

    With ``stop_at_critical`` the lowest eigenvalue of the tangent's symmetric part is tracked
    (meaningful for conservative systems: a tensioned span, a free ring); a belt drive with
    friction is not conservative and is continued without it.  Pulley angular velocities
    start each step from rolling without slip (``SteadyProblem.guess``).  The shape
    starts from a secant predictor in v0; a belt drive's spin-up starts from the previous
    state (its configuration may slide along the belt, which a secant would extrapolate).
    """
    conditions = model.conditions(load=load, torque=torque)

    def at(p):
        return model.steady(conditions.replace(**{parameter: p}))

    def solve(v0, guess):
        problem = at(v0)
        try:
            return newton(problem.equations, problem.guess(guess), settings, model.dof_scale,
                          model.force_scale,
                          branches=problem.branches)
        except SolverError as err:
            raise SolverError(f"stationary solve at {parameter} = {v0:.6g}: {err}",
                              last=path) from None

    def eigenvalue(v0, q):
        if not stop_at_critical:
            return np.nan
        problem = at(v0)
        return lowest_eigenvalue(problem.equations(q, True, problem.branches(q))[1])

    path = SpeedPath()
    first = solve(v0_start, q0)
    if not first.converged:
        raise SolverError(f"no stationary state at v0 = {v0_start:g} m/s ({first.reason})",
                          last=path)
    path.append(v0_start, first.x, first.iterations, eigenvalue(v0_start, first.x))
    speeds = np.linspace(v0_start, v0_end, steps + 1)[1:]
    k, v_prev = 0, v0_start
    while k < len(speeds):
        v0 = speeds[k]
        q_prev = path.final
        if len(path.states) > 1 and parameter == "v0":    # secant predictor
            ds = path.speeds[-1] - path.speeds[-2]
            guess = q_prev + (q_prev - path.states[-2]) * (v0 - v_prev) / ds
        else:
            guess = q_prev
        result = solve(v0, guess)
        if not result.converged:
            half = 0.5 * (v_prev + v0)
            if abs(v0 - v_prev) < 1e-6 * max(abs(v0_end), 1e-12):
                raise SolverError(f"stationary solve failed at v0 = {v0:.6g} m/s "
                                  f"({result.reason})", last=path)
            speeds = np.insert(speeds, k, half)
            continue
        value = eigenvalue(v0, result.x)
        if stop_at_critical and path.eigenvalues[-1] > 0.0 >= value:
            start = path.final

            def eigenvalue_at(v):
                return eigenvalue(v, solve(v, start).x)

            critical = locate_crossing(eigenvalue_at, v_prev, v0, path.eigenvalues[-1], value)
            raise CriticalSpeed(critical * (v0_final if parameter == "speed" else 1.0), path)
        path.append(v0, result.x, result.iterations, value)
        if progress is not None:
            name = "v0" if parameter == "v0" else "speed factor"
            progress(f"{name} = {v0:.6g}: {result.iterations} Newton iterations")
        v_prev = v0
        k += 1
    return path


def zero_drift_speed(model, z0, v0, gauge, settings=NewtonSettings(), torque=1.0, stick=True,
                     start=None, settled=True):
    """The transport speed at which a belt drive is truly stationary, and its state.

    With friction, a steady state of the transport element exists only if the material
    speed in the stick zones matches the pulleys: v0 (1 + eps_stick) = R omega.  At another
    v0 the configuration would drift through the mesh.  So v0 becomes an unknown, and the
    equation that goes with it holds the ``gauge`` node at its reference position along the
    belt (its spring is then unloaded): a bordered Newton system whose extra column, dR/dv0,
    is a finite difference (speed factor 1: prescribed pulley speeds at their final values;
    load torques at ``torque`` times theirs).  From the static state ``z0`` the solve runs on
    frozen contact branches, every point in contact sticking at first (``stick``); given
    ``start`` = (z, v0) of a nearby steady state (another friction law's), semi-smooth Newton
    on the law itself runs from there instead.  ``settled=False`` accepts a state solved on
    frozen branches that the law would still change (a start for another solve).  Returns
    (v0, z, Newton iterations); a failure's ``SolverError.last`` is the last iterate (z, v0).
    """
    n = model.n
    rows = model.pattern.reduced[gauge.position_dofs]
    if np.any(rows < 0):
        raise SolverError("the gauge node of the belt drive is fixed by a support")
    delta = 1e-7 * max(abs(v0), 1e-3)

    def split(w):
        return w[:n], w[n]

    conditions = model.conditions(torque=torque)

    def at(v):
        return model.steady(conditions.replace(v0=v))

    def evaluate(w, jacobian, active=None):
        z, v = split(w)
        problem = at(v)
        R, J = problem.equations(z, jacobian, active)
        q = model.expand(problem.split(z)[0])
        gap = gauge.direction @ (q[gauge.position_dofs] - gauge.anchor)
        R_aug = np.append(R, gap)
        if not jacobian:
            return R_aug, None
        R_plus = at(v + delta).equations(z, False, active)[0]
        column = sp.csr_matrix(((R_plus - R) / delta)[:, None])
        row = sp.csr_matrix((gauge.direction, (np.zeros(2, dtype=int), rows)), shape=(1, n))
        return R_aug, sp.bmat([[J, column], [row, None]], format="csr")

    def branches(w, previous=None):
        z, v = split(w)
        return at(v).branches(z, previous=previous)

    scale = np.append(model.dof_scale, max(abs(v0), 1e-3))
    if start is not None:
        result = semismooth(evaluate, np.append(*start), settings, scale)
    else:
        start_problem = at(v0)
        z0 = start_problem.guess(z0)                         # pulleys rolling with the belt
        active = start_problem.branches(z0, stick=stick)
        result = newton(evaluate, np.append(z0, v0), settings, scale, model.force_scale,
                        branches=branches, active=active)
    if not result.converged:
        raise SolverError(f"no drift-free steady state ({result.reason})", last=split(result.x))
    if settled and not result.settled:
        raise SolverError(f"no drift-free steady state: {result.reason}", last=split(result.x))
    z, v = split(result.x)
    return float(v), z, result.iterations
