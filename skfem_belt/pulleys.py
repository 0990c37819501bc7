"""Rigid pulleys (rolls): kinematics, inertia and load torques.  SI: m, rad, rad/s, kg m^2, N m.

A pulley has a centre m(t) = m0 + u(t) (u a prescribed shift, zero by default) and a rotation
that is either

- driven: omega(t) prescribed (angle = its time integral); no DOF, the belt's torque on it is
  a reaction (the driving torque is minus that), or
- free: the angle theta is a DOF with  I theta_tt + c theta_t + T_load(t) sgn(theta_t) = tau,
  tau the torque of the belt on the pulley.  The load torque opposes the rotation; sgn is
  regularised as w / sqrt(w^2 + w_reg^2) so that it is smooth through standstill.
  Steady (static, stationary) evaluations scale prescribed speeds and load torques together.

``Pulleys`` is a model term: it owns the free pulleys' DOFs (appended after the belt's) and
adds their inertia and load; ``contact.RollContact`` adds the belt's torque.
"""
from dataclasses import dataclass

import numpy as np

from .functions import PiecewiseLinear
from .terms.base import Term


# A bearing damping [N m s] added in steady evaluations only: a free pulley that touches
# nothing (an idler the belt lifts off, a Newton iterate) has an undetermined angular velocity
# there, which makes the steady equations singular; this sets it to zero and changes the
# torques of the others by 1e-9 omega N m.
STEADY_DAMPING = 1e-9


@dataclass(frozen=True)
class Pulley:
    name: str
    center: tuple
    radius: float
    omega: PiecewiseLinear = None            # prescribed angular velocity (driven pulley)
    inertia: float = 0.0                     # free pulley
    damping: float = 0.0                     # viscous bearing torque coefficient [N m s]
    load_torque: PiecewiseLinear = None      # magnitude of the opposing load torque [N m]
    shift: tuple = (0.0, 0.0)                # centre displacement reached at shift_times[1]
    shift_times: tuple = (0.0, 0.0)
    omega_regularization: float = 1e-3       # [rad/s], for the sign of the load torque

    def __post_init__(self):
        if not self.radius > 0.0:
            raise ValueError(f"pulley {self.name}: radius must be positive")
        if self.omega is None and not self.inertia > 0.0:
            raise ValueError(f"pulley {self.name}: give a prescribed omega or a positive inertia")
        if self.omega is not None and (self.inertia or self.load_torque is not None):
            raise ValueError(f"pulley {self.name}: a driven pulley (omega given) has no inertia "
                             "or load torque")
        object.__setattr__(self, "center", np.asarray(self.center, dtype=float))
        object.__setattr__(self, "shift", np.asarray(self.shift, dtype=float))

    @property
    def driven(self):
        return self.omega is not None

    def _shift_fraction(self, t):
        t0, t1 = self.shift_times
        if t1 <= t0:
            return (1.0 if t >= t0 else 0.0), 0.0
        if t <= t0:
            return 0.0, 0.0
        if t > t1:                           # at t1 the rate of the ending ramp (see functions)
            return 1.0, 0.0
        return (t - t0) / (t1 - t0), 1.0 / (t1 - t0)

    def center_at(self, t, load=1.0):
        """Centre position and velocity at time t (None: steady, the shift times ``load``)."""
        if t is None:
            return self.center + load * self.shift, np.zeros(2)
        fraction, rate = self._shift_fraction(t)
        return self.center + fraction * self.shift, rate * self.shift

    def omega_at(self, t, speed=1.0):
        """Prescribed angle and angular velocity (None: steady, final omega times ``speed``)."""
        if t is None:
            return 0.0, speed * self.omega.final
        return self.omega.integral(t), self.omega.value(t)

    def final_center(self):
        return self.center + self.shift

    def load_sign(self, omega):
        """The regularised sgn(omega) of the load torque, omega / hypot(omega, omega_reg), and
        its derivative by omega (hypot: no overflow for a wild Newton iterate)."""
        root = np.hypot(omega, self.omega_regularization)
        return omega / root, (self.omega_regularization / root) ** 2 / root

    def breakpoints(self):
        times = set(self.shift_times) if self.shift_times[1] > self.shift_times[0] else set()
        for f in (self.omega, self.load_torque):
            if f is not None:
                times.update(f.times)
        return times


@dataclass
class PulleyState:
    """Pulley kinematics at one evaluation, arrays over pulleys."""

    center: np.ndarray          # (P, 2)
    center_velocity: np.ndarray  # (P, 2)
    angle: np.ndarray           # (P,)
    omega: np.ndarray           # (P,)
    dof: np.ndarray             # (P,) full DOF index of the angle, -1 for driven pulleys
    radius: np.ndarray          # (P,)


class Pulleys(Term):
    """Model term for a set of pulleys; DOFs: the angles of the free ones, in order.

    The angles are cyclic: nothing depends on them, only on their rates, so in steady solves
    the unknowns in their place are the angular velocities (``steady.SteadyProblem``).
    """

    name = "pulleys"
    cyclic = True

    def __init__(self, pulleys):
        super().__init__()
        self.pulleys = tuple(pulleys)
        names = [p.name for p in self.pulleys]
        if len(set(names)) != len(names):
            raise ValueError(f"pulley names must be distinct, got {names}")
        self.free = np.array([k for k, p in enumerate(self.pulleys) if not p.driven],
                             dtype=np.int64)
        self.n_dofs = len(self.free)
        self.radius = np.array([p.radius for p in self.pulleys])

    def index(self, name):
        return [p.name for p in self.pulleys].index(name)

    def dof_names(self):
        """"pulley <name> angle" for each free pulley, in the order of its DOFs."""
        return [f"pulley {self.pulleys[k].name} angle" for k in self.free]

    # --- term protocol ---------------------------------------------------------------------
    def blocks(self, model):
        return [self.dofs()[None, :]] if self.n_dofs else []

    def setup(self, model):
        self._positions = model.pattern.positions(self.dofs(), self.dofs())
        self._dof_array = self.dofs()
        self._dof_index = np.full(len(self.pulleys), -1)
        self._dof_index[self.free] = self._dof_array
        self._inertia = np.array([self.pulleys[k].inertia for k in self.free])
        self._damping = np.array([self.pulleys[k].damping for k in self.free])
        self._prescribed = None                  # (t, load, speed) and what they prescribe

    def breakpoints(self):
        times = set()
        for p in self.pulleys:
            times.update(p.breakpoints())
        return times

    def state(self, q_full, v_full, t, conditions=None):
        """Kinematics at time t (None: steady under ``conditions``: shifts times its load
        factor, prescribed speeds times its speed factor; see ``terms.base``)."""
        load, speed = (1.0, 1.0) if conditions is None else (conditions.load, conditions.speed)
        key = (t, load, speed)
        if self._prescribed is None or self._prescribed[0] != key:
            P = len(self.pulleys)
            center, velocity = np.zeros((P, 2)), np.zeros((P, 2))
            angle, omega = np.zeros(P), np.zeros(P)
            for k, p in enumerate(self.pulleys):
                center[k], velocity[k] = p.center_at(t, load)
                if p.driven:
                    angle[k], omega[k] = p.omega_at(t, speed)
            if self._prescribed is not None and np.array_equal(center, self._prescribed[1]):
                center = self._prescribed[1]      # the same object while the centres rest
            self._prescribed = (key, center, velocity, angle, omega)
        _, center, velocity, angle, omega = self._prescribed
        angle, omega = angle.copy(), omega.copy()
        if self.n_dofs:
            angle[self.free] = q_full[self._dof_array]
            omega[self.free] = v_full[self._dof_array]
        return PulleyState(center, velocity, angle, omega, self._dof_index, self.radius)

    def add(self, model, s, acc):
        if not self.n_dofs:
            return
        dofs, inertia = self._dof_array, self._inertia
        damping = self._damping + STEADY_DAMPING if s.steady else self._damping
        omega = s.v[dofs]
        load, dload = self._load(s.t, omega, s.torque)
        acc.residual[dofs] += inertia * s.a[dofs] + damping * omega + load
        if acc.jacobian:
            acc.add("M", self._positions, inertia)
            acc.add("C", self._positions, damping + dload)

    def _load(self, t, omega, factor=1.0):
        """Opposing load torques of the free pulleys and their derivative by omega.

        In a steady evaluation (t None) the load is its final value times ``factor`` (the
        state's ``torque``: by default its speed factor, so that a belt drive at rest carries
        no load)."""
        load, dload = np.zeros(self.n_dofs), np.zeros(self.n_dofs)
        for i, k in enumerate(self.free):
            p = self.pulleys[k]
            if p.load_torque is None:
                continue
            T = factor * p.load_torque.final if t is None else p.load_torque.value(t)
            sign, dsign = p.load_sign(omega[i])
            load[i], dload[i] = T * sign, T * dsign
        return load, dload

    def energies(self, model, q_full, v_full, t):
        if not self.n_dofs:
            return {}
        return {"pulley_kinetic": float(0.5 * self._inertia @ v_full[self._dof_array] ** 2)}

    def history(self, model, q_full, v_full, t):
        """<name>.angle [rad] and <name>.omega [rad/s] of every pulley."""
        state = self.state(q_full, v_full, t)
        out = {}
        for k, p in enumerate(self.pulleys):
            out[f"{p.name}.angle"] = state.angle[k]
            out[f"{p.name}.omega"] = state.omega[k]
        return out

    def resisting_torques(self, v_full, t):
        """(load, damping) over the free pulleys [N m]: the load torque T_load(t) sgn(omega)
        and the bearing damping torque c omega, as the equations have them (positive against
        a positive rotation)."""
        omega = v_full[self._dof_array]
        return self._load(t, omega)[0], self._damping * omega

    def applied(self, model, q_full, v_full, t):
        """<name>.load_torque and <name>.damping_torque [N m] of every free pulley
        (``resisting_torques``) and load_power [W], the power of both (negative: taken out of
        the drive)."""
        if not self.n_dofs:
            return {"load_power": 0.0}
        load, damping = self.resisting_torques(v_full, t)
        out = {}
        for i, k in enumerate(self.free):
            out[f"{self.pulleys[k].name}.load_torque"] = load[i]
            out[f"{self.pulleys[k].name}.damping_torque"] = damping[i]
        out["load_power"] = float(-(load + damping) @ v_full[self._dof_array])
        return out

    def describe(self):
        parts = []
        for p in self.pulleys:
            kind = ("driven" if p.driven else
                    f"free, I = {p.inertia:g} kg m^2" + (", loaded" if p.load_torque is not None else ""))
            parts.append(f"{p.name} (r = {p.radius:g} m at ({p.center[0]:g}, {p.center[1]:g}) m, {kind})")
        return f"pulleys: {len(self.pulleys)}, {self.n_dofs} free: " + "; ".join(parts)
