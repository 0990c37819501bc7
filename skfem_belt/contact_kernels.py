"""Compiled roll contact (numba): the law of eqs 40-49 and its consistent tangent, pair by pair.

``roll_contact`` runs over (contact point, pulley) pairs and calls three pieces:

- kinematics of the contact point against the pulley, ``surface_point``: p_c = r + y n on
  the side facing the centre m (eq 40), d = p_c - m, the gap (eq 41) and v_c (eq 48);
  ``surface_point_derivatives``: dp_c/dq and dv_c/dq (dv_c/dq_t is dp_c/dq);
- the friction law, one function per reading of eq 49: ``vector_law`` (friction from the whole
  relative velocity v_roll - v_c, as eq 49 is written) and ``tangential_law`` (from its part
  along t_roll), and ``given_law``, a friction force and its derivatives computed outside
  (a user's law, ``friction_laws.UserLaw``, from the inputs ``law_inputs`` computes).  Each
  returns the contact force F = F_N + F_T (eqs 42-44, 49) on the branch it is given and, if
  asked, fills its derivatives with respect to d, v_c and omega;
- the scatter: ``add_force`` puts -dp_c/dq^T F into the belt's residual and d x F into a
  free pulley's, ``add_tangent`` the chain rule of the derivatives into the K and C data.

``contact_law.py`` is the same law in numpy, written to be read against the paper, and
``tests/test_contact_law.py`` holds the two equal.  A point's shape table S = shapes[pt]
(3, 4) holds N, N', N'' at it; local element DOFs are ordered (function k, component c) ->
2 k + c.  The tangent works with 2 x 8 matrices on the element DOFs: B = dp_c/dq =
sum_a S_a (x) A_a (a 2 x 2 block A_a per shape-function derivative), V = dv_c/dq and the
derivatives of F made of them; K and C are products B^T (..) of two.  The helpers are inlined
into the loop (``inline="always"``): as calls they slowed it down (``add_tangent`` alone by
8 %).
"""
from collections import namedtuple

import numpy as np
from numba import njit

# branch of a (point, pulley) pair; the tangential law slips forwards or backwards along
# t_roll, the vector law's slip is SLIP_FORWARD (along v_roll - v_c, or a held direction)
OFF, STICK, SLIP_FORWARD, SLIP_BACKWARD = 0, 1, 2, 3

# per-pair output of ``roll_contact`` (zero for a pair out of contact but its gap):
# in contact (1.0 / 0.0), branch by the law, F on the belt (x, y), F_T . t_roll, tangential
# slip rate (v_roll - v_c) . t_roll, d x F, gap (eq 41), the slip speed the law compares with
# its bound (|v_roll - v_c| or |slip rate|), friction power F_T . (v_roll - v_c), and the unit
# direction of the slip velocity the law uses (x, y), and the power of the friction force in
# the transport of the material through the mesh, F_T . v0 p_c' (v_c less the mesh-point rate
# of p_c: what an energy balance in mesh-point velocities books to the transport)
COLUMNS = ("on", "branch", "force_x", "force_y", "friction", "slip_rate", "moment", "gap",
           "slip_speed", "friction_power", "slip_x", "slip_y", "convected_friction_power")
(ON, BRANCH, FORCE_X, FORCE_Y, FRICTION, SLIP_RATE, MOMENT, GAP, SLIP_SPEED, FRICTION_POWER,
 SLIP_X, SLIP_Y, CONVECTED_FRICTION_POWER) = range(len(COLUMNS))

# what roll_contact is given, grouped
Points = namedtuple("Points", "shapes dofs element area half_thickness")
"""Contact points: shape tables (points, 3, 4), element DOFs (points, 8), element, A_c, H/2."""
Rolls = namedtuple("Rolls", "center center_velocity omega radius dof slot")
"""Pulleys at this evaluation: m, m_t, omega, R, full DOF of the angle (-1: driven), and
the index of a free pulley's coupled block (-1: driven)."""
# the friction law a pair runs (``Law.kind``)
VECTOR_LAW, TANGENTIAL_LAW, GIVEN_LAW = 0, 1, 2
Law = namedtuple("Law", "c_c c_cT mu kind")
"""Contact stiffness, creep factor, friction coefficient; which friction law (``*_LAW``)."""

# per pair, what a friction law computed outside gives ``given_law``: F_T on the belt (x, y),
# dF_T/d(v_roll - v_c) (row-major 2 x 2), dF_T/d|F_N| (x, y; the pressure |F_N| / A_c varied
# with it), dF_T/dt_roll along t_roll^perp (x, y; the only way a unit t_roll turns), branch
GIVEN = ("force_x", "force_y", "relative_xx", "relative_xy", "relative_yx", "relative_yy",
         "normal_x", "normal_y", "tangent_x", "tangent_y", "branch")
# per pair, the inputs of a friction law computed outside (``law_inputs``): gap, v_roll - v_c
# (x, y), t_roll (x, y), |F_N| = -c_c A_c g
INPUTS = ("gap", "relative_x", "relative_y", "tangent_x", "tangent_y", "normal_force")
Target = namedtuple("Target", "assemble jacobian residual element_positions coupled_positions "
                              "dataK cK dataC cC")
"""Where forces go: residual (full), and with ``jacobian`` cK K into dataK, cC C into dataC
at pattern positions per element (8, 8) or per coupled (free pulley, element) block (9, 9)."""

SurfacePoint = namedtuple("SurfacePoint",
                          "y d rho gap v_c tangent stretch slope_rate convection")
"""Kinematics of a contact point against a pulley: offset y, d = p_c - m, |d|, gap, v_c,
unit tangent t, |r'|, the material rate of the slope r'_t + v0 r'' and v0 p_c', the part of
v_c that the transport adds to the mesh point's rate."""
ContactForce = namedtuple("ContactForce", "F friction slip_rate slip_speed power branch "
                                          "slip_direction")
"""The force on the belt and what the output reports of it (see COLUMNS)."""
Derivatives = namedtuple("Derivatives", "d v_c omega")
"""Work arrays a friction law fills: dF/dd (2, 2), dF/dv_c (2, 2) and dF/domega (2,)."""


@njit(cache=True, inline="always")
def surface_point(points, pt, q, v, center, radius, v0, Dn):
    """Kinematics of contact point pt against the pulley (centre, radius), a SurfacePoint.

    Fills Dn = dn/dr' = R (I - t t^T) / |r'| (R the rotation by +90 degrees, n = R t, eq 4).
    """
    shapes, dofs, half_thickness = points.shapes, points.dofs, points.half_thickness
    r0 = r1 = a0 = a1 = b0 = b1 = u0 = u1 = w0 = w1 = 0.0
    for k in range(4):
        i0, i1 = dofs[pt, 2 * k], dofs[pt, 2 * k + 1]
        r0 += shapes[pt, 0, k] * q[i0]
        r1 += shapes[pt, 0, k] * q[i1]
        a0 += shapes[pt, 1, k] * q[i0]
        a1 += shapes[pt, 1, k] * q[i1]
        b0 += shapes[pt, 2, k] * q[i0]
        b1 += shapes[pt, 2, k] * q[i1]
        u0 += shapes[pt, 0, k] * v[i0]
        u1 += shapes[pt, 0, k] * v[i1]
        w0 += shapes[pt, 1, k] * v[i0]
        w1 += shapes[pt, 1, k] * v[i1]
    stretch = np.sqrt(a0 * a0 + a1 * a1)
    t0, t1 = a0 / stretch, a1 / stretch
    n0, n1 = -t1, t0
    m0, m1 = center[0], center[1]
    # the contact surface is the one facing the pulley: p_c = r + y n, y = +-H/2 (eq 40)
    y = half_thickness if n0 * (m0 - r0) + n1 * (m1 - r1) >= 0.0 else -half_thickness
    d0 = r0 + y * n0 - m0
    d1 = r1 + y * n1 - m1
    rho = np.sqrt(d0 * d0 + d1 * d1)
    Dn[0, 0] = -(-t1 * t0) / stretch
    Dn[0, 1] = -(1.0 - t1 * t1) / stretch
    Dn[1, 0] = (1.0 - t0 * t0) / stretch
    Dn[1, 1] = (-t0 * t1) / stretch
    ar0 = w0 + v0 * b0
    ar1 = w1 + v0 * b1
    # v_c = p_c_t + v0 p_c' = r_t + v0 r' + y dn/dr' (r'_t + v0 r'')  (eq 48)
    vc0 = u0 + v0 * a0 + y * (Dn[0, 0] * ar0 + Dn[0, 1] * ar1)
    vc1 = u1 + v0 * a1 + y * (Dn[1, 0] * ar0 + Dn[1, 1] * ar1)
    cv0 = v0 * (a0 + y * (Dn[0, 0] * b0 + Dn[0, 1] * b1))
    cv1 = v0 * (a1 + y * (Dn[1, 0] * b0 + Dn[1, 1] * b1))
    return SurfacePoint(y, (d0, d1), rho, rho - radius, (vc0, vc1), (t0, t1), stretch,
                        (ar0, ar1), (cv0, cv1))


@njit(cache=True, inline="always")
def _G(t0, t1, stretch, z0, z1, out):
    """G(r', z) = [(t.z) Q + t (Qz)^T + (Qz) t^T] / |r'|^2 with Q = I - t t^T, into ``out``:
    minus the derivative of Q z / |r'| with respect to r', so d(dn/dr' z)/dr' = -R G."""
    tz = t0 * z0 + t1 * z1
    Qz0 = z0 - t0 * tz
    Qz1 = z1 - t1 * tz
    m = stretch * stretch
    out[0, 0] = (tz * (1.0 - t0 * t0) + 2.0 * t0 * Qz0) / m
    out[0, 1] = (tz * (-t0 * t1) + t0 * Qz1 + Qz0 * t1) / m
    out[1, 0] = (tz * (-t1 * t0) + t1 * Qz0 + Qz1 * t0) / m
    out[1, 1] = (tz * (1.0 - t1 * t1) + 2.0 * t1 * Qz1) / m


@njit(cache=True, inline="always")
def surface_point_derivatives(points, pt, point, Dn, v0, B, V, G):
    """B = dp_c/dq = sum_a S_a (x) A_a (a over N, N', N''), A = (I, y dn/dr', 0), and
    V = dv_c/dq = N' (x) Jv + N'' (x) v0 y dn/dr', both (2, 8).  dv_c/dq_t = dp_c/dq, v_c
    being linear in the velocities."""
    shapes, y = points.shapes, point.y
    t0, t1 = point.tangent
    _G(t0, t1, point.stretch, point.slope_rate[0], point.slope_rate[1], G)
    # v_c = r_t + v0 r' + y dn/dr' (r'_t + v0 r''): through r', v0 I + y d(dn/dr' z)/dr'
    Jv = ((v0 + y * G[1, 0], y * G[1, 1]), (-y * G[0, 0], v0 - y * G[0, 1]))
    yDn = ((y * Dn[0, 0], y * Dn[0, 1]), (y * Dn[1, 0], y * Dn[1, 1]))
    # the sums over a done once here, not in every entry of K and C
    for k in range(4):
        N, N1, N2 = shapes[pt, 0, k], shapes[pt, 1, k], shapes[pt, 2, k]
        for c in range(2):
            for r in range(2):
                B[r, 2 * k + c] = N1 * yDn[r][c] + (N if r == c else 0.0)
                V[r, 2 * k + c] = N1 * Jv[r][c] + N2 * v0 * yDn[r][c]


@njit(cache=True, inline="always")
def normal_force(point, k_n):
    """|F_N| = -c_c A_c g (eqs 43-44; on a frozen branch extended past g = 0, where it turns
    negative), k_n = c_c A_c, along n_roll = d / |d| (eq 42).  Returns |F_N|, n_roll."""
    return k_n * (-point.gap), (point.d[0] / point.rho, point.d[1] / point.rho)


@njit(cache=True, inline="always")
def _normal_force_derivative(point, k_n, n_roll, Fd):
    """Fd = dF_N/dd = -k_n [n_roll n_roll^T + (g / rho) (I - n_roll n_roll^T)]."""
    nr0, nr1 = n_roll
    pp00, pp01, pp11 = 1.0 - nr0 * nr0, -nr0 * nr1, 1.0 - nr1 * nr1
    g_rho = -point.gap / point.rho
    Fd[0, 0] = k_n * (-nr0 * nr0 + g_rho * pp00)
    Fd[0, 1] = k_n * (-nr0 * nr1 + g_rho * pp01)
    Fd[1, 0] = k_n * (-nr1 * nr0 + g_rho * pp01)
    Fd[1, 1] = k_n * (-nr1 * nr1 + g_rho * pp11)


@njit(cache=True, inline="always")
def _slip_velocities(point, n_roll, m_t, R_omega):
    """t_roll = n_roll^perp, m_t - v_c, the tangential slip rate (v_roll - v_c) . t_roll and
    v_roll - v_c, with v_roll = m_t + R omega t_roll (eq 47; the centre may move)."""
    tr0, tr1 = -n_roll[1], n_roll[0]
    rel0 = m_t[0] - point.v_c[0]
    rel1 = m_t[1] - point.v_c[1]
    rate = rel0 * tr0 + rel1 * tr1 + R_omega
    return (tr0, tr1), (rel0, rel1), rate, (rel0 + R_omega * tr0, rel1 + R_omega * tr1)


@njit(cache=True, inline="always")
def _roll_tangent_derivative(n_roll, rho):
    """dt_roll/dd = R (I - n_roll n_roll^T) / rho, as (row 0, row 1)."""
    nr0, nr1 = n_roll
    pp00, pp01, pp11 = 1.0 - nr0 * nr0, -nr0 * nr1, 1.0 - nr1 * nr1
    return (-pp01 / rho, -pp11 / rho), (pp00 / rho, pp01 / rho)


@njit(cache=True, inline="always")
def _unit(x, y, norm):
    return (x / norm, y / norm) if norm > 0.0 else (0.0, 0.0)


@njit(cache=True, inline="always")
def vector_law(point, m_t, omega, R, area, law, frozen, held, derivatives, dF):
    """F = F_N + F_T with F_T from the whole relative velocity dv = v_roll - v_c (eq 49 as
    written): c_cT A_c dv (stick) or mu |F_N| dv / |dv| (slip).

    ``frozen``: the branch (STICK, or a slip along the held unit vector ``held``: mu |F_N| dv /
    |dv| is singular at dv = 0, which Newton's iterates may cross), or -1 for the law's own.
    Returns the ContactForce; with ``derivatives`` fills dF (see Derivatives)."""
    k_n = law.c_c * area
    fN, n_roll = normal_force(point, k_n)
    t_roll, _, rate, dv = _slip_velocities(point, n_roll, m_t, R * omega)
    nr0, nr1 = n_roll
    tr0, tr1 = t_roll
    dv0, dv1 = dv
    speed = np.sqrt(dv0 * dv0 + dv1 * dv1)
    by_law = SLIP_FORWARD if law.c_cT * area * speed > law.mu * fN else STICK
    slip = by_law == SLIP_FORWARD if frozen < 0 else frozen >= SLIP_FORWARD
    held_slip = slip and frozen >= 0
    if held_slip:
        e0, e1 = held
        FT0, FT1 = law.mu * fN * e0, law.mu * fN * e1
        power = FT0 * dv0 + FT1 * dv1
    else:
        # F_T = s dv with s = c_cT A_c (stick) or mu |F_N| / |dv| (slip)
        scale = law.mu * fN / max(speed, 1e-300) if slip else law.c_cT * area
        FT0, FT1 = scale * dv0, scale * dv1
        power = scale * speed * speed
    force = ContactForce((fN * nr0 + FT0, fN * nr1 + FT1), FT0 * tr0 + FT1 * tr1, rate, speed,
                         power, by_law, _unit(dv0, dv1, speed))
    if not derivatives:
        return force
    Fd, Fv, Fw = dF.d, dF.v_c, dF.omega
    _normal_force_derivative(point, k_n, n_roll, Fd)
    if slip:                                  # mu |F_N| e varies with |F_N|: -mu k_n e n_roll^T
        sn = law.mu * law.c_c * area
        e0, e1 = (held[0], held[1]) if held_slip else (dv0 / speed, dv1 / speed)
        Fd[0, 0] -= sn * e0 * nr0
        Fd[0, 1] -= sn * e0 * nr1
        Fd[1, 0] -= sn * e1 * nr0
        Fd[1, 1] -= sn * e1 * nr1
    if held_slip:                             # and nothing else with a held direction
        Fv[:, :] = 0.0
        Fw[0] = Fw[1] = 0.0
        return force
    # dF_T/d(dv) = E: c_cT A_c I (stick) or mu |F_N| (I - e e^T) / |dv| (slip);
    # d(dv)/dd = R omega dt_roll/dd, d(dv)/dv_c = -I, d(dv)/domega = R t_roll
    if slip:
        h = law.mu * fN / speed
        E00, E01, E11 = h * (1.0 - e0 * e0), -h * e0 * e1, h * (1.0 - e1 * e1)
    else:
        E00, E01, E11 = law.c_cT * area, 0.0, law.c_cT * area
    (dt00, dt01), (dt10, dt11) = _roll_tangent_derivative(n_roll, point.rho)
    Rw = R * omega
    Fd[0, 0] += Rw * (E00 * dt00 + E01 * dt10)
    Fd[0, 1] += Rw * (E00 * dt01 + E01 * dt11)
    Fd[1, 0] += Rw * (E01 * dt00 + E11 * dt10)
    Fd[1, 1] += Rw * (E01 * dt01 + E11 * dt11)
    Fv[0, 0], Fv[0, 1], Fv[1, 0], Fv[1, 1] = -E00, -E01, -E01, -E11
    Fw[0], Fw[1] = R * (E00 * tr0 + E01 * tr1), R * (E01 * tr0 + E11 * tr1)
    return force


@njit(cache=True, inline="always")
def tangential_law(point, m_t, omega, R, area, law, frozen, held, derivatives, dF):
    """F = F_N + f_T t_roll with f_T from the tangential slip rate s = (v_roll - v_c) . t_roll:
    c_cT A_c s (stick) or +-mu |F_N| (slip forwards / backwards): eq 49 along t_roll.

    ``frozen``: the branch (STICK, SLIP_FORWARD, SLIP_BACKWARD) or -1 for the law's own;
    ``held`` is not used (the slip direction is +-t_roll).  Returns the ContactForce; with
    ``derivatives`` fills dF (see Derivatives)."""
    k_n = law.c_c * area
    fN, n_roll = normal_force(point, k_n)
    t_roll, rel, rate, _ = _slip_velocities(point, n_roll, m_t, R * omega)
    nr0, nr1 = n_roll
    tr0, tr1 = t_roll
    speed = abs(rate)
    if law.c_cT * area * speed > law.mu * fN:
        by_law = SLIP_FORWARD if rate >= 0.0 else SLIP_BACKWARD
    else:
        by_law = STICK
    branch = by_law if frozen < 0 else frozen
    slip = branch >= SLIP_FORWARD
    sign = -1.0 if branch == SLIP_BACKWARD else 1.0
    creep = 0.0 if slip else law.c_cT * area
    fT = law.mu * fN * sign if slip else creep * rate
    force = ContactForce((fN * nr0 + fT * tr0, fN * nr1 + fT * tr1), fT, rate, speed,
                         fT * rate, by_law, _unit(rate * tr0, rate * tr1, speed))
    if not derivatives:
        return force
    Fd, Fv, Fw = dF.d, dF.v_c, dF.omega
    _normal_force_derivative(point, k_n, n_roll, Fd)
    # df_T/dd: through t_roll in s (stick), through |F_N| (slip); F_T adds f_T dt_roll/dd
    rel0, rel1 = rel
    (dt00, dt01), (dt10, dt11) = _roll_tangent_derivative(n_roll, point.rho)
    slip_n = law.mu * sign * law.c_c * area if slip else 0.0
    dfd0 = creep * (dt00 * rel0 + dt10 * rel1) - slip_n * nr0
    dfd1 = creep * (dt01 * rel0 + dt11 * rel1) - slip_n * nr1
    Fd[0, 0] += tr0 * dfd0 + fT * dt00
    Fd[0, 1] += tr0 * dfd1 + fT * dt01
    Fd[1, 0] += tr1 * dfd0 + fT * dt10
    Fd[1, 1] += tr1 * dfd1 + fT * dt11
    Fv[0, 0], Fv[0, 1] = -creep * tr0 * tr0, -creep * tr0 * tr1
    Fv[1, 0], Fv[1, 1] = -creep * tr1 * tr0, -creep * tr1 * tr1
    Fw[0], Fw[1] = creep * R * tr0, creep * R * tr1
    return force


@njit(cache=True, inline="always")
def given_law(point, m_t, omega, R, area, law, given, derivatives, dF):
    """F = F_N + F_T with F_T and its derivatives by the law's inputs given (a row as GIVEN):
    the chain rule through v_roll - v_c = m_t + R omega t_roll - v_c, |F_N| = -c_c A_c g and
    t_roll, each a function of d = p_c - m (and v_c, omega).  Returns the ContactForce; with
    ``derivatives`` fills dF (see Derivatives)."""
    k_n = law.c_c * area
    fN, n_roll = normal_force(point, k_n)
    t_roll, _, rate, dv = _slip_velocities(point, n_roll, m_t, R * omega)
    nr0, nr1 = n_roll
    tr0, tr1 = t_roll
    dv0, dv1 = dv
    FT0, FT1 = given[0], given[1]
    speed = np.sqrt(dv0 * dv0 + dv1 * dv1)
    force = ContactForce((fN * nr0 + FT0, fN * nr1 + FT1), FT0 * tr0 + FT1 * tr1, rate, speed,
                         FT0 * dv0 + FT1 * dv1, int(given[10]), _unit(dv0, dv1, speed))
    if not derivatives:
        return force
    Fd, Fv, Fw = dF.d, dF.v_c, dF.omega
    _normal_force_derivative(point, k_n, n_roll, Fd)
    E00, E01, E10, E11 = given[2], given[3], given[4], given[5]
    N0, N1 = given[6], given[7]
    T0, T1 = given[8] / point.rho, given[9] / point.rho
    (dt00, dt01), (dt10, dt11) = _roll_tangent_derivative(n_roll, point.rho)
    Rw = R * omega
    # d|F_N|/dd = -k_n n_roll^T; dt_roll = t_roll^perp (t_roll . dd) / rho
    Fd[0, 0] += Rw * (E00 * dt00 + E01 * dt10) - k_n * N0 * nr0 + T0 * tr0
    Fd[0, 1] += Rw * (E00 * dt01 + E01 * dt11) - k_n * N0 * nr1 + T0 * tr1
    Fd[1, 0] += Rw * (E10 * dt00 + E11 * dt10) - k_n * N1 * nr0 + T1 * tr0
    Fd[1, 1] += Rw * (E10 * dt01 + E11 * dt11) - k_n * N1 * nr1 + T1 * tr1
    Fv[0, 0], Fv[0, 1], Fv[1, 0], Fv[1, 1] = -E00, -E01, -E10, -E11
    Fw[0], Fw[1] = R * (E00 * tr0 + E01 * tr1), R * (E10 * tr0 + E11 * tr1)
    return force


@njit(cache=True, inline="always")
def add_force(points, pt, y, Dn, F, moment, pulley_dof, residual):
    """The generalised force of F at p_c on the belt, -dp_c/dq^T F (sign: R = ... - f_ext),
    and the moment d x F on a free pulley's angle (-F acts on the pulley at p_c)."""
    shapes, dofs = points.shapes, points.dofs
    F0, F1 = F
    yDF0 = y * (Dn[0, 0] * F0 + Dn[1, 0] * F1)
    yDF1 = y * (Dn[0, 1] * F0 + Dn[1, 1] * F1)
    for k in range(4):
        residual[dofs[pt, 2 * k]] -= shapes[pt, 0, k] * F0 + shapes[pt, 1, k] * yDF0
        residual[dofs[pt, 2 * k + 1]] -= shapes[pt, 0, k] * F1 + shapes[pt, 1, k] * yDF1
    if pulley_dof >= 0:
        residual[pulley_dof] += moment


@njit(cache=True, inline="always")
def add_tangent(points, pt, point, F, dF, slot, target, w):
    """K = d(-dp_c/dq^T F)/dq and C = d(..)/dq_t of the pair, with the couplings of a free
    pulley (``slot`` >= 0: row d(d x F)/d(q, q_t), column d/d omega), into the data vectors.

    dF/dq = Fd B + Fv V, dF/dq_t = Fv B (chain rule through d = p_c - m and v_c, Fd = dF/dd,
    Fv = dF/dv_c), as (2, 8) matrices DF and DFt; K = -B^T DF - y N'^T G(r', F^perp) N' (the
    offset point's second derivative) and C = -B^T DFt.  ``w``: work arrays, B and V filled
    by ``surface_point_derivatives``."""
    B, V, DF, DFt, G = w.B, w.V, w.DF, w.DFt, w.G
    Fd, Fv = dF.d, dF.v_c
    shapes, element, y = points.shapes, points.element[pt], point.y
    F0, F1 = F
    # scalars in locals here and below: the compiler reloads array entries after every store
    (Fd00, Fd01), (Fd10, Fd11) = (Fd[0, 0], Fd[0, 1]), (Fd[1, 0], Fd[1, 1])
    (Fv00, Fv01), (Fv10, Fv11) = (Fv[0, 0], Fv[0, 1]), (Fv[1, 0], Fv[1, 1])
    for j in range(8):
        B0, B1, V0, V1 = B[0, j], B[1, j], V[0, j], V[1, j]
        DF[0, j] = Fd00 * B0 + Fd01 * B1 + Fv00 * V0 + Fv01 * V1
        DF[1, j] = Fd10 * B0 + Fd11 * B1 + Fv10 * V0 + Fv11 * V1
        DFt[0, j] = Fv00 * B0 + Fv01 * B1
        DFt[1, j] = Fv10 * B0 + Fv11 * B1
    t0, t1 = point.tangent
    _G(t0, t1, point.stretch, -F1, F0, G)
    positions = (target.element_positions[element] if slot < 0
                 else target.coupled_positions[slot, element])
    dataK, dataC, cK, cC = target.dataK, target.dataC, target.cK, target.cC
    # two products an entry (the shape sums are in B and DF), added straight into the data
    # vectors: no 9 x 9 blocks to fill and read back
    for i in range(8):
        Bi0, Bi1 = B[0, i], B[1, i]
        yN1 = y * shapes[pt, 1, i // 2]
        Gi0, Gi1 = G[i % 2, 0], G[i % 2, 1]
        for j in range(8):
            yNN = yN1 * shapes[pt, 1, j // 2]
            pos = positions[i, j]
            dataK[pos] += cK * (-(Bi0 * DF[0, j] + Bi1 * DF[1, j])
                                - yNN * (Gi0 if j % 2 == 0 else Gi1))
            dataC[pos] += cC * -(Bi0 * DFt[0, j] + Bi1 * DFt[1, j])
    if slot < 0:
        return
    # no column d/d angle in K: the angle is cyclic, nothing depends on it but through omega
    d0, d1 = point.d
    Fw0, Fw1 = dF.omega[0], dF.omega[1]
    mF0, mF1 = F1, -F0                         # d(d x F)/dd = -F^perp
    Pd0, Pd1 = -d1, d0                         # d(d x F)/dF = d^perp
    for j in range(8):
        pos = positions[8, j]
        dataK[pos] += cK * (mF0 * B[0, j] + mF1 * B[1, j] + Pd0 * DF[0, j] + Pd1 * DF[1, j])
        dataC[pos] += cC * (Pd0 * DFt[0, j] + Pd1 * DFt[1, j])
        # -dp_c/dq^T dF/domega
        dataC[positions[j, 8]] += cC * -(B[0, j] * Fw0 + B[1, j] * Fw1)
    dataC[positions[8, 8]] += cC * (Pd0 * Fw0 + Pd1 * Fw1)


Work = namedtuple("Work", "B V DF DFt G")
_NOTHING_GIVEN = np.zeros((1, len(GIVEN)))


@njit(cache=True)
def largest_reach(q, q_old, reach):
    """max_i |q_i - q_old_i| reach_i over the belt DOFs (those of q_old): how far the change
    since q_old can have carried a contact point (``RollContact._candidates``)."""
    largest = 0.0
    for i in range(q_old.size):
        largest = max(largest, abs(q[i] - q_old[i]) * reach[i])
    return largest


def roll_contact(point, pulley, frozen, held, points, rolls, law, v0, q, v, target, out,
                 given=None):
    """Roll contact of eqs 40-49 for the pairs (point[i], pulley[i]); out[i] as COLUMNS.

    frozen[i]: the branch to evaluate on (OFF, STICK, SLIP_FORWARD, SLIP_BACKWARD), each
    extended smoothly past its switch, or -1 for the law itself; held[i]: a frozen slip's
    direction (vector law); given[i]: the friction of the pair as GIVEN (GIVEN_LAW).
    ``points``, ``rolls``, ``law``, ``target``: the named tuples above; q, v: full DOF
    vectors.  With ``target.assemble`` the forces go into the residual and, with
    ``target.jacobian``, the tangent into the data vectors."""
    # as plain tuples: numba types a named tuple argument in Python, ~1 us each call; the
    # pairs contiguous (np.nonzero's are strided views), one specialisation to compile
    _roll_contact(np.ascontiguousarray(point), np.ascontiguousarray(pulley), frozen, held,
                  tuple(points), tuple(rolls), tuple(law), v0, q, v, tuple(target), out,
                  _NOTHING_GIVEN if given is None else given)


@njit(cache=True)
def _roll_contact(point, pulley, frozen, held, points, rolls, law, v0, q, v, target, out, given):
    points, rolls, law, target = Points(*points), Rolls(*rolls), Law(*law), Target(*target)
    Dn = np.zeros((2, 2))
    dF = Derivatives(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2))
    w = Work(np.zeros((2, 8)), np.zeros((2, 8)), np.zeros((2, 8)), np.zeros((2, 8)),
             np.zeros((2, 2)))
    for i in range(point.size):
        pt, pl = point[i], pulley[i]
        for col in range(out.shape[1]):
            out[i, col] = 0.0
        center = (rolls.center[pl, 0], rolls.center[pl, 1])
        kin = surface_point(points, pt, q, v, center, rolls.radius[pl], v0, Dn)
        out[i, GAP] = kin.gap
        if frozen[i] == OFF or (frozen[i] < 0 and kin.gap >= 0.0):
            continue
        m_t = (rolls.center_velocity[pl, 0], rolls.center_velocity[pl, 1])
        omega, R, area = rolls.omega[pl], rolls.radius[pl], points.area[pt]
        slip_held = (held[i, 0], held[i, 1])
        if law.kind == VECTOR_LAW:
            force = vector_law(kin, m_t, omega, R, area, law, frozen[i], slip_held,
                               target.jacobian, dF)
        elif law.kind == GIVEN_LAW:
            force = given_law(kin, m_t, omega, R, area, law, given[i], target.jacobian, dF)
        else:
            force = tangential_law(kin, m_t, omega, R, area, law, frozen[i], slip_held,
                                   target.jacobian, dF)
        F0, F1 = force.F
        moment = kin.d[0] * F1 - kin.d[1] * F0
        out[i, ON] = 1.0
        out[i, BRANCH] = force.branch
        out[i, FORCE_X], out[i, FORCE_Y] = F0, F1
        out[i, FRICTION], out[i, SLIP_RATE] = force.friction, force.slip_rate
        out[i, MOMENT] = moment
        out[i, SLIP_SPEED], out[i, FRICTION_POWER] = force.slip_speed, force.power
        out[i, SLIP_X], out[i, SLIP_Y] = force.slip_direction
        fN = law.c_c * area * (-kin.gap)             # F_T = F - F_N, F_N along n_roll = d / rho
        out[i, CONVECTED_FRICTION_POWER] = ((F0 - fN * kin.d[0] / kin.rho) * kin.convection[0]
                                            + (F1 - fN * kin.d[1] / kin.rho) * kin.convection[1])
        if not target.assemble:
            continue
        add_force(points, pt, kin.y, Dn, force.F, moment, rolls.dof[pl], target.residual)
        if target.jacobian:
            surface_point_derivatives(points, pt, kin, Dn, v0, w.B, w.V, w.G)
            add_tangent(points, pt, kin, force.F, dF, rolls.slot[pl], target, w)


def law_inputs(point, pulley, points, rolls, c_c, v0, q, v):
    """The inputs of a friction law computed outside at the pairs (point[i], pulley[i]): an
    array (pairs, len(INPUTS)), as INPUTS."""
    out = np.empty((point.size, len(INPUTS)))
    _law_inputs(point, pulley, tuple(points), tuple(rolls), c_c, v0, q, v, out)
    return out


@njit(cache=True)
def _law_inputs(point, pulley, points, rolls, c_c, v0, q, v, out):
    points, rolls = Points(*points), Rolls(*rolls)
    Dn = np.zeros((2, 2))
    for i in range(point.size):
        pt, pl = point[i], pulley[i]
        center = (rolls.center[pl, 0], rolls.center[pl, 1])
        kin = surface_point(points, pt, q, v, center, rolls.radius[pl], v0, Dn)
        m_t = (rolls.center_velocity[pl, 0], rolls.center_velocity[pl, 1])
        fN, n_roll = normal_force(kin, c_c * points.area[pt])
        t_roll, _, _, dv = _slip_velocities(kin, n_roll, m_t, rolls.radius[pl] * rolls.omega[pl])
        out[i, 0] = kin.gap
        out[i, 1], out[i, 2] = dv
        out[i, 3], out[i, 4] = t_roll
        out[i, 5] = fN
