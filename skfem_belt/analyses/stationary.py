"""Stationary (quasi-static) analysis of an axially moving belt, eq 31.

The static state is the static analysis's (``analyses.static.static_equilibrium``).  A span
or loop: static state, then continuation in the transport speed up to v0, stopping at
a critical speed.  A belt drive: static state, then straight to the steady state at the
final speeds and loads (``_steady_drive``): free pulleys turn at the angular velocity their
torque balance asks for, and the transport speed is the one at which nothing drifts through
the mesh: v0 in summary.json is that speed, v0_prescribed the scene's.  The vector friction
law (eq 49 as written) starts from the tangential law's steady state.  A drive that does not
converge so, below the load that friction transmits, is solved with a softer contact law and
stiffened back (``solvers.continuation``; summary.json's "continuation" names the coefficient
and its values).  Above that load a steady state may exist all the same, a stall (the loaded
pulley held still by its load, the driver slipping under the belt): ``stalled`` refuses it.
"""
from dataclasses import dataclass

import numpy as np

from .. import diagnostics
from ..adapt import AdaptSettings, adapt, transfer
from ..contact import RollContact
from ..postprocess import mean_axial_force
from ..pulleys import Pulleys
from ..solvers.continuation import stiffen
from ..solvers.newton import SolverError, newton
from ..solvers.stationary import CriticalSpeed, continue_in_speed, zero_drift_speed
from ..scene import ANALYSIS
from ..terms import GaugeSpring
from .static import StaticNotes, static_equilibrium
from .common import Clock, Result, finish, newton_settings, warn, write_state


DEFAULT_PASSES = ANALYSIS.keys["active_set_passes"].default


def target_speed(model):
    """The transport speed of the steady state: the final value of v0(t)."""
    return model.speed(None)[0]


def stationary_state(scene, model, v0, progress=None, start=None):
    """Static equilibrium (load stepping) and then continuation in v0 up to ``v0``; from
    ``start`` = (z, transport speed) of a nearby stationary state instead (a state
    transferred to a new mesh by ``adapt``), one solve at ``v0`` from there.

    Returns (z, info dict, failure message or None); info["warnings"] lists what the summary
    should warn about.
    """
    analysis = scene["analysis"]
    settings = newton_settings(analysis)
    info = {"newton_iterations": 0, "v0": v0, "warnings": []}
    if start is not None:
        return _from_start(scene, model, v0, start, settings, info)
    if scene["pulley"]:
        return _steady_drive(scene, model, v0, settings, info, progress)
    notes = StaticNotes()
    try:
        static = static_equilibrium(model, analysis["load_steps"], settings, progress, notes)
    except SolverError as err:
        path = err.last
        info["newton_iterations"] = path.newton_iterations
        return path.final, info, str(err)
    info["newton_iterations"] = static.newton_iterations
    info["warnings"] += notes.warnings
    if v0 == 0.0:
        return static.final, info, None
    try:
        path = continue_in_speed(model, static.final, 0.0, v0, analysis["speed_steps"],
                                 settings, progress=progress)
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


@dataclass
class SteadyDrive:
    """A solved steady state of a belt drive: the unknowns z, the drift-free transport speed,
    the Newton iterations spent on it (static state included) and the static state's
    warnings."""

    z: np.ndarray
    v0: float
    newton_iterations: int
    warnings: list


def _steady_drive(scene, model, v0, settings, info, progress):
    """The steady state of a belt drive of transport elements at its final speeds and loads.

    From the static state the bordered Newton solve of ``zero_drift_speed`` goes straight to
    full speed and load, v0 being an unknown with the condition that nothing drifts through
    the mesh.  Going there straight matters: a frictional steady state is not unique, and a
    continuation in the speed keeps the static tension locked in the adhesion arcs, while a
    drive run up in time renews them with the tension the belt brings in (the state this
    solve finds: the end of a long dynamic run, see tests/test_belt_drive.py).  At full
    speed the load torques may be stepped up instead (``LOAD_STEPS``): the adhesion arcs
    renew at any load, so that path ends in the same state.

    The static state is the static analysis's (``static_equilibrium``): where that converges,
    this gets past it.  A steady state off the pulleys is refused (``diagnostics.off_pulleys``),
    and so is a steady solve that fails at a transport speed above a span's critical speed
    (``above_critical_speed``: lost contact) or at a load above the capstan limit
    (``gross_slip``); another failure says what the contact of the last iterate makes
    singular (``iterate_contact``).

    Where that fails with a steady state in reach (no gross slip), the contact law is
    softened and stiffened back (``solvers.continuation.stiffen``): first the penalty c_c
    (a stiff penalty's tiny basin), then the creep coefficient c_cT (the sharp Coulomb
    saturation near the transmissible torque).  Neither changes the state reached: each step
    of the continuation is a steady solve at full speed and load (with one active-set pass
    the penalty's continuation ends in the state three passes reach straight, to 1e-12).
    A steady state need not be a stable one: near the transmissible torque the tangential
    law's may not be (tests/test_stationary_continuation.py), and nothing here checks it.
    """
    contact = model.term_of(RollContact)
    gauge = model.term_of(GaugeSpring)
    load_steps = scene["analysis"]["load_steps"]
    if model.transport is None or gauge is None:
        return model.initial(), info, ("a stationary belt drive needs transport elements "
                                       "([transport]) on a closed belt held only by its pulleys")

    def steady_from(static, warnings=()):
        v_steady, z, count = _drive_state(model, static.final, v0, gauge, contact, settings)
        return SteadyDrive(z, v_steady, static.newton_iterations + count, list(warnings))

    def resolve(state):
        v_steady, z, count = zero_drift_speed(model, state.z, v0, gauge, settings,
                                              start=(state.z, state.v0))
        return SteadyDrive(z, v_steady, state.newton_iterations + count, state.warnings)

    def solved(state):
        lost = diagnostics.off_pulleys(model, model.expand(model.split_stationary(state.z)[0]))
        if lost:
            beyond = above_critical_speed(model, static.final, v0)
            return state.z, info, (f"the steady state lost contact: {lost}"
                                   + (f"; {beyond}" if beyond else ""))
        stall = stalled(model, state.z, static.final, contact, v0)
        if stall:
            return state.z, info, stall
        return _solved(state, v0, info)

    notes = StaticNotes()
    try:
        static = static_equilibrium(model, load_steps, settings, progress, notes)
    except SolverError as err:
        info["newton_iterations"] = err.last.newton_iterations
        return err.last.final, info, str(err)
    if v0 == 0.0:
        # a drive at rest (no transport terms): its steady state is the static state
        return solved(SteadyDrive(static.final, 0.0, static.newton_iterations, notes.warnings))
    try:
        return solved(steady_from(static, notes.warnings))
    except SolverError as err:
        failure = err
    # clearly above the capstan estimate: no steady state; within its uncertainty the
    # continuations may find one
    stop = (above_critical_speed(model, static.final, v0)
            or gross_slip(model, static.final, contact, v0, margin=1.05))
    if stop:
        info["newton_iterations"] = static.newton_iterations
        return static.final, info, stop
    if contact is not None:
        # the penalty: its continuation solves the static state again at each value (the
        # static phase as the static analysis solves it); the creep coefficient from this
        # static state (statics has no friction: it serves every c_cT)
        continuations = {
            "c_c": lambda: steady_from(static_equilibrium(model, load_steps, settings,
                                                          progress)),
            "c_cT": lambda: steady_from(static, notes.warnings)}
        for name, solve in continuations.items():
            try:
                state, values = stiffen(contact, name, solve, resolve)
            except SolverError:
                continue
            info["continuation"] = {name: values}
            return solved(state)
    info["newton_iterations"] = static.newton_iterations
    slipping = gross_slip(model, static.final, contact, v0)
    if slipping:
        return static.final, info, slipping
    passes = f"[analysis] active_set_passes (this run: {settings.max_passes})"
    if settings.max_passes >= DEFAULT_PASSES:
        hint = ""                        # more passes than the default settle no further here
    elif contact is not None and contact.law.start_from is not None:
        hint = (f" (from the {contact.law.start_from} friction law's steady state as a start; "
                f"more {passes} may bring that start closer)")
    else:
        hint = f"; more {passes} may settle them" if "unsettled" in str(failure) else ""
    return static.final, info, (f"stationary belt drive: {failure}{hint}"
                                + iterate_contact(model, contact, failure.last))


def iterate_contact(model, contact, last):
    """What the contact of a failed steady solve's last iterate ``last`` = (z, v0) says about
    its tangent, or "": a belt lifted off a pulley floats (nothing holds it in the pulley's
    normal direction), and a wrap on which no point sticks fixes neither its pulley's angular
    velocity nor the drift-free transport speed (saturated friction does not depend on
    them): either makes the tangent singular."""
    if contact is None or not isinstance(last, tuple):
        return ""
    z, v0 = last
    q, v = model.split_stationary(z)
    q_full, v_full = model.expand(q), model.expand_rate(v)
    touching = contact.points_per_pulley(model, q_full, v_full, None)
    sticking = contact.sticking_per_pulley(model, q_full, v_full, None, v0)
    names = [p.name for p in model.term_of(Pulleys).pulleys]
    wrapped = sorted({r.pulley for r in model.regions if r.kind == "wrap"})
    off = [names[k] for k in wrapped if touching[k] == 0]
    slipping = [names[k] for k in wrapped if touching[k] > 0 and sticking[k] == 0]
    said = ([f"the belt touches no point of {', '.join(off)} (Newton lifted it off: it "
             "floats there)"] if off else []) + (
        [f"no contact point sticks on {', '.join(slipping)} (the belt slips on the whole "
         "wrap: saturated friction fixes neither the pulley's speed nor the transport "
         "speed)"] if slipping else [])
    return f"; at the last iterate (v0 = {v0:.4g} m/s) {' and '.join(said)}" if said else ""


def _solved(state, v0, info):
    info["newton_iterations"] += state.newton_iterations
    info["warnings"] += state.warnings
    info.update(v0=state.v0, v0_prescribed=v0, speed_factor=1.0)
    return state.z, info, None


def _drive_state(model, z_static, v0, gauge, contact, settings):
    """(v0, z, Newton iterations) of the steady drive from the static state ``z_static``:
    straight to full load, or else (a law with a start, the vector law's: a loaded drive)
    in ``LOAD_STEPS``."""
    if contact is None or contact.law.start_from is None:
        return zero_drift_speed(model, z_static, v0, gauge, settings)
    try:
        return _vector_law_state(model, z_static, v0, gauge, contact, settings, 1.0)
    except SolverError:
        if not _loaded(model):
            raise
    count, previous = 0, None
    for torque in LOAD_STEPS:
        v_steady, z, n = _vector_law_state(model, z_static, v0, gauge, contact, settings,
                                           torque, previous)
        count, previous = count + n, (z, v_steady)
    return v_steady, z, count


LOAD_STEPS = (0.25, 0.5, 0.75, 1.0)   # fractions of the load torques, when straight fails


def _loaded(model):
    drive = model.term_of(Pulleys)
    return drive is not None and any(p.load_torque is not None for p in drive.pulleys)


def _vector_law_state(model, z_static, v0, gauge, contact, settings, torque, previous=None):
    """(v0, z, Newton iterations) of the steady state with eq 49 as written, at ``torque``
    times the load torques.  Its normal part (v0 times the slope of the gap) makes friction
    forces of the size of the contact forces, and Newton on frozen branches from the static
    state wanders off; the tangential law's steady state (settled or not) is close, and
    semi-smooth Newton on the vector law converges from there, or else from ``previous``
    (z, v0), the vector law's state at a smaller load."""
    with contact.friction_law(contact.law.start_from):
        v_start, z_start, count = zero_drift_speed(model, z_static, v0, gauge, settings,
                                                   torque=torque, settled=False)
    try:
        v_steady, z, more = zero_drift_speed(model, z_static, v0, gauge, settings,
                                             torque=torque, start=(z_start, v_start))
    except SolverError:
        if previous is None:
            raise
        v_steady, z, more = zero_drift_speed(model, z_static, v0, gauge, settings,
                                             torque=torque, start=previous)
    return v_steady, z, count + more


def gross_slip(model, z_static, contact, v0, margin=0.95):
    """The message for a load torque above ``margin`` times what friction can transmit, or
    None.

    The capstan (Euler-Eytelwein) limit of a pulley wrapped by the angle theta, for a belt at
    speed v0: per unit angle the pulley's normal force on the belt is N - rhoA v0^2 (the
    centrifugal force takes its share), and friction acting at the pulley's radius r changes
    the centreline's tension N by r / (r + H/2) of itself (the moment balance about the centre),
    so the tight and slack side tensions satisfy (N_t - m v0^2) / (N_s - m v0^2) <=
    exp(mu_r theta), mu_r = mu r / (r + H/2).  With N_t + N_s = 2 N_0 (N_0 the static
    pretension, the mean axial force of the spans) the tension difference it transmits is at
    most 2 (N_0 - m v0^2) tanh(mu_r theta / 2).  A load torque T on a pulley needs the
    difference T / (r + H/2) on every pulley that passes torque on (the driving ones and the
    loaded ones; an idler passes none), so the first of them to slip is the one of least
    wrap: on a drive of unequal pulleys, the small one.  An estimate (bending and the penalty
    contact's compliance are left out); a load within 5 % of it may or may not slip."""
    drive = model.term_of(Pulleys)
    if contact is None or drive is None or not model.regions:
        return None
    q = model.expand(model.split_stationary(z_static)[0])
    spans = [r for r in model.regions if r.kind == "span"]
    pretension = max(float(np.mean([mean_axial_force(model, q, r.start, r.end)
                                    for r in spans])), 0.0)
    centrifugal = model.section.rhoA * v0 ** 2
    offset = 0.5 * model.section.thickness
    wraps = {}                          # pulley -> mu_r theta, of those that pass torque on
    for k, pulley in enumerate(drive.pulleys):
        if pulley.driven or pulley.load_torque is not None:
            wrap = sum(r.end - r.start for r in model.regions
                       if r.kind == "wrap" and r.pulley == k)
            wraps[k] = contact.mu * pulley.radius * wrap / (pulley.radius + offset) ** 2
    if not wraps:
        return None
    grip = min(wraps.values())
    # pulleys of equal grip (within 1 %) slip together: name a loaded one, the one that falls
    # behind
    weakest = min(wraps, key=lambda k: (wraps[k] > 1.01 * grip, drive.pulleys[k].driven))
    weak = drive.pulleys[weakest]
    difference = 2.0 * max(pretension - centrifugal, 0.0) * np.tanh(0.5 * grip)
    theta = grip * (weak.radius + offset) / (contact.mu * weak.radius)
    for pulley in drive.pulleys:
        if pulley.load_torque is None:
            continue
        limit = (pulley.radius + offset) * difference
        load = abs(pulley.load_torque.final)
        if load > margin * limit:
            return (f"the load torque {load:.3g} N m exceeds what friction transmits (about "
                    f"{limit:.3g} N m: 2 (N0 - rhoA v0^2) tanh(mu r / (r + H/2) theta / 2) "
                    f"(r + H/2) with mu = {contact.mu:g}, wrap {np.degrees(theta):.0f} deg, "
                    f"pretension N0 = {pretension:.3g} N, rhoA v0^2 = {centrifugal:.3g} N): "
                    f"the belt slips on {weak.name}")
    return None


def above_critical_speed(model, z_static, v0):
    """The message for a transport speed at or above a span's critical speed in the static
    state (``diagnostics.span_critical_speeds``), or "": there the centrifugal force rhoA v0^2
    reaches the span's tension (up to (1 + eps)), the spans lose their transverse stiffness
    and the wraps their contact pressure; a belt drive has no steady state on its pulleys."""
    q = model.expand(model.split_stationary(z_static)[0])
    for start, end, tension, critical in diagnostics.span_critical_speeds(model, q):
        if abs(v0) >= critical:
            return (f"the transport speed {abs(v0):.4g} m/s is above the critical speed "
                    f"{critical:.4g} m/s of the span x = {start:.4g}-{end:.4g} m "
                    f"(sqrt(N / ((1 + eps) rhoA)), static N = {tension:.4g} N): the "
                    f"centrifugal force rhoA v0^2 = {model.section.rhoA * v0 ** 2:.4g} N lifts "
                    "the belt off its pulleys (lost contact): no steady state")
    return ""


def stalled(model, z, z_static, contact, v0):
    """The message for a steady state in which a loaded pulley stands (nearly) still, or "".

    A load torque opposes the rotation, T times a regularised sign (``Pulley.load_sign``): above
    what friction transmits the drive has a steady state all the same, the loaded pulley
    held by its load at |omega| within a few omega_regularization and the driver slipping
    under the belt.  That is a stall, not the drive the scene asks for: its numbers are those
    of the regularisation.  A pulley stalls here when its load is below 99 % of its own."""
    drive = model.term_of(Pulleys)
    if drive is None:
        return ""
    q, v = model.split_stationary(z)
    omega = drive.state(model.expand(q), model.expand_rate(v), None,
                        model.conditions()).omega
    for k, pulley in enumerate(drive.pulleys):
        if pulley.load_torque is None or pulley.load_torque.final == 0.0:
            continue
        realised = abs(pulley.load_sign(omega[k])[0])
        if realised < 0.99:
            capstan = gross_slip(model, z_static, contact, v0)
            return (f"the drive stalls: {pulley.name} stands still (omega = {omega[k]:.2g} "
                    f"rad/s, {realised:.0%} of its load torque)" + (f"; {capstan}" if capstan
                                                                  else ""))
    return ""


def _from_start(scene, model, v0, start, settings, info):
    z, v_start = start
    try:
        if scene["pulley"]:
            gauge = model.term_of(GaugeSpring)
            v_steady, z, count = zero_drift_speed(model, z, v0, gauge, settings,
                                                  start=(z, v_start))
            info.update(v0=v_steady, v0_prescribed=v0, speed_factor=1.0)
        else:
            problem = model.steady(model.conditions(v0=v0))
            result = newton(problem.equations, z, settings, model.dof_scale, model.force_scale,
                            branches=problem.branches)
            if not result.converged:
                raise SolverError(f"no stationary state at v0 = {v0:g} m/s ({result.reason})",
                                  last=None)
            z, count = result.x, result.iterations
    except SolverError as err:
        return z, info, f"stationary state from the transferred one: {err}"
    info["newton_iterations"] += count
    return z, info, None


class StationaryProblem:
    """The stationary state at transport speed ``v0`` as the ``adapt`` loop solves it: from the
    static state on its first mesh, from the transferred stationary state (shape, pulley
    rates and transport speed) on the next."""

    def __init__(self, scene, v0, progress=None):
        self.scene, self.v0, self.progress = scene, v0, progress

    def solve(self, model, start):
        z, info, failure = stationary_state(self.scene, model, self.v0, self.progress, start)
        return (z, info), failure

    @staticmethod
    def state(model, solution):
        q, v = model.split_stationary(solution[0])
        return model.expand(q), model.expand_rate(v)

    @staticmethod
    def iterations(solution):
        return solution[1]["newton_iterations"]

    def start(self, old, new, solution):
        q_full, v_full = (transfer(old, new, f) for f in self.state(old, solution))
        z = q_full[new.free]
        z[new.cyclic] = v_full[new.free][new.cyclic]
        return z, solution[1]["v0"]


def _pulley_states(model, q_full, v_full, speed, v0):
    """{name: {omega [rad/s], torque [N m] of the belt on it}} in a steady state reached at
    speed factor ``speed`` and transport speed ``v0``."""
    drive = model.term_of(Pulleys)
    contact = model.term_of(RollContact)
    if drive is None:
        return {}
    steady = model.conditions(speed=speed)
    state = drive.state(q_full, v_full, None, steady)
    torque = (contact.report(model, q_full, v_full, None, v0, steady)["torque"]
              if contact is not None else np.zeros(len(drive.pulleys)))
    return {p.name: {"omega": float(state.omega[k]), "torque": float(torque[k])}
            for k, p in enumerate(drive.pulleys)}


def run_stationary(scene, model, out=None, progress=None):
    clock = Clock()
    v0 = target_speed(model)
    adapted = None
    if AdaptSettings.of(scene) is not None:
        adapted = adapt(scene, model, StationaryProblem(scene, v0, progress), out, progress)
        model, (z, info) = adapted.model, adapted.solution
        failure = adapted.warning if adapted.failed else None
    else:
        z, info, failure = stationary_state(scene, model, v0, progress)
    q, v = model.split_stationary(z)
    q_full, v_full = model.expand(q), model.expand_rate(v)
    summary = {"kind": "stationary", "warnings": [], "converged": failure is None,
               "wall_time_s": clock.elapsed,
               "newton_iterations": info.pop("newton_iterations"), "v0_target": v0}
    solve_warnings = info.pop("warnings")
    summary.update(info)
    if failure:
        summary["error"] = failure
    if failure:
        # the files hold the last state that was solved, not a stationary one: report no
        # pulley torques or gauge force of it as if they were the steady state's
        summary["written_state"] = ("the static state" if scene["pulley"] else
                                    f"the last converged state (v0 = {summary['v0']:g} m/s)")
    else:
        pulleys = _pulley_states(model, q_full, v_full, info.get("speed_factor") or 0.0,
                                 summary["v0"])
        if pulleys:
            summary["pulleys"] = pulleys
        gauge = model.term_of(GaugeSpring)
        if gauge is not None:
            summary["gauge_force"] = gauge.force(q_full)
    if adapted is not None:
        summary["adapt"] = adapted.summary(AdaptSettings.of(scene))
        summary["warnings"] += warn([adapted.warning] if adapted.warning else [])
    # a failed run's state is no stationary state: nothing to say about it
    summary["warnings"] += warn(solve_warnings
                                + diagnostics.at_start(model, model.expand(model.initial()))
                                + ([] if failure else diagnostics.at_state(
                                    model, q_full, v_full, None, summary["v0"])))
    if not failure:
        summary.update(diagnostics.penetration_summary(model, q_full, v_full, summary["v0"]))
    summary["scene"] = scene.data
    nodes, profile = write_state(out, scene, model, q_full, v_full, v0=summary["v0"],
                                 extra_columns=("speed",))
    result = Result("stationary", failure is None, summary, model, q_full, v_full, nodes=nodes,
                    profile=profile, out=out)
    return finish(out, result, failure)
