"""Elastica forces of eq 39: dW_I/dq_i = int (EA eps deps/dq_i + EI (K - K0) dK/dq_i) dx.

Assembled by the compiled kernel (``assembly = "fast"``) or by the scikit-fem forms
``forms.elastic_force`` / ``forms.elastic_tangent`` (``assembly = "forms"``);
``tests/test_kernels.py`` holds the two equal.
"""
import numpy as np

from .. import forms
from ..kernels import ElasticKernel
from .base import Term

ASSEMBLIES = ("fast", "forms")


def check_assembly(assembly):
    if assembly not in ASSEMBLIES:
        raise ValueError(f"assembly must be 'fast' or 'forms', got {assembly!r}")
    return assembly


class Elastica(Term):
    """Axial and bending forces with reference curvature K0 [1/m] (a number or a callable of
    the reference arc length x).  ``K0_release = (t0, t1)`` releases K0 linearly to zero
    between these times [s] (a smooth start from a stress-free wrapped configuration); steady
    evaluations use K0 = 0 then."""

    name = "elastica"

    def __init__(self, K0=0.0, K0_release=None, assembly="fast"):
        super().__init__()
        if not (callable(K0) or np.ndim(K0) == 0):
            raise ValueError("K0 must be a number or a callable of the reference arc length x")
        self.K0_function = K0
        self.K0_release = None if K0_release is None else tuple(float(v) for v in K0_release)
        if self.K0_release is not None and not self.K0_release[1] > self.K0_release[0] >= 0.0:
            raise ValueError(f"K0_release needs 0 <= t0 < t1, got {K0_release}")
        self.assembly = check_assembly(assembly)

    def setup(self, model):
        basis = model.mesh.basis
        self.K0 = (np.asarray(self.K0_function(basis.global_coordinates()[0]), dtype=float)
                   if callable(self.K0_function) else float(self.K0_function))
        self.kernel = ElasticKernel(model.tables, model.section, self.K0)
        self._in_force = (1.0, self.K0)

    def curvature_factor(self, t, load=1.0):
        """How much of the reference curvature K0 is in force at time t.  A steady evaluation
        (t None) releases it with the load factor: 1 - load, so that static load stepping
        starts from the stress-free wrapped configuration (in equilibrium at load 0) and ends
        released; a released belt at load 0, free to spring off its pulleys, would leave
        Newton without a start."""
        if self.K0_release is None:
            return 1.0
        if t is None:
            return 1.0 - load
        t0, t1 = self.K0_release
        return min(max((t1 - t) / (t1 - t0), 0.0), 1.0)

    def reference_curvature(self, x, t=None):
        """K0 at reference arc lengths x, as in force at time t [1/m]."""
        K0 = self.K0_function(x) if callable(self.K0_function) else self.K0_function
        return K0 * self.curvature_factor(t)

    def _K0_at(self, t, load=1.0):
        """K0 in force, the same object while its factor is (the kernel keeps its table)."""
        factor = self.curvature_factor(t, load)
        if factor != self._in_force[0]:
            self._in_force = (factor, self.K0 if factor == 1.0 else factor * self.K0)
        return self._in_force[1]

    def add(self, model, s, acc):
        fe, Ke = self.element_arrays(model, s.q[:model.n_belt], acc.jacobian, s.t, s.load)
        acc.add_element_forces(model.tables.element_dofs, fe)
        if Ke is not None:
            acc.add("K", model.element_positions, Ke)

    def element_arrays(self, model, q, jacobian, t=None, load=1.0):
        """Element forces (nel, 8) and tangents (nel, 8, 8) or None at belt DOFs q."""
        K0 = self._K0_at(t, load)
        if self.assembly == "fast":
            return self.kernel.force_and_tangent(q, jacobian, K0)
        basis = model.mesh.basis
        w = dict(r=basis.interpolate(q), EA=model.section.EA, EI=model.section.EI, K0=K0)
        fe = forms.elastic_force.elemental(basis, **w).tolocal()
        Ke = (forms.elastic_tangent.elemental(basis, **w).tolocal().transpose(0, 2, 1)
              if jacobian else None)
        return fe, Ke

    def strain_energy(self, q, t):
        """Strain energy [J] at belt DOFs q against the reference curvature in force at t."""
        return self.kernel.energy(q, self._K0_at(t))

    def energies(self, model, q_full, v_full, t):
        return {"strain": self.strain_energy(q_full[:model.n_belt], t)}

    def describe(self):
        release = (f", K0 released over {self.K0_release[0]:g}-{self.K0_release[1]:g} s"
                   if self.K0_release else "")
        curved = "K0 from the path" if callable(self.K0_function) else f"K0 = {self.K0_function:g} 1/m"
        return f"elastica (eq 39, {self.assembly} assembly): EA eps, EI (K - K0), {curved}{release}"
