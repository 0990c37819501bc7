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
    state z at speed v0.

    The linearisation of a piecewise-smooth law (contact) is its own derivative on the branch
    each point is on at z (``active=None``), not the frozen branches a Newton pass solves with:
    a frozen slip holds its direction, so its force would not depend on the slip velocity.
    That dependence, mu |F_N| (I - e e^T) / |v_roll - v_c| in the vector law's slip, is what
    damps the slip zones: measured on the stationary paper drive, the frozen branches give
    real eigenvalues of +11.5 and +14,040 1/s, the law's derivative none (every dynamic run
    of that drive stays steady)."""
    q, v = model.split_stationary(z)
    _, mats = model.evaluate(q, v, None, None, model.conditions(v0=v0), separate=True,
                             active=None)
    return quadratic_eigenvalues(mats["K"], mats["C"], mats["M"], count)


def unverified_friction(model):
    """The warning for modes about a state with friction contact: they linearise the
    stick/slip law on the branch each point is on, and at a point on a switch that is one
    side of it.  Measured on the paper's drive: stable, as every dynamic run of it; with the
    tangential law, mu = 0.3 and 3.5 N m: flutter (0.8 1/s at 256 rad/s), and the dynamic run
    leaves that steady state (11.85 -> 11.24 rad/s)."""
    contact = model.term_of(RollContact)
    if contact is None or not contact.mu > 0.0:
        return []
    return ["the modes of a state with friction contact linearise the stick/slip law on the "
            "branch each contact point is on (one-sided at a switch): confirm a stability "
            "verdict with a dynamic run"]


def run_modes(scene, model, out=None, progress=None):
    analysis = scene["analysis"]
    clock = Clock()
    settings = newton_settings(analysis)
    speeds = sorted(analysis.get("v0_values", [target_speed(model)]))
    count = analysis["modes"]
    # the static state, then each speed's stationary state from the previous one; beyond a
    # critical speed the (unstable) stationary branch is followed: its modes show the instability
    drive = bool(scene["pulley"])
    q, info, failure = stationary_state(scene, model, target_speed(model) if drive else 0.0,
                                        progress)
    if drive:
        # a drive's steady state sets its own transport speed (nothing drifts through the
        # mesh) at its driver's speed: the one state to linearise about, not a sweep in v0
        speeds = [info["v0"]] if not failure else []
    rows = {"v0": [], "mode": [], "omega": [], "growth": []}
    per_speed, near_critical = [], []
    iterations = info["newton_iterations"]
    for v0 in speeds:
        if failure:
            break
        if not drive:
            problem = model.steady(model.conditions(v0=v0))
            result = newton(problem.equations, q, settings, model.dof_scale,
                            model.force_scale, branches=problem.branches)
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
    ignored = ([f"[analysis] v0_values is not used for a belt drive: its modes are those of "
                f"its steady state at its own transport speed ({per_speed[0]['v0']:.6g} m/s)"]
               if drive and "v0_values" in analysis and per_speed else [])
    summary["warnings"] += warn(diagnostics.at_start(model, model.expand(model.initial()))
                                + near_critical + unverified_friction(model) + ignored)
    summary["scene"] = scene.data
    q_free, v_free = model.split_stationary(q)
    q_full = model.expand(q_free)
    nodes, profile = write_state(out, scene, model, q_full, model.expand_rate(v_free),
                                 v0=per_speed[-1]["v0"] if per_speed else 0.0)
    result = Result("modes", failure is None, summary, model, q_full, nodes=nodes,
                    profile=profile, out=out, extra={"modes": {k: np.array(v) for k, v in rows.items()}})
    return finish(out, result, failure)
