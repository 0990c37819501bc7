"""Compiled loops (numba) for the two integrals that run in every Newton iteration.

- ``elastica_elements``: the elastica force and tangent of eq 39, element by element and
  point by point, with the formulas of ``elastica.py`` written out for one point (the
  scikit-fem forms of ``forms.py`` stay the source of truth: ``tests/test_kernels.py`` holds
  the two equal to round-off); ``scatter_elements`` adds element arrays to the system.
- ``roll_contact``: the contact law of eqs 40-49 for a list of (contact point, pulley) pairs,
  the consistent tangent included (see ``contact.py`` for the law and its reading).

They add into the residual and into the data vector of the model's sparsity pattern
(``pattern.Pattern``; index nnz is a dump slot for entries of fixed DOFs), scaled by the
Jacobian coefficient of their kind, so no Python runs per element or contact point.  Local
element DOFs are ordered (function k, component c) -> 2 k + c.
"""
import numpy as np
from numba import njit

OFF, STICK, SLIP_FORWARD, SLIP_BACKWARD = 0, 1, 2, 3


@njit(cache=True)
def scatter_elements(dofs, fe, residual, positions, ke, data, c, jacobian):
    """residual[dofs] += fe and data[positions] += c ke, element by element."""
    nel = fe.shape[0]
    for e in range(nel):
        for i in range(8):
            residual[dofs[e, i]] += fe[e, i]
    if jacobian and c != 0.0:
        for e in range(nel):
            for i in range(8):
                for j in range(8):
                    data[positions[e, i, j]] += c * ke[e, i, j]


@njit(cache=True)
def elastica_elements(local, dN, ddN, W, EA, EI, K0, jacobian, fe, ke):
    """Element forces fe (nel, 8) and, with ``jacobian``, tangents ke (nel, 8, 8) of eq 39.

    local (nel, 8) element DOFs; dN, ddN (nel, nq, 4) shape-function derivatives; W (nel, nq)
    quadrature weights times |J|; K0 (nel, nq) reference curvature.  Returns the strain energy.
    """
    nel, nq = W.shape
    D = np.zeros((4, 4))
    energy = 0.0
    fe[:, :] = 0.0
    if jacobian:
        ke[:, :, :] = 0.0
    for e in range(nel):
        for p in range(nq):
            a0 = a1 = b0 = b1 = 0.0
            for k in range(4):
                a0 += dN[e, p, k] * local[e, 2 * k]
                a1 += dN[e, p, k] * local[e, 2 * k + 1]
                b0 += ddN[e, p, k] * local[e, 2 * k]
                b1 += ddN[e, p, k] * local[e, 2 * k + 1]
            m = a0 * a0 + a1 * a1
            s = np.sqrt(m)
            eps = s - 1.0                                   # eq 35
            t0, t1 = a0 / s, a1 / s
            K = (a0 * b1 - a1 * b0) / m                     # eq 36
            N = EA * eps
            M = EI * (K - K0[e, p])
            w = W[e, p]
            energy += 0.5 * w * (N * eps + M * (K - K0[e, p]))
            dK0 = (b1 - 2.0 * K * a0) / m
            dK1 = (-b0 - 2.0 * K * a1) / m
            dK2 = -a1 / m
            dK3 = a0 / m
            s0 = N * t0 + M * dK0                           # dw/dg, eq 39
            s1 = N * t1 + M * dK1
            s2 = M * dK2
            s3 = M * dK3
            for k in range(4):
                fe[e, 2 * k] += w * (dN[e, p, k] * s0 + ddN[e, p, k] * s2)
                fe[e, 2 * k + 1] += w * (dN[e, p, k] * s1 + ddN[e, p, k] * s3)
            if not jacobian:
                continue
            deps = (t0, t1)
            dK = (dK0, dK1, dK2, dK3)
            a = (a0, a1)
            pa = (-a1 / m, a0 / m)
            u = (2.0 * (-b1) / m + 4.0 * K * a0 / m, 2.0 * b0 / m + 4.0 * K * a1 / m)
            for i in range(4):
                for j in range(4):
                    D[i, j] = EI * dK[i] * dK[j]
            for i in range(2):
                for j in range(2):
                    delta = 1.0 if i == j else 0.0
                    D[i, j] += (EA * (deps[i] * deps[j] + eps * (delta - deps[i] * deps[j]) / s)
                                + M * ((u[i] * a[j] + a[i] * u[j]) / m - 2.0 * K * delta / m))
                    D[i, 2 + j] += M * (-2.0 * a[i] / m * pa[j])
            D[0, 3] += M / m
            D[1, 2] -= M / m
            for i in range(2):
                for j in range(2):
                    D[2 + j, i] = D[i, 2 + j]
            # ke += w B^T D B with B[c, 2k + c] = dN_k, B[2 + c, 2k + c] = ddN_k
            for k in range(4):
                for c in range(2):
                    for l in range(4):
                        for d in range(2):
                            ke[e, 2 * k + c, 2 * l + d] += w * (
                                dN[e, p, k] * (D[c, d] * dN[e, p, l] + D[c, 2 + d] * ddN[e, p, l])
                                + ddN[e, p, k] * (D[2 + c, d] * dN[e, p, l]
                                                  + D[2 + c, 2 + d] * ddN[e, p, l]))
    return energy


@njit(cache=True)
def _G(t0, t1, stretch, z0, z1, out):
    """G(a, z) = [(t.z) Q + t (Qz)^T + (Qz) t^T] / |a|^2 with Q = I - t t^T."""
    tz = t0 * z0 + t1 * z1
    Qz0 = z0 - t0 * tz
    Qz1 = z1 - t1 * tz
    m = stretch * stretch
    out[0, 0] = (tz * (1.0 - t0 * t0) + 2.0 * t0 * Qz0) / m
    out[0, 1] = (tz * (-t0 * t1) + t0 * Qz1 + Qz0 * t1) / m
    out[1, 0] = (tz * (-t1 * t0) + t1 * Qz0 + Qz1 * t0) / m
    out[1, 1] = (tz * (1.0 - t1 * t1) + 2.0 * t1 * Qz1) / m


@njit(cache=True)
def roll_contact(point, pulley, frozen, direction, shapes, dofs, q, v, center, center_velocity,
                 omega, radius, slot, area, half_thickness, c_c, c_cT, mu, v0, vector_law, element,
                 residual, pulley_dof, assemble, jacobian, element_positions,
                 coupled_positions, dataK, cK, dataC, cC, out):
    """Roll contact of eqs 40-49 for the pairs (point[i], pulley[i]).

    ``vector_law``: friction from the whole relative velocity v_roll - v_c as eq 49 is
    written (slip is SLIP_FORWARD, along it); otherwise from its tangential part (slip
    forwards or backwards along t_roll).  frozen[i] is the branch to evaluate on (OFF, STICK,
    SLIP_FORWARD, SLIP_BACKWARD) or -1 for the law itself; a frozen vector slip acts along the
    unit vector direction[i] (mu fN dv / |dv| is singular at dv = 0, so its direction is held
    in a pass and updated between passes like the branches).  With ``assemble`` the forces go into ``residual`` (belt DOFs and the
    pulley angle ``pulley_dof``, -1 for a driven pulley) and, with ``jacobian``, cK K into
    dataK and cC C into dataC (positions per element, or with the pulley DOF per free-pulley
    slot).  out[i] = (in contact, branch by the law, F_x, F_y, f_T (along t_roll), tangential
    slip rate, d x F, gap, the slip speed the law compares with its bound, friction power).
    """
    A = np.zeros((3, 2, 2))           # dp_c/dq = sum_a S_a (x) A_a
    X = np.zeros((3, 2, 2))           # dF/dq  = sum_b S_b (x) X_b
    Y = np.zeros((3, 2, 2))           # dF/dq_t
    Kb = np.zeros((3, 3, 2, 2))
    Cb = np.zeros((3, 3, 2, 2))
    K9 = np.zeros((9, 9))
    C9 = np.zeros((9, 9))
    Dn = np.zeros((2, 2))
    Fd = np.zeros((2, 2))
    Fv = np.zeros((2, 2))
    G = np.zeros((2, 2))
    Jv1 = np.zeros((2, 2))
    for i in range(point.size):
        pt, pl = point[i], pulley[i]
        for col in range(out.shape[1]):
            out[i, col] = 0.0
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
        n0, n1 = -t1, t0                                            # eq 4
        m0, m1 = center[pl, 0], center[pl, 1]
        y = half_thickness if n0 * (m0 - r0) + n1 * (m1 - r1) >= 0.0 else -half_thickness
        d0 = r0 + y * n0 - m0                                       # p_c - m, eq 40
        d1 = r1 + y * n1 - m1
        rho = np.sqrt(d0 * d0 + d1 * d1)
        gap = rho - radius[pl]                                      # eq 41
        out[i, 7] = gap
        branch_frozen = frozen[i]
        if branch_frozen == OFF or (branch_frozen < 0 and gap >= 0.0):
            continue
        out[i, 0] = 1.0
        # dn/dr' = R (I - t t^T) / |r'|
        Dn[0, 0] = -(-t1 * t0) / stretch
        Dn[0, 1] = -(1.0 - t1 * t1) / stretch
        Dn[1, 0] = (1.0 - t0 * t0) / stretch
        Dn[1, 1] = (-t0 * t1) / stretch
        ar0 = w0 + v0 * b0                                          # material rate of r'
        ar1 = w1 + v0 * b1
        vc0 = u0 + v0 * a0 + y * (Dn[0, 0] * ar0 + Dn[0, 1] * ar1)  # eq 48
        vc1 = u1 + v0 * a1 + y * (Dn[1, 0] * ar0 + Dn[1, 1] * ar1)
        nr0, nr1 = d0 / rho, d1 / rho
        tr0, tr1 = -nr1, nr0
        R = radius[pl]
        ar = area[pt]
        fN = c_c * ar * (-gap)                                      # eqs 43-44
        rel0 = center_velocity[pl, 0] - vc0
        rel1 = center_velocity[pl, 1] - vc1
        rate = rel0 * tr0 + rel1 * tr1 + R * omega[pl]              # tangential slip rate
        dv0 = rel0 + R * omega[pl] * tr0                            # v_roll - v_c (eq 47-48)
        dv1 = rel1 + R * omega[pl] * tr1
        speed = np.sqrt(dv0 * dv0 + dv1 * dv1) if vector_law else abs(rate)
        law_slip = c_cT * ar * speed > mu * fN
        law_sign = 1.0 if (vector_law or rate >= 0.0) else -1.0
        out[i, 1] = (SLIP_FORWARD if law_sign > 0 else SLIP_BACKWARD) if law_slip else STICK
        if branch_frozen < 0:
            slip, sign = law_slip, law_sign
        else:
            slip = branch_frozen >= SLIP_FORWARD
            sign = -1.0 if branch_frozen == SLIP_BACKWARD else 1.0

        held = vector_law and slip and branch_frozen >= 0
        if held:                                                    # eq 49, held direction
            FT0, FT1 = mu * fN * direction[i, 0], mu * fN * direction[i, 1]
            fT = FT0 * tr0 + FT1 * tr1
            power = FT0 * dv0 + FT1 * dv1
        elif vector_law:                                            # eq 49 as written
            scale = mu * fN / max(speed, 1e-300) if slip else c_cT * ar
            FT0, FT1 = scale * dv0, scale * dv1
            fT = FT0 * tr0 + FT1 * tr1
            power = scale * speed * speed
        else:                                                       # eq 49 along t_roll
            fT = mu * fN * sign if slip else c_cT * ar * rate
            FT0, FT1 = fT * tr0, fT * tr1
            power = fT * rate
        F0 = fN * nr0 + FT0
        F1 = fN * nr1 + FT1
        moment = d0 * F1 - d1 * F0
        out[i, 2], out[i, 3], out[i, 4], out[i, 5], out[i, 6] = F0, F1, fT, rate, moment
        out[i, 8], out[i, 9] = speed, power
        if speed > 0.0:
            out[i, 10], out[i, 11] = dv0 / speed, dv1 / speed
        if not assemble:
            continue
        e = element[pt]
        # residual: -dp_c/dq^T F on the belt, d x F on a free pulley's angle
        yDF0 = y * (Dn[0, 0] * F0 + Dn[1, 0] * F1)
        yDF1 = y * (Dn[0, 1] * F0 + Dn[1, 1] * F1)
        for k in range(4):
            residual[dofs[pt, 2 * k]] -= shapes[pt, 0, k] * F0 + shapes[pt, 1, k] * yDF0
            residual[dofs[pt, 2 * k + 1]] -= shapes[pt, 0, k] * F1 + shapes[pt, 1, k] * yDF1
        dof = pulley_dof[pl]
        if dof >= 0:
            residual[dof] += moment
        if not jacobian:
            continue
        # derivatives of the force with respect to d = p_c - m, v_c and omega
        pp00, pp01, pp11 = 1.0 - nr0 * nr0, -nr0 * nr1, 1.0 - nr1 * nr1
        g_rho = -gap / rho
        k_n = c_c * ar
        creep = 0.0 if slip else c_cT * ar
        # dt_roll/dd = R P_perp / rho
        dt00, dt01 = -pp01 / rho, -pp11 / rho
        dt10, dt11 = pp00 / rho, pp01 / rho
        slip_n = mu * sign * c_c * ar if slip else 0.0
        dfd0 = creep * (dt00 * rel0 + dt10 * rel1) - slip_n * nr0
        dfd1 = creep * (dt01 * rel0 + dt11 * rel1) - slip_n * nr1
        Fd[0, 0] = k_n * (-nr0 * nr0 + g_rho * pp00)
        Fd[0, 1] = k_n * (-nr0 * nr1 + g_rho * pp01)
        Fd[1, 0] = k_n * (-nr1 * nr0 + g_rho * pp01)
        Fd[1, 1] = k_n * (-nr1 * nr1 + g_rho * pp11)
        if held:
            # F_T = mu fN e with e held: only fN varies
            sn = mu * c_c * ar
            Fd[0, 0] -= sn * direction[i, 0] * nr0
            Fd[0, 1] -= sn * direction[i, 0] * nr1
            Fd[1, 0] -= sn * direction[i, 1] * nr0
            Fd[1, 1] -= sn * direction[i, 1] * nr1
            Fv[0, 0] = Fv[0, 1] = Fv[1, 0] = Fv[1, 1] = 0.0
            Fw0 = Fw1 = 0.0
        elif vector_law:
            # F_T = c dv (stick) or mu fN e (slip), dv = v_roll - v_c, e = dv / |dv|:
            # dF_T/d(dv) = c I or mu fN (I - e e^T) / |dv|; d(dv)/dd = R omega dt_roll/dd
            if slip:
                e0, e1 = dv0 / speed, dv1 / speed
                h = mu * fN / speed
                E00, E01, E11 = h * (1.0 - e0 * e0), -h * e0 * e1, h * (1.0 - e1 * e1)
                sn = mu * c_c * ar                                   # -d(mu fN)/d(gap)
                Fd[0, 0] -= sn * e0 * nr0
                Fd[0, 1] -= sn * e0 * nr1
                Fd[1, 0] -= sn * e1 * nr0
                Fd[1, 1] -= sn * e1 * nr1
            else:
                E00, E01, E11 = c_cT * ar, 0.0, c_cT * ar
            Rw = R * omega[pl]
            Fd[0, 0] += Rw * (E00 * dt00 + E01 * dt10)
            Fd[0, 1] += Rw * (E00 * dt01 + E01 * dt11)
            Fd[1, 0] += Rw * (E01 * dt00 + E11 * dt10)
            Fd[1, 1] += Rw * (E01 * dt01 + E11 * dt11)
            Fv[0, 0], Fv[0, 1], Fv[1, 0], Fv[1, 1] = -E00, -E01, -E01, -E11
            Fw0, Fw1 = R * (E00 * tr0 + E01 * tr1), R * (E01 * tr0 + E11 * tr1)
        else:
            Fd[0, 0] += tr0 * dfd0 + fT * dt00
            Fd[0, 1] += tr0 * dfd1 + fT * dt01
            Fd[1, 0] += tr1 * dfd0 + fT * dt10
            Fd[1, 1] += tr1 * dfd1 + fT * dt11
            Fv[0, 0], Fv[0, 1] = -creep * tr0 * tr0, -creep * tr0 * tr1
            Fv[1, 0], Fv[1, 1] = -creep * tr1 * tr0, -creep * tr1 * tr1
            Fw0, Fw1 = creep * R * tr0, creep * R * tr1
        # operators: A (dp_c/dq), X (dF/dq = Fd A + Fv Jv), Y (dF/dq_t = Fv A)
        A[:, :, :] = 0.0
        A[0, 0, 0] = A[0, 1, 1] = 1.0
        for r in range(2):
            for c in range(2):
                A[1, r, c] = y * Dn[r, c]
        _G(t0, t1, stretch, ar0, ar1, G)
        # Jv: N' (x) (v0 I - y R G(a, a_rate)) + N'' (x) v0 y Dn, with R = [[0, -1], [1, 0]]
        Jv1[0, 0] = v0 + y * G[1, 0]
        Jv1[0, 1] = y * G[1, 1]
        Jv1[1, 0] = -y * G[0, 0]
        Jv1[1, 1] = v0 - y * G[0, 1]
        for r in range(2):
            for c in range(2):
                X[0, r, c] = Fd[r, 0] * A[0, 0, c] + Fd[r, 1] * A[0, 1, c]
                X[1, r, c] = (Fd[r, 0] * A[1, 0, c] + Fd[r, 1] * A[1, 1, c]
                              + Fv[r, 0] * Jv1[0, c] + Fv[r, 1] * Jv1[1, c])
                X[2, r, c] = v0 * y * (Fv[r, 0] * Dn[0, c] + Fv[r, 1] * Dn[1, c])
                for b in range(2):
                    Y[b, r, c] = Fv[r, 0] * A[b, 0, c] + Fv[r, 1] * A[b, 1, c]
                Y[2, r, c] = 0.0
        for ia in range(3):
            for ib in range(3):
                for r in range(2):
                    for c in range(2):
                        Kb[ia, ib, r, c] = -(A[ia, 0, r] * X[ib, 0, c] + A[ia, 1, r] * X[ib, 1, c])
                        Cb[ia, ib, r, c] = -(A[ia, 0, r] * Y[ib, 0, c] + A[ia, 1, r] * Y[ib, 1, c])
        # second derivative of the offset point: y N'^T G(a, F^perp) N'
        _G(t0, t1, stretch, -F1, F0, G)
        for r in range(2):
            for c in range(2):
                Kb[1, 1, r, c] -= y * G[r, c]
        for k9 in range(9):
            for l9 in range(9):
                K9[k9, l9] = 0.0
                C9[k9, l9] = 0.0
        for k in range(4):
            for c in range(2):
                for l in range(4):
                    for dd in range(2):
                        sk = 0.0
                        sc = 0.0
                        for ia in range(3):
                            for ib in range(3):
                                prod = shapes[pt, ia, k] * shapes[pt, ib, l]
                                sk += prod * Kb[ia, ib, c, dd]
                                sc += prod * Cb[ia, ib, c, dd]
                        K9[2 * k + c, 2 * l + dd] = sk
                        C9[2 * k + c, 2 * l + dd] = sc
        if dof >= 0:
            # couplings with the pulley angle (its rate omega)
            mF0, mF1 = F1, -F0                         # d(d x F)/dd = -F^perp
            Pd0, Pd1 = -d1, d0                         # d(d x F)/dF = d^perp
            for k in range(4):
                for c in range(2):
                    col = 2 * k + c
                    C9[col, 8] = -(shapes[pt, 0, k] * (Fw0 if c == 0 else Fw1)
                                   + shapes[pt, 1, k] * y * (Dn[0, c] * Fw0 + Dn[1, c] * Fw1))
                    row_k = 0.0
                    row_c = 0.0
                    for ia in range(3):
                        row_k += shapes[pt, ia, k] * (A[ia, 0, c] * mF0 + A[ia, 1, c] * mF1
                                                      + X[ia, 0, c] * Pd0 + X[ia, 1, c] * Pd1)
                        row_c += shapes[pt, ia, k] * (Y[ia, 0, c] * Pd0 + Y[ia, 1, c] * Pd1)
                    K9[8, col] = row_k
                    C9[8, col] = row_c
            C9[8, 8] = Pd0 * Fw0 + Pd1 * Fw1
            for k9 in range(9):
                for l9 in range(9):
                    pos = coupled_positions[slot[pl], e, k9, l9]
                    dataK[pos] += cK * K9[k9, l9]
                    dataC[pos] += cC * C9[k9, l9]
        else:
            for k9 in range(8):
                for l9 in range(8):
                    pos = element_positions[e, k9, l9]
                    dataK[pos] += cK * K9[k9, l9]
                    dataC[pos] += cC * C9[k9, l9]
