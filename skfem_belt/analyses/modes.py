"""Stability analysis ("modes"): the gyroscopic eigenproblem about stationary states."""
import numpy as np

from .. import diagnostics
from ..contact import RollContact
from ..output import write_csv
from ..plots import plot_modes
from ..solvers.eigen import classify, quadratic_eigenvalues
from ..solvers.newton import SolverError, newton
from .common import Clock, Result, finish, newton_settings, warn, write_state
from .stationary import stationary_state, target_speed


def modes_at(model, z, v0, count):
    """Eigenvalues (complex, one per conjugate pair) of the linearisation about the stationary
    state z at speed v0."""
    q, v = model.split_stationary(z)
    conditions = model.conditions(v0=v0)
    _, mats = model.evaluate(q, v, None, None, conditions, separate=True,
                             active=model.branches(q, v, None, None, conditions))
    return quadratic_eigenvalues(mats["K"], mats["C"], mats["M"], count)


def unverified_friction(model):
    """The warning for modes about a state with friction contact.  They are those of the
    contact law linearised on its branches at the state, and points at the stick/slip switch
    make that one-sided; on the paper's drive they grow by up to 11.5 1/s (all points
    sticking: 2.0 1/s; and with c_cT = 1e6 or 1e8 instead of 1e7: 0 and 48 1/s) where its
    dynamic runs stay steady for 60 s."""
    contact = model.term_of(RollContact)
    if contact is None or not contact.mu > 0.0:
        return []
    return ["the modes of a state with friction contact are those of the stick/slip law "
            "linearised on its branches, which may show growth where the motion is stable "
            "(not verified for drives): check a stability verdict with a dynamic run"]


def run_modes(scene, model, out=None, progress=None):
    analysis = scene["analysis"]
    clock = Clock()
    settings = newton_settings(analysis)
    speeds = sorted(analysis.get("v0_values", [target_speed(model)]))
    count = analysis["modes"]
    # the static state, then each speed's stationary state from the previous one; beyond a
    # critical speed the (unstable) stationary branch is followed: its modes show the instability
    q, info, failure = stationary_state(scene, model, 0.0, progress)
    rows = {"v0": [], "mode": [], "omega": [], "growth": []}
    per_speed, near_critical = [], []
    iterations = info["newton_iterations"]
    for v0 in speeds:
        if failure:
            break
        problem = model.steady(model.conditions(v0=v0))
        result = newton(problem.equations, q, settings, model.dof_scale, model.force_scale,
                        branches=problem.branches)
        iterations += result.iterations
        if not result.converged:
            failure = f"no stationary state at v0 = {v0:g} m/s ({result.reason})"
            break
        q = result.x
        near_critical += diagnostics.near_critical_speed(
            model, model.expand(model.split_stationary(q)[0]), v0)
        try:
            values = modes_at(model, q, v0, count)
        except (SolverError, ValueError, RuntimeError) as err:
            failure = f"eigenvalue solve failed at v0 = {v0:g} m/s: {err}"
            break
        state = classify(values)
        per_speed.append({"v0": v0, "stability": state})
        for k, lam in enumerate(values, start=1):
            rows["v0"].append(v0)
            rows["mode"].append(k)
            rows["omega"].append(abs(lam.imag))
            rows["growth"].append(lam.real)
        if progress is not None:
            progress(f"v0 = {v0:g} m/s: {state}, omega = "
                     + ", ".join(f"{abs(l.imag):.4g}" for l in values))
    write_csv(out / "modes.csv", rows)
    if rows["v0"]:
        plot_modes(out / "modes.png", rows)
    first = {kind: next((s["v0"] for s in per_speed if s["stability"] == kind), None)
             for kind in ("divergence", "flutter")}
    summary = {"kind": "modes", "warnings": [], "converged": failure is None,
               "wall_time_s": clock.elapsed,
               "newton_iterations": iterations, "speeds": per_speed,
               "divergence": first["divergence"] is not None, "divergence_v0": first["divergence"],
               "flutter": first["flutter"] is not None, "flutter_v0": first["flutter"]}
    if failure:
        summary["error"] = failure
    summary["warnings"] += warn(diagnostics.at_start(model, model.expand(model.initial()))
                                + near_critical + unverified_friction(model))
    summary["scene"] = scene.data
    q_free, v_free = model.split_stationary(q)
    q_full = model.expand(q_free)
    nodes, profile = write_state(out, scene, model, q_full, model.expand_rate(v_free),
                                 v0=per_speed[-1]["v0"] if per_speed else 0.0)
    result = Result("modes", failure is None, summary, model, q_full, nodes=nodes,
                    profile=profile, out=out, extra={"modes": {k: np.array(v) for k, v in rows.items()}})
    return finish(out, result, failure)
