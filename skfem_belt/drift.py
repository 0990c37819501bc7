"""Drift of a transport-element belt through its mesh, and the control that keeps it put.

The transport element describes the belt in a mesh coordinate x through which the material
flows at the transport speed v0 (eq 1).  v0 is the mesh's choice, not the material's: any
smooth v0(t) describes the same motion (its rate enters the equations, see ``transport``).
Only one v0 keeps the *configuration* in place, the one at which the material speed in the
stick zones matches the pulleys, v0 (1 + eps_stick) = R omega; ``follow`` (v0 = R omega /
stretch) misses it by the stick-zone strain (0.2 % in the paper's drive), so the belt's shape
drifts through the mesh (2.5 mm/s there) until the contact leaves the fine mesh regions.

``DriftControl`` steers v0 = v_follow(t) + delta(t) with a PI law on the measured drift d (the
mean tangential displacement of the nodes, ``postprocess.tangential_displacement``):

    delta = k_p d + k_i int d dt,   k_p = 2 omega_c, k_i = omega_c^2,   omega_c = 2 pi / T

Since d_dot = -(v0 - v0_drift_free), the drift obeys  d'' + k_p d' + k_i d = -(d/dt) (v_follow -
v0_drift_free): critically damped with time constant T, and the integral settles at the
drift-free speed's offset.  T must be short against the time in which a slip of the belt
(a start faster than friction accelerates the belt) moves its configuration out of the fine
mesh regions, and long against the time step (``DriftControl.gains``).  ``ContactDriftWatch`` warns when contact reaches elements coarser
than those the contact regions started on.
"""
import numpy as np

from .postprocess import tangential_displacement


STEPS = 100            # time steps per time constant at least: omega_c h <= 2 pi / STEPS


class DriftControl:
    """An observer of the time loop that steers ``model.transport`` after each accepted step."""

    def __init__(self, model, time_constant=0.1):
        if not time_constant > 0.0:
            raise ValueError(f"the drift control's time constant must be positive, got "
                             f"{time_constant!r}")
        self.model = model
        self.transport = model.transport
        self.time_constant = time_constant
        self.integral = 0.0                  # int d dt [m s]

    def gains(self, h):
        """(k_p, k_i) for a step of h [s]: omega_c = 2 pi / T with T at least ``STEPS`` steps.
        The loop is closed once per step, a step late (d_{n+1} = d_n - h k_p d_n + ...): a
        sampled control wants its crossover well below the sampling rate, and v0 steered
        within a few steps moves the belt's displacement error estimate (the step control's)
        with it."""
        omega = 2.0 * np.pi / max(self.time_constant, STEPS * h)
        return 2.0 * omega, omega ** 2

    def __call__(self, step):
        drift = tangential_displacement(self.model, self.model.expand(step.q))
        self.integral += drift * step.h
        gain, integral_gain = self.gains(step.h)
        correction = gain * drift + integral_gain * self.integral
        # reached over one step from the correction in force now: v0 stays continuous
        self.transport.steer(step.t, correction, max(step.h, 1e-12))

    def state(self):
        """What a resumed run needs: the integral and the steering in force [SI]."""
        return {"drift_integral": self.integral,
                "transport_steering": np.array(self.transport.steering)}

    def restore(self, saved):
        self.integral = float(saved["drift_integral"])
        self.transport.steering = tuple(float(v) for v in saved["transport_steering"])


class ContactDriftWatch:
    """Warns once when a contact point sits on an element more than ``ratio`` times longer
    than the longest element in contact at the start: the configuration has drifted (or the
    contact spread) out of the mesh's fine regions."""

    def __init__(self, model, contact, q_full, v_full, ratio=1.5):
        self.model, self.contact, self.ratio = model, contact, ratio
        h = model.mesh.element_length
        elements = contact.elements_in_contact(model, q_full, v_full, 0.0)
        self.fine = float(h[elements].max()) if elements.size else None
        self.message = None

    def __call__(self, step):
        if self.fine is None or self.message is not None:
            return
        q_full, v_full = self.model.expand(step.q), self.model.expand_rate(step.v)
        elements = self.contact.elements_in_contact(self.model, q_full, v_full, step.t)
        if not elements.size:
            return
        coarsest = float(self.model.mesh.element_length[elements].max())
        if coarsest > self.ratio * self.fine:
            drift = tangential_displacement(self.model, q_full)
            self.message = (f"at t = {step.t:.4g} s contact reaches elements of {coarsest:.3g} m "
                            f"(it started on elements up to {self.fine:.3g} m), the "
                            f"configuration having drifted {1e3 * drift:.3g} mm through the "
                            "mesh: results may be wrong from there on (a finer mesh along "
                            "the belt, or drift control for a transport speed that follows "
                            "a pulley)")

    def warnings(self):
        return [self.message] if self.message else []
