"""What a state means: energies, fields along the belt, angular momentum and drift.

Functions of a model and full DOF vectors, for writers and analyses; each term reports its own
energies, fields and history columns (``terms.base.Term``), these add the belt's kinematics.
"""
import numpy as np

from .kernels import material_velocity
from .recovery import section_forces
from .terms.elastic import Elastica


def energies(model, q_full, v_full, t=None):
    """{name: energy [J]} of every term that has one (kinetic, strain, gravity, contact, ...)."""
    out = {}
    for term in model.terms:
        out.update(term.energies(model, q_full, v_full, t))
    return out


def angular_momentum(model, q_full, v_full, t=None):
    """Angular momentum of the belt about the origin, int rhoA r x (r_t + v0 r') [kg m^2/s]."""
    v0, _ = model.speed(t)
    n = model.n_belt
    r = model.tables.values(q_full[:n])
    velocity = material_velocity(model.tables, v_full[:n], q_full[:n], v0)
    return model.section.rhoA * model.tables.integrate(r[0] * velocity[1] - r[1] * velocity[0])


def tangential_displacement(model, q_full):
    """Mean displacement of the nodes along their reference tangents [m]: how far the
    configuration has moved along the belt (the material's travel for the standard element,
    the configuration's drift through the mesh for the transport element)."""
    mesh = model.mesh
    r = q_full[mesh.nodal_dofs[:2]] - model.reference[mesh.nodal_dofs[:2]]
    t0 = model.reference[mesh.nodal_dofs[2:]]
    t0 = t0 / np.hypot(t0[0], t0[1])
    return float(np.mean(np.einsum("cn,cn->n", r, t0)))


def mean_axial_force(model, q_full, start, end, points=31):
    """Mean axial force [N] between reference arc lengths start and end (a span; past the
    end of a closed belt's loop it continues from x = 0), at ``points`` interior points."""
    x = np.linspace(start, end, points + 2)[1:-1]
    if model.mesh.closed:
        x = np.mod(x, model.mesh.length)
    return float(np.mean(fields(model, q_full, x)["axial_force"]))


def term_fields(model, q_full, x, t=None, v_full=None, v0=None):
    """Fields that terms define along the belt (contact_pressure [Pa] and slip_velocity [m/s]
    with roll contact)."""
    out = {}
    for term in model.terms:
        out.update(term.fields(model, q_full, x, t, v_full, v0))
    return out


def term_history(model, q_full, v_full, t):
    """History columns of the terms (pulley angles and torques, powers, ...): their state
    and what they apply, both at this state."""
    out = term_state(model, q_full, v_full, t)
    out.update(term_applied(model, q_full, v_full, t))
    return out


def term_state(model, q_full, v_full, t):
    """The terms' ``history`` columns (pulley angles, contact points, ...)."""
    out = {}
    for term in model.terms:
        out.update(term.history(model, q_full, v_full, t))
    return out


def term_applied(model, q_full, v_full, t):
    """The terms' ``applied`` columns (torques, forces, powers)."""
    out = {}
    for term in model.terms:
        out.update(term.applied(model, q_full, v_full, t))
    return out


def fields(model, q_full, x, v_full=None, t=None, v0=None):
    """Centreline quantities at reference arc lengths x (arrays of len(x)).

    rx, ry [m]; axial_force N [N] and bending_moment M [N m]: the section's stress
    resultants recovered from element equilibrium (``recovery``); axial_force_strain
    N = EA eps [N] and bending_moment_strain M = EI (K - K0) [N m]: of the strain at the
    point (the element's parasitic oscillation in N); curvature K (material curvature, eq 36) [1/m]; strain eps (eq 35); velocity: the
    material velocity r_t + v0 r' (eq 6), (2, len(x)) [m/s]; speed: its magnitude [m/s].
    """
    r, d1, d2 = model.mesh.evaluate(q_full[:model.n_belt], x)
    eps = np.hypot(d1[0], d1[1]) - 1.0
    K = (d1[0] * d2[1] - d1[1] * d2[0]) / (d1[0]**2 + d1[1]**2)
    elastica = model.term_of(Elastica)
    K0 = elastica.reference_curvature(x, t) if elastica is not None else 0.0
    out = {"x": np.asarray(x, dtype=float), "rx": r[0], "ry": r[1], "drx": d1[0], "dry": d1[1],
           "axial_force_strain": model.section.EA * eps,
           "bending_moment_strain": model.section.EI * (K - K0), "curvature": K, "strain": eps}
    if elastica is not None:
        recovered = section_forces(model, q_full, t, v_full, v0)
        out["axial_force"] = recovered.axial_force(x)
        out["bending_moment"] = recovered.bending_moment(x)
    else:                                # no elastic forces to recover from
        out["axial_force"] = out["axial_force_strain"]
        out["bending_moment"] = out["bending_moment_strain"]
    v0, _ = model.speed(t, v0)
    rt = model.mesh.evaluate(v_full[:model.n_belt], x, 0)[0] if v_full is not None else 0.0 * r
    out["velocity"] = rt + v0 * d1
    out["speed"] = np.hypot(*out["velocity"])
    return out
