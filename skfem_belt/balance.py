"""The energy balance of a time integration, step by step, from the scheme's own equation.

A step n -> n+1 enforces R(q_bar, v_bar, a_bar, t_bar) = 0 at the scheme's evaluation point
(``Step.stage``; generalised-alpha: q_bar = (1 - alpha_f) q_{n+1} + alpha_f q_n, ...).  R is
the sum of the terms' residuals r_k there, and with dq = q_{n+1} - q_n every term books

    (change of its stored energy) - (works of the agents it passes on) - (numerical work)
        = r_k . dq,

so that, summed, the energies' change equals the works plus the numerical work plus R . dq,
Newton's leftover (the balance's residual, a check: nothing is computed as "what is left"):

- belt inertia: N = dT - M a_bar . dq, T = 1/2 q_t . M q_t the kinetic energy of the mesh
  points (with transport elements the material's, kinetic_energy, plus transport_energy);
- elastica: N = dV - release - f(q_bar, t_bar) . dq, where release = V(q_bar, K0(t_{n+1})) -
  V(q_bar, K0(t_n)) is the work of the change of the stress-free curvature (release_work);
- free pulleys: N = d(1/2 I w^2) - I a_bar dtheta; load_work -T_load dtheta, damping_work
  -c w_bar dtheta (the load and bearing torques at the stage);
- roll contact: drive_work -tau_bar dtheta of each driven pulley (the reaction of its
  prescribed rotation), shift_work -F_bar . dm of each moving centre, friction_work
  -h F_T . (v_roll - v_c) <= 0, with transport elements -h F_T . v0 p_c' into transport_work
  (the friction force's power in the material's transport through the mesh, which an energy in
  mesh-point velocities does not see); N = dE_contact - these - r . dq;
- transport terms: transport_work -r . dq; material damping: damping_work -r . dq;
- any other term: with an energy, stored (N = dE - r . dq); without, ``<name>_work`` -r . dq.

All at the stage with the branches the step was solved on (``Step.active``).
"""
from .contact import RollContact
from .pulleys import Pulleys
from .terms import (Accumulator, BeltInertia, Elastica, MaterialDamping, TransportInertia)

FIXED_WORKS = ("drive_work", "shift_work", "load_work", "damping_work", "friction_work",
               "release_work")
TRANSPORT_WORK = "transport_work"
NUMERICAL_WORK = "numerical_work"
ENERGY_GAIN = "energy_gain"       # why a step is rejected: the scheme added energy

# a step whose numerical work is above this share of the energy it turns over (the stored
# energies at its start, their changes and the agents' works over the step) adds energy that
# nothing put in: the scheme is unstable at that step, the energy growing by a quarter or more
# per step.  Generalised-alpha dissipates (N <= 0) on a linear problem; where contact starts
# or stops within a step (an impact) N is positive, up to a tenth of the turnover once
ENERGY_GAIN_TOLERANCE = 0.2


class EnergyBalance:
    """The works of a dynamic run, step by step (see the module docstring).

    ``measure(step)`` computes a step's works, numerical work and the terms' applied values at
    its stage (``terms.base.Term.applied``) before the step is accepted (while the transport
    speed is the one it was solved with); ``__call__(step)`` books an accepted step.
    ``works`` holds the cumulative works [J] by column name; ``energies`` the last booked
    state's energies by term, ``energy_columns`` by name (as ``model.energies``), ``applied``
    the applied values of its step."""

    def __init__(self, model, q, v, t):
        self.model = model
        q_full, v_full = model.expand(q), model.expand_rate(v)
        self._stored = {id(term): bool(term.energies(model, q_full, v_full, t))
                        for term in model.terms}
        names = list(FIXED_WORKS)
        if model.moving:
            names.append(TRANSPORT_WORK)
        for term in model.terms:
            if (self._kind(term) == "other" and not self._stored[id(term)]
                    and not term.steady_only):
                names.append(f"{term.name}_work")
        names.append(NUMERICAL_WORK)
        self.works = dict.fromkeys(names, 0.0)
        self.residual = 0.0                 # sum of R . dq [J]
        self.energies, self.energy_columns = self._energies(q_full, v_full, t)
        self.initial_energy = sum(self.energies.values())
        self.applied = model.term_applied(q_full, v_full, t)
        self._pending = None                # (step, energies at its end, works, residual, applied)

    @staticmethod
    def _kind(term):
        for kind, cls in (("inertia", BeltInertia), ("elastica", Elastica),
                          ("pulleys", Pulleys), ("contact", RollContact),
                          ("transport", TransportInertia), ("damping", MaterialDamping)):
            if isinstance(term, cls):
                return kind
        return "other"

    def _energies(self, q_full, v_full, t):
        """({term id: its energies summed}, {name: energy}) at a state (the transport's
        energy booked with the inertia's)."""
        by_term, columns = {}, {}
        inertia = id(self.model.term_of(BeltInertia))
        for term in self.model.terms:
            if self._stored[id(term)]:
                values = term.energies(self.model, q_full, v_full, t)
                columns.update(values)
                key = inertia if self._kind(term) == "transport" else id(term)
                by_term[key] = by_term.get(key, 0.0) + sum(values.values())
        return by_term, columns

    def measure(self, step):
        """(numerical work, scale) of ``step`` [J]: what the scheme added, and the energy the
        step turned over (the stored energies at its start, their changes and the agents'
        works)."""
        model = self.model
        qb, vb, ab, tb = step.stage
        q1_full, v1_full = model.expand(step.q), model.expand_rate(step.v)
        dq = q1_full - model.expand(step.start[0])
        state = model.state(qb, vb, ab, tb)
        frozen = model.frozen_branches(step.active)
        energies, columns = self._energies(q1_full, v1_full, step.t)
        works = dict.fromkeys(self.works, 0.0)
        residual = 0.0
        applied = {}
        for term in model.terms:
            if not term.applies(state):
                continue
            state.active = frozen.get(id(term))
            acc = Accumulator(model.n_full, model.pattern.nnz, False)
            kind = self._kind(term)
            exchange = None
            if kind == "contact":
                exchange = term.exchange(model, state, acc)
                applied.update(term.applied_of(exchange, state))
            else:
                term.add(model, state, acc)
                applied.update(term.applied(model, state.q, state.v, tb))
            share = float(acc.residual @ dq)
            residual += share
            if kind == "transport":
                works[TRANSPORT_WORK] -= share
            elif kind == "damping":
                works["damping_work"] -= share
            elif kind == "other" and not self._stored[id(term)]:
                works[f"{term.name}_work"] -= share
            else:
                change = energies.get(id(term), 0.0) - self.energies.get(id(term), 0.0)
                passed = self._passed(term, kind, state, step, dq, exchange, works)
                works[NUMERICAL_WORK] += change - passed - share
        self._pending = (step, (energies, columns), works, residual, applied)
        scale = (sum(abs(e) for e in self.energies.values())
                 + sum(abs(energies[k] - self.energies.get(k, 0.0)) for k in energies)
                 + sum(abs(w) for name, w in works.items() if name != NUMERICAL_WORK))
        return works[NUMERICAL_WORK], scale

    def _passed(self, term, kind, state, step, dq, exchange, works):
        """The works a term passes on over the step (added into ``works``), their sum."""
        before = sum(works.values())
        t0, t1 = step.start[3], step.t
        if kind == "elastica" and term.curvature_factor(t0) != term.curvature_factor(t1):
            q = state.q[:self.model.n_belt]
            works["release_work"] += term.strain_energy(q, t1) - term.strain_energy(q, t0)
        elif kind == "pulleys" and term.n_dofs:
            load, damping = term.resisting_torques(state.v, state.t)
            dtheta = dq[term.dofs()]
            works["load_work"] -= float(load @ dtheta)
            works["damping_work"] -= float(damping @ dtheta)
        elif kind == "contact":
            for k, p in enumerate(term.pulleys.pulleys):
                if p.driven:
                    works["drive_work"] -= exchange["torque"][k] * (p.omega_at(t1)[0]
                                                                    - p.omega_at(t0)[0])
                works["shift_work"] -= float(exchange["force"][k]
                                             @ (p.center_at(t1)[0] - p.center_at(t0)[0]))
            works["friction_work"] -= step.h * exchange["friction_power"]
            if self.model.moving:
                works[TRANSPORT_WORK] -= step.h * exchange["convected_friction_power"]
        return sum(works.values()) - before

    def __call__(self, step):
        """Book the accepted ``step`` (measured last by ``measure``, or now)."""
        if self._pending is None or self._pending[0] is not step:
            self.measure(step)
        _, (energies, self.energy_columns), works, residual, self.applied = self._pending
        self._pending = None
        for name, value in works.items():
            self.works[name] += value
        self.residual += residual
        self.energies = energies

    def state(self):
        """What a resumed run needs (numbers for state.npz): the works so far, the residual
        and the initial energy."""
        out = {f"balance_{name}": value for name, value in self.works.items()}
        out.update(balance_residual=self.residual, balance_initial_energy=self.initial_energy)
        return out

    def restore(self, saved):
        """Continue the works of a run from its ``state`` in ``saved`` (an npz)."""
        for name in self.works:
            if f"balance_{name}" in saved:
                self.works[name] = float(saved[f"balance_{name}"])
        if "balance_initial_energy" in saved:
            self.residual = float(saved["balance_residual"])
            self.initial_energy = float(saved["balance_initial_energy"])

    def input_work(self):
        """The works that put energy in so far [J] (the positive ones, numerical aside)."""
        return sum(max(w, 0.0) for name, w in self.works.items() if name != NUMERICAL_WORK)

    def summary(self, energies):
        """summary.json's "balance": the final ``energies`` (columns) and works [J], the
        residual (energies' change less works), the input work and the numerical share."""
        total = sum(energies.values())
        change = total - self.initial_energy
        input_work = self.input_work()
        residual = change - sum(self.works.values())
        share = self.works[NUMERICAL_WORK] / input_work if input_work > 0.0 else 0.0
        return {"energies_J": dict(energies), "works_J": dict(self.works),
                "energy_change_J": change, "input_work_J": input_work, "residual_J": residual,
                "residual_share": residual / input_work if input_work > 0.0 else 0.0,
                "numerical_share": share}

    def warnings(self):
        """A warning when the numerical work is more than 1 % of the input work (or, where
        next to nothing is put in, of a millionth of the energy stored: round-off is none)."""
        input_work = self.input_work()
        numerical = self.works[NUMERICAL_WORK]
        stored = sum(abs(e) for e in self.energies.values())
        if input_work > 0.0 and abs(numerical) > 0.01 * max(input_work, 1e-6 * stored):
            what = "dissipated" if numerical < 0.0 else "added"
            return [f"the time scheme {what} {abs(numerical):.3g} J, "
                    f"{100 * abs(numerical) / input_work:.3g} % "
                    f"of the input work {input_work:.3g} J (numerical_work): a shorter dt or a "
                    f"larger rho_inf takes less"]
        return []


class EnergyGuard:
    """A ``StepSizeController`` around another that also rejects a step whose numerical work
    is above ``tolerance`` times the energy it turns over (``EnergyBalance.measure``): energy
    from nowhere, the scheme unstable at that step; it is retried shorter as the controller
    shortens any rejected step."""

    def __init__(self, control, balance, tolerance=ENERGY_GAIN_TOLERANCE):
        self.control, self.balance, self.tolerance = control, balance, tolerance
        self.dt_min = control.dt_min
        self.last_gain = None                # (t, numerical work, scale) of the last rejection
        if hasattr(control, "state"):
            self.state = control.state

    def first_step(self, *state):
        return self.control.first_step(*state)

    def reason_to_reject(self, step):
        reason = self.control.reason_to_reject(step)
        if reason:
            return reason
        numerical, scale = self.balance.measure(step)
        if numerical > self.tolerance * scale:
            self.last_gain = (step.start[3], numerical, scale)
            return ENERGY_GAIN
        return ""

    def accept(self, h, step):
        return self.control.accept(h, step)

    def reject(self, h, reason):
        return self.control.reject(h, reason)

    def explain(self):
        """One line on why steps were refused for energy gain (the last one)."""
        t, numerical, scale = self.last_gain
        return (f"the time scheme adds energy from nowhere at t = {t:.6g} s: a step's numerical "
                f"work +{numerical:.3g} J against {scale:.3g} J turned over (tolerance "
                f"{self.tolerance:g}) at every step down to dt_min = {self.dt_min:g} s; the "
                f"state is unstable or the model ill-posed there")
