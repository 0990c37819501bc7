"""The discrete belt model: DOF layout, supports and the residual the solvers drive to zero.

    R(q, q_t, q_tt, t) = M q_tt + G(v0) q_t + f_int(q) + f_transport(q) + f_damp(q, q_t)
                         - lambda f_ext(q) + (terms: contact, pulleys) = 0

with M, G, f_transport from eq 30 (plus dv0/dt G_1 q for a time-dependent speed, see
``transport.py``), f_int from eq 39 and lambda the load factor of static load stepping.

Solvers see only ``evaluate`` on the vector of *free* DOFs: supported DOFs are eliminated
(their values are prescribed) and every Jacobian is a data vector on one ``Pattern``.  Terms
that bring DOFs of their own (pulley rotations) append them after the belt DOFs.
"""
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import FacetBasis

from . import forms
from .compiled import scatter_elements
from .kernels import DampingKernel, ElasticKernel, ElementTables, material_velocity
from .mesh import DOF_NAMES
from .pattern import Pattern


@dataclass(frozen=True)
class Support:
    """Fixed DOFs at ``node``: a subset of rx, ry, drx, dry.

    Fixed positions move by ``displacement`` [m] from the reference (scaled by the load factor in
    statics); fixed slopes keep their reference value.  Fixing both slope components fixes the
    slope vector r' itself, its length (the stretch |r'| = 1) included: for a clamp that fixes
    only the direction of a belt along x, fix ["rx", "ry", "dry"].
    """

    node: int
    fix: tuple
    displacement: tuple = (0.0, 0.0)

    def __post_init__(self):
        bad = [d for d in self.fix if d not in DOF_NAMES]
        if bad or not self.fix:
            raise ValueError(f"support fix must list DOFs among {DOF_NAMES}, got {self.fix!r}")


class Accumulator:
    """What the model's pieces add up: a full residual and the Jacobian's data vectors.

    The Jacobian is wanted either combined, cK dR/dq + cC dR/dq_t + cM dR/dq_tt in one data
    vector, or ``separate`` (one vector per kind).  Pieces add to ``target(kind)``, a data
    vector (with a dump slot at index nnz for entries of fixed DOFs) and the factor that their
    kind carries; a factor of 0 means the piece is not needed.
    """

    def __init__(self, n_full, nnz, jacobian, coefficients=(1.0, 0.0, 0.0), separate=False):
        self.residual = np.zeros(n_full)
        self.jacobian = jacobian
        self.nnz = nnz
        if not jacobian:
            self.data, self.factor = {}, {"K": 0.0, "C": 0.0, "M": 0.0}
        elif separate:
            self.data = {k: np.zeros(nnz + 1) for k in "KCM"}
            self.factor = {"K": 1.0, "C": 1.0, "M": 1.0}
        else:
            shared = np.zeros(nnz + 1)
            self.data = {k: shared for k in "KCM"}
            self.factor = dict(zip("KCM", coefficients))

    def target(self, kind):
        return self.data.get(kind), self.factor[kind]

    def add(self, kind, positions, values):
        """Add values at pattern positions (arrays of the same shape)."""
        data, c = self.target(kind)
        if c != 0.0:
            data += np.bincount(positions.ravel(), weights=c * np.ravel(values),
                                minlength=self.nnz + 1)

    def add_data(self, kind, vector, scale=1.0):
        """Add a matrix given as a data vector on the pattern, times ``scale``."""
        data, c = self.target(kind)
        if c * scale != 0.0:
            data[:self.nnz] += (c * scale) * vector


@dataclass
class State:
    """Full DOF vectors and the parameters they are evaluated at.

    ``t`` is None for a *steady* evaluation (statics, stationary states, their linearisation):
    every prescribed function of time takes its final value and has zero rate; prescribed
    displacements are scaled by ``load`` and prescribed speeds (driven pulleys, and v0 unless
    given explicitly) by ``speed``.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: float
    load: float
    v0: float
    dv0: float
    speed: float = 1.0
    torque: float = None           # steady load torques: this fraction of their final value
    active: np.ndarray = None      # frozen branches of switching terms (see ``branches``)


class BeltModel:
    """A belt: mesh, section, reference configuration, supports, loads, transport and terms.

    Parameters
    ----------
    mesh : BeltMesh
    section : Section
    reference : DOF vector of the reference configuration (``mesh.nodal_values(path)``)
    K0 : reference curvature [1/m], a number or a callable of the reference arc length x
    supports, loads : sequences of ``Support`` and ``loads.NodalLoad``
    gravity : (gx, gy) [m/s^2] or None
    transport : ``transport.Transport`` or None (the standard Lagrangian element)
    terms : further force terms with the ``Term`` protocol (contact, pulleys)
    assembly : "fast" (vectorised kernels) or "forms" (scikit-fem forms each iteration)
    transport_form : "eq30" or "eq29" (the matrices of eq 29 with its surface terms)
    path : the reference path, kept for output (optional)
    K0_release : (t0, t1): K0 is released linearly to zero between these times [s] (a smooth
        start from a stress-free wrapped configuration); steady evaluations use K0 = 0 then
    """

    def __init__(self, mesh, section, reference, *, K0=0.0, supports=(), loads=(), gravity=None,
                 transport=None, terms=(), assembly="fast", transport_form="eq30", path=None,
                 K0_release=None):
        if assembly not in ("fast", "forms"):
            raise ValueError(f"assembly must be 'fast' or 'forms', got {assembly!r}")
        if transport_form not in ("eq30", "eq29"):
            raise ValueError(f"transport_form must be 'eq30' or 'eq29', got {transport_form!r}")
        self.mesh = mesh
        self.section = section
        self.path = path
        self.n_belt = mesh.n_dofs
        self.reference = np.asarray(reference, dtype=float)
        if self.reference.shape != (self.n_belt,):
            raise ValueError("reference configuration does not match the mesh")
        self.assembly = assembly
        self.supports = tuple(supports)
        self.loads = tuple(loads)
        self.gravity = None if gravity is None else np.asarray(gravity, dtype=float)
        self.transport = transport
        self.terms = tuple(terms)

        self.tables = ElementTables(mesh)
        if not (callable(K0) or np.ndim(K0) == 0):
            raise ValueError("K0 must be a number or a callable of the reference arc length x")
        self._K0 = K0
        self.K0 = (np.asarray(K0(mesh.basis.global_coordinates()[0]), dtype=float)
                   if callable(K0) else float(K0))          # at the quadrature points
        self.elastic = ElasticKernel(self.tables, section, self.K0)
        self.K0_release = None if K0_release is None else tuple(float(v) for v in K0_release)
        if self.K0_release is not None and not self.K0_release[1] > self.K0_release[0] >= 0.0:
            raise ValueError(f"K0_release needs 0 <= t0 < t1, got {K0_release}")
        self.damping = DampingKernel(self.tables, section) if section.has_damping else None

        # DOF layout: belt DOFs, then the DOFs of each term
        self.n_full = self.n_belt
        for term in self.terms:
            term.first_dof = self.n_full
            self.n_full += term.n_dofs
        self.fixed, self._fixed_displacement = self._support_dofs()
        free = np.setdiff1d(np.arange(self.n_full), self.fixed)
        blocks = [mesh.element_dofs] + [b for term in self.terms for b in term.blocks(self)]
        self.pattern = Pattern(self.n_full, free, blocks)
        self._element_positions = np.ascontiguousarray(self.pattern.block_scatter(mesh.element_dofs))

        self._assemble_constant_matrices(transport_form)
        self._load_positions = [self.pattern.block_scatter(self._node_dofs(l.node)[:, None])[0]
                                for l in self.loads]
        for term in self.terms:
            term.setup(self)
        self.reference_full = np.concatenate([self.reference] +
                                             [term.initial_dofs() for term in self.terms])
        # sizes of an acceptable Newton update (positions relative to the belt length) and of a
        # negligible force (one that strains the belt by 1e-6)
        scale = np.ones(self.n_full)
        scale[mesh.nodal_dofs[:2].ravel()] = mesh.length
        self.dof_scale = scale[self.free]
        self.force_scale = 1e-6 * section.EA
        # DOFs whose residual depends on their rate only (pulley angles): in static and
        # stationary solves the unknown in their place is the rate
        cyclic = np.zeros(self.n_full, dtype=bool)
        for term in self.terms:
            if getattr(term, "cyclic", False):
                cyclic[term.first_dof:term.first_dof + term.n_dofs] = True
        self.cyclic = np.flatnonzero(cyclic[self.free])
        self._cyclic_columns = np.isin(self.pattern.indices, self.cyclic)

    # ---- set-up -------------------------------------------------------------------------------

    def _node_dofs(self, node):
        return self.mesh.nodal_dofs[:, node]

    def _support_dofs(self):
        fixed, displacement = [], []
        for s in self.supports:
            for name in s.fix:
                fixed.append(self.mesh.dof(name, s.node))
                displacement.append({"rx": s.displacement[0], "ry": s.displacement[1]}.get(name, 0.0))
        fixed = np.asarray(fixed, dtype=np.int64)
        if np.unique(fixed).size != fixed.size:
            raise ValueError("a DOF is fixed by more than one support")
        order = np.argsort(fixed)
        return fixed[order], np.asarray(displacement)[order]

    def _assemble_constant_matrices(self, transport_form):
        basis = self.mesh.basis
        rhoA = self.section.rhoA

        def local(form, **w):
            return form.elemental(basis, **w).tolocal().transpose(0, 2, 1)

        def full(elements):
            rows = np.broadcast_to(self.mesh.element_dofs.T[:, :, None], elements.shape)
            cols = np.broadcast_to(self.mesh.element_dofs.T[:, None, :], elements.shape)
            return sp.csr_matrix((elements.ravel(), (rows.ravel(), cols.ravel())),
                                 shape=(self.n_full, self.n_full))

        mass = local(forms.mass, rhoA=rhoA)
        if transport_form == "eq30":
            gyroscopic = local(forms.gyroscopic, rhoA=rhoA)                      # G_1
            transport = local(forms.transport_stiffness, rhoA=rhoA)              # T_1
            surface_G = surface_T = None
        else:
            gyroscopic = 0.5 * local(forms.gyroscopic_eq29, rhoA=rhoA)
            transport = local(forms.transport_stiffness_eq29, rhoA=rhoA)
            surface_G = surface_T = None
            if not self.mesh.closed:
                facets = FacetBasis(self.mesh.skfem_mesh, self.mesh.element)
                surface_G = 0.5 * forms.gyroscopic_eq29_surface.assemble(facets, rhoA=rhoA)
                surface_T = forms.transport_stiffness_eq29_surface.assemble(facets, rhoA=rhoA)
        self.mass_matrix = full(mass)
        self.gyroscopic_matrix = full(gyroscopic)
        self.transport_matrix = full(transport)
        if surface_G is not None:
            self.gyroscopic_matrix = self.gyroscopic_matrix + self._embed(surface_G)
            self.transport_matrix = self.transport_matrix + self._embed(surface_T)
        self._mass_data = self.pattern.data_of(self.mass_matrix)
        self._gyroscopic_data = self.pattern.data_of(self.gyroscopic_matrix)
        self._transport_data = self.pattern.data_of(self.transport_matrix)
        self._no_elements = np.zeros((self.mesh.n_elements, 8, 8))
        self.gravity_vector = np.zeros(self.n_full)
        if self.gravity is not None:
            self.gravity_vector[:self.n_belt] = forms.gravity.assemble(
                basis, rhoA=rhoA, gx=self.gravity[0], gy=self.gravity[1])

    def _embed(self, belt_matrix):
        coo = sp.coo_matrix(belt_matrix)
        return sp.csr_matrix((coo.data, (coo.row, coo.col)), shape=(self.n_full, self.n_full))

    # ---- state vectors ------------------------------------------------------------------------

    @property
    def n(self):
        """Number of unknowns (free DOFs)."""
        return self.pattern.n

    @property
    def free(self):
        return self.pattern.free

    def prescribed(self, load=1.0):
        """Full vector with the prescribed values at the fixed DOFs (the reference elsewhere)."""
        q = self.reference_full.copy()
        q[self.fixed] += load * self._fixed_displacement
        return q

    def expand(self, q, load=1.0):
        """Full configuration from free DOFs."""
        full = self.prescribed(load)
        full[self.free] = q
        return full

    def expand_rate(self, v):
        """Full velocity (or acceleration) from free DOFs: supports do not move in time."""
        full = np.zeros(self.n_full)
        full[self.free] = v
        return full

    def initial(self):
        """Free DOFs of the reference configuration."""
        return self.reference_full[self.free].copy()

    def speed(self, t, v0=None, speed=1.0):
        """Transport speed and its rate at time t (None: steady, the final speed times
        ``speed``); ``v0`` overrides with a constant speed."""
        if v0 is not None:
            return float(v0), 0.0
        if self.transport is None:
            return 0.0, 0.0
        if t is None:
            return speed * self.transport.function.final, 0.0
        return self.transport.speed(t), self.transport.acceleration(t)

    def curvature_factor(self, t):
        """How much of the reference curvature K0 is in force at time t."""
        if self.K0_release is None:
            return 1.0
        if t is None:
            return 0.0
        t0, t1 = self.K0_release
        return float(np.clip((t1 - t) / (t1 - t0), 0.0, 1.0))

    def breakpoints(self):
        """Times where prescribed functions have kinks; time steps land on them."""
        times = set(self.transport.function.times) if self.transport is not None else set()
        for term in self.terms:
            times.update(term.breakpoints())
        return sorted(times)

    # ---- the residual and its Jacobian --------------------------------------------------------

    def _state(self, q, v, a, t, load, v0, speed, active=None, torque=None):
        zeros = np.zeros(self.n)
        transport_speed, acceleration = self.speed(t, v0, speed)
        return State(q=self.expand(q, load),
                     v=self.expand_rate(zeros if v is None else v),
                     a=self.expand_rate(zeros if a is None else a),
                     t=t, load=load, v0=transport_speed, dv0=acceleration, speed=speed,
                     torque=speed if torque is None else torque, active=active)

    def branches(self, q, v=None, a=None, t=None, *, load=1.0, v0=None, speed=1.0,
                 torque=None, previous=None, stick=False):
        """Which branch of their piecewise-smooth laws the switching points of the terms are on
        (contact off / stick / slip), as one integer array; None if no term switches.
        ``previous`` (an earlier result) lets a term make switches depend on the old branch."""
        state = self._state(q, v, a, t, load, v0, speed, torque=torque)
        old = self._split_branches(previous) if previous is not None else {}
        parts = [term.branches(self, state, old.get(id(term)), stick=stick)
                 for term in self.terms if hasattr(term, "branches")]
        return np.concatenate(parts) if parts else None

    def _split_branches(self, active):
        out, start = {}, 0
        for term in self.terms:
            if hasattr(term, "branches"):
                out[id(term)] = active[start:start + term.n_branches]
                start += term.n_branches
        return out

    def evaluate(self, q, v=None, a=None, t=None, *, load=1.0, v0=None, speed=1.0, torque=None,
                 coefficients=(1.0, 0.0, 0.0), jacobian=True, separate=False, active=None):
        """Residual on the free DOFs and its Jacobian.

        With ``separate=False`` the Jacobian is the CSR matrix cK dR/dq + cC dR/dq_t + cM dR/dq_tt
        for ``coefficients`` = (cK, cC, cM); with ``separate=True`` a dict of the three matrices.
        ``t=None`` is a steady evaluation (see ``State``; load torques are ``torque`` times
        their final value, by default ``speed`` times); ``active`` freezes the branches of
        switching terms (an array from ``branches``).
        """
        state = self._state(q, v, a, t, load, v0, speed, torque=torque)
        frozen = self._split_branches(active) if active is not None else {}
        acc = Accumulator(self.n_full, self.pattern.nnz, jacobian, coefficients, separate)
        self._add_belt(state, acc)
        for term in self.terms:
            if t is None or not getattr(term, "steady_only", False):
                state.active = frozen.get(id(term))
                term.add(self, state, acc)
        R = acc.residual[self.free]
        if not jacobian:
            return R, None
        if separate:
            return R, {k: self.pattern.matrix(acc.data[k][:-1]) for k in "KCM"}
        return R, self.pattern.matrix(acc.data["K"][:-1])

    def residual(self, q, v=None, a=None, t=None, **kwargs):
        return self.evaluate(q, v, a, t, jacobian=False, **kwargs)[0]

    def split_stationary(self, z):
        """(q, v) free vectors of a stationary unknown z: cyclic DOFs hold their rate."""
        q, v = np.array(z, dtype=float), np.zeros(self.n)
        v[self.cyclic] = q[self.cyclic]
        q[self.cyclic] = 0.0
        return q, v

    def stationary(self, z, *, load=1.0, v0=None, speed=1.0, torque=None, jacobian=True,
                   active=None):
        """Residual and Jacobian of the steady equations (eq 31 and the pulleys' torque balance).

        Velocities are zero except the cyclic DOFs (pulley rotations), whose entries of z are
        angular velocities; the Jacobian column of such a DOF is its velocity derivative.
        """
        q, v = self.split_stationary(z)
        kwargs = dict(load=load, v0=v0, speed=speed, torque=torque, active=active)
        if not jacobian:
            return self.evaluate(q, v, None, None, jacobian=False, **kwargs)
        if self.cyclic.size == 0:
            return self.evaluate(q, v, None, None, **kwargs)
        R, mats = self.evaluate(q, v, None, None, separate=True, **kwargs)
        data = np.where(self._cyclic_columns, mats["C"].data, mats["K"].data)
        return R, self.pattern.matrix(data)

    def stationary_guess(self, z, *, load=1.0, v0=None, speed=1.0, torque=None):
        """z with its cyclic entries (pulley angular velocities) set to rolling without slip,
        where a term can tell (a start for steady solves)."""
        q, v = self.split_stationary(z)
        state = self._state(q, v, None, None, load, v0, speed, torque=torque)
        z = np.array(z, dtype=float)
        for term in self.terms:
            if hasattr(term, "rolling_rates"):
                for dof, rate in term.rolling_rates(self, state).items():
                    z[self.pattern.reduced[dof]] = rate
        return z

    def stationary_branches(self, z, *, load=1.0, v0=None, speed=1.0, torque=None,
                            previous=None, stick=None):
        """Branches at a steady state; without ``previous`` (the start of a solve) every point
        in contact is taken to stick (the usual state of steady rolling) unless ``stick`` is
        False."""
        q, v = self.split_stationary(z)
        stick = previous is None if stick is None else stick
        return self.branches(q, v, None, None, load=load, v0=v0, speed=speed, torque=torque,
                             previous=previous, stick=stick)

    def stationary_solver(self, **kwargs):
        """(equations(z, jacobian, active), branches(z)) of the steady problem, for ``newton``."""
        def equations(z, jacobian, active=None):
            return self.stationary(z, jacobian=jacobian, active=active, **kwargs)

        def branches(z, previous=None):
            return self.stationary_branches(z, previous=previous, **kwargs)
        return equations, branches

    def _add_belt(self, s, acc):
        R = acc.residual
        q = s.q[:self.n_belt]
        # inertia and transport, eq 30 (+ dv0/dt G_1 q for a time-dependent speed)
        R += self.mass_matrix @ s.a
        acc.add_data("M", self._mass_data)
        if s.v0 != 0.0 or s.dv0 != 0.0:
            R += 2.0 * s.v0 * (self.gyroscopic_matrix @ s.v)
            R += s.v0**2 * (self.transport_matrix @ s.q) + s.dv0 * (self.gyroscopic_matrix @ s.q)
            acc.add_data("C", self._gyroscopic_data, 2.0 * s.v0)
            acc.add_data("K", self._transport_data, s.v0**2)
            acc.add_data("K", self._gyroscopic_data, s.dv0)
        # elastic forces, eq 39
        fe, Ke = self._elastic(q, acc.jacobian, self.curvature_factor(s.t))
        data, c = acc.target("K")
        jac = acc.jacobian and Ke is not None
        scatter_elements(self.tables.element_dofs, np.ascontiguousarray(fe), R,
                         self._element_positions, np.ascontiguousarray(Ke) if jac else self._no_elements,
                         data if jac else self._no_elements[0, 0], c, jac)
        if self.damping is not None:
            fd, Kd, Cd = self._damping(q, s.v[:self.n_belt], s.v0, acc.jacobian)
            R[:self.n_belt] += self.tables.gather(fd, self.n_belt)
            if acc.jacobian:
                acc.add("K", self._element_positions, Kd)
                acc.add("C", self._element_positions, Cd)
        # external loads
        R -= s.load * self.gravity_vector
        for load, positions in zip(self.loads, self._load_positions):
            dofs = self._node_dofs(load.node)
            f, df = load.generalised_force(s.q[dofs[2:]], self.reference[dofs[2:]])
            R[dofs] -= s.load * f
            if acc.jacobian:
                acc.add("K", positions, -s.load * df)

    def _elastic(self, q, jacobian, factor=1.0):
        K0 = self.K0 if factor == 1.0 else factor * self.K0
        if self.assembly == "fast":
            return self.elastic.force_and_tangent(q, jacobian, K0)
        w = dict(r=self.mesh.basis.interpolate(q), EA=self.section.EA, EI=self.section.EI,
                 K0=K0)
        fe = forms.elastic_force.elemental(self.mesh.basis, **w).tolocal()
        Ke = (forms.elastic_tangent.elemental(self.mesh.basis, **w).tolocal().transpose(0, 2, 1)
              if jacobian else None)
        return fe, Ke

    def _damping(self, q, qdot, v0, jacobian):
        if self.assembly == "fast":
            return self.damping.force_and_matrices(q, qdot, v0, jacobian)
        basis = self.mesh.basis
        w = dict(r=basis.interpolate(q), rdot=basis.interpolate(qdot), v0=v0,
                 d_EA=self.section.damping_EA, d_EI=self.section.damping_EI)
        fd = forms.damping_force.elemental(basis, **w).tolocal()
        if not jacobian:
            return fd, None, None
        Kd = forms.damping_stiffness.elemental(basis, **w).tolocal().transpose(0, 2, 1)
        Cd = forms.damping_matrix.elemental(basis, **w).tolocal().transpose(0, 2, 1)
        return fd, Kd, Cd

    # ---- what the state means -----------------------------------------------------------------

    def energies(self, q_full, v_full, t=None, v0=None):
        """Kinetic (eq 19, material velocity), strain (eq 38) and gravity energy [J]."""
        v0, _ = self.speed(t, v0)
        qb, vb = q_full[:self.n_belt], v_full[:self.n_belt]
        velocity = material_velocity(self.tables, vb, qb, v0)
        kinetic = 0.5 * self.section.rhoA * self.tables.integrate(velocity[0]**2 + velocity[1]**2)
        factor = self.curvature_factor(t)
        out = {"kinetic": kinetic,
               "strain": self.elastic.energy(qb, self.K0 if factor == 1.0 else factor * self.K0),
               "gravity": -float(self.gravity_vector[:self.n_belt] @ qb)}
        for term in self.terms:
            out.update(term.energies(self, q_full, v_full, t))
        return out

    def angular_momentum(self, q_full, v_full, t=None):
        """Angular momentum of the belt about the origin, int rhoA r x (r_t + v0 r') [kg m^2/s]."""
        v0, _ = self.speed(t)
        qb, vb = q_full[:self.n_belt], v_full[:self.n_belt]
        r = self.tables.values(qb)
        velocity = material_velocity(self.tables, vb, qb, v0)
        return self.section.rhoA * self.tables.integrate(r[0] * velocity[1] - r[1] * velocity[0])

    def tangential_displacement(self, q_full):
        """Mean displacement of the nodes along their reference tangents [m]: how far the
        configuration has moved along the belt (the material's travel for the standard
        element, the configuration's drift through the mesh for the transport element)."""
        mesh = self.mesh
        r = q_full[mesh.nodal_dofs[:2]] - self.reference[mesh.nodal_dofs[:2]]
        t0 = self.reference[mesh.nodal_dofs[2:]]
        t0 = t0 / np.hypot(t0[0], t0[1])
        return float(np.mean(np.einsum("cn,cn->n", r, t0)))

    def term_fields(self, q_full, x, t=None):
        """Fields that terms define along the belt (contact_pressure [Pa] with roll contact)."""
        out = {}
        for term in self.terms:
            if hasattr(term, "fields"):
                out.update(term.fields(self, q_full, x, t))
        return out

    def term_history(self, q_full, v_full, t):
        out = {}
        for term in self.terms:
            if hasattr(term, "history"):
                out.update(term.history(self, q_full, v_full, t))
        return out

    def fields(self, q_full, x, v_full=None, t=None, v0=None):
        """Centreline quantities at reference arc lengths x (arrays of len(x)).

        rx, ry [m]; axial_force N = EA eps [N]; bending_moment M = EI (K - K0) [N m];
        curvature K (material curvature, eq 36) [1/m]; speed: material speed |r_t + v0 r'| [m/s].
        """
        qb = q_full[:self.n_belt]
        r, d1, d2 = self.mesh.evaluate(qb, x)
        eps = np.hypot(d1[0], d1[1]) - 1.0
        K = (d1[0] * d2[1] - d1[1] * d2[0]) / (d1[0]**2 + d1[1]**2)
        K0 = (self._K0(x) if callable(self._K0) else self._K0) * self.curvature_factor(t)
        out = {"x": np.asarray(x, dtype=float), "rx": r[0], "ry": r[1], "drx": d1[0], "dry": d1[1],
               "axial_force": self.section.EA * eps, "bending_moment": self.section.EI * (K - K0),
               "curvature": K, "strain": eps}
        v0, _ = self.speed(t, v0)
        rt = self.mesh.evaluate(v_full[:self.n_belt], x, 0)[0] if v_full is not None else 0.0 * r
        velocity = rt + v0 * d1
        out["speed"] = np.hypot(velocity[0], velocity[1])
        return out
