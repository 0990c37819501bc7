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

    @classmethod
    def constant(cls, v0):
        return cls(PiecewiseLinear.constant(v0))

    def speed(self, t):
        return self.function.value(t)

    def acceleration(self, t):
        return self.function.rate(t)

    def distance(self, t):
        """How far the material has moved through the mesh since t = 0 [m]."""
        return self.function.integral(t)
