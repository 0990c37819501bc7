"""Transport terms of the axially moving element: rhoA (2 v0 r'_t + v0^2 r'') (eq 30), or the
same from eq 29 with its surface terms, plus (dv0/dt) G_1 q for a time-dependent speed (see
``skfem_belt.transport``).

    eq 30:  G = G_1 = int rhoA S_j' . S_i,   T = T_1 = int rhoA S_j'' . S_i
    eq 29:  G = (G_1 - G_1^T) / 2 + surface,  T = -int rhoA S_j' . S_i' + surface

Both give the same discrete equations (``tests/test_transport_forms.py``); eq 29 needs no
second derivative of the test function's partner and carries the in/outflow surface terms
of an open span explicitly.
"""
from skfem import FacetBasis

from .. import forms
from .base import Term
from .inertia import BeltInertia

FORMS = ("eq30", "eq29")


class TransportInertia(Term):
    """2 v0 G r_t + v0^2 T r + (dv0/dt) G r, the transport speed v0 from ``state.v0``."""

    name = "transport"

    def __init__(self, form="eq30"):
        super().__init__()
        if form not in FORMS:
            raise ValueError(f"transport form must be 'eq30' or 'eq29', got {form!r}")
        self.form = form

    def setup(self, model):
        rhoA = model.section.rhoA
        if self.form == "eq30":
            self.gyroscopic_matrix = model.belt_matrix(forms.gyroscopic, rhoA=rhoA)
            self.stiffness_matrix = model.belt_matrix(forms.transport_stiffness, rhoA=rhoA)
        else:
            self.gyroscopic_matrix = 0.5 * model.belt_matrix(forms.gyroscopic_eq29, rhoA=rhoA)
            self.stiffness_matrix = model.belt_matrix(forms.transport_stiffness_eq29, rhoA=rhoA)
            if not model.mesh.closed:
                facets = FacetBasis(model.mesh.skfem_mesh, model.mesh.element)
                self.gyroscopic_matrix = self.gyroscopic_matrix + model.embed(
                    0.5 * forms.gyroscopic_eq29_surface.assemble(facets, rhoA=rhoA))
                self.stiffness_matrix = self.stiffness_matrix + model.embed(
                    forms.transport_stiffness_eq29_surface.assemble(facets, rhoA=rhoA))
        self._gyroscopic_data = model.pattern.data_of(self.gyroscopic_matrix)
        self._stiffness_data = model.pattern.data_of(self.stiffness_matrix)

    def add(self, model, s, acc):
        if s.v0 == 0.0 and s.dv0 == 0.0:
            return
        acc.add_product(self.gyroscopic_matrix, s.v, 2.0 * s.v0)
        acc.add_product(self.stiffness_matrix, s.q, s.v0**2)
        acc.add_product(self.gyroscopic_matrix, s.q, s.dv0)
        acc.add_data("C", self._gyroscopic_data, 2.0 * s.v0)
        acc.add_data("K", self._stiffness_data, s.v0**2)
        acc.add_data("K", self._gyroscopic_data, s.dv0)

    def energies(self, model, q_full, v_full, t):
        """transport: the kinetic energy of the mesh points, 1/2 q_t . M q_t, less the
        material's (``BeltInertia``'s, eq 19).  The discrete equations balance the energy in
        mesh-point velocities (see ``balance``); with this the energy columns sum to it, while
        kinetic_energy stays the material's."""
        inertia = model.term_of(BeltInertia)
        if inertia is None:
            return {}
        mesh_points = 0.5 * float(v_full @ (inertia.matrix @ v_full))
        return {"transport": mesh_points - inertia.energies(model, q_full, v_full, t)["kinetic"]}

    def history(self, model, q_full, v_full, t):
        """v0: the transport speed [m/s] (steered by ``drift.DriftControl`` when it follows a
        pulley)."""
        return {"v0": model.speed(t)[0]}

    def describe(self):
        return f"transport ({self.form.replace('eq', 'eq ')}): rhoA (2 v0 r'_t + v0^2 r'')"
