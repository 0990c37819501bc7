"""Static analysis: Newton with load stepping, optionally tracking the tangent's stability."""
from .. import diagnostics
from ..adapt import AdaptSettings, adapt, transfer
from ..solvers.newton import SolverError, newton
from ..solvers.stability import locate_crossing, lowest_eigenvalue
from ..solvers.statics import solve_static
from .common import Clock, Result, finish, newton_settings, warn, write_state


def run_static(scene, model, out=None, progress=None):
    analysis = scene["analysis"]
    clock = Clock()
    settings = newton_settings(analysis)
    eigenvalues = []

    def monitor(load, q):
        eigenvalues.append((load, _tangent_eigenvalue(model, q, load)))

    failure, adapted = None, None
    if AdaptSettings.of(scene) is not None:
        adapted = adapt(scene, model, StaticProblem(analysis["load_steps"], settings, progress),
                        out, progress)
        model, path = adapted.model, adapted.solution
        failure = adapted.warning if adapted.failed else None
    if adapted is None or (analysis["stability"] and failure is None):
        # the stability is tracked along the whole load path on the final mesh
        try:
            path = solve_static(model, analysis["load_steps"], settings=settings,
                                progress=progress,
                                on_step=monitor if analysis["stability"] else None)
        except SolverError as err:
            path, failure = err.last, str(err)
    q = model.expand(path.final, path.load[-1])
    summary = {"kind": "static", "warnings": [], "converged": failure is None,
               "wall_time_s": clock.elapsed,
               "newton_iterations": path.newton_iterations, "load_factor": path.load[-1],
               "load_steps": len(path.load) - 1}
    if failure:
        summary["error"] = failure
    if analysis["stability"]:
        summary["stability"] = _stability(model, path, eigenvalues, settings)
    if adapted is not None:
        summary["adapt"] = adapted.summary(AdaptSettings.of(scene))
        summary["warnings"] += warn([adapted.warning] if adapted.warning else [])
    summary["warnings"] += warn(diagnostics.at_start(model, model.expand(model.initial()))
                                + ([] if failure else diagnostics.at_state(model, q)))
    summary["wall_time_s"] = clock.elapsed
    summary["scene"] = scene.data
    nodes, profile = write_state(out, scene, model, q)
    result = Result("static", failure is None, summary, model, q, nodes=nodes, profile=profile,
                    out=out, extra={"load_path": path})
    return finish(out, result, failure)


class StaticProblem:
    """Equilibrium at the full load as the ``adapt`` loop solves it: by load stepping on its
    first mesh, in one step from the transferred equilibrium on the next."""

    def __init__(self, load_steps, settings, progress=None):
        self.load_steps, self.settings, self.progress = load_steps, settings, progress

    def solve(self, model, start):
        try:
            return solve_static(model, self.load_steps if start is None else 1, q0=start,
                                settings=self.settings, progress=self.progress), None
        except SolverError as err:
            return err.last, str(err)

    @staticmethod
    def state(model, path):
        return model.expand(path.final, path.load[-1]), None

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
