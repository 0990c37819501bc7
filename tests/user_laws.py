"""Friction laws written as a user writes them (``[contact] law``), for the tests.

``vector`` is eq 49 as written, re-implemented in numpy from the paper: it must reproduce the
built-in "vector" law (contact_kernels.vector_law) wherever the built-in does not hold a slip
direction.  Its derivatives come by complex step (no law_tangent).
"""
import numpy as np

STICK, SLIP = 0, 1


def vector(relative, normal_force, area, mu, c_cT, branch=None, direction=None, **inputs):
    """Eq 49: F_T = c_cT A_c w while c_cT A_c |w| <= mu |F_N| (stick), mu |F_N| w / |w|
    otherwise (slip), w = v_roll - v_c; branches 0 stick, 1 slip; on frozen branches a slip
    along its held direction."""
    speed = np.linalg.norm(relative, axis=1)
    creep = c_cT * area
    bound = mu * normal_force
    slips = creep * speed > bound if branch is None else branch == SLIP
    along = relative / np.maximum(speed, 1e-300)[:, None] if direction is None else direction
    force = np.where(slips[:, None], bound[:, None] * along, creep[:, None] * relative)
    return force, np.where(slips, SLIP, STICK)


def vector_smooth(relative, normal_force, area, mu, c_cT, **inputs):
    """Eq 49 without declared branches (the solver sees a smooth law)."""
    return vector(relative, normal_force, area, mu, c_cT)[0]


def vector_free_direction(relative, normal_force, area, mu, c_cT, branch=None, **inputs):
    """Eq 49 with branches but no held direction (a slip follows w / |w| within a pass)."""
    return vector(relative, normal_force, area, mu, c_cT, branch)


def vector_tangent(relative, normal_force, area, mu, c_cT, branch=None, direction=None,
                   **inputs):
    """The derivatives of ``vector`` by hand: (dF_T/d relative, dF_T/d |F_N|)."""
    speed = np.linalg.norm(relative, axis=1)
    creep = c_cT * area
    slips = creep * speed > mu * normal_force if branch is None else branch == SLIP
    e = relative / np.maximum(speed, 1e-300)[:, None] if direction is None else direction
    eye = np.eye(2)[None]
    slip = (0.0 if direction is not None else
            (mu * normal_force / np.maximum(speed, 1e-300))[:, None, None] * (
                eye - e[:, :, None] * e[:, None, :]))
    d_relative = np.where(slips[:, None, None], slip, creep[:, None, None] * eye)
    d_normal = np.where(slips[:, None], mu * e, 0.0)
    return d_relative, d_normal


def vector_wrong_tangent(relative, normal_force, area, mu, c_cT, branch=None, direction=None,
                         **inputs):
    """``vector_tangent`` with the sign of dF_T/d|F_N| wrong."""
    d_relative, d_normal = vector_tangent(relative, normal_force, area, mu, c_cT, branch,
                                          direction)
    return d_relative, -d_normal


def tangential(relative, tangent, normal_force, area, mu, c_cT, **inputs):
    """Eq 49 along the roll's tangent (the built-in "tangential" law), branches not declared:
    it reads ``tangent``, whose derivative the contact's tangent then needs.  A pair that the
    solver holds in contact past g = 0 has a negative normal force: no friction there."""
    rate = np.sum(relative * tangent, axis=1)
    creep = c_cT * area * rate
    bound = mu * np.maximum(normal_force, 0.0)
    return np.clip(creep, -bound, bound)[:, None] * tangent


def failing(relative, **inputs):
    raise ZeroDivisionError("the law divided by zero")


def not_finite(relative, **inputs):
    return np.full(relative.shape, np.nan)


def wrong_shape(relative, **inputs):
    return relative[:, 0]


def real_only(relative, normal_force, mu, **inputs):
    """Leaves complex arithmetic: float() of each point's numbers."""
    return np.array([[float(np.real(n)) * mu * float(np.real(w[0])), 0.0]
                     for n, w in zip(normal_force, relative)])
