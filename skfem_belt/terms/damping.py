"""Material (strain-rate) damping: int (d_EA eps_dot deps/dq_i + d_EI K_dot dK/dq_i) dx with
material rates (``forms.damping_force``).  Not in the paper; as in peer codes."""
from .. import forms
from ..kernels import DampingKernel
from .base import Term
from .elastic import check_assembly


class MaterialDamping(Term):
    """Damping with the section's d_EA [N s] and d_EI [N m^2 s]; the material rate of the
    strains includes v0 times their x-derivative."""

    name = "damping"

    def __init__(self, assembly="fast"):
        super().__init__()
        self.assembly = check_assembly(assembly)

    def setup(self, model):
        self.kernel = DampingKernel(model.tables, model.section)

    def add(self, model, s, acc):
        n = model.n_belt
        fd, Kd, Cd = self.element_arrays(model, s.q[:n], s.v[:n], s.v0, acc.jacobian)
        acc.add_element_forces(model.tables.element_dofs, fd)
        if acc.jacobian:
            acc.add("K", model.element_positions, Kd)
            acc.add("C", model.element_positions, Cd)

    def element_arrays(self, model, q, qdot, v0, jacobian):
        """Element forces, stiffness and velocity matrices (None without ``jacobian``)."""
        if self.assembly == "fast":
            return self.kernel.force_and_matrices(q, qdot, v0, jacobian)
        basis = model.mesh.basis
        w = dict(r=basis.interpolate(q), rdot=basis.interpolate(qdot), v0=v0,
                 d_EA=model.section.damping_EA, d_EI=model.section.damping_EI)
        fd = forms.damping_force.elemental(basis, **w).tolocal()
        if not jacobian:
            return fd, None, None
        Kd = forms.damping_stiffness.elemental(basis, **w).tolocal().transpose(0, 2, 1)
        Cd = forms.damping_matrix.elemental(basis, **w).tolocal().transpose(0, 2, 1)
        return fd, Kd, Cd

    def describe(self):
        return f"material damping ({self.assembly} assembly): d_EA eps_dot, d_EI K_dot"
