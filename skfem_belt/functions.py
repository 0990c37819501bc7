"""Functions of time for prescribed quantities (speeds, rotations, shifts, torques).

They are evaluated at scalar times in every Newton iteration, so the pieces are found by
``bisect`` on the tuple of times: numpy's searchsorted and interp cost microseconds per call
in converting their arguments.
"""
from bisect import bisect_left, bisect_right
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
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "values", tuple(y.tolist()))
        # the integral at every break, for integral(t) without a loop
        if t.size > 1:
            cumulative = np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))))
        else:
            cumulative = np.zeros(1)
        object.__setattr__(self, "_cumulative", cumulative)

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
        times, values = self.times, self.values
        if t <= times[0]:
            return values[0]
        if t >= times[-1]:
            return values[-1]
        k = bisect_right(times, t) - 1
        slope = (values[k + 1] - values[k]) / (times[k + 1] - times[k])
        return slope * (t - times[k]) + values[k]

    def rate(self, t):
        times, values = self.times, self.values
        if len(times) < 2 or t <= times[0] or t > times[-1]:
            return 0.0
        k = bisect_left(times, t) - 1
        return (values[k + 1] - values[k]) / (times[k + 1] - times[k])

    def integral(self, t):
        return self._antiderivative(t) - self._antiderivative(0.0)

    def _antiderivative(self, t):
        """Integral from times[0] to t (constant extension on both sides)."""
        tt, y = self.times, self.values
        if t <= tt[0]:
            return y[0] * (t - tt[0])
        if t >= tt[-1]:
            return self._cumulative[-1] + y[-1] * (t - tt[-1])
        k = bisect_right(tt, t) - 1
        yt = y[k] + (y[k + 1] - y[k]) * (t - tt[k]) / (tt[k + 1] - tt[k])
        return self._cumulative[k] + 0.5 * (y[k] + yt) * (t - tt[k])

    @property
    def final(self):
        return self.values[-1]

    @property
    def is_zero(self):
        return not any(self.values)
