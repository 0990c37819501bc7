"""The term protocol: every piece of physics in a model is one ``Term``.

The model's residual is the sum of what its terms add,

    R(q, q_t, q_tt; t, conditions) = sum over terms  = 0,

with the sign convention of the equation of motion  M q_tt + f_int + f_term = f_ext: inertia,
internal and dissipative forces are added as they are, external forces with a minus sign.

What a term receives
--------------------
``add(model, state, acc)`` gets a ``State``:

    state.q, state.v, state.a   full DOF vectors (belt DOFs first, then each term's own DOFs)
    state.t                     time [s]; None in a steady evaluation (statics, stationary
                                states, their linearisation): prescribed functions of time take
                                their final value and have zero rate
    state.conditions            the analysis ``Conditions`` (load factor, speed factor, ...)
    state.v0, state.dv0         transport speed [m/s] and its rate [m/s^2]
    state.active                this term's frozen branches (``switching`` terms), or None

What a term adds
----------------
Into the ``Accumulator``:

    acc.residual[dofs] += force          its generalised force (full DOF indices)
    acc.add_element_forces(dofs, fe)     element force arrays (nel, 8) at DOFs (nel, 8)
    acc.add_product(matrix, x, scale)    residual += scale matrix @ x (a constant CSR matrix)
    acc.add(kind, positions, values)     tangent entries at pattern positions, kind "K" (d/dq),
    acc.add_data(kind, data, scale)      "C" (d/dq_t) or "M" (d/dq_tt); a factor of 0 for a kind
                                         means the solver does not want it (``acc.target``)

Positions come from ``model.pattern`` (``block_scatter``, ``positions``), made in ``setup``;
the matrix blocks a term needs must be declared in ``blocks`` so that the pattern holds them.
Element arrays are (n_elements, 8) and (n_elements, 8, 8) in the element's local DOF order,
``model.mesh.element_dofs.T``; ``model.element_positions`` has their pattern positions.

Its own DOFs, outputs and capabilities
--------------------------------------
    n_dofs, first_dof     DOFs the term brings (a free pulley's angle); the model appends them
                          after the belt's and sets first_dof before ``blocks`` and ``setup``
    initial_dofs()        their reference values
    dof_names()           what each is, for messages (default "<name> DOF k")
    cyclic                True if nothing depends on the DOFs, only on their rates (pulley
                          angles): steady solves take the rates as unknowns in their place
    steady_only           True: only in steady evaluations (a gauge spring of a free loop)
    analyses              the analyses the term supports (subset of ANALYSES)
    switching             True: a piecewise-smooth law (contact on/off, stick/slip): it has
                          ``n_branches`` and ``branches(model, state, previous, stick)`` naming
                          the branch of each switching point, and evaluates on the frozen
                          branches ``state.active`` when given (see ``solvers.newton``)
    energies(), history(), fields()   {name: value} for history.csv, profiles and frames
    applied()             {name: value} of what the term applies (forces, torques, powers):
                          a dynamic history evaluates it where each step enforces its
                          equations (``Step.stage``), ``history`` at the step's end
    breakpoints()         times where its prescribed functions have kinks
    describe()            one line for ``skfem-belt check``

Analyses and writers find terms by type (``model.term_of(Pulleys)``) or by these declared
capabilities, never by probing attributes.
"""
from dataclasses import dataclass, replace

import numpy as np

from ..compiled import add_at, add_product, add_scaled

ANALYSES = frozenset({"static", "stationary", "dynamic", "modes"})


@dataclass(frozen=True)
class Conditions:
    """What an analysis holds fixed while it evaluates the model (steady evaluations only scale
    by these; a dynamic evaluation at time t takes prescribed values at t and ignores them).

    load     factor of external loads, prescribed displacements and pulley shifts (statics'
             load stepping)
    speed    factor of prescribed speeds: driven pulleys and the transport speed
    torque   factor of the free pulleys' load torques; None: the same as ``speed`` (a drive at
             rest carries no load)
    v0       a transport speed [m/s] that overrides the prescribed one (continuation in v0)
    """

    load: float = 1.0
    speed: float = 1.0
    torque: float = None
    v0: float = None

    @property
    def torque_factor(self):
        return self.speed if self.torque is None else self.torque

    def replace(self, **changes):
        return replace(self, **changes)


@dataclass
class State:
    """Full DOF vectors and the conditions they are evaluated at (see the module docstring)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: float
    conditions: Conditions
    v0: float
    dv0: float
    active: np.ndarray = None

    @property
    def steady(self):
        return self.t is None

    @property
    def load(self):
        return self.conditions.load

    @property
    def speed(self):
        return self.conditions.speed

    @property
    def torque(self):
        return self.conditions.torque_factor


class Accumulator:
    """What the terms add up: a full residual and the Jacobian's data vectors.

    The Jacobian is wanted either combined, cK dR/dq + cC dR/dq_t + cM dR/dq_tt in one data
    vector, or ``separate`` (one vector per kind).  Terms add to ``target(kind)``, a data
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

    def wants(self, kind):
        return self.factor[kind] != 0.0

    # the adds run compiled loops, which do not check their indices: the shapes are checked
    # here, so that a term's mistake is an error rather than memory written out of bounds

    def add(self, kind, positions, values):
        """Add values at pattern positions (arrays of the same shape)."""
        data, c = self.target(kind)
        if c != 0.0:
            values = np.asarray(values, dtype=float)
            if values.shape != positions.shape:
                raise ValueError(f"tangent values of shape {values.shape} for positions of "
                                 f"shape {positions.shape}")
            add_at(data, positions.ravel(), values.ravel(), c)

    def add_element_forces(self, element_dofs, forces):
        """residual[element_dofs] += forces for element arrays (nel, 8) at their full DOF
        indices (nel, 8); a DOF shared by elements gets the sum."""
        forces = np.asarray(forces, dtype=float)
        if forces.shape != element_dofs.shape:
            raise ValueError(f"element forces of shape {forces.shape} for element DOFs of "
                             f"shape {element_dofs.shape}")
        add_at(self.residual, element_dofs.ravel(), forces.ravel(), 1.0)

    def add_product(self, matrix, x, scale=1.0):
        """residual += scale matrix @ x for a CSR matrix over the full DOFs."""
        if scale != 0.0:
            if matrix.format != "csr" or matrix.shape != (self.residual.size, x.size):
                raise ValueError(f"add_product needs a CSR matrix of shape "
                                 f"{(self.residual.size, x.size)}, got a {matrix.format} "
                                 f"matrix of shape {matrix.shape}")
            add_product(matrix.indptr, matrix.indices, matrix.data, x, scale, self.residual)

    def add_data(self, kind, vector, scale=1.0):
        """Add a matrix given as a data vector on the pattern, times ``scale``."""
        data, c = self.target(kind)
        if c * scale != 0.0:
            if vector.shape != (self.nnz,):
                raise ValueError(f"a data vector of {self.nnz} entries, got shape "
                                 f"{vector.shape}")
            add_scaled(data, vector, c * scale)


class UserCodeFailure(RuntimeError):
    """A user's code (a term's form, a friction law) failed while the model was evaluated: no
    solver retries it, the analysis stops; ``in_analysis(kind)`` is the one line to report,
    naming the code, the exception or bad value, the time and the analysis."""

    def in_analysis(self, kind):
        raise NotImplementedError


class Term:
    """Base class of the model's terms; see the module docstring for the contract.

    Subclasses override ``add`` and whatever else they have; the defaults describe a term with
    no DOFs, no extra matrix blocks and no outputs, present in every analysis.
    """

    name = "term"
    n_dofs = 0
    cyclic = False
    steady_only = False
    switching = False
    analyses = ANALYSES

    def __init__(self):
        self.first_dof = None

    def dofs(self):
        """Full indices of the term's own DOFs."""
        return self.first_dof + np.arange(self.n_dofs)

    def blocks(self, model):
        """Dense blocks (k, n_blocks) of DOFs that the term's matrices may couple."""
        return []

    def setup(self, model):
        """Everything that does not change between evaluations (positions, tables)."""

    def initial_dofs(self):
        return np.zeros(self.n_dofs)

    def dof_names(self):
        """What each of the term's own DOFs is, in order, for messages ("<name> DOF k")."""
        return [f"{self.name} DOF {k}" for k in range(self.n_dofs)]

    def breakpoints(self):
        return set()

    def applies(self, state):
        """Whether the term takes part in the evaluation at ``state``."""
        return state.steady or not self.steady_only

    def add(self, model, state, acc):
        raise NotImplementedError

    def rolling_rates(self, model, state):
        """{full DOF index: angular velocity} at which the term's pulleys would roll with the
        belt (a first guess for steady solves)."""
        return {}

    def energies(self, model, q_full, v_full, t):
        return {}

    def history(self, model, q_full, v_full, t):
        return {}

    def applied(self, model, q_full, v_full, t):
        return {}

    def fields(self, model, q_full, x, t=None, v_full=None, v0=None):
        """{name: array of len(x)} along the belt at reference arc lengths x (``v0``: a
        transport speed in place of the prescribed one, as in ``model.speed``)."""
        return {}

    def describe(self):
        return self.name
