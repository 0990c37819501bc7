"""Prescribed axial transport speed v0(t) of the material through the mesh [m/s].

The mesh coordinate x is fixed in space; a material point xi sits at x = xi + s(t) with
ds/dt = v0(t) (eq 1 with v0 t replaced by s(t)).  Its velocity and acceleration are

    v = r_t + v0 r'                                               (eq 6)
    a = r_tt + 2 v0 r'_t + v0^2 r'' + (dv0/dt) r'.

Deriving the equations of motion from eq 15 with a time-dependent v0 changes only the first
term: d/dt dT/dq_i_t = d/dt int rhoA (v0 r' + r_t) . S_i = int rhoA (v0_t r' + v0 r'_t + r_tt) . S_i,
while dT/dq_i (eq 25) and the surface terms (eq 28) keep their form with v0 = v0(t).  After the
integration by parts that turns eq 29 into eq 30 the inertia term is int rhoA a . S_i: the
constant-speed terms of eq 30 plus (dv0/dt) G_1 q, with G_1 the ``forms.gyroscopic`` matrix.
"""
from .functions import PiecewiseLinear


class Transport:
    """Axial speed v0(t) as a ``PiecewiseLinear`` function of time (constant: one value)."""

    def __init__(self, speed):
        self.function = speed if isinstance(speed, PiecewiseLinear) else PiecewiseLinear.constant(speed)
        self.steering = (0.0, 0.0, 0.0, 0.0)         # (t0, correction at t0, t1, at t1)

    @classmethod
    def constant(cls, v0):
        return cls(PiecewiseLinear.constant(v0))

    def speed(self, t):
        return self.function.value(t) + self.correction(t)

    def acceleration(self, t):
        return self.function.rate(t) + self.correction_rate(t)

    def steer(self, t, correction, duration):
        """From time t [s] on, add ``correction`` [m/s] to the prescribed speed, reached
        linearly over ``duration`` [s] from the correction in force at t (a transport speed is
        the mesh's choice, not the material's: any smooth v0(t) describes the same motion, so
        ``drift.DriftControl`` may steer it to keep the configuration where the mesh is
        fine).  Only times from t on are evaluated afterwards."""
        self.steering = (t, self.correction(t), t + duration, float(correction))

    def correction(self, t):
        t0, c0, t1, c1 = self.steering
        if t <= t0:
            return c0
        if t >= t1:
            return c1
        return c0 + (c1 - c0) * (t - t0) / (t1 - t0)

    def correction_rate(self, t):
        t0, c0, t1, c1 = self.steering
        return (c1 - c0) / (t1 - t0) if t0 < t <= t1 else 0.0

    def distance(self, t):
        """How far the material has moved through the mesh since t = 0 [m]."""
        return self.function.integral(t)
