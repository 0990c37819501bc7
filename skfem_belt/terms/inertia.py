"""Belt inertia: the mass matrix of eq 30, int rhoA r_tt . S_i dx (``forms.mass``)."""
from .. import forms
from ..kernels import material_velocity
from .base import Term


class BeltInertia(Term):
    """M r_tt with M the mass matrix; its energy is the kinetic energy of the material (eq 19),
    whose velocity r_t + v0 r' (eq 6) includes the transport speed."""

    name = "inertia"
    analyses = frozenset({"dynamic", "modes"})

    def setup(self, model):
        self.matrix = model.belt_matrix(forms.mass, rhoA=model.section.rhoA)
        self.data = model.pattern.data_of(self.matrix)

    def add(self, model, s, acc):
        acc.add_product(self.matrix, s.a)
        acc.add_data("M", self.data)

    def energies(self, model, q_full, v_full, t):
        v0, _ = model.speed(t)
        n = model.n_belt
        velocity = material_velocity(model.tables, v_full[:n], q_full[:n], v0)
        return {"kinetic": 0.5 * model.section.rhoA
                * model.tables.integrate(velocity[0]**2 + velocity[1]**2)}

    def describe(self):
        return "inertia: rhoA r_tt (eq 30)"
