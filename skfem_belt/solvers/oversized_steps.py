"""A watch over the time loop that says when the steps were too long for the motion.

Without a time tolerance the step is the user's choice, and an oversized one still converges:
the run says nothing while the answer is off.  Every accepted step carries the estimate of its
local error (``Step.error``, see ``Scheme.local_error``); this observer keeps, for named groups
of unknowns, the median of that estimate over the worst stretch of ``WINDOW`` consecutive
steps and the range of the quantity itself, and warns when the one exceeds ``fraction`` of
the other:

- a "rate" group (one unknown, a pulley's angle): the error of the step's mean rate,
  |error| / h, against the range of the rate (the angular velocity);
- a "position" group (the belt's positions): max |error_i| against the range of the
  displacement from the start, max |q_i(t) - q_i(0)|.

A median, not the max: the few steps after a restart of the scheme's acceleration (at a kink
of a prescribed function) or after a contact point snaps carry estimates far above the rest,
so a max would warn on every run.  Over a stretch, not the whole run: the error sits in the
transients (a spin-up), and a long steady tail would dilute it.  On the paper's drive the
position estimate in % of the displacement's range, as the whole run's median / the worst
41-step stretch's, was 0.13 / 0.34 at dt = 2.5 ms (the example's step), 0.74 / 1.43 at 5 ms
(0.062 rad/s off), 3.5 / 4.3 at 10 ms when this was written (2026-12-15; on 0.2 s runs 0.18 /
0.35, 1.5 (40 steps, the whole run) and 9.7).  Measured 2026-12-22 (drift control, the
released curvature): the worst stretch 0.59 % at 2.5 ms (0.018 rad/s off) and 1.14 % at 5 ms
(0.067 off) with the example's Newton tolerance 1e-6, but 0.70 % and 0.69 % at 5e-7 (0.016
and 0.069 off): near 5 ms the estimate follows single stick/slip switches, and the 1 % bar
separates the two steps only narrowly.
"""
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

RATE, POSITION = "rate", "position"
WINDOW = 41                     # steps: about 0.1 s of the paper's drive at its 2.5 ms


class OversizedSteps:
    """Observer (``integrate(..., observer=...)`` or called from one) of named groups
    ``{label: (kind, indices)}`` with kind ``RATE`` (a single unknown) or ``POSITION``."""

    def __init__(self, groups, q0, v0, fraction=0.01):
        self.groups = {label: (kind, np.atleast_1d(np.asarray(indices, dtype=np.int64)))
                       for label, (kind, indices) in groups.items()}
        self.fraction = fraction
        self.q0 = np.array(q0, dtype=float)
        self.errors = {label: [] for label in self.groups}
        self.low = {label: v0[i].copy() for label, (_, i) in self.groups.items()}
        self.high = {label: v0[i].copy() for label, (_, i) in self.groups.items()}
        # a range below this (1e-9 of the size of the positions) is round-off, not motion
        self.still = {label: 1e-9 * max(float(np.max(np.abs(self.q0[i]))), 1e-300)
                      if kind == POSITION else 0.0
                      for label, (kind, i) in self.groups.items()}

    def __call__(self, step):
        if step.error is None:              # a start or a restart state, not a step
            return
        for label, (kind, i) in self.groups.items():
            if kind == RATE:
                self.errors[label].append(float(np.max(np.abs(step.error[i]))) / step.h)
                value = step.v[i]
            else:
                self.errors[label].append(float(np.max(np.abs(step.error[i]))))
                value = np.max(np.abs(step.q[i] - self.q0[i]), keepdims=True)
            np.minimum(self.low[label], value, out=self.low[label])
            np.maximum(self.high[label], value, out=self.high[label])

    def ranges(self):
        return {label: float(np.max(self.high[label] - (self.low[label] if kind == RATE
                                                         else 0.0)))
                for label, (kind, _) in self.groups.items()}

    def typical_errors(self):
        """Per group the median of the steps' error estimates over the worst stretch of
        ``WINDOW`` steps (the whole run if shorter; 0 before the first step)."""
        return {label: _worst_stretch(e) for label, e in self.errors.items()}

    def warnings(self):
        """One-line warnings: the groups whose typical error exceeds the fraction of their
        range (a group that did not move, a steady run, has none)."""
        ranges, errors = self.ranges(), self.typical_errors()
        out = []
        for label, (kind, _) in self.groups.items():
            moved = ranges[label] > self.still[label]
            if moved and errors[label] > self.fraction * ranges[label]:
                what = "rate" if kind == RATE else "displacement"
                out.append(f"time step too long for {label}: its typical local {what} error "
                           f"{errors[label]:.3g} is {errors[label] / ranges[label]:.1%} of its "
                           f"range {ranges[label]:.3g} (more than {self.fraction:.0%}); "
                           "shorten dt or set [analysis] time_tolerance")
        return out


def _worst_stretch(errors):
    if not errors:
        return 0.0
    if len(errors) < WINDOW:
        return float(np.median(errors))
    return float(np.median(sliding_window_view(np.asarray(errors), WINDOW), axis=1).max())
