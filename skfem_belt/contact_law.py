"""The roll contact law of paper section 5 (eqs 40-49) in numpy, to be read against the paper.

Vectorised over (contact point, pulley) pairs: vectors are arrays (n, 2), scalars (n,).  The
model runs the compiled law of ``contact_kernels.py`` (with its consistent tangent); this is
the reference that ``tests/test_contact_law.py`` holds it equal to.  The law, for a contact
point on the belt's surface and a pulley of centre m, radius R, angular velocity omega:

    p_c = r + y n,  y = +-H/2 on the side facing m                       (eq 40)
    g = |p_c - m| - R,  n_roll = (p_c - m) / |p_c - m|,  t_roll = n_roll^perp   (eqs 41-42)
    F_N = -c_c g A_c n_roll  if g < 0  (A_c = W L / 2: half an element)  (eqs 43-44)
    v_roll = m_t + R omega t_roll,  v_c = p_c_t + v0 p_c'                (eqs 47-48)
    F_T = c_cT A_c w            while c_cT A_c |w| <= mu |F_N|  (stick)
          mu |F_N| w / |w|      otherwise                       (slip)   (eqs 45, 49)

with w the relative velocity v_roll - v_c (``friction="vector"``, eq 49 as written) or its
part along the roll's surface, ((v_roll - v_c) . t_roll) t_roll (``"tangential"``).  The belt
feels F = F_N + F_T at p_c, the pulley -F there: the torque on it is -(p_c - m) x F.  The
paper's centres are fixed; a shifting centre's velocity m_t enters v_roll.
"""
from dataclasses import dataclass

import numpy as np

from .contact_kernels import OFF, SLIP_BACKWARD, SLIP_FORWARD, STICK


def perp(a):
    """a rotated by +90 degrees."""
    return np.stack((-a[..., 1], a[..., 0]), axis=-1)


def dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def surface_point(r, r_x, r_xx, r_t, r_xt, m, half_thickness, v0):
    """The contact point p_c on the belt surface that faces the pulley centre m (eq 40) and
    its velocity v_c = p_c_t + v0 p_c' (eq 48, the transport speed v0 of the ALE element).

    r, r_x, r_xx: the centreline and its x-derivatives at the point; r_t, r_xt: the rates of
    r and r_x.  The normal n = r_x^perp / |r_x| (eq 4) turns with the slope: a change z of
    r_x changes n by (z - t (t . z))^perp / |r_x|."""
    stretch = np.linalg.norm(r_x, axis=-1)[:, None]
    t = r_x / stretch
    n = perp(t)
    # the paper's strip lies below its roll (y = +H/2); here the side is whichever faces m
    y = np.where(dot(n, m - r) >= 0.0, half_thickness, -half_thickness)[:, None]

    def change_of_n(change_of_slope):
        return perp(change_of_slope - t * dot(t, change_of_slope)[:, None]) / stretch

    p_c = r + y * n
    p_c_t = r_t + y * change_of_n(r_xt)
    p_c_x = r_x + y * change_of_n(r_xx)
    return p_c, p_c_t + v0 * p_c_x


@dataclass
class ContactPairs:
    """The law at a set of (contact point, pulley) pairs."""

    gap: np.ndarray              # g (eq 41)
    branch: np.ndarray           # the law's branch at this state: OFF where g >= 0, else
                                 # STICK or SLIP_FORWARD / SLIP_BACKWARD (sign of the slip rate,
                                 # tangential law; the vector law's slip is SLIP_FORWARD)
    force: np.ndarray            # F = F_N + F_T on the belt, on the branch evaluated
    friction: np.ndarray         # F_T . t_roll
    slip_rate: np.ndarray        # (v_roll - v_c) . t_roll
    slip_speed: np.ndarray       # |w|, which the law compares with its bound
    slip_direction: np.ndarray   # w / |w| (zero where w = 0)
    friction_power: np.ndarray   # F_T . (v_roll - v_c)
    torque: np.ndarray           # of the belt on the pulley, -(p_c - m) x F


def contact_law(p_c, v_c, m, m_t, radius, omega, area, c_c, c_cT, mu, friction,
                branch=None, held=None):
    """Eqs 41-49 at the pairs (p_c, v_c of the point; m, m_t, radius, omega of the pulley;
    area A_c of the point), with ``friction`` "vector" or "tangential" (the reading of eq 49).

    ``branch``: per pair the branch to evaluate on (OFF, STICK, SLIP_FORWARD, SLIP_BACKWARD),
    or -1 for the law's own; None: the law's own everywhere.  A pair frozen on a branch past
    its switch keeps that branch's formula (past g = 0 the normal force turns into a pull).
    ``held``: per pair the unit direction of a frozen slip of the vector law (mu |F_N| w / |w|
    is singular at w = 0, so a solver holds the direction within a pass)."""
    d = p_c - m
    rho = np.linalg.norm(d, axis=-1)
    gap = rho - radius                                             # eq 41
    n_roll = d / rho[:, None]                                      # eq 42
    t_roll = perp(n_roll)
    normal = c_c * area * (-gap)                                   # |F_N|, eqs 43-44
    v_roll = m_t + (radius * omega)[:, None] * t_roll              # eq 47
    relative = v_roll - v_c
    slip_rate = dot(relative, t_roll)
    vector = friction == "vector"
    w = relative if vector else slip_rate[:, None] * t_roll        # eq 49, read as `friction`
    speed = np.linalg.norm(w, axis=-1)
    direction = np.divide(w, speed[:, None], out=np.zeros_like(w), where=speed[:, None] > 0)

    bound = mu * normal                                            # eq 45
    slips = c_cT * area * speed > bound
    forward = vector | (slip_rate >= 0.0)
    by_law = np.where(gap >= 0.0, OFF,
                      np.where(slips, np.where(forward, SLIP_FORWARD, SLIP_BACKWARD), STICK))

    evaluated = by_law if branch is None else np.where(branch < 0, by_law, branch)
    on = evaluated != OFF
    slip = evaluated >= SLIP_FORWARD
    frozen = np.zeros(gap.shape, dtype=bool) if branch is None else branch >= 0
    # the direction of a slip: the law's own w / |w|, or on a frozen branch the held one
    # (vector law) or +-t_roll (tangential law, forwards / backwards)
    if vector:
        slip_along = direction if held is None else np.where((frozen & slip)[:, None], held,
                                                             direction)
    else:
        sign = np.where(evaluated == SLIP_BACKWARD, -1.0, 1.0)
        slip_along = sign[:, None] * t_roll
    F_N = normal[:, None] * n_roll                                 # eq 44
    F_T = np.where(slip[:, None], bound[:, None] * slip_along,     # eq 49: slip, stick
                   c_cT * area[:, None] * w)
    F_N, F_T = (np.where(on[:, None], f, 0.0) for f in (F_N, F_T))
    F = F_N + F_T
    return ContactPairs(gap=gap, branch=by_law, force=F, friction=dot(F_T, t_roll),
                        slip_rate=slip_rate, slip_speed=speed, slip_direction=direction,
                        friction_power=dot(F_T, relative),
                        torque=-(d[:, 0] * F[:, 1] - d[:, 1] * F[:, 0]))
