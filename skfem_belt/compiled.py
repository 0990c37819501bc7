"""Compiled loops (numba) for the elastica, which runs in every Newton iteration.

- ``elastica_elements``: the elastica force and tangent of eq 39, element by element and
  point by point, with the formulas of ``elastica.py`` written out for one point (the
  scikit-fem forms of ``forms.py`` stay the source of truth: ``tests/test_kernels.py`` holds
  the two equal to round-off); ``scatter_elements`` adds element arrays to the system.

They add into the residual and into the data vector of the model's sparsity pattern
(``pattern.Pattern``; index nnz is a dump slot for entries of fixed DOFs), scaled by the
Jacobian coefficient of their kind, so no Python runs per element.  Local element DOFs are
ordered (function k, component c) -> 2 k + c.  The roll contact's loops are in
``contact_kernels.py``, the band solver's in ``solvers/band_kernels.py``.
"""
import numpy as np
from numba import njit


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
