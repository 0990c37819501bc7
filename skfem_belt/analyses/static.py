"""Static analysis: Newton with load stepping, optionally tracking the tangent's stability.

The load path is solved again with shorter steps where a step jumps (``solvers.load_path``),
and a contact penalty too stiff for the load stepping is reached by continuation from a softer
one (``solvers.continuation``).
"""
import numpy as np

from .. import diagnostics
from ..adapt import AdaptSettings, adapt, transfer
from ..contact import RollContact
from ..solvers.continuation import stiffen
from ..solvers.load_path import resolved_static
from ..solvers.newton import SolverError, newton
from ..solvers.stability import locate_crossing, lowest_eigenvalue
from ..solvers.statics import NonFiniteLoadStep, solve_static
from .common import (Clock, Result, finish, newton_settings, non_finite_message, warn,
                     write_state)


def run_static(scene, model, out=None, progress=None):
    analysis = scene["analysis"]
    clock = Clock()
    settings = newton_settings(analysis)
    failure, adapted = None, None
    problem = StaticProblem(analysis["load_steps"], settings, progress)
    notes = problem.notes
    if AdaptSettings.of(scene) is not None:
        adapted = adapt(scene, model, problem, out, progress)
        model, path = adapted.model, adapted.solution
        failure = adapted.warning if adapted.failed else None
    if adapted is None or (analysis["stability"] and failure is None):
        # the stability is tracked along the whole load path on the final mesh
        try:
            path = static_equilibrium(model, analysis["load_steps"], settings, progress, notes)
        except NonFiniteLoadStep as err:
            path, failure = err.last, non_finite_message(
                model, err.what, err.dofs, f"at load factor {err.load:.6g}", err.state,
                err.conditions)
        except SolverError as err:
            path, failure = err.last, str(err)
    q = model.expand(path.final, path.load[-1])
    summary = {"kind": "static", "warnings": [], "converged": failure is None,
               "wall_time_s": clock.elapsed,
               "newton_iterations": path.newton_iterations, "load_factor": path.load[-1],
               "load_steps": int(np.sum(np.diff(path.load) > 0.0))}
    if notes.continuation:
        summary["continuation"] = notes.continuation
    if failure:
        summary["error"] = failure
    if analysis["stability"]:
        eigenvalues = [(load, _tangent_eigenvalue(model, state, load))
                       for load, state in zip(path.load[1:], path.states[1:])]
        summary["stability"] = _stability(model, path, eigenvalues, settings)
        notes.warnings += ([f"the stability is that of the load path at c_c = "
                            f"{notes.continuation['c_c'][0]:g} (the stiffer penalty is reached "
                            "at the full load only)"] if notes.continuation else [])
    summary["warnings"] += warn(notes.warnings)
    if adapted is not None:
        summary["adapt"] = adapted.summary(AdaptSettings.of(scene))
        summary["warnings"] += warn([adapted.warning] if adapted.warning else [])
    summary["warnings"] += warn(diagnostics.at_start(model, model.expand(model.initial()))
                                + ([] if failure else diagnostics.at_state(model, q,
                                                                           rolling=False)))
    if not failure:
        summary.update(diagnostics.penetration_summary(model, q))
    summary["wall_time_s"] = clock.elapsed
    summary["scene"] = scene.data
    nodes, profile = write_state(out, scene, model, q)
    result = Result("static", failure is None, summary, model, q, nodes=nodes, profile=profile,
                    out=out, extra={"load_path": path})
    return finish(out, result, failure)


class StaticNotes:
    """What ``static_equilibrium`` has to tell: warnings, and the coefficients of a contact
    continuation ({name: values solved at})."""

    def __init__(self):
        self.warnings, self.continuation = [], {}


def static_equilibrium(model, load_steps, settings, progress=None, notes=None):
    """The equilibrium at the full load by load stepping (``resolved_static``: again with
    shorter steps where a step jumps), from the reference configuration.  If that fails on a
    model with roll contact, or ends in a state off the pulleys (``diagnostics.off_pulleys``:
    a load step that passed the belt through a pulley; solved again with ``MORE_STEPS`` times
    the steps first), the load path is solved with a softer penalty and the penalty raised
    back at the full load (``stiffen``); the returned ``LoadPath`` then ends with the states
    of that continuation at load factor 1.  Raises ``SolverError`` (with the direct attempt's
    partial path) if both fail, or if every path ends off the pulleys (naming that)."""
    notes = StaticNotes() if notes is None else notes

    def on_pulleys(path, warning=None):
        lost = diagnostics.off_pulleys(model, model.expand(path.final, path.load[-1]))
        if lost:
            raise OffPulleys(f"static state: {lost}", last=path)
        return path, warning

    contact = model.term_of(RollContact)
    try:
        path, warning = on_pulleys(*resolved_static(model, load_steps, settings, progress))
    except NonFiniteLoadStep:
        raise                 # NaN or Inf: no softer contact penalty is tried
    except SolverError as err:
        if contact is None:
            raise
        failure = err
        if isinstance(err, OffPulleys):
            try:
                path, warning = on_pulleys(*resolved_static(
                    model, MORE_STEPS * load_steps, settings, progress))
            except SolverError:
                pass
            else:
                notes.warnings += [warning] if warning else []
                return path
    else:
        notes.warnings += [warning] if warning else []
        return path

    def solve():
        return on_pulleys(*resolved_static(model, load_steps, settings, progress))

    def resolve(state):
        path, warning = state
        problem = model.steady(model.conditions(load=1.0, speed=0.0))
        result = newton(problem.equations, path.final, settings, model.dof_scale,
                        model.force_scale, branches=problem.branches)
        if not result.converged:
            raise SolverError(result.reason)
        path.append(1.0, result.x, result.iterations)
        return on_pulleys(path, warning)

    try:
        (path, warning), values = stiffen(contact, "c_c", solve, resolve)
    except SolverError:
        raise failure from None
    notes.warnings += [warning] if warning else []
    notes.continuation["c_c"] = values
    return path


MORE_STEPS = 4            # load steps, times the scene's, for a path that ended off the pulleys


class OffPulleys(SolverError):
    """A solved state in which the belt has left pulleys its path wraps; ``last``: its path."""


class StaticProblem:
    """Equilibrium at the full load as the ``adapt`` loop solves it: by load stepping on its
    first mesh (``static_equilibrium``, which books its warnings into ``notes``), in one step
    from the transferred equilibrium on the next."""

    def __init__(self, load_steps, settings, progress=None):
        self.load_steps, self.settings, self.progress = load_steps, settings, progress
        self.notes = StaticNotes()

    def solve(self, model, start):
        try:
            if start is None:
                return static_equilibrium(model, self.load_steps, self.settings,
                                          self.progress, self.notes), None
            return solve_static(model, 1, q0=start, settings=self.settings,
                                progress=self.progress), None
        except SolverError as err:
            return err.last, str(err)

    @staticmethod
    def state(model, path):
        return model.expand(path.final, path.load[-1]), None

    @staticmethod
    def iterations(path):
        return path.newton_iterations

    def start(self, old, new, path):
        return transfer(old, new, self.state(old, path)[0])[new.free]


def _static(model, load):
    return model.steady(model.conditions(load=load, speed=0.0))


def _tangent_eigenvalue(model, q, load):
    problem = _static(model, load)
    return lowest_eigenvalue(problem.equations(q, True, problem.branches(q))[1])


def _stability(model, path, eigenvalues, settings):
    """Lowest tangent eigenvalue along the path and the first load factor where it is zero."""
    info = {"lowest_eigenvalue": [[l, e] for l, e in eigenvalues], "critical_load_factor": None}
    states = dict(zip(path.load, path.states))
    previous = (0.0, _tangent_eigenvalue(model, path.states[0], 0.0))
    for load, value in eigenvalues:
        if previous[1] > 0.0 >= value:
            start = states[previous[0]]

            def eigenvalue_at(p):
                problem = _static(model, p)
                x = newton(problem.equations, start, settings, model.dof_scale,
                           model.force_scale, branches=problem.branches).x
                return _tangent_eigenvalue(model, x, p)

            info["critical_load_factor"] = locate_crossing(eigenvalue_at, previous[0], load,
                                                           previous[1], value)
            break
        previous = (load, value)
    return info
