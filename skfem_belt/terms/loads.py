"""Point loads at nodes: dead forces, moments and follower forces (SI: N, N m); external
forces, scaled by the load factor.

A moment M at a node does work M * theta, with theta = atan2(r'_y, r'_x) the tangent angle, so
its generalised force acts on the slope DOFs: M dtheta/dr' = M (r')^perp / |r'|^2.  A follower
force keeps its components along the local tangent t = r'/|r'| and normal n = t^perp: given as
a vector F in the reference configuration, it is F_t t + F_n n with F_t = F . t0, F_n = F . n0.
Both depend on the slope DOFs, so they contribute a (non-symmetric for the follower) tangent.
"""
from dataclasses import dataclass

import numpy as np

from ..elastica import perp
from .base import Term

_ROT = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class NodalLoad:
    """Load at ``node``; ``force`` [N] (x, y), ``moment`` [N m] counter-clockwise."""

    node: int
    force: tuple = (0.0, 0.0)
    moment: float = 0.0
    follower: bool = False

    def generalised_force(self, slope, slope0):
        """Force on (r, r') of the node, 4-vector, and its derivative by (r, r'), 4 x 4."""
        f = np.zeros(4)
        df = np.zeros((4, 4))
        a = np.asarray(slope, dtype=float)
        m = a @ a
        if self.moment != 0.0:
            f[2:] += self.moment * perp(a) / m
            df[2:, 2:] += self.moment * (_ROT / m - 2.0 * np.outer(perp(a), a) / m**2)
        force = np.asarray(self.force, dtype=float)
        if self.follower:
            t0 = np.asarray(slope0, dtype=float) / np.linalg.norm(slope0)
            Ft, Fn = force @ t0, force @ perp(t0)
            stretch = np.sqrt(m)
            t = a / stretch
            dt = (np.eye(2) - np.outer(t, t)) / stretch
            f[:2] += Ft * t + Fn * perp(t)
            df[:2, 2:] += Ft * dt + Fn * _ROT @ dt
        else:
            f[:2] += force
        return f, df


class NodalLoads(Term):
    """The ``NodalLoad``s of a model: -lambda f(q) on the DOFs of their nodes."""

    name = "loads"

    def __init__(self, loads):
        super().__init__()
        self.loads = tuple(loads)

    def setup(self, model):
        self._dofs = [model.mesh.nodal_dofs[:, load.node] for load in self.loads]
        self._positions = [model.pattern.block_scatter(dofs[:, None])[0] for dofs in self._dofs]

    def add(self, model, s, acc):
        for load, dofs, positions in zip(self.loads, self._dofs, self._positions):
            f, df = load.generalised_force(s.q[dofs[2:]], model.reference[dofs[2:]])
            acc.residual[dofs] -= s.load * f
            if acc.jacobian:
                acc.add("K", positions, -s.load * df)

    def describe(self):
        kinds = ", ".join(f"node {l.node}: F = ({l.force[0]:g}, {l.force[1]:g}) N, "
                          f"M = {l.moment:g} N m{' (follower)' if l.follower else ''}"
                          for l in self.loads)
        return f"nodal loads: {kinds}"
