"""Compiled loops (numba) for the elastica and the accumulator, which run in every Newton
iteration.

- ``elastica_elements``: the elastica force and tangent of eq 39, element by element and
  point by point, with the formulas of ``elastica.py`` written out for one point (the
  scikit-fem forms of ``forms.py`` stay the source of truth: ``tests/test_kernels.py`` holds
  the two equal to round-off).
- the accumulator's adds (``terms.base.Accumulator``), into the residual and into the data
  vector of the model's sparsity pattern (``pattern.Pattern``; index nnz is a dump slot for
  entries of fixed DOFs), so that no Python runs per element: ``add_at`` element forces and
  tangent entries at their positions (numpy's bincount makes a pass over all nnz entries
  for a pulley's one, add.at costs more than a pulley's few entries), ``add_product`` a
  constant matrix's product (mass, transport) without the temporaries of
  ``residual += scale * (A @ x)`` (the transport term: 27 -> 13 us on the paper's mesh),
  ``add_scaled`` a constant matrix's data vector, without numpy's temporary.
- ``apply_operator``: a tabulated operator of ``kernels.ElementTables`` (r, r', the strain)
  at the quadrature points, for the observer's energies and the damping kernel.

Local element DOFs are ordered (function k, component c) -> 2 k + c.  The roll contact's
loops are in ``contact_kernels.py``, the band solver's in ``solvers/band_kernels.py``.
"""
import numpy as np
from numba import njit


@njit(cache=True)
def elastica_elements(local, dN, ddN, W, EA, EI, K0, jacobian, fe, ke):
    """Element forces fe (nel, 8) and, with ``jacobian``, tangents ke (nel, 8, 8) of eq 39.

    local (nel, 8) element DOFs; dN, ddN (nel, nq, 4) shape-function derivatives; W (nel, nq)
    quadrature weights times |J|; K0 (nel, nq) reference curvature.  Returns the strain energy.
    """
    nel, nq = W.shape
    energy = 0.0
    fe[:, :] = 0.0                                          # callers reuse fe and ke
    for e in range(nel):
        if jacobian:
            ke[e, :, :] = 0.0                               # here, while it is in cache
        for p in range(nq):
            a0 = a1 = b0 = b1 = 0.0
            for k in range(4):
                a0 += dN[e, p, k] * local[e, 2 * k]
                a1 += dN[e, p, k] * local[e, 2 * k + 1]
                b0 += ddN[e, p, k] * local[e, 2 * k]
                b1 += ddN[e, p, k] * local[e, 2 * k + 1]
            m = a0 * a0 + a1 * a1
            s = np.sqrt(m)
            i_m = 1.0 / m                                   # one division per point
            i_s = s * i_m
            eps = s - 1.0                                   # eq 35
            K = (a0 * b1 - a1 * b0) * i_m                   # eq 36
            N = EA * eps
            M = EI * (K - K0[e, p])
            w = W[e, p]
            energy += 0.5 * w * (N * eps + M * (K - K0[e, p]))
            dK0 = (b1 - 2.0 * K * a0) * i_m
            dK1 = (-b0 - 2.0 * K * a1) * i_m
            dK2 = -a1 * i_m
            dK3 = a0 * i_m
            wN, wM = w * N * i_s, w * M
            s0 = wN * a0 + wM * dK0                         # w dw/dg, eq 39; deps/da = a / |a|
            s1 = wN * a1 + wM * dK1
            s2 = wM * dK2
            s3 = wM * dK3
            for k in range(4):
                fe[e, 2 * k] += dN[e, p, k] * s0 + ddN[e, p, k] * s2
                fe[e, 2 * k + 1] += dN[e, p, k] * s1 + ddN[e, p, k] * s3
            if not jacobian:
                continue
            # w D, D = d2w/dg2 = EI dK dK^T + EA t t^T + N d2eps/dg2 + M d2K/dg2 (eq 38-39) with
            # t = a / |a|, d2eps/da2 = (I - t t^T) / |a| and d2K/dg2 as in
            # elastica.material_curvature.  D is a Hessian, so symmetric: its entries i <= j
            wEI, wEA, q = w * EI, (w * EA - wN) * i_m, 2.0 * wM * i_m
            h0, h1, h2 = wEI * dK0, wEI * dK1, wEI * dK2
            D00 = h0 * dK0 + wEA * a0 * a0 + wN - q * (2.0 * dK0 * a0 + K)
            D11 = h1 * dK1 + wEA * a1 * a1 + wN - q * (2.0 * dK1 * a1 + K)
            D01 = h0 * dK1 + wEA * a0 * a1 - q * (dK0 * a1 + a0 * dK1)
            c0, c1, wMm = h0 - q * a0, h1 - q * a1, wM * i_m
            D02, D03, D12, D13 = c0 * dK2, c0 * dK3 + wMm, c1 * dK2 - wMm, c1 * dK3
            D22, D23, D33 = h2 * dK2, h2 * dK3, wEI * dK3 * dK3
            # ke += B^T (w D) B with B[c, 2k + c] = dN_k, B[2 + c, 2k + c] = ddN_k.  B is sparse:
            # row 2k + c of B^T w D is E = dN_k (w D)[c] + ddN_k (w D)[2 + c], and then
            # ke[2k + c, 2l + d] = E[d] dN_l + E[2 + d] ddN_l.  ke is symmetric, so only its
            # upper triangle is summed here (blocks l >= k) and mirrored after the last point
            for k in range(4):
                x, y = dN[e, p, k], ddN[e, p, k]
                E00, E01 = x * D00 + y * D02, x * D01 + y * D12       # row 2k
                E02, E03 = x * D02 + y * D22, x * D03 + y * D23
                E10, E11 = x * D01 + y * D03, x * D11 + y * D13       # row 2k + 1
                E12, E13 = x * D12 + y * D23, x * D13 + y * D33
                ke[e, 2 * k, 2 * k] += E00 * x + E02 * y
                ke[e, 2 * k, 2 * k + 1] += E01 * x + E03 * y
                ke[e, 2 * k + 1, 2 * k + 1] += E11 * x + E13 * y
                for l in range(k + 1, 4):
                    u, v = dN[e, p, l], ddN[e, p, l]
                    ke[e, 2 * k, 2 * l] += E00 * u + E02 * v
                    ke[e, 2 * k, 2 * l + 1] += E01 * u + E03 * v
                    ke[e, 2 * k + 1, 2 * l] += E10 * u + E12 * v
                    ke[e, 2 * k + 1, 2 * l + 1] += E11 * u + E13 * v
        if jacobian:
            for i in range(1, 8):
                for j in range(i):
                    ke[e, i, j] = ke[e, j, i]
    return energy


@njit(cache=True)
def add_product(indptr, indices, data, x, scale, out):
    """out += scale A x for the CSR matrix A = (data, indices, indptr)."""
    for i in range(indptr.size - 1):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        out[i] += scale * s


@njit(cache=True)
def add_at(data, positions, values, c):
    """data[positions] += c values, with repeated positions summed."""
    for k in range(positions.size):
        data[positions[k]] += c * values[k]


@njit(cache=True)
def add_scaled(out, x, c):
    """out[:x.size] += c x, in one pass (numpy's makes a temporary of c x first)."""
    for k in range(x.size):
        out[k] += c * x[k]


@njit(cache=True)
def apply_operator(operator, q, dofs):
    """Values (k, nel, nq) of an operator (nel, nq, k, 8) on the element DOFs q[dofs[:, e]]
    (dofs (8, nel)), summed in the DOFs' order as numpy's einsum does (the damping kernel's
    test holds it to the forms' round-off entry by entry)."""
    nel, nq, k, n = operator.shape
    out = np.empty((k, nel, nq))
    for e in range(nel):
        for p in range(nq):
            for g in range(k):
                total = 0.0
                for i in range(n):
                    total += operator[e, p, g, i] * q[dofs[i, e]]
                out[g, e, p] = total
    return out
