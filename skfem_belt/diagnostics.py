"""Warnings a run gives about the trust its results deserve: one-line strings for
summary.json's "warnings", each a case where the numbers may be wrong without any solver
failing.

- ``initial_penetration``: the belt starts inside a pulley (the contact law pushes it out
  with the penalty stiffness: a violent start, energy that is not in the scene).
- ``near_critical_speed``: a transport speed near a span's critical speed (the string's,
  where a tensioned moving span loses its transverse stiffness, eq 31): in the reference arc
  length the span's transverse stiffness is N / (1 + eps) against rhoA v0^2, so
  c = sqrt(N / ((1 + eps) rhoA)).
- ``coarse_contact``: a pulley in contact at fewer points than resolve a pressure profile.
- ``unresolved_contact_vibration``: with the tangential friction law nothing damps the
  penalty contact's normal vibration, omega_n = sqrt(c_c W / rhoA) (a contact point's spring
  c_c A_c against its mass rhoA L / 2, A_c = W L / 2); a step longer than 1 / omega_n does
  not resolve it.
- ``deep_penetration``: the deepest penetration of the belt's contact points into a pulley
  (of a steady state, or the largest over a dynamic run's history rows,
  ``PenetrationWatch``) above ``DEEP_PENETRATION`` of the belt's thickness: the penalty is
  too soft for the load, or the belt is kinked into the pulley.
- ``regularised_creep``: the regularised stick law (eq 49, F_T = c_cT A_c w) creeps at
  w = traction / c_cT where the belt sticks; Euler's elastic creep, the slip the belt's
  stretch needs, is v dN / EA (v the rim speed, dN = |torque| / (R + H/2) the tension
  difference a pulley passes on).  Where the first exceeds ``REGULARISED_CREEP`` of the second,
  the pulleys' speeds are set by c_cT, not by the belt: the slip falls like 1 / c_cT.
  Pulleys whose tension difference is below ``TRANSMITTING`` of the mean tension pass no load
  to speak of and are not judged.
- ``normal_friction``: the vector law takes the whole relative velocity, so where the belt's
  surface moves along the roll's normal (v0 times the slope of the gap on a discrete wrap)
  friction has a normal part; its net share of the normal force, above ``NORMAL_FRICTION``,
  changes the contact pressure by about as much (grows with the belt speed: fast drives,
  see benchmarks/reports/hard.md).  Judged on steady states only.
- ``steady_window`` (a dynamic run's history, from the last change of a prescribed input to
  its end): friction power with no load to transmit (its mean above the power the free
  pulleys take, loads, bearing damping and their kinetic energy's rate, by more than
  ``IDLE_FRICTION`` of the mean tension times the belt speed), and a free pulley faster on
  average than the fastest driver's rim speed allows (by more than the belt's strain spread
  plus ``OVERSPEED``): a spurious dissipative state, not a drive.
"""
import numpy as np

from .contact import RollContact
from .postprocess import mean_axial_force
from .pulleys import Pulleys

PENETRATION = 0.01            # of the belt thickness: a penetration a start should not have
NEAR_CRITICAL = 0.95          # of the critical speed
MIN_CONTACT_POINTS = 4        # per pulley in contact
DEEP_PENETRATION = 0.1        # of the belt thickness: the deepest a solved state may go
REGULARISED_CREEP = 0.1       # of the elastic creep: the stick law's own slip
TRANSMITTING = 0.05           # of the mean tension: a tension difference that passes a load
NORMAL_FRICTION = 0.1         # of the normal force: the vector law's normal friction, net
IDLE_FRICTION = 0.1           # of mean tension x belt speed: friction power with nothing to do
OVERSPEED = 0.01              # relative, beyond the strain spread: a free pulley's mean speed


def initial_penetration(model, q_full):
    """Penetration of the state q_full with the pulleys where they are at t = 0."""
    contact = model.term_of(RollContact)
    if contact is None:
        return []
    x = model.mesh.sample(8)
    pressure = contact.fields(model, q_full, x, 0.0)["contact_pressure"]
    depth = pressure / contact.c_c
    if depth.max() <= PENETRATION * model.section.thickness:
        return []
    energy = model.energies(q_full, np.zeros_like(q_full), 0.0)["contact"]
    k = int(np.argmax(depth))
    return [f"the belt starts {1e3 * depth[k]:.3g} mm inside a pulley (at x = {x[k]:.4g} m; "
            f"contact energy {energy:.3g} J at t = 0): the penalty contact pushes it out "
            "violently; start from a configuration around the pulleys (path kind = "
            "\"pulleys\") or from [analysis] initial = \"static\""]


def span_critical_speeds(model, q_full):
    """(start, end, N, c) of every span in tension (the whole belt when it has no regions):
    N its mean axial force [N] and c = sqrt(N / ((1 + eps) rhoA)) its critical speed [m/s],
    eps = N / EA."""
    spans = [(r.start, r.end) for r in model.regions if r.kind == "span"]
    mesh = model.mesh
    spans = spans or [(mesh.x[0], mesh.x[0] + mesh.length)]
    out = []
    for start, end in spans:
        tension = mean_axial_force(model, q_full, start, end)
        if tension > 0.0:
            out.append((start, end, tension, np.sqrt(
                tension / ((1.0 + tension / model.section.EA) * model.section.rhoA))))
    return out


def near_critical_speed(model, q_full, v0):
    """Spans whose transport speed is near or above their critical speed
    (``span_critical_speeds``)."""
    if v0 == 0.0:
        return []
    out = []
    for start, end, tension, critical in span_critical_speeds(model, q_full):
        if abs(v0) / critical >= NEAR_CRITICAL - 1e-9:          # 0.95 c itself is near
            out.append(f"the transport speed {abs(v0):.4g} m/s is {abs(v0) / critical:.3g} of "
                       f"the critical speed {critical:.4g} m/s (sqrt(N / ((1 + eps) rhoA))) of the span "
                       f"x = {start:.4g}-{end:.4g} m (N = {tension:.4g} N): the span's "
                       "transverse stiffness vanishes there")
    return out


def coarse_contact(model, q_full, v_full, t):
    contact, pulleys = model.term_of(RollContact), model.term_of(Pulleys)
    if contact is None:
        return []
    report = contact.points_per_pulley(model, q_full, v_full, t)
    when = "in the solved state" if t is None else f"at t = {t:.4g} s"
    return [f"pulley {pulleys.pulleys[k].name} touches the belt at only {count} contact points "
            f"{when}: the mesh is too coarse there to resolve the contact pressure"
            for k, count in enumerate(report) if 0 < count < MIN_CONTACT_POINTS]


def unresolved_contact_vibration(model, dt):
    contact = model.term_of(RollContact)
    if contact is None or contact.law.damps_normal is not False:
        return []
    omega = np.sqrt(contact.c_c * model.section.width / model.section.rhoA)
    if omega * dt <= 1.0:
        return []
    return [f"the penalty contact's normal vibration (omega_n = sqrt(c_c W / rhoA) = "
            f"{omega:.4g} rad/s) is not resolved by dt = {dt:.3g} s (omega_n dt = "
            f"{omega * dt:.3g}) and the tangential friction law does not damp it: take dt "
            f"below {1.0 / omega:.2g} s, or friction = \"vector\""]


def off_pulleys(model, q_full):
    """The message for a solved steady state q_full in which the belt touches none of the
    pulleys that its path wraps (``model.regions``), or "": with how far it lies from its path
    at most and the spans' mean axial force."""
    contact, drive = model.term_of(RollContact), model.term_of(Pulleys)
    if contact is None or drive is None:
        return ""
    wrapped = sorted({r.pulley for r in model.regions if r.kind == "wrap"})
    touching = contact.points_per_pulley(model, q_full, np.zeros_like(q_full), None)
    left = [drive.pulleys[k].name for k in wrapped if touching[k] == 0]
    if not left:
        return ""
    positions = model.mesh.nodal_dofs[:2]
    distance = np.max(np.hypot(*(q_full[positions] - model.reference[positions])))
    spans = [r for r in model.regions if r.kind == "span"]
    tension = np.mean([mean_axial_force(model, q_full, r.start, r.end) for r in spans])
    return (f"the belt has left pulley{'s' if len(left) > 1 else ''} {', '.join(left)} "
            f"(no point in contact; up to {distance:.3g} m from its path, mean span force "
            f"{tension:.3g} N): a solution of the equations, not the drive")


def at_start(model, q_full, dt=None):
    """Warnings about a run's initial state q_full (and its time step dt [s], if dynamic)."""
    return initial_penetration(model, q_full) + (
        unresolved_contact_vibration(model, dt) if dt is not None else [])


def at_state(model, q_full, v_full=None, t=None, v0=0.0, rolling=True):
    """Warnings about a solved state at time t (None: steady, whose penetration is judged
    here; a dynamic run's is its history's, ``PenetrationWatch``) and transport speed v0
    [m/s]; with ``rolling`` (a stationary or dynamic state, not a static one, whose pulleys
    do not turn) those about its friction too: the regularised creep (of a dynamic state only
    once the prescribed inputs are constant: during a spin-up the stick zone creeps for the
    acceleration, not for the regularisation), and of a steady state the normal friction (a
    dynamic state's rings with the contact's vibration from step to step)."""
    v_full = np.zeros_like(q_full) if v_full is None else v_full
    steady = deep_penetration(model, *deepest_penetration(model, q_full, v_full, t, v0)) \
        if t is None else []
    friction = []
    if rolling and (t is None or t >= max(model.breakpoints(), default=0.0)):
        friction += regularised_creep(model, q_full, v_full, t, v0)
    if rolling and t is None:
        friction += normal_friction(model, q_full, v_full, t, v0)
    return (near_critical_speed(model, q_full, v0) + coarse_contact(model, q_full, v_full, t)
            + steady + friction)


def deepest_penetration(model, q_full, v_full=None, t=None, v0=0.0):
    """(depth [m], pulley name) of the deepest contact point of the state; (0, None) without
    contact."""
    contact, pulleys = model.term_of(RollContact), model.term_of(Pulleys)
    if contact is None:
        return 0.0, None
    v_full = np.zeros_like(q_full) if v_full is None else v_full
    depth = contact.report(model, q_full, v_full, t, v0)["penetration"]
    k = int(np.argmax(depth))
    return (float(depth[k]), pulleys.pulleys[k].name) if depth[k] > 0.0 else (0.0, None)


def penetration_summary(model, q_full, v_full=None, v0=0.0):
    """summary.json's max_penetration [m] and max_penetration_at {pulley} of a steady state;
    {} without contact."""
    if model.term_of(RollContact) is None:
        return {}
    depth, pulley = deepest_penetration(model, q_full, v_full, None, v0)
    return {"max_penetration": depth, "max_penetration_at": {"pulley": pulley}}


def deep_penetration(model, depth, pulley, t=None):
    """The warning for a penetration ``depth`` [m] into ``pulley`` (at time t, None: the
    solved state) deeper than ``DEEP_PENETRATION`` of the belt's thickness."""
    thickness = model.section.thickness
    if depth <= DEEP_PENETRATION * thickness:
        return []
    when = "in the solved state" if t is None else f"at t = {t:.4g} s"
    where = f"pulley {pulley}" if pulley is not None else "a pulley"
    return [f"the belt penetrates {where} by {1e3 * depth:.3g} mm {when}, "
            f"{depth / thickness:.0%} of its thickness (more than {DEEP_PENETRATION:.0%}): the "
            "contact penalty c_c is too soft for the load, or the belt is kinked into the "
            "pulley (history.csv max_penetration)"]


class PenetrationWatch:
    """The deepest penetration over a dynamic run's history rows (their max_penetration),
    where and when: the pulley is named once, at the end, from the deepest row's state."""

    def __init__(self, model):
        self.model = model
        self.depth, self.t, self.state = 0.0, None, None

    def __call__(self, step, row):
        depth = row.get("max_penetration", 0.0)
        if depth > self.depth:
            self.depth, self.t = depth, step.t
            self.state = (self.model.expand(step.q), self.model.expand_rate(step.v))

    def resume(self, depth, t):
        """The deepest row of a resumed run's earlier part (its state is gone: the pulley
        is not named if it stays the deepest)."""
        self.depth, self.t, self.state = depth, t, None

    def pulley(self):
        if self.state is None:
            return None
        return deepest_penetration(self.model, *self.state, self.t, self.model.speed(self.t)[0])[1]

    def summary(self):
        """summary.json's max_penetration [m] and, if the belt touched, max_penetration_at."""
        out = {"max_penetration": self.depth}
        if self.t is not None:
            out["max_penetration_at"] = {"pulley": self.pulley(), "t": self.t}
        return out

    def warnings(self):
        return deep_penetration(self.model, self.depth, self.pulley(), self.t)


def _window_power(history, window, span, works):
    """The mean power [W] of agents over the window of the rows, from their works' change
    (what the scheme applied: exact where a sampled power aliases), into the belt > 0."""
    return sum(history[name][window][-1] - history[name][window][0] for name in works) / span


def _mean_tension(model, q_full):
    mesh = model.mesh
    return max(mean_axial_force(model, q_full, mesh.x[0], mesh.x[0] + mesh.length, 101), 0.0)


def regularised_creep(model, q_full, v_full, t, v0):
    """Pulleys whose sticking points creep by the regularisation more than by the belt's
    stretch (see the module docstring)."""
    contact, drive = model.term_of(RollContact), model.term_of(Pulleys)
    if contact is None or drive is None:
        return []
    state = drive.state(q_full, v_full, t)
    torque = contact.report(model, q_full, v_full, t, v0)["torque"]
    slip = contact.friction_report(model, q_full, v_full, t, v0)["stick_slip"]
    tension = _mean_tension(model, q_full)
    out = []
    for k, pulley in enumerate(drive.pulleys):
        difference = abs(torque[k]) / (pulley.radius + 0.5 * model.section.thickness)
        if difference <= TRANSMITTING * tension or slip[k] == 0.0:
            continue
        elastic = abs(state.omega[k]) * pulley.radius * difference / model.section.EA
        if elastic == 0.0:                  # a pulley at rest: no creep to compare with
            continue
        ratio = slip[k] / elastic
        if ratio > REGULARISED_CREEP:
            out.append(f"on pulley {pulley.name} the regularised stick law creeps at "
                       f"{slip[k]:.3g} m/s (traction / c_cT), {ratio:.3g} times the elastic "
                       f"creep v dN / EA = {elastic:.3g} m/s: the pulley speeds are set by "
                       f"c_cT = {contact.c_cT:.3g} N s/m^3, not by the belt: raise c_cT above "
                       f"{contact.c_cT * ratio / REGULARISED_CREEP:.2g} (the creep falls like "
                       "1 / c_cT)")
    return out


def normal_friction(model, q_full, v_full, t, v0):
    """Pulleys where the friction law's normal part holds more than ``NORMAL_FRICTION`` of
    the normal force (see the module docstring); not judged for a law known to have none."""
    contact, drive = model.term_of(RollContact), model.term_of(Pulleys)
    if contact is None or contact.law.damps_normal is False:
        return []
    report = contact.friction_report(model, q_full, v_full, t, v0)
    share = np.divide(report["normal_friction"], report["normal"],
                      out=np.zeros(len(report["normal"])), where=report["normal"] > 0.0)
    return [f"on pulley {drive.pulleys[k].name} the normal part of the friction of "
            f"{contact.law.where} (it takes the rate of penetration as slip, as eq 49 as "
            f"written does) is {share[k]:+.1%} of the normal force: the contact pressure is "
            f"off by about as much; friction = \"tangential\" takes the slip along the roll "
            f"only" for k in np.flatnonzero(np.abs(share) > NORMAL_FRICTION)]


def steady_window(model, history, q_full):
    """Warnings from a dynamic run's history rows (a ``HistoryObserver``) after the last change
    of a prescribed input (driver speeds, shifts, loads, the release of K0; none if the run
    ends before it): friction power with no load to transmit, and a free pulley faster than
    kinematics allows."""
    drive = model.term_of(Pulleys)
    if drive is None or model.term_of(RollContact) is None or len(history) < 2:
        return []
    t = history["t"]
    start = max(model.breakpoints(), default=t[0])      # the inputs are constant after it
    window = t >= start
    if window.sum() < 2 or t[-1] - start <= 0.0:
        return []
    span = t[-1] - start
    drivers = [(p.radius * abs(history[f"{p.name}.omega"][window].mean()), p)
               for p in drive.pulleys if p.driven]
    if not drivers:
        return []
    speed, driver = max(drivers, key=lambda d: d[0])
    out = []
    tension = _mean_tension(model, q_full)
    kinetic = sum(0.5 * p.inertia * history[f"{p.name}.omega"][window][[0, -1]]**2
                  for p in drive.pulleys if not p.driven)
    taken = -_window_power(history, window, span, ("load_work", "damping_work")) + (
        (kinetic[1] - kinetic[0]) / span if np.ndim(kinetic) else 0.0)
    friction = -_window_power(history, window, span, ("friction_work",))
    if friction > max(taken, 0.0) + IDLE_FRICTION * tension * speed:
        out.append(f"from t = {start:.4g} s to {t[-1]:.4g} s the contact dissipates "
                   f"{friction:.3g} W of friction power on average while the free pulleys take "
                   f"{taken:.3g} W (loads, bearings, their kinetic energy): a spurious "
                   f"dissipative state (belt slipping on its pulleys with nothing to transmit), "
                   f"not a drive")
    spread = np.ptp(model.fields(q_full, model.mesh.sample(4))["axial_force"]) / model.section.EA
    for p in drive.pulleys:
        if p.driven:
            continue
        omega = abs(history[f"{p.name}.omega"][window].mean())
        allowed = speed / p.radius * (1.0 + spread + OVERSPEED)
        if omega > allowed:
            out.append(f"from t = {start:.4g} s to {t[-1]:.4g} s the free pulley {p.name} "
                       f"turns at {omega:.4g} rad/s on average, faster than the belt can turn "
                       f"it ({speed / p.radius:.4g} rad/s from {driver.name}'s rim speed, "
                       f"{1.0 + spread + OVERSPEED:.4g} times that with the belt's strain "
                       f"spread): the belt slips on it, a spurious state")
    return out
