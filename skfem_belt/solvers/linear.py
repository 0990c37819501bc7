"""Linear solves for a fixed sparsity pattern: a band plus a dense border.

A belt's Jacobian couples each node with its neighbours only, so after a reverse
Cuthill-McKee ordering it is a band a few nodes wide (a closed loop too); the few unknowns
coupled to many others (a free pulley's angle) form a border.  Factorising the band with
LAPACK (gbtrf) and the border by its Schur complement costs a fraction of a general sparse
LU, whose ordering and symbolic analysis would be redone at every call.  Everything here is derived from the
pattern alone; a pattern that is not narrow falls back to SuperLU.

The matrix is equilibrated first, D J D y = D b with D = |diag J|^(-1/2), x = D y: the
unknowns' units differ (positions, slopes, angles), and unscaled, gbtrf's partial pivoting
swaps more rows of a belt's Jacobian and its fill-in decays into subnormal numbers, which
the floating-point unit handles some ten times slower (on 10,000 elements, 40,000 rows:
19,000 row swaps and 34,000 subnormal factors against 12,000 and 600 equilibrated, 2.5
times the time).  The swaps that remain come from the belt's stiffness, not its units:
scaling rows and columns separately to unit largest entries (Ruiz) leaves as many.
"""
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import dgbtrf, dgbtrs
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .band_kernels import (border_solve, equilibrating, fill_band, fill_block,
                           schur_complement, small_inverse)


class SingularMatrix(RuntimeError):
    pass


# A pivot of the border's Schur complement below this fraction of the terms summed into it is
# round-off, not a value: the subtraction D - C Z cancels them to a few ulps times their
# number, whatever the machine's order of summation (an exactly singular border's pivot is
# then a few eps of that scale, or exactly zero, depending on the order of the sums).
SCHUR_PIVOT_TOLERANCE = 1e-12


class BandedBordered:
    """Solver for CSR matrices on one pattern (``indptr``, ``indices``, size n)."""

    def __init__(self, indptr, indices, n, max_border=8):
        indptr, indices = np.asarray(indptr), np.asarray(indices)
        rows = np.repeat(np.arange(n), np.diff(indptr))
        degree = np.bincount(rows, minlength=n) + np.bincount(indices, minlength=n)
        typical = np.median(degree)
        border = np.flatnonzero(degree > 6 * typical)
        if border.size > max_border:
            border = border[np.argsort(degree[border])[::-1][:max_border]]
        inner = np.setdiff1d(np.arange(n), border)
        local = np.full(n, -1)
        local[inner] = np.arange(inner.size)
        keep = (local[rows] >= 0) & (local[indices] >= 0)
        graph = sp.csr_matrix((np.ones(keep.sum()), (local[rows[keep]], local[indices[keep]])),
                              shape=(inner.size, inner.size))
        order = _band_order(graph)
        position = np.empty(inner.size, dtype=np.int64)
        position[order] = np.arange(inner.size)
        band = np.full(n, -1)
        band[inner] = position[local[inner]]                 # band index of each unknown
        self.n, self.border, self.inner_order = n, border, inner[order]
        br, bc = band[rows], band[indices]
        in_band = (br >= 0) & (bc >= 0)
        offset = br[in_band] - bc[in_band]
        self.kl = int(max(offset.max(initial=0), 0))
        self.ku = int(max((-offset).max(initial=0), 0))
        self.usable = (self.kl + self.ku) < 0.25 * max(inner.size, 1) and inner.size > 0
        m = border.size
        border_index = np.full(n, -1)
        border_index[border] = np.arange(m)
        # where each stored entry goes: the band (LAPACK storage, column-major as gbtrf
        # wants it, so that it factors in place; in column order, to be written in one pass
        # through memory), B, C or D
        band_entries = np.flatnonzero(in_band)
        by_column = np.lexsort((br[band_entries], bc[band_entries]))
        self._band = band_entries[by_column]
        self._band_row, self._band_column = br[self._band], bc[self._band]
        # the stored diagonal entries and whose they are (a row may have none: the v0 row of
        # a bordered zero-drift system)
        self._diagonal = np.flatnonzero(in_band & (rows == indices))
        self._diagonal_row = br[self._diagonal]
        self._border_diagonal = np.flatnonzero((br < 0) & (rows == indices))
        self._border_diagonal_row = border_index[rows[self._border_diagonal]]
        self._band_shape = (2 * self.kl + self.ku + 1, inner.size)
        # the border blocks' stored entries and their (row, column) in B, C and D
        right = (br >= 0) & (bc < 0)
        self._B = (np.flatnonzero(right), br[right], border_index[indices[right]])
        below = (br < 0) & (bc >= 0)
        # C's stored columns only: the border couples to a few band unknowns (a pulley to
        # its contact points), and the band solutions it multiplies decay along the band
        # into subnormal numbers, slow in a full-length product
        self._C_columns, column = np.unique(bc[below], return_inverse=True)
        self._C = (np.flatnonzero(below), border_index[rows[below]], column)
        corner = (br < 0) & (bc < 0)
        self._D = (np.flatnonzero(corner), border_index[rows[corner]],
                   border_index[indices[corner]])
        self.m = m

    def factor(self, data):
        return _Factors(self, data)


class _Factors:
    def __init__(self, solver, data):
        self.s = s = solver
        ni = s._band_shape[1]
        self.inner_scale = equilibrating(ni, s._diagonal_row, data, s._diagonal)
        band = np.empty(s._band_shape, order="F")
        fill_band(data, s._band, s._band_row, s._band_column, self.inner_scale, s.kl, s.ku,
                  band)
        self.lu, self.piv, info = dgbtrf(band, s.kl, s.ku, overwrite_ab=True)
        if info != 0:
            raise SingularMatrix(f"band factorisation failed (info {info})")
        if s.m:
            self.border_scale = equilibrating(s.m, s._border_diagonal_row, data,
                                              s._border_diagonal)
            B, self.C, D = (np.empty((ni, s.m)), np.empty((s.m, s._C_columns.size)),
                            np.empty((s.m, s.m)))
            fill_block(data, *s._B, self.inner_scale, self.border_scale, B)
            fill_block(data, *s._C, self.border_scale, self.inner_scale[s._C_columns], self.C)
            fill_block(data, *s._D, self.border_scale, self.border_scale, D)
            self.Z = self._band_solve(B)
            schur, summed = schur_complement(D, self.C, self.Z, s._C_columns)
            self.schur_inverse, regular = small_inverse(schur, SCHUR_PIVOT_TOLERANCE * summed)
            if not regular:
                raise SingularMatrix("the border's Schur complement is singular")

    def _band_solve(self, rhs):
        x, info = dgbtrs(self.lu, self.s.kl, self.s.ku, rhs, self.piv)
        return x

    def solve(self, b):
        s = self.s
        y = self._band_solve(b[s.inner_order] * self.inner_scale)
        x = np.empty(s.n)
        if s.m:
            xb = border_solve(self.schur_inverse, b[s.border] * self.border_scale, self.C,
                              s._C_columns, self.Z, y)
            x[s.border] = xb * self.border_scale
        x[s.inner_order] = y * self.inner_scale
        return x


def _band_order(graph):
    """A reverse Cuthill-McKee ordering of the graph's unknowns in which unknowns of one
    pattern (a node's coordinates) stay together in their given order: RCM of the graph of
    these groups.  RCM alone reverses them too, slopes before positions, and in that order
    gbtrf's partial pivoting swaps 2-5 times as many rows of a belt's Jacobian (on 10,000
    elements 28,700 against 12,300 of 40,000 rows, on 1,000 elements 2,200 against 440 of
    4,000), each swap widening the rank-one update of the rows below it."""
    n = graph.shape[0]
    pattern = (graph + graph.T + sp.eye(n, format="csr")).tocsr()
    pattern.sort_indices()
    groups = {}
    group = np.array([groups.setdefault(pattern.indices[a:b].tobytes(), len(groups))
                      for a, b in zip(pattern.indptr[:-1], pattern.indptr[1:])])
    member = sp.csr_matrix((np.ones(n), (np.arange(n), group)), shape=(n, len(groups)))
    quotient = (member.T @ pattern @ member).tocsr()
    rank = np.empty(len(groups), dtype=np.int64)
    rank[reverse_cuthill_mckee(quotient, symmetric_mode=True)] = np.arange(len(groups))
    return np.lexsort((np.arange(n), rank[group]))


class SuperLU:
    """General sparse LU (scipy's SuperLU), for patterns without a narrow band."""

    def __init__(self, indptr, indices, n):
        self.indptr, self.indices, self.n = indptr, indices, n

    def factor(self, data):
        J = sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
        try:
            return spla.splu(J.tocsc())
        except RuntimeError as err:                       # "Factor is exactly singular"
            raise SingularMatrix(str(err)) from None


def solver_for(indptr, indices, n):
    banded = BandedBordered(indptr, indices, n)
    return banded if banded.usable else SuperLU(indptr, indices, n)
