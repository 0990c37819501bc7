"""Static analysis: Newton with load stepping, optionally tracking the tangent's stability."""
from ..solvers.newton import SolverError, newton
from ..solvers.stability import locate_crossing, lowest_eigenvalue
from ..solvers.statics import solve_static
from .common import Clock, Result, finish, newton_settings, output_dir, write_state


def run_static(scene, model, out=None, progress=None):
    analysis = scene["analysis"]
    out = output_dir(scene, out)
    clock = Clock()
    settings = newton_settings(analysis)
    eigenvalues = []

    def monitor(load, q):
        eigenvalues.append((load, _tangent_eigenvalue(model, q, load)))

    failure = None
    try:
        path = solve_static(model, analysis["load_steps"], settings=settings, progress=progress,
                            on_step=monitor if analysis["stability"] else None)
    except SolverError as err:
        path, failure = err.last, str(err)
    q = model.expand(path.final, path.load[-1])
    summary = {"kind": "static", "converged": failure is None, "wall_time_s": clock.elapsed,
               "newton_iterations": path.newton_iterations, "load_factor": path.load[-1],
               "load_steps": len(path.load) - 1}
    if failure:
        summary["error"] = failure
    if analysis["stability"]:
        summary["stability"] = _stability(model, path, eigenvalues, settings)
    summary["wall_time_s"] = clock.elapsed
    summary["scene"] = scene.data
    nodes, profile = write_state(out, scene, model, q)
    result = Result("static", failure is None, summary, model, q, nodes=nodes, profile=profile,
                    out=out, extra={"load_path": path})
    return finish(out, result, failure)


def _tangent_eigenvalue(model, q, load):
    equations, branches = model.stationary_solver(load=load, speed=0.0)
    return lowest_eigenvalue(equations(q, True, branches(q))[1])


def _stability(model, path, eigenvalues, settings):
    """Lowest tangent eigenvalue along the path and the first load factor where it is zero."""
    info = {"lowest_eigenvalue": [[l, e] for l, e in eigenvalues], "critical_load_factor": None}
    states = dict(zip(path.load, path.states))
    previous = (0.0, _tangent_eigenvalue(model, path.states[0], 0.0))
    for load, value in eigenvalues:
        if previous[1] > 0.0 >= value:
            start = states[previous[0]]

            def eigenvalue_at(p):
                equations, branches = model.stationary_solver(load=p, speed=0.0)
                x = newton(equations, start, settings, model.dof_scale, model.force_scale,
                           branches=branches).x
                return _tangent_eigenvalue(model, x, p)

            info["critical_load_factor"] = locate_crossing(eigenvalue_at, previous[0], load,
                                                           previous[1], value)
            break
        previous = (load, value)
    return info
