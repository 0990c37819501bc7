"""Weight of the belt: the generalised force int rhoA g . S_i dx (``forms.gravity``), an
external force (it enters the residual with a minus sign), scaled by the load factor."""
import numpy as np

from .. import forms
from .base import Term


class Gravity(Term):
    """Uniform gravity g = (gx, gy) [m/s^2]."""

    name = "gravity"

    def __init__(self, g):
        super().__init__()
        self.g = np.asarray(g, dtype=float)
        if self.g.shape != (2,):
            raise ValueError(f"gravity must be two numbers (gx, gy), got {g!r}")

    def setup(self, model):
        self.vector = np.zeros(model.n_full)
        self.vector[:model.n_belt] = forms.gravity.assemble(
            model.mesh.basis, rhoA=model.section.rhoA, gx=self.g[0], gy=self.g[1])

    def add(self, model, s, acc):
        acc.residual -= s.load * self.vector

    def energies(self, model, q_full, v_full, t):
        return {"gravity": -float(self.vector @ q_full)}

    def describe(self):
        return f"gravity: rhoA g, g = ({self.g[0]:g}, {self.g[1]:g}) m/s^2"
