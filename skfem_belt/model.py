"""The discrete belt model: DOF layout, supports and the evaluation loop over its terms.

    R(q, q_t, q_tt; t, conditions) = sum over terms (``terms.base``) = 0

The terms are the belt's physics (inertia, elastica of eq 39, transport of eqs 29-30, damping,
gravity, loads; ``terms.belt_terms``) and any others (pulleys, roll contact, a user's forms).
Solvers see only ``evaluate`` on the vector of *free* DOFs: supported DOFs are eliminated
(their values are prescribed) and every Jacobian is a data vector on one ``Pattern``.  Terms
that bring DOFs of their own (pulley rotations) append them after the belt DOFs.  The steady
reformulation is ``steady.SteadyProblem``; what a state means, ``postprocess``.
"""
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import postprocess
from .kernels import ElementTables
from .mesh import DOF_NAMES
from .pattern import Pattern
from .steady import SteadyProblem
from .terms import Accumulator, Conditions, State, TransportInertia, belt_terms
from .terms.elastic import check_assembly


_DEFAULT_CONDITIONS = Conditions()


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


class BeltModel:
    """A belt: mesh, section, reference configuration, supports, transport and terms.

    Parameters
    ----------
    mesh : BeltMesh
    section : Section
    reference : DOF vector of the reference configuration (``mesh.nodal_values(path)``)
    supports : sequence of ``Support``
    transport : ``transport.Transport`` or None (the standard Lagrangian element)
    terms : further terms (``terms.base.Term``: pulleys, roll contact, ``FormTerm``)
    path : the reference path, kept for output (optional)
    regions : the spans and wraps of a belt around pulleys (``beltpath.Region``), if known
    belt : the belt's own terms; None: ``terms.belt_terms`` of the keywords below
    K0, K0_release, loads, gravity, transport_form, assembly, inertia : what ``belt_terms``
        builds (reference curvature [1/m], its release times [s], ``NodalLoad``s, (gx, gy)
        [m/s^2], "eq30" or "eq29", "fast" or "forms", whether to include inertia); transport
        terms are included when ``transport`` is given or ``moving`` is True
    """

    def __init__(self, mesh, section, reference, *, supports=(), transport=None, terms=(),
                 path=None, regions=(), belt=None, K0=0.0, K0_release=None, loads=(), gravity=None,
                 transport_form="eq30", assembly="fast", inertia=True, moving=None):
        self.mesh = mesh
        self.section = section
        self.path = path
        self.regions = tuple(regions)
        self.n_belt = mesh.n_dofs
        self.reference = np.asarray(reference, dtype=float)
        if self.reference.shape != (self.n_belt,):
            raise ValueError("reference configuration does not match the mesh")
        self.assembly = check_assembly(assembly)
        self.supports = tuple(supports)
        self.transport = transport
        if belt is None:
            belt = belt_terms(section, K0=K0, K0_release=K0_release, loads=loads,
                              gravity=gravity, transport_form=transport_form, inertia=inertia,
                              assembly=assembly,
                              moving=transport is not None if moving is None else moving)
        self.terms = tuple(belt) + tuple(terms)
        self.moving = any(isinstance(term, TransportInertia) for term in self.terms)
        self.tables = ElementTables(mesh)

        # DOF layout: belt DOFs, then the DOFs of each term
        self.n_full = self.n_belt
        for term in self.terms:
            term.first_dof = self.n_full
            self.n_full += term.n_dofs
        self.fixed, self._fixed_displacement = self._support_dofs()
        self._speed_at = None    # (t, conditions, steering) and the transport speed there
        self._prescribed = None  # (load, the vector of ``prescribed``)
        free = np.setdiff1d(np.arange(self.n_full), self.fixed)
        blocks = [mesh.element_dofs] + [b for term in self.terms for b in term.blocks(self)]
        self.pattern = Pattern(self.n_full, free, blocks)
        self.element_positions = np.ascontiguousarray(self.pattern.block_scatter(mesh.element_dofs))
        self.reference_full = np.concatenate([self.reference] +
                                             [term.initial_dofs() for term in self.terms])
        for term in self.terms:
            term.setup(self)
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
            if term.cyclic:
                cyclic[term.dofs()] = True
        self.cyclic = np.flatnonzero(cyclic[self.free])
        self.cyclic_columns = np.isin(self.pattern.indices, self.cyclic)
        self._switching = [term for term in self.terms if term.switching]

    # ---- set-up -------------------------------------------------------------------------------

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

    def belt_matrix(self, form, **w):
        """A scikit-fem BilinearForm over the belt, assembled once, as an n_full x n_full CSR
        matrix (for terms' constant matrices)."""
        basis = self.mesh.basis
        elements = form.elemental(basis, **w).tolocal().transpose(0, 2, 1)
        dofs = self.mesh.element_dofs.T
        rows = np.broadcast_to(dofs[:, :, None], elements.shape)
        cols = np.broadcast_to(dofs[:, None, :], elements.shape)
        return sp.csr_matrix((elements.ravel(), (rows.ravel(), cols.ravel())),
                             shape=(self.n_full, self.n_full))

    def embed(self, belt_matrix):
        """A matrix over the belt DOFs as an n_full x n_full CSR matrix."""
        coo = sp.coo_matrix(belt_matrix)
        return sp.csr_matrix((coo.data, (coo.row, coo.col)), shape=(self.n_full, self.n_full))

    # ---- terms --------------------------------------------------------------------------------

    def term_of(self, kind):
        """The first term of type ``kind``, or None."""
        return next((term for term in self.terms if isinstance(term, kind)), None)

    def terms_of(self, kind):
        return [term for term in self.terms if isinstance(term, kind)]

    def describe(self):
        """Lines that say what the model is: mesh, DOFs, terms (for ``skfem-belt check``)."""
        mesh = self.mesh
        lines = [f"mesh: {mesh.n_elements} elements, {'closed' if mesh.closed else 'open'}, "
                 f"{mesh.length:.6g} m; element sizes {mesh.element_length.min():.3g}-"
                 f"{mesh.element_length.max():.3g} m",
                 f"DOFs: {self.n_full} ({self.n_belt} belt, {self.n_full - self.n_belt} of terms), "
                 f"{self.fixed.size} fixed, {self.n} unknowns",
                 f"transport: {'v0(t) prescribed' if self.transport is not None else 'none (standard element)'}",
                 "terms:"]
        lines += [f"  {term.describe()}" for term in self.terms]
        return lines

    # ---- state vectors ------------------------------------------------------------------------

    @property
    def n(self):
        """Number of unknowns (free DOFs)."""
        return self.pattern.n

    @property
    def free(self):
        return self.pattern.free

    def prescribed(self, load=1.0):
        """Full vector with the prescribed values at the fixed DOFs (the reference elsewhere),
        a new array; made once per load factor (every evaluation asks for it)."""
        if self._prescribed is None or self._prescribed[0] != load:
            q = self.reference_full.copy()
            q[self.fixed] += load * self._fixed_displacement
            self._prescribed = (load, q)
        return self._prescribed[1].copy()

    def expand(self, q, load=1.0):
        """Full configuration from free DOFs."""
        full = self.prescribed(load)
        full[self.free] = q
        return full

    def expand_rate(self, v):
        """Full velocity (or acceleration) from free DOFs (None: zero): supports do not move in
        time."""
        full = np.zeros(self.n_full)
        if v is not None:
            full[self.free] = v
        return full

    def initial(self):
        """Free DOFs of the reference configuration."""
        return self.reference_full[self.free].copy()

    def dof_names(self, indices):
        """What the unknowns ``indices`` (into the free DOFs) are: "node 12 rx" for the belt's
        (``mesh.DOF_NAMES``), the term's ``dof_names()`` for a term's ("pulley driven angle")."""
        rows, nodes = np.empty(self.n_belt, dtype=int), np.empty(self.n_belt, dtype=int)
        rows[self.mesh.nodal_dofs], nodes[self.mesh.nodal_dofs] = np.indices(
            self.mesh.nodal_dofs.shape)
        names = []
        for dof in self.free[np.asarray(indices, dtype=np.int64)]:
            if dof < self.n_belt:
                names.append(f"node {nodes[dof]} {DOF_NAMES[rows[dof]]}")
                continue
            term = next(t for t in self.terms if 0 <= dof - t.first_dof < t.n_dofs)
            names.append(term.dof_names()[dof - term.first_dof])
        return names

    @staticmethod
    def conditions(**values):
        """Analysis conditions (``terms.base.Conditions``): load, speed, torque, v0."""
        return Conditions(**values)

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

    def breakpoints(self):
        """Times where prescribed functions have kinks; time steps land on them."""
        times = set(self.transport.function.times) if self.transport is not None else set()
        for term in self.terms:
            times.update(term.breakpoints())
        return sorted(times)

    # ---- the residual and its Jacobian --------------------------------------------------------

    def state(self, q, v, a, t, conditions=None):
        """The full ``State`` that terms see for free vectors q, v, a (None: zero)."""
        conditions = _DEFAULT_CONDITIONS if conditions is None else conditions
        # the transport speed depends on the time and conditions only (and drift control's
        # steering): a Newton solve evaluates at one of them some 20 times
        key = (t, conditions, None if self.transport is None else self.transport.steering)
        if self._speed_at is None or self._speed_at[0] != key:
            transport_speed, acceleration = self.speed(t, conditions.v0, conditions.speed)
            if transport_speed != 0.0 and not self.moving:
                raise ValueError(f"a transport speed v0 = {transport_speed:g} m/s on a model "
                                 "without transport terms: build it with moving=True (or a "
                                 "transport)")
            self._speed_at = (key, transport_speed, acceleration)
        _, transport_speed, acceleration = self._speed_at
        return State(q=self.expand(q, conditions.load), v=self.expand_rate(v),
                     a=self.expand_rate(a), t=t, conditions=conditions, v0=transport_speed,
                     dv0=acceleration)

    def branches(self, q, v=None, a=None, t=None, conditions=None, *, previous=None,
                 stick=False):
        """Which branch of their piecewise-smooth laws the switching points of the terms are on
        (contact off / stick / slip), as one integer array; None if no term switches.
        ``previous`` (an earlier result) lets a term make switches depend on the old branch."""
        if not self._switching:
            return None
        state = self.state(q, v, a, t, conditions)
        old = self._split_branches(previous) if previous is not None else {}
        return np.concatenate([term.branches(self, state, old.get(id(term)), stick=stick)
                               for term in self._switching])

    def frozen_branches(self, active):
        """{id(term): its part of ``active``} (a ``branches`` array; None: {})."""
        return {} if active is None else self._split_branches(active)

    def _split_branches(self, active):
        out, start = {}, 0
        for term in self._switching:
            out[id(term)] = active[start:start + term.n_branches]
            start += term.n_branches
        return out

    def evaluate(self, q, v=None, a=None, t=None, conditions=None, *,
                 coefficients=(1.0, 0.0, 0.0), jacobian=True, separate=False, active=None):
        """Residual on the free DOFs and its Jacobian.

        With ``separate=False`` the Jacobian is the CSR matrix cK dR/dq + cC dR/dq_t + cM dR/dq_tt
        for ``coefficients`` = (cK, cC, cM); with ``separate=True`` a dict of the three matrices.
        ``t=None`` is a steady evaluation under ``conditions`` (``terms.base.Conditions``);
        ``active`` freezes the branches of switching terms (an array from ``branches``).
        """
        state = self.state(q, v, a, t, conditions)
        frozen = self._split_branches(active) if active is not None else {}
        acc = Accumulator(self.n_full, self.pattern.nnz, jacobian, coefficients, separate)
        for term in self.terms:
            if term.applies(state):
                state.active = frozen.get(id(term))
                term.add(self, state, acc)
        R = acc.residual[self.free]
        if not jacobian:
            return R, None
        if separate:
            return R, {k: self.pattern.matrix(acc.data[k][:-1]) for k in "KCM"}
        return R, self.pattern.matrix(acc.data["K"][:-1])

    def residual(self, q, v=None, a=None, t=None, conditions=None, **kwargs):
        return self.evaluate(q, v, a, t, conditions, jacobian=False, **kwargs)[0]

    def steady(self, conditions=None):
        """The steady equations under ``conditions`` (a ``steady.SteadyProblem``)."""
        return SteadyProblem(self, Conditions() if conditions is None else conditions)

    def split_stationary(self, z):
        """(q, v) free vectors of a stationary unknown z (see ``steady``)."""
        return self.steady().split(z)

    # ---- what the state means (``postprocess``) -----------------------------------------------

    def energies(self, q_full, v_full, t=None):
        return postprocess.energies(self, q_full, v_full, t)

    def angular_momentum(self, q_full, v_full, t=None):
        return postprocess.angular_momentum(self, q_full, v_full, t)

    def tangential_displacement(self, q_full):
        return postprocess.tangential_displacement(self, q_full)

    def term_fields(self, q_full, x, t=None, v_full=None, v0=None):
        return postprocess.term_fields(self, q_full, x, t, v_full, v0)

    def term_history(self, q_full, v_full, t):
        return postprocess.term_history(self, q_full, v_full, t)

    def term_state(self, q_full, v_full, t):
        return postprocess.term_state(self, q_full, v_full, t)

    def term_applied(self, q_full, v_full, t):
        return postprocess.term_applied(self, q_full, v_full, t)

    def fields(self, q_full, x, v_full=None, t=None, v0=None):
        return postprocess.fields(self, q_full, x, v_full, t, v0)
