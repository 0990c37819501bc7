"""The belt mesh: a scikit-fem line mesh in the reference arc length x with a vector Hermite basis.

Nodal DOFs are the ANCF coordinates of eq 9, (rx, ry, drx, dry) = (r, r') at the node.  An open
belt with N elements has N + 1 nodes; a closed belt (a loop) has N nodes and its last element
runs from the last node back to node 0, through scikit-fem's periodic ``MeshLine1DG``.
"""
import numpy as np
from skfem import Basis, ElementVector, MeshLine, MeshLine1DG

from .element import ElementLineHermiteLocal, hermite_shape

DOF_NAMES = ("rx", "ry", "drx", "dry")


class BeltMesh:
    """Nodes at reference arc lengths ``x`` [m], open (a span) or closed (a loop of that length).

    For a closed mesh ``x`` lists the N distinct nodes and ``length`` is the loop length
    (x[0] + length is the same point as x[0]).  ``intorder`` is the polynomial degree the
    Gauss rule integrates exactly (7: four points per element, exact for the mass matrix).
    """

    def __init__(self, x, closed=False, length=None, intorder=7):
        x = np.asarray(x, dtype=float)
        if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)):
            raise ValueError("mesh nodes must be a 1D array of at least two finite arc lengths")
        if np.any(np.diff(x) <= 0.0):
            raise ValueError("mesh nodes must be strictly increasing in arc length")
        self.closed = bool(closed)
        if self.closed:
            if length is None or not length > x[-1] - x[0]:
                raise ValueError("a closed mesh needs its loop length, longer than x[-1] - x[0]")
            self.length = float(length)
            ends = np.append(x, x[0] + self.length)
            self.skfem_mesh = MeshLine1DG.periodic(MeshLine(ends), np.array([x.size]), np.array([0]))
        else:
            self.length = float(x[-1] - x[0])
            self.skfem_mesh = MeshLine(x)
        self.x = x
        self.element = ElementVector(ElementLineHermiteLocal(), 2)
        self.basis = Basis(self.skfem_mesh, self.element, intorder=intorder)
        edges = np.append(x, x[0] + self.length) if self.closed else x
        self.element_start = edges[:-1]
        self.element_length = np.diff(edges)
        self.nodal_dofs = self.basis.nodal_dofs            # (4, nodes): rows rx, ry, drx, dry
        self.element_dofs = self.basis.element_dofs        # (8, elements), local order of eq 10

    @classmethod
    def uniform(cls, length, elements, closed=False, start=0.0, **kwargs):
        if int(elements) != elements or elements < 1:
            raise ValueError(f"a mesh needs a positive whole number of elements, got {elements!r}")
        nodes = start + np.linspace(0.0, length, int(elements) + 1)
        if closed:
            return cls(nodes[:-1], closed=True, length=length, **kwargs)
        return cls(nodes, **kwargs)

    @property
    def n_nodes(self):
        return self.x.size

    @property
    def n_elements(self):
        return self.element_length.size

    @property
    def n_dofs(self):
        return self.basis.N

    def dof(self, name, node):
        """Global index of DOF ``name`` (one of rx, ry, drx, dry) at ``node``."""
        return int(self.nodal_dofs[DOF_NAMES.index(name), node])

    def node_at(self, x, tol=1e-9):
        """Index of the node at reference arc length ``x``."""
        if self.closed:
            half = 0.5 * self.length
            dist = np.abs(np.mod(x - self.x + half, self.length) - half)
        else:
            dist = np.abs(self.x - x)
        node = int(np.argmin(dist))
        if dist[node] > tol * max(self.length, 1.0):
            raise ValueError(f"no mesh node at x = {x} m")
        return node

    def nodal_values(self, path):
        """DOF vector with r and r' of ``path`` at the nodes (the reference configuration)."""
        q = np.zeros(self.n_dofs)
        s = self.x - self.x[0]
        r, t = path.point(s), path.tangent(s)
        for row, values in enumerate((r[0], r[1], t[0], t[1])):
            q[self.nodal_dofs[row]] = values
        return q

    def locate(self, x):
        """Element index and reference coordinate s in [0, 1] of arc lengths ``x``."""
        x = np.asarray(x, dtype=float)
        rel = x - self.x[0]
        if self.closed:
            rel = np.mod(rel, self.length)
        elif np.any(rel < -1e-12 * self.length) or np.any(rel > self.length * (1 + 1e-12)):
            raise ValueError("points outside the mesh")
        edges = self.element_start - self.x[0]
        element = np.clip(np.searchsorted(edges, rel, side="right") - 1, 0, self.n_elements - 1)
        s = (rel - edges[element]) / self.element_length[element]
        return element, np.clip(s, 0.0, 1.0)

    def sample(self, points_per_element):
        """Arc lengths that sample every element at ``points_per_element`` equal steps (and the end)."""
        s = np.arange(points_per_element) / points_per_element
        x = (self.element_start[:, None] + self.element_length[:, None] * s).ravel()
        return x if self.closed else np.append(x, self.x[-1])

    def evaluate(self, q, x, derivatives=2):
        """r and its x-derivatives at arc lengths ``x``: list of arrays of shape (2, len(x))."""
        element, s = self.locate(x)
        shapes = hermite_shape(s, self.element_length[element])
        local = q[self.element_dofs[:, element]].reshape(4, 2, -1)     # (function, component, point)
        return [np.einsum("kcp,kp->cp", local, shapes[d]) for d in range(derivatives + 1)]
