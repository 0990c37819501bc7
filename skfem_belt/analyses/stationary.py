"""Stationary (quasi-static) analysis of an axially moving belt, eq 31."""
from ..solvers.newton import SolverError
from ..solvers.stationary import CriticalSpeed, continue_in_speed
from ..solvers.statics import solve_static
from .common import Clock, Result, finish, newton_settings, output_dir, write_state


def target_speed(scene):
    transport = scene.get("transport")
    return 0.0 if transport is None else transport["v0"]["values"][-1]


def stationary_state(scene, model, v0, progress=None):
    """Static equilibrium (load stepping) and then continuation in v0 up to ``v0``.

    Returns (q_free, info dict, failure message or None).
    """
    analysis = scene["analysis"]
    settings = newton_settings(analysis)
    info = {"newton_iterations": 0, "v0": v0}
    try:
        static = solve_static(model, analysis["load_steps"], settings=settings, v0=0.0,
                              progress=progress)
    except SolverError as err:
        path = err.last
        info["newton_iterations"] = path.newton_iterations
        return path.final, info, str(err)
    info["newton_iterations"] = static.newton_iterations
    if v0 == 0.0:
        return static.final, info, None
    try:
        path = continue_in_speed(model, static.final, 0.0, v0, analysis["speed_steps"], settings,
                                 progress=progress)
    except CriticalSpeed as err:
        info.update(critical_speed=err.speed, newton_iterations=info["newton_iterations"]
                    + err.last.newton_iterations, v0=err.last.speeds[-1])
        return err.last.final, info, str(err)
    except SolverError as err:
        path = err.last
        failure = str(err)
    else:
        failure = None
    info["newton_iterations"] += path.newton_iterations
    if path.speeds:
        info["v0"] = path.speeds[-1]
        info["lowest_eigenvalue"] = path.eigenvalues[-1]
    return (path.final if path.states else static.final), info, failure


def run_stationary(scene, model, out=None, progress=None):
    out = output_dir(scene, out)
    clock = Clock()
    v0 = target_speed(scene)
    z, info, failure = stationary_state(scene, model, v0, progress)
    q, v = model.split_stationary(z)
    q_full, v_full = model.expand(q), model.expand_rate(v)
    summary = {"kind": "stationary", "converged": failure is None, "wall_time_s": clock.elapsed,
               "newton_iterations": info.pop("newton_iterations"), "v0_target": v0}
    summary.update(info)
    if failure:
        summary["error"] = failure
    summary["scene"] = scene.data
    nodes, profile = write_state(out, scene, model, q_full, v_full, v0=summary["v0"],
                                 extra_columns=("speed",))
    result = Result("stationary", failure is None, summary, model, q_full, v_full, nodes=nodes,
                    profile=profile, out=out)
    return finish(out, result, failure)
