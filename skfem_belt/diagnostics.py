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
"""
import numpy as np

from .contact import RollContact
from .postprocess import mean_axial_force
from .pulleys import Pulleys

PENETRATION = 0.01            # of the belt thickness: a penetration a start should not have
NEAR_CRITICAL = 0.95          # of the critical speed
MIN_CONTACT_POINTS = 4        # per pulley in contact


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
    if contact is None or contact.vector_law:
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


def at_state(model, q_full, v_full=None, t=None, v0=0.0):
    """Warnings about a solved state at time t (None: steady) and transport speed v0 [m/s]."""
    v_full = np.zeros_like(q_full) if v_full is None else v_full
    return near_critical_speed(model, q_full, v0) + coarse_contact(model, q_full, v_full, t)
