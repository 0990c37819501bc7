"""A gauge spring for the steady equations of a free belt loop."""
import numpy as np

from .base import Term


class GaugeSpring(Term):
    """A very soft spring along the reference tangent at one node, for steady solves only.

    A free belt loop around frictionless (or, in a steady state, creeping) pulleys can slide
    along its own path at no cost: the steady equations are singular in that direction (and
    for the transport element the same motion is the configuration drifting through the mesh).
    This spring fixes that gauge; it is ``steady_only`` (the model skips it in dynamic
    evaluations).  Its stiffness (1 % of EA per belt length in scenes) keeps the drift at
    micrometres; the force it has to supply, reported by ``force`` and in summary.json, is
    what the discretisation leaves unbalanced along the belt (1e-5 N in the paper's drive).
    """

    name = "gauge"
    steady_only = True

    def __init__(self, node, stiffness):
        super().__init__()
        self.node, self.stiffness = int(node), float(stiffness)

    def setup(self, model):
        mesh = model.mesh
        self.position_dofs = np.array([mesh.dof("rx", self.node), mesh.dof("ry", self.node)])
        slope = model.reference[[mesh.dof("drx", self.node), mesh.dof("dry", self.node)]]
        self.direction = slope / np.linalg.norm(slope)
        self.anchor = model.reference[self.position_dofs]
        self._positions = model.pattern.positions(self.position_dofs[:, None], self.position_dofs[None, :])
        self._matrix = self.stiffness * np.outer(self.direction, self.direction)

    def force(self, q_full):
        """Spring force along the tangent [N]."""
        return float(self.stiffness * self.direction @ (q_full[self.position_dofs] - self.anchor))

    def add(self, model, s, acc):
        acc.residual[self.position_dofs] += self._matrix @ (s.q[self.position_dofs] - self.anchor)
        if acc.jacobian:
            acc.add("K", self._positions, self._matrix)

    def describe(self):
        return (f"gauge spring (steady solves only): node {self.node}, "
                f"{self.stiffness:.3g} N/m along the belt")
