"""Fast assembly of the forms that run in every Newton iteration.

The integrals are those of ``forms.py`` (elastic force and tangent of eq 39, material damping).
The shape functions are tabulated once per mesh as a strain operator B (generalised strain g
at each quadrature point from the 8 element DOFs), so that every integral is a batched product
over elements and quadrature points: f_e = sum_q B^T dw/dg, K_e = sum_q B^T d2w/dg2 B.  The
elastica force and tangent, which run in every Newton iteration, are compiled loops
(``compiled.py``); damping uses the numpy functions of ``elastica.py``.  This avoids
scikit-fem's per-basis-function Python loop; ``tests/test_kernels.py`` holds the paths equal
to 1e-12.
"""
import numpy as np

from .compiled import apply_operator, elastica_elements
from .elastica import damping_density
from .element import hermite_shape


class ElementTables:
    """Strain operators of a mesh at its quadrature points (those of ``mesh.basis``)."""

    def __init__(self, mesh):
        basis = mesh.basis
        self.dofs = mesh.element_dofs                     # (8, nel), local order (function, component)
        self.weights = basis.dx                           # (nel, nq), Gauss weight * |J|
        s = basis.X[0]
        N, dN, ddN, dddN = hermite_shape(s[None, :], mesh.element_length[:, None])
        self.shape_values = N                             # (4, nel, nq)
        self.dN = np.ascontiguousarray(np.moveaxis(dN, 0, -1))    # (nel, nq, 4), compiled loops
        self.ddN = np.ascontiguousarray(np.moveaxis(ddN, 0, -1))
        self.element_dofs = np.ascontiguousarray(self.dofs.T)     # (nel, 8)
        self.strain_operator = self._operator(dN, ddN)    # g = B q_e: (nel, nq, 4, 8)
        self.slope_operator = np.ascontiguousarray(self.strain_operator[:, :, :2])
        self._strain_operator_T = np.ascontiguousarray(np.swapaxes(self.strain_operator, -1, -2))
        self.shift_operator = self._operator(ddN, dddN)   # (r'', r''') = B' q_e
        self.value_operator = np.ascontiguousarray(self._operator(N, dN)[:, :, :2])  # r = N q_e
        self.n_elements, self.n_points = self.weights.shape

    @staticmethod
    def _operator(first, second):
        """Operator from local DOFs (function k, component c) to (first_c, second_c)."""
        n_fun, nel, nq = first.shape
        B = np.zeros((nel, nq, 4, n_fun, 2))
        for c in range(2):
            B[:, :, c, :, c] = np.moveaxis(first, 0, -1)
            B[:, :, 2 + c, :, c] = np.moveaxis(second, 0, -1)
        return B.reshape(nel, nq, 4, 2 * n_fun)

    def strain(self, q):
        """Generalised strain g (4, nel, nq) of configuration q."""
        return self._apply(self.strain_operator, q)

    def shift(self, q):
        return self._apply(self.shift_operator, q)

    def values(self, q):
        """r at the quadrature points (2, nel, nq)."""
        return self._apply(self.value_operator, q)

    def slopes(self, q):
        """r' at the quadrature points (2, nel, nq)."""
        return self._apply(self.slope_operator, q)

    def _apply(self, operator, q):
        """operator (nel, nq, k, 8) applied to the element DOFs of q: (k, nel, nq), a compiled
        loop (einsum's generic one took 74 of an observer row's 490 us on the paper's mesh)."""
        return apply_operator(operator, q, self.dofs)

    def integrate_vector(self, stress, operator=None):
        """Element vectors (nel, 8) of sum_q w B^T stress, stress of shape (4, nel, nq)."""
        B = self.strain_operator if operator is None else operator
        return np.einsum("eqgi,eqg->ei", B, np.moveaxis(stress * self.weights, 0, -1))

    def integrate_matrix(self, D, right=None):
        """Element matrices (nel, 8, 8) of sum_q w B^T D B_right, D of shape (4, 4, nel, nq)."""
        Br = self.strain_operator if right is None else right
        DW = np.moveaxis(D * self.weights, (0, 1), (-2, -1))          # (nel, nq, 4, 4)
        return (self._strain_operator_T @ (DW @ Br)).sum(axis=1)

    def gather(self, element_vectors, n_dofs):
        """Global vector of summed element vectors (nel, 8)."""
        return np.bincount(self.dofs.T.ravel(), weights=element_vectors.ravel(), minlength=n_dofs)

    def integrate(self, density):
        """Integral over the belt of a density given at the quadrature points (nel, nq)."""
        return float(np.sum(density * self.weights))


class ElasticKernel:
    """Elastica force and tangent (eq 39) of a mesh: compiled loops (``compiled.py``)."""

    def __init__(self, tables, section, K0):
        self.tables = tables
        self.EA, self.EI = section.EA, section.EI
        self.K0 = K0                                      # scalar or (nel, nq)
        shape = tables.weights.shape
        self._fe = np.zeros((shape[0], 8))
        self._ke = np.zeros((shape[0], 8, 8))
        self._table = (None, None)

    def _curvature(self, K0):
        """K0 at the quadrature points as the kernel wants it, (nel, nq) contiguous; kept for
        the next call with the same K0 (every Newton iteration after the release)."""
        K0 = self.K0 if K0 is None else K0
        if self._table[0] is not K0:
            table = np.broadcast_to(np.asarray(K0, dtype=float), self.tables.weights.shape)
            self._table = (K0, np.ascontiguousarray(table))
        return self._table[1]

    def energy(self, q, K0=None):
        """Strain energy W_I of eq 38 [J]."""
        t = self.tables
        return elastica_elements(q[t.element_dofs], t.dN, t.ddN, t.weights, self.EA, self.EI,
                                 self._curvature(K0), False, self._fe,
                                 self._ke)

    def force_and_tangent(self, q, tangent=True, K0=None):
        """Element force vectors (nel, 8) and tangent matrices (nel, 8, 8) or None; the arrays
        are reused by the next call."""
        t = self.tables
        elastica_elements(q[t.element_dofs], t.dN, t.ddN, t.weights, self.EA, self.EI,
                          self._curvature(K0), tangent, self._fe, self._ke)
        return self._fe, (self._ke if tangent else None)


class DampingKernel:
    """Strain-rate damping force, its velocity matrix and stiffness (``forms.damping_*``)."""

    def __init__(self, tables, section):
        self.tables = tables
        self.d_EA, self.d_EI = section.damping_EA, section.damping_EI

    def force_and_matrices(self, q, qdot, v0, tangent=True):
        t = self.tables
        rate = t.strain(qdot) + v0 * t.shift(q)
        s, ds_drate, ds_dg = damping_density(t.strain(q), rate, self.d_EA, self.d_EI)
        fe = t.integrate_vector(s)
        if not tangent:
            return fe, None, None
        Ce = t.integrate_matrix(ds_drate)
        Ke = t.integrate_matrix(ds_dg)
        if v0 != 0.0:
            Ke = Ke + v0 * t.integrate_matrix(ds_drate, right=t.shift_operator)
        return fe, Ke, Ce


def material_velocity(tables, qdot, q, v0):
    """Velocity of the material at the quadrature points, r_t + v0 r' (eq 6): (2, nel, nq)."""
    return tables.values(qdot) + v0 * tables.slopes(q)

