"""Penalty roll contact with regularised Coulomb friction, paper section 5 (eqs 40-49).

Every element has n = ``points_per_element`` contact points (2 by default, the paper's:
x_bar = -L/4 and +L/4, reference s = 1/4, 3/4; in general the midpoints s = (k + 1/2) / n of n
equal parts, a midpoint rule for the contact pressure over the element), on
the belt surface that faces the pulley: p_c = r + y_c n with y_c = +-H/2 (eq 40), the sign
chosen per point and pulley so that the offset points towards the pulley centre m.  With
d = p_c - m, rho = |d|, n_roll = d / rho, t_roll = n_roll^perp:

    gap        g = rho - R                                          (eq 41)
    normal     F_N = -c_c g A_c n_roll  if g < 0, A_c = W L / n     (eqs 42-44)
    velocities v_c = p_c_t + v0 p_c'  (eq 48),   v_roll = m_t + R omega t_roll  (eq 47)
    friction   F_T = c_cT A_c (v_roll - v_c)  while |F_T| <= mu |F_N|,
               F_T = mu |F_N| (v_roll - v_c) / |v_roll - v_c|  otherwise          (eq 49)

F = F_N + F_T acts on the belt at p_c (generalised force F . dp_c/dq); -F acts on the pulley
at the same point, so the belt's torque on the pulley is -(p_c - m) x F.  The pulley centre
velocity m_t enters v_roll because the paper's driving pulley is shifted.

The friction law is one of ``friction_laws.LAWS`` by name or a law object (a user's own,
``friction_laws.UserLaw``).  ``friction = "vector"`` (the default) is eq 49 as written: the
whole relative velocity, whose normal part (the rate of penetration) the friction law then
damps too, up to the Coulomb bound.  ``friction = "tangential"`` takes only the tangential
slip rate s = (v_roll - v_c) . t_roll, F_T = sat(c_cT A_c s, mu |F_N|) t_roll: then nothing
damps the contact's normal vibration (about sqrt(c_c A_c / (rho A L / 2)) = 3000 rad/s for the
paper's belt), which a time step has to resolve.

Switches: the law is continuous (F_N -> 0 as g -> 0, the stick and slip branches meet where
c_cT |v_roll - v_c| = mu |F_N|) but its derivative jumps at contact/no-contact and at
stick/slip, and the stick branch is very stiff (c_cT A_c against the inertia of a point),
so a point at a switch can make Newton cycle.  The term therefore names the branch of every
(point, pulley) pair (``branches``: 0 off, 1 stick, 2 / 3 slip (forwards / backwards for the
tangential law)) and evaluates the law on frozen branches when asked (``state.active``),
each branch extended smoothly past its switch; the solver re-checks the branches after
convergence and solves again if they changed (see ``solvers.newton``), so the converged
state satisfies the law as written.  A slipping point of the vector law keeps the direction
of its slip within a pass (mu |F_N| (v_roll - v_c) / |v_roll - v_c| is singular where the
relative velocity vanishes, which Newton's iterates may cross); the direction is part of its
branch, updated between passes (and a slip that turned by more than 90 degrees sticks).
Candidates: only the (point, pulley) pairs whose centreline point lies within R + 1.5 margin
of the centre are run (margin: H plus the longest element by default; a list kept while
nothing moved more than a quarter of the margin).  The law itself runs compiled, pair by pair
(``contact_kernels.roll_contact``); ``contact_law.py`` is the same law in numpy, to read.  A
user's law runs in numpy over the pairs in contact, and its force and derivatives go through
the same compiled loop (``contact_kernels.given_law``); its branches are its own (no band),
with held slip directions if it takes them (``friction_laws``).
"""
from contextlib import contextmanager

import numpy as np

from . import contact_kernels as kernel
from . import friction_laws
from .contact_law import dot, perp, surface_point
from .element import hermite_shape
from .terms.base import Term


class RollContact(Term):
    """Contact between the belt of a model and the pulleys of a ``pulleys.Pulleys`` term."""

    name = "contact"
    switching = True
    POINTS = (0.25, 0.75)      # reference coordinates of the paper's two points per element
    OFF, STICK, SLIP_FORWARD, SLIP_BACKWARD = (kernel.OFF, kernel.STICK, kernel.SLIP_FORWARD,
                                               kernel.SLIP_BACKWARD)

    def __init__(self, pulleys, c_c, c_cT, mu, friction="vector", margin=None, hysteresis=1e-3,
                 points_per_element=2):
        if not (c_c > 0 and c_cT >= 0 and mu >= 0 and 0 <= hysteresis < 1):
            raise ValueError("contact needs c_c > 0, c_cT >= 0, mu >= 0, 0 <= hysteresis < 1")
        super().__init__()
        self.law = friction_laws.friction_law(friction)
        if int(points_per_element) != points_per_element or points_per_element < 1:
            raise ValueError(f"points_per_element must be a whole number >= 1, got "
                             f"{points_per_element!r}")
        self.points = (np.arange(int(points_per_element)) + 0.5) / points_per_element
        self.pulleys = pulleys
        self.c_c, self.c_cT, self.mu = float(c_c), float(c_cT), float(mu)
        self.margin = margin
        self.hysteresis = float(hysteresis)

    @contextmanager
    def friction_law(self, friction):
        """Evaluate with the law ``friction`` (a name or a law) inside the block: a solver can
        start the vector law from the tangential law's solution."""
        saved, self.law = self.law, friction_laws.friction_law(friction)
        try:
            yield self
        finally:
            self.law = saved

    # --- term protocol ---------------------------------------------------------------------
    def blocks(self, model):
        mesh = model.mesh
        return [np.vstack((mesh.element_dofs, np.full(mesh.n_elements, dof)))
                for dof in (self.pulleys.dofs() if self.pulleys.n_dofs else [])]

    def setup(self, model):
        mesh, section = model.mesh, model.section
        if not (section.width > 0 and section.thickness > 0):
            raise ValueError("roll contact needs the belt's width and thickness")
        self.half_thickness = 0.5 * section.thickness
        s = self.points
        h = mesh.element_length
        shapes = hermite_shape(s[None, :], h[:, None])[:3]                  # 3 x (4, nel, 2)
        self.shapes = np.ascontiguousarray(np.array(shapes).transpose(2, 3, 0, 1).reshape(-1, 3, 4))
        self.element = np.repeat(np.arange(mesh.n_elements), len(s))   # point -> element
        self.x = (mesh.element_start[:, None] + h[:, None] * s).ravel()  # arc length of points
        self.area = np.repeat(section.width * h / len(s), len(s))      # A_c = W L / n (eq 44)
        self.dofs = np.ascontiguousarray(mesh.element_dofs[:, self.element].T)   # (points, 8)
        self.n_belt = model.n_belt
        self.margin = self.margin if self.margin is not None else section.thickness + h.max()
        self._element_positions = model.element_positions
        self.n_pulleys = len(self.pulleys.pulleys)
        self.n_pairs = len(self.element) * self.n_pulleys
        # per (point, pulley) pair its branch, and for slip its direction (e_x, e_y)
        self.n_branches = 3 * self.n_pairs
        self._verlet = None
        # how far a belt DOF's change can carry a point: positions by it, slopes times L
        self._reach = np.ones(self.n_belt)
        self._reach[mesh.nodal_dofs[2:].ravel()] = h.max()
        self._slot = np.full(self.n_pulleys, -1)
        self._slot[list(self.pulleys.free)] = np.arange(self.pulleys.n_dofs)
        blocks = self.blocks(model)
        self._coupled_positions = (np.ascontiguousarray(np.stack([model.pattern.block_scatter(b)
                                                                  for b in blocks]))
                                   if blocks else np.zeros((1, 1, 9, 9), dtype=np.int64))
        self._dummy = np.zeros(1)
        self._points = kernel.Points(self.shapes, self.dofs, self.element, self.area,
                                     self.half_thickness)

    # --- geometry ---------------------------------------------------------------------------
    def _candidates(self, q_full, state):
        """(point, pulley) index pairs whose distance allows contact, and for them the law's
        own branches (-1) and no held slip directions, the inputs of a live evaluation (a
        Verlet list: kept while the pulleys did not move and no belt DOF moved enough to carry
        a point a quarter of the margin: positions by their change, slopes times the element
        length)."""
        cached = self._verlet
        if cached is not None and (cached[0] is state.center
                                   or np.array_equal(cached[0], state.center)):
            if 1.5 * kernel.largest_reach(q_full, cached[1], self._reach) < 0.25 * self.margin:
                return cached[2:]
        local = q_full[self.dofs].reshape(-1, 4, 2)
        centreline = np.einsum("pk,pkc->pc", self.shapes[:, 0], local)
        # every point against every pulley: a drive has a few pulleys, and this is 1.7 ms on
        # 2 x 20,000 pairs where a k-d tree's ball query took 20 ms (its Python lists)
        clearance = np.hypot(centreline[:, None, 0] - state.center[None, :, 0],
                             centreline[:, None, 1] - state.center[None, :, 1])
        clearance -= state.radius
        point, pulley = np.nonzero(clearance <= 1.5 * self.margin)
        # the centres are not copied: ``Pulleys.state`` makes new arrays when they move
        self._verlet = (state.center, q_full[:self.n_belt].copy(), point, pulley,
                        np.full(point.size, -1, dtype=np.int64), np.zeros((point.size, 2)))
        return self._verlet[2:]

    def _evaluate(self, q_full, v_full, t, v0, conditions=None, active=None):
        """(point, pulley, out, state) of the pairs in contact by the law (or the frozen
        branches of ``active``); out as ``contact_kernels.COLUMNS``."""
        point, pulley, out, state = self._run(q_full, v_full, t, v0, conditions, active)
        on = out[:, kernel.ON] > 0.0
        return point[on], pulley[on], out[on], state

    def _run(self, q_full, v_full, t, v0, conditions=None, active=None, acc=None):
        """Run the law on the candidate pairs (or the frozen ones of ``active``); with ``acc``
        add forces and, if it wants them, Jacobians.  Returns (point, pulley, out, state) of
        all pairs run."""
        state = self.pulleys.state(q_full, v_full, t, conditions)
        if active is None:
            point, pulley, frozen, direction = self._candidates(q_full, state)
        else:
            codes = active[:self.n_pairs]
            pair = np.flatnonzero(codes)
            point, pulley = pair // self.n_pulleys, pair % self.n_pulleys
            frozen = codes[pair].astype(np.int64)
            direction = np.ascontiguousarray(
                active[self.n_pairs:].reshape(2, self.n_pairs)[:, pair].T)
        out = np.empty((point.size, len(kernel.COLUMNS)))
        assemble = acc is not None
        jacobian = assemble and acc.jacobian
        dataK, cK = acc.target("K") if jacobian else (self._dummy, 0.0)
        dataC, cC = acc.target("C") if jacobian else (self._dummy, 0.0)
        rolls = self._rolls(state)
        law = (self.c_c, self.c_cT, self.mu, self.law.kernel)          # a ``kernel.Law``
        target = kernel.Target(assemble, jacobian, acc.residual if assemble else self._dummy,
                               self._element_positions, self._coupled_positions,
                               dataK, cK, dataC, cC)
        given = (self._user_friction(point, pulley, frozen, direction, rolls, v0, q_full, v_full,
                                     jacobian, t)
                 if self.law.kernel == kernel.GIVEN_LAW else None)
        kernel.roll_contact(point, pulley, frozen, direction, self._points, rolls, law, v0,
                            q_full, v_full, target, out, given)
        return point, pulley, out, state

    def _rolls(self, state):
        return kernel.Rolls(state.center, state.center_velocity, state.omega, state.radius,
                            state.dof, self._slot)

    def check_law(self, q_full, v_full, t, v0):
        """A user's law evaluated at the pairs in contact at this state (or, if none is, at
        every candidate pair), its derivatives compared with central differences there: the
        largest relative difference of each kind (``UserLaw.verify``), or None for a built-in
        law.  Raises ``friction_laws.LawError`` if the law fails."""
        if self.law.kernel != kernel.GIVEN_LAW:
            return None
        state = self.pulleys.state(q_full, v_full, t)
        point, pulley, frozen, _ = self._candidates(q_full, state)
        rolls = self._rolls(state)
        on, inputs = self.law_inputs(point, pulley, frozen, rolls, v0, q_full, v_full)
        if not on.size:
            on, inputs = self.law_inputs(point, pulley, np.ones_like(frozen), rolls, v0,
                                         q_full, v_full)
        return self.law.verify(inputs) if on.size else {}

    def law_inputs(self, point, pulley, frozen, rolls, v0, q_full, v_full):
        """The indices of the pairs in contact (by their gap, or frozen on) among those given,
        and the inputs of a user's law there (a dict of ``friction_laws.INPUTS``)."""
        inputs = kernel.law_inputs(point, pulley, self._points, rolls, self.c_c, v0, q_full,
                                   v_full)
        on = np.flatnonzero((frozen > 0) | ((frozen < 0) & (inputs[:, 0] < 0.0)))
        area = self.area[point[on]]
        inputs = inputs[on]
        normal = inputs[:, 5]
        return on, dict(relative=inputs[:, 1:3], tangent=inputs[:, 3:5], normal_force=normal,
                        area=area, pressure=normal / area, mu=self.mu, c_cT=self.c_cT)

    def _user_friction(self, point, pulley, frozen, direction, rolls, v0, q_full, v_full,
                       derivatives, t):
        """The user's law at the pairs in contact, as ``contact_kernels.GIVEN`` rows."""
        on, inputs = self.law_inputs(point, pulley, frozen, rolls, v0, q_full, v_full)
        given = np.zeros((point.size, len(kernel.GIVEN)))
        if on.size:
            # frozen pairs carry STICK + the law's branch (``branches``)
            held = ((frozen[on] - self.STICK, direction[on]) if np.all(frozen[on] > 0)
                    else None)
            given[on] = self.law.forces(inputs, held, derivatives, t)[2]
        return given

    # --- assembly --------------------------------------------------------------------------
    def add(self, model, s, acc):
        self._run(s.q, s.v, s.t, s.v0, s.conditions, s.active, acc)

    def branches(self, model, s, previous=None, stick=False):
        """Branch of every (point, pulley) pair, flattened: OFF, STICK or SLIP_FORWARD /
        SLIP_BACKWARD by the law at state s (``stick``: every point in contact sticks, a
        first guess for steady rolling).

        Given the ``previous`` branches (those the state was solved with), a point that
        slipped one way and whose slip rate has reversed goes to STICK (it passed through
        zero relative velocity), not to slip the other way; and a point within the relative
        band ``hysteresis`` of the Coulomb bound keeps its branch.  The band stops points at
        the stick/slip switch from flipping between solver passes; it changes their friction
        force by at most that fraction of mu |F_N|.  Slipping pairs of the vector law also
        carry the direction of their slip (entries n_pairs + pair and 2 n_pairs + pair)."""
        branches = np.zeros(self.n_branches)
        point, pulley, out, _ = self._evaluate(s.q, s.v, s.t, s.v0, s.conditions)
        if point.size == 0:
            return branches
        index = point * self.n_pulleys + pulley
        if self.law.kernel == kernel.GIVEN_LAW:
            return self._user_branches(branches, index, out, previous, stick)
        branch = out[:, kernel.BRANCH].astype(np.int8)
        slip = (branch >= self.SLIP_FORWARD) & (not stick)
        forward = (out[:, kernel.SLIP_RATE] >= 0.0) | self.law.held_direction
        if previous is not None:
            old = previous[index].astype(np.int8)
            area = self.area[point]
            ratio = self.c_cT * area * out[:, kernel.SLIP_SPEED] / np.maximum(
                self.mu * self.c_c * area * (-out[:, kernel.GAP]), 1e-300)
            was_slip = old >= self.SLIP_FORWARD
            was_forward = old == self.SLIP_FORWARD
            keep = (old != self.OFF) & (np.abs(ratio - 1.0) <= self.hysteresis)
            if self.law.held_direction:         # reversed: the slip turned by more than 90 deg
                held = np.stack((previous[self.n_pairs + index],
                                 previous[2 * self.n_pairs + index]), axis=1)
                slip_now = out[:, [kernel.SLIP_X, kernel.SLIP_Y]]
                turned = np.einsum("pi,pi->p", held, slip_now) < 0.0
                reversed_ = was_slip & turned
                keep &= ~reversed_
            else:
                keep &= ~was_slip | (forward == was_forward)
                reversed_ = was_slip & (forward != was_forward)
            slip = np.where(keep, was_slip, slip & ~reversed_)
            forward = np.where(keep & was_slip, was_forward, forward)
        branches[index] = np.where(slip, np.where(forward, self.SLIP_FORWARD,
                                                  self.SLIP_BACKWARD), self.STICK)
        if self.law.held_direction:
            branches[self.n_pairs + index] = np.where(slip, out[:, kernel.SLIP_X], 0.0)
            branches[2 * self.n_pairs + index] = np.where(slip, out[:, kernel.SLIP_Y], 0.0)
        return branches

    def _user_branches(self, branches, index, out, previous, stick):
        """``branches`` of a user's law: its own pieces (STICK + the law's branch; no band, its
        switch is not known here) and, if it holds them, the directions of the slipping
        pairs; a slip that turned by more than 90 degrees since ``previous`` sticks."""
        codes = np.full(index.size, self.STICK) if stick else out[:, kernel.BRANCH]
        slip = codes > self.STICK
        direction = out[:, [kernel.SLIP_X, kernel.SLIP_Y]]
        if self.law.held_direction and previous is not None:
            held = np.stack((previous[self.n_pairs + index],
                             previous[2 * self.n_pairs + index]), axis=1)
            turned = (previous[index] > self.STICK) & (
                np.einsum("pi,pi->p", held, direction) < 0.0)
            codes = np.where(slip & turned, self.STICK, codes)
            slip &= ~turned
        branches[index] = codes
        if self.law.held_direction:
            branches[self.n_pairs + index] = np.where(slip, direction[:, 0], 0.0)
            branches[2 * self.n_pairs + index] = np.where(slip, direction[:, 1], 0.0)
        return branches

    # --- what the contact does (output) ----------------------------------------------------
    def energies(self, model, q_full, v_full, t):
        point, _, out, _ = self._evaluate(q_full, v_full, t, model.speed(t)[0])
        gap = out[:, kernel.GAP]
        return {"contact": float(np.sum(0.5 * self.c_c * self.area[point] * gap ** 2))}

    def elements_in_contact(self, model, q_full, v_full, t):
        """Indices of the elements with a contact point in contact."""
        point, _, _, _ = self._evaluate(q_full, v_full, t, model.speed(t)[0])
        return np.unique(self.element[point])

    def points_per_pulley(self, model, q_full, v_full, t):
        """How many contact points are in contact with each pulley."""
        _, pulley, _, _ = self._evaluate(q_full, v_full, t, model.speed(t)[0])
        return np.bincount(pulley, minlength=self.n_pulleys)

    def sticking_per_pulley(self, model, q_full, v_full, t, v0, conditions=None):
        """How many contact points stick (friction below its Coulomb limit) on each pulley."""
        _, pulley, out, _ = self._evaluate(q_full, v_full, t, v0, conditions)
        stick = out[:, kernel.BRANCH] == self.STICK
        return np.bincount(pulley[stick], minlength=self.n_pulleys)

    def report(self, model, q_full, v_full, t, v0, conditions=None):
        """Per pulley: belt torque and force on it, the deepest penetration -g of a contact
        point [m]; friction power; active points."""
        point, pulley, out, _ = self._evaluate(q_full, v_full, t, v0, conditions)
        report = self._per_pulley(pulley, out)
        report.update(active=int(point.size),
                      slipping=int(np.sum(out[:, kernel.BRANCH] >= self.SLIP_FORWARD)))
        return report

    def exchange(self, model, s, acc):
        """``add`` at state s (the frozen branches ``s.active`` if given), and what the
        contact exchanged there: the ``report``'s torques, forces and friction power, and
        ``convected_friction_power``, the friction force's power in the material's transport
        through the mesh, F_T . v0 p_c' [W] (see ``balance``)."""
        point, pulley, out, _ = self._run(s.q, s.v, s.t, s.v0, s.conditions, s.active, acc)
        on = out[:, kernel.ON] > 0.0
        report = self._per_pulley(pulley[on], out[on])
        report["convected_friction_power"] = float(
            np.sum(out[on, kernel.CONVECTED_FRICTION_POWER]))
        return report

    def _per_pulley(self, pulley, out):
        torque = -np.bincount(pulley, weights=out[:, kernel.MOMENT], minlength=self.n_pulleys)
        force = -np.stack([np.bincount(pulley, weights=out[:, col], minlength=self.n_pulleys)
                           for col in (kernel.FORCE_X, kernel.FORCE_Y)], axis=1)
        penetration = np.zeros(self.n_pulleys)
        np.maximum.at(penetration, pulley, -out[:, kernel.GAP])
        return {"torque": torque, "force": force, "penetration": penetration,
                "friction_power": float(np.sum(out[:, kernel.FRICTION_POWER]))}

    def friction_report(self, model, q_full, v_full, t, v0):
        """Per pulley, what the friction law does in the state: ``normal`` the normal force
        sum |F_N| [N]; ``normal_friction`` the friction's part along the roll's normal, sum
        F_T . n_roll [N] (the vector law's, from the rate of penetration in eq 49; negative:
        pressing the belt in, so that the penalty carries more than the contact force);
        ``stick_slip`` the size of the mean slip rate (v_roll - v_c) . t_roll [m/s] of the
        sticking points, weighted by their normal force and by how far their friction is
        from the Coulomb bound (0 without sticking points): the regularised stick law's
        creep, traction / c_cT, where it moves the whole adhesion arc and with it the
        pulley's speed; the slip rates' oscillation from contact point to contact point (the
        element's parasitic strain) mostly averages out."""
        point, pulley, out, _ = self._evaluate(q_full, v_full, t, v0)
        normal = self.c_c * self.area[point] * (-out[:, kernel.GAP])
        # F = (|F_N| + F_T . n) n + (F_T . t) t: its normal part from |F| and the friction's
        # tangential part (the normal part stays outwards: F_T . n > -|F_N| in any state
        # that holds the belt off the pulley's centre)
        along = np.sqrt(np.maximum(np.hypot(out[:, kernel.FORCE_X], out[:, kernel.FORCE_Y])**2
                                   - out[:, kernel.FRICTION]**2, 0.0))
        stick = out[:, kernel.BRANCH] == self.STICK

        def per_pulley(weights):
            return np.bincount(pulley, weights=weights, minlength=self.n_pulleys)

        # the points far from the Coulomb bound count most: the adhesion arc's, not those
        # about to slip, whose slip is the transition's own
        reserve = np.clip(1.0 - np.abs(out[:, kernel.FRICTION])
                          / np.maximum(self.mu * normal, 1e-300), 0.0, 1.0)
        weight = np.where(stick, normal * reserve, 0.0)
        sticking = per_pulley(weight)
        creep = np.abs(per_pulley(weight * out[:, kernel.SLIP_RATE]))
        return {"normal": per_pulley(normal), "normal_friction": per_pulley(along - normal),
                "stick_slip": np.divide(creep, sticking, out=np.zeros(self.n_pulleys),
                                        where=sticking > 0.0)}

    def rolling_rates(self, model, s):
        """Angular velocities at which the free pulleys would roll with the belt without slip
        (the tangential material speed at their contact points over the radius, weighted by
        the normal force): a first guess for steady solves.  {full DOF index: omega}."""
        point, pulley, out, state = self._evaluate(s.q, s.v, s.t, s.v0, s.conditions)
        R = state.radius[pulley]
        belt_speed = out[:, kernel.SLIP_RATE] - R * state.omega[pulley]   # (m_t - v_c) . t_roll
        weight = -out[:, kernel.GAP]
        rates = {}
        for k in self.pulleys.free:
            sel = pulley == k
            if np.any(sel):
                rates[int(state.dof[k])] = float(-np.sum(weight[sel] * belt_speed[sel])
                                                 / np.sum(weight[sel]) / state.radius[k])
        return rates

    def applied(self, model, q_full, v_full, t):
        """<name>.torque (the belt's on the pulley) [N m], <name>.force_x/_y [N], and powers [W]:
        drive_power (into driven pulleys, -torque omega), shift_power (by the centre motions),
        friction_power (dissipated, F_T . (v_roll - v_c) >= 0)."""
        report = self.report(model, q_full, v_full, t, model.speed(t)[0])
        return self._applied(report, self.pulleys.state(q_full, v_full, t))

    def applied_of(self, exchange, s):
        """``applied`` from an ``exchange`` at state s (the law run once)."""
        return self._applied(exchange, self.pulleys.state(s.q, s.v, s.t, s.conditions))

    def _applied(self, report, state):
        out = {}
        drive = shift = 0.0
        for k, p in enumerate(self.pulleys.pulleys):
            out[f"{p.name}.torque"] = report["torque"][k]
            out[f"{p.name}.force_x"], out[f"{p.name}.force_y"] = report["force"][k]
            if p.driven:
                drive -= report["torque"][k] * state.omega[k]
            shift -= report["force"][k] @ state.center_velocity[k]
        out.update(drive_power=drive, shift_power=shift, friction_power=report["friction_power"])
        return out

    def history(self, model, q_full, v_full, t):
        """<name>.torque_end, <name>.force_x_end/_y_end: the belt's torque [N m] and force [N]
        on each pulley at the state itself (``applied`` has them where a time step applies
        them); contact_points and slipping_points; max_penetration [m], the deepest
        penetration of a contact point into any pulley."""
        report = self.report(model, q_full, v_full, t, model.speed(t)[0])
        out = {}
        for k, p in enumerate(self.pulleys.pulleys):
            out[f"{p.name}.torque_end"] = report["torque"][k]
            out[f"{p.name}.force_x_end"], out[f"{p.name}.force_y_end"] = report["force"][k]
        out.update(contact_points=report["active"], slipping_points=report["slipping"],
                   max_penetration=float(report["penetration"].max(initial=0.0)))
        return out

    def fields(self, model, q_full, x, t=None, v_full=None, v0=None):
        """At reference arc lengths x, against the pulley the belt penetrates deepest:
        contact_pressure c_c max(-g, 0) [Pa] (eq 43) and slip_velocity (v_c - v_roll) . e
        [m/s] (eqs 47-48, e the belt's unit tangent: positive where the belt surface runs
        ahead of the rim towards increasing x; NaN where the belt touches no pulley)."""
        n = self.n_belt
        v_full = np.zeros_like(q_full) if v_full is None else v_full
        r, r_x, r_xx = (a.T for a in model.mesh.evaluate(q_full[:n], x))
        r_t, r_xt = (a.T for a in model.mesh.evaluate(v_full[:n], x, 1))
        tangent = r_x / np.linalg.norm(r_x, axis=1)[:, None]
        state = self.pulleys.state(q_full, v_full, t)
        v0 = model.speed(t, v0)[0]
        depth, slip = np.zeros(len(x)), np.full(len(x), np.nan)
        for m, m_t, omega, radius in zip(state.center, state.center_velocity, state.omega,
                                         state.radius):
            p_c, v_c = surface_point(r, r_x, r_xx, r_t, r_xt, m, self.half_thickness, v0)
            d = p_c - m
            rho = np.linalg.norm(d, axis=1)
            deeper = radius - rho > depth
            v_roll = m_t + radius * omega * perp(d / rho[:, None])
            slip = np.where(deeper, dot(v_c - v_roll, tangent), slip)
            depth = np.where(deeper, radius - rho, depth)
        return {"contact_pressure": self.c_c * depth, "slip_velocity": slip}

    def describe(self):
        points = self.n_pairs // max(self.n_pulleys, 1)
        return (f"roll contact (eqs 40-49): {self.law.describe()}, mu = {self.mu:g}, "
                f"c_c = {self.c_c:.3g} N/m^3, c_cT = {self.c_cT:.3g} N s/m^3, {points} contact "
                f"points x {self.n_pulleys} pulleys")
