"""Compiled loops (numba) of the band solver in ``linear.py``.

- ``fill_band``: the band's stored entries, equilibrated, written into a fresh array in
  LAPACK's band storage column by column (zeros where the pattern has none): one pass in
  memory order, where numpy's zeros and scatter took two and a random one (on 10,000
  elements 1.5 ms against 3.9 ms; the LU itself takes 7).
- ``equilibrating``, ``fill_block``, ``schur_complement``, ``small_inverse``: the scale, the
  border blocks B, C, D, and the border's Schur complement with its inverse; as numpy calls
  they took about 90 of the 131 us of a factorisation on the paper's mesh (fill_band and
  LAPACK's LU: 33 us), compiled the factorisation takes 68 us.

Band storage: entry (r, c) of the matrix sits in ``ab[kl + ku + r - c, c]``; the first kl
rows hold the fill-in of U, which gbtrf zeroes before use.  A compiled gbtrf (LAPACK's
``dgbtf2`` loops written out) was measured too: faster than LAPACK only where it pivots on
most rows (0.78 of its time at 29,000 swaps of 40,000 rows), not at the fewer swaps in the
order of ``linear._band_order`` (1.0-1.2 of its time), so LAPACK's stays.
"""
import numpy as np
from numba import njit


@njit(cache=True)
def fill_band(data, entries, rows, columns, scale, kl, ku, ab):
    """ab[kl + ku + r - c, c] = scale[r] data[e] scale[c] for the stored entries e at
    (rows, columns), which are sorted by column; every other entry is zero, but for the first
    kl rows of columns from kl + ku on, which gbtrf zeroes as it reaches them."""
    width, n = ab.shape
    k = 0
    for c in range(n):
        for i in range(kl if c >= kl + ku else 0, width):
            ab[i, c] = 0.0
        while k < entries.size and columns[k] == c:
            r = rows[k]
            ab[kl + ku + r - c, c] = scale[r] * data[entries[k]] * scale[c]
            k += 1


@njit(cache=True)
def equilibrating(n, rows, data, entries):
    """The scale of n unknowns that makes their diagonal +-1: |d|^(-1/2) for the stored
    diagonal entries d = data[entries] of ``rows``, 1 where d = 0 or none is stored."""
    scale = np.ones(n)
    for k in range(rows.size):
        size = abs(data[entries[k]])
        if size > 0.0:
            scale[rows[k]] = 1.0 / np.sqrt(size)
    return scale


@njit(cache=True)
def fill_block(data, entries, rows, columns, row_scale, column_scale, block):
    """block[r, c] = row_scale[r] data[e] column_scale[c] for the stored entries e at (rows,
    columns); zero elsewhere."""
    block[:, :] = 0.0
    for k in range(entries.size):
        r, c = rows[k], columns[k]
        block[r, c] = row_scale[r] * data[entries[k]] * column_scale[c]


@njit(cache=True)
def schur_complement(D, C, Z, columns):
    """D - C Z[columns] for the few border rows, and the size of what was summed into it
    (max over entries of |D| + |C| |Z[columns]|: the scale of its round-off); Z's entries below
    the smallest normal number become zeros first (the border's influence decays along the
    band into subnormal numbers, which cost a hundred times a normal one in every later
    product with Z)."""
    tiny = np.finfo(np.float64).tiny
    for i in range(Z.shape[0]):
        for j in range(Z.shape[1]):
            if abs(Z[i, j]) < tiny:
                Z[i, j] = 0.0
    S = D.copy()
    largest = 0.0                       # a running max: no array max for numba to compile
    for i in range(C.shape[0]):
        for j in range(Z.shape[1]):
            summed = abs(D[i, j])
            for k in range(columns.size):
                c = C[i, k]
                if c != 0.0:
                    S[i, j] -= c * Z[columns[k], j]
                    summed += abs(c * Z[columns[k], j])
            largest = max(largest, summed)
    return S, largest


@njit(cache=True)
def small_inverse(S, zero=0.0):
    """The inverse of a small matrix (the border's Schur complement, a few rows) by
    Gauss-Jordan elimination with partial pivoting, and whether it is regular: every pivot
    finite and larger in size than ``zero`` (the size below which an entry is round-off)."""
    m = S.shape[0]
    A, inverse = S.copy(), np.eye(m)
    for k in range(m):
        p = k + np.argmax(np.abs(A[k:, k]))
        if not abs(A[p, k]) > zero or not np.isfinite(A[p, k]):
            return inverse, False
        for j in range(m):
            A[k, j], A[p, j] = A[p, j], A[k, j]
            inverse[k, j], inverse[p, j] = inverse[p, j], inverse[k, j]
        pivot = A[k, k]
        for j in range(m):
            A[k, j] /= pivot
            inverse[k, j] /= pivot
        for i in range(m):
            if i != k and A[i, k] != 0.0:
                f = A[i, k]
                for j in range(m):
                    A[i, j] -= f * A[k, j]
                    inverse[i, j] -= f * inverse[k, j]
    return inverse, True


@njit(cache=True)
def border_solve(schur_inverse, rhs, C, columns, Z, y):
    """The border's unknowns x_b = S^-1 (rhs - C y[columns]) of a bordered solve, and the band's
    y - Z x_b in place (y: the band solution of the right-hand side); with these products as
    numpy calls a solve on the paper's mesh took 21 us, with this 13 us (dgbtrs: 7 us)."""
    m = rhs.size
    reduced = rhs.copy()
    for i in range(m):
        for k in range(columns.size):
            reduced[i] -= C[i, k] * y[columns[k]]
    border = np.zeros(m)
    for i in range(m):
        for j in range(m):
            border[i] += schur_inverse[i, j] * reduced[j]
    for r in range(y.size):
        for j in range(m):
            y[r] -= Z[r, j] * border[j]
    return border
