"""Point loads at nodes: dead forces, moments and follower forces (SI: N, N m).

A moment M at a node does work M * theta, with theta = atan2(r'_y, r'_x) the tangent angle, so
its generalised force acts on the slope DOFs: M dtheta/dr' = M (r')^perp / |r'|^2.  A follower
force keeps its components along the local tangent t = r'/|r'| and normal n = t^perp: given as
a vector F in the reference configuration, it is F_t t + F_n n with F_t = F . t0, F_n = F . n0.
Both depend on the slope DOFs, so they contribute a (non-symmetric for the follower) tangent.
"""
from dataclasses import dataclass

import numpy as np

from .elastica import perp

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


class GaugeSpring:
    """A very soft spring along the reference tangent at one node, for steady solves only.

    A free belt loop around frictionless (or, in a steady state, creeping) pulleys can slide
    along its own path at no cost: the steady equations are singular in that direction (and
    for the transport element the same motion is the configuration drifting through the mesh).
    This spring fixes that gauge; it is ``steady_only`` (the model skips it in dynamic
    evaluations).  Its stiffness (1 % of EA per belt length in scenes) keeps the drift at
    micrometres; the force it has to supply, reported by ``force`` and in summary.json, is
    what the discretisation leaves unbalanced along the belt (1e-5 N in the paper's drive).
    """

    n_dofs = 0
    steady_only = True

    def __init__(self, node, stiffness):
        self.node, self.stiffness = int(node), float(stiffness)
        self.first_dof = None

    def blocks(self, model):
        return []

    def setup(self, model):
        mesh = model.mesh
        self.dofs = np.array([mesh.dof("rx", self.node), mesh.dof("ry", self.node)])
        slope = model.reference[[mesh.dof("drx", self.node), mesh.dof("dry", self.node)]]
        self.direction = slope / np.linalg.norm(slope)
        self.anchor = model.reference[self.dofs]
        self._positions = model.pattern.positions(self.dofs[:, None], self.dofs[None, :])
        self._matrix = self.stiffness * np.outer(self.direction, self.direction)

    def initial_dofs(self):
        return np.zeros(0)

    def breakpoints(self):
        return set()

    def energies(self, model, q_full, v_full, t):
        return {}

    def force(self, q_full):
        """Spring force along the tangent [N]."""
        return float(self.stiffness * self.direction @ (q_full[self.dofs] - self.anchor))

    def add(self, model, s, acc):
        acc.residual[self.dofs] += self._matrix @ (s.q[self.dofs] - self.anchor)
        if acc.jacobian:
            acc.add("K", self._positions, self._matrix)
