"""Functions of time for prescribed quantities (speeds, rotations, shifts, torques)."""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PiecewiseLinear:
    """Linear interpolation of ``values`` at ``times`` [s], constant before and after.

    ``value(t)``, its rate ``rate(t)`` and its integral from 0 to t, ``integral(t)`` (an angle
    from an angular velocity).  At a break the rate is that of the piece that ends there: a
    time step that lands on a kink sees the rate it integrated; the integrator restarts just
    after the kink, where the next piece's rate holds.
    """

    times: tuple
    values: tuple

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float)
        y = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.shape != y.shape or t.size < 1:
            raise ValueError("a piecewise linear function needs equally many times and values")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("the times of a piecewise linear function must increase")
        object.__setattr__(self, "times", tuple(t))
        object.__setattr__(self, "values", tuple(y))

    @classmethod
    def constant(cls, value):
        return cls((0.0,), (float(value),))

    @classmethod
    def ramp(cls, value, t_start, t_end, initial=0.0):
        """``initial`` until ``t_start``, linear to ``value`` at ``t_end``, then constant."""
        if t_end <= t_start:
            return cls((t_start,), (float(value),)) if t_start > 0 else cls.constant(value)
        return cls((t_start, t_end), (float(initial), float(value)))

    def value(self, t):
        return float(np.interp(t, self.times, self.values))

    def rate(self, t):
        times, values = self.times, self.values
        if len(times) < 2 or t <= times[0] or t > times[-1]:
            return 0.0
        k = int(np.searchsorted(times, t, side="left")) - 1
        return (values[k + 1] - values[k]) / (times[k + 1] - times[k])

    def integral(self, t):
        times = np.asarray(self.times)
        values = np.asarray(self.values)
        knots = np.concatenate(([0.0], times[(times > 0.0) & (times < t)], [t])) if t > 0 else np.array([0.0, t])
        y = np.interp(knots, times, values)
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(knots)))

    @property
    def is_constant(self):
        return len(set(self.values)) == 1

    @property
    def final(self):
        return self.values[-1]
