"""A fixed sparsity pattern for the Jacobians of a model, restricted to its free DOFs.

Every matrix a model produces (mass, gyroscopic, tangent, contact coupling) is stored as a data
vector on one CSR pattern, so that the Newton matrix cK K + cC C + cM M is a sum of vectors and
one CSR wrap, with no sparse-matrix algebra (and none of its Python overhead) per iteration.
Constrained DOFs are dropped when entries are scattered: the pattern holds J[free, free].
"""
import copy

import numpy as np
import scipy.sparse as sp


class Pattern:
    """CSR pattern over ``free`` DOFs of an ``n_full``-DOF system.

    ``blocks`` is a list of integer arrays of shape (k, n_blocks): each column lists the DOFs
    of a dense k-by-k block (an element, a contact point with its pulley) that may be non-zero.
    """

    def __init__(self, n_full, free, blocks):
        self.n_full = int(n_full)
        self.free = np.asarray(free, dtype=np.int64)
        self.reduced = np.full(self.n_full, -1, dtype=np.int64)
        self.reduced[self.free] = np.arange(self.free.size)
        self.n = self.free.size
        rows, cols = [np.arange(self.n)], [np.arange(self.n)]
        for dofs in blocks:
            r = self.reduced[dofs]
            rr = np.repeat(r[:, None, :], r.shape[0], axis=1)
            cc = np.repeat(r[None, :, :], r.shape[0], axis=0)
            keep = (rr >= 0) & (cc >= 0)
            rows.append(rr[keep])
            cols.append(cc[keep])
        keys = np.unique(np.concatenate(rows) * self.n + np.concatenate(cols))
        self.keys = keys
        self.nnz = keys.size
        self.indices = (keys % self.n).astype(np.int32)
        self.indptr = np.searchsorted(keys, np.arange(self.n + 1) * self.n).astype(np.int32)
        self.diagonal = self.positions(np.arange(self.n), np.arange(self.n), reduced=True)
        self._template = sp.csr_matrix((np.zeros(self.nnz), self.indices, self.indptr),
                                       shape=(self.n, self.n))

    def positions(self, rows, cols, reduced=False):
        """Index into the data vector of entries (rows, cols); ``nnz`` (a dump slot) if dropped."""
        rows, cols = np.asarray(rows), np.asarray(cols)
        if not reduced:
            rows, cols = self.reduced[rows], self.reduced[cols]
        key = rows * self.n + cols
        pos = np.searchsorted(self.keys, key)
        ok = (rows >= 0) & (cols >= 0) & (pos < self.nnz)
        ok[ok] = self.keys[pos[ok]] == key[ok]
        if np.any((rows >= 0) & (cols >= 0) & ~ok):
            raise ValueError("matrix entry outside the model's sparsity pattern")
        return np.where(ok, pos, self.nnz)

    def block_scatter(self, dofs):
        """Positions for dense blocks over ``dofs`` (k, n_blocks): an array (n_blocks, k, k)."""
        rows = np.broadcast_to(dofs.T[:, :, None], (dofs.shape[1],) + (dofs.shape[0],) * 2)
        cols = np.broadcast_to(dofs.T[:, None, :], rows.shape)
        return self.positions(rows, cols)

    def scatter(self, positions, values):
        """Data vector with ``values`` summed into ``positions`` (same shapes)."""
        return np.bincount(positions.ravel(), weights=values.ravel(), minlength=self.nnz + 1)[:-1]

    def data_of(self, matrix):
        """Data vector of a full (n_full x n_full) scipy matrix on this pattern."""
        coo = sp.coo_matrix(matrix)
        return self.scatter(self.positions(coo.row, coo.col), coo.data)

    def matrix(self, data):
        """The CSR matrix of a data vector (nnz floats), sharing the pattern's index arrays:
        a copy of a template, as scipy's constructor would check the index arrays again in
        every iteration (17 us, against 2 us for the copy)."""
        if data.shape != (self.nnz,):
            raise ValueError(f"a data vector of {self.nnz} entries, got shape {data.shape}")
        matrix = copy.copy(self._template)
        matrix.data = data
        return matrix

    def restrict(self, vector):
        """Free part of a full vector."""
        return vector[self.free]
