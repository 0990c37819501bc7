"""A watch over the time loop that says when the steps were too long for the motion.

Without a time tolerance the step is the user's choice, and an oversized one still converges:
the run says nothing while the answer is off.  Every accepted step carries the estimate of its
local error (``Step.error``, see ``Scheme.local_error``); this observer keeps, for named groups
of unknowns, the median over the steps of that estimate and the range of the quantity itself,
and warns when the one exceeds ``fraction`` of the other:

- a "rate" group (one unknown, a pulley's angle): the error of the step's mean rate,
  |error| / h, against the range of the rate (the angular velocity);
- a "position" group (the belt's positions): max |error_i| against the range of the
  displacement from the start, max |q_i(t) - q_i(0)|.

The median, not the max: the few steps after a restart of the scheme's acceleration (at a kink
of a prescribed function) or after a contact point snaps carry estimates far above the rest
(on the paper's drive at dt = 2.5 ms the max of the position estimate is 18 % of the
displacement's range, its median 0.2 %; at 5 ms the median is 1.5 %, at 10-50 ms 6-23 %), so
a max would warn on every run.  It also keeps the largest ``Step.time_error`` of the run.
"""
import numpy as np

RATE, POSITION = "rate", "position"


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
        self.time_error_max = 0.0
        # a range below this (1e-9 of the size of the positions) is round-off, not motion
        self.still = {label: 1e-9 * max(float(np.max(np.abs(self.q0[i]))), 1e-300)
                      if kind == POSITION else 0.0
                      for label, (kind, i) in self.groups.items()}

    def __call__(self, step):
        if step.error is None:              # a start or a restart state, not a step
            return
        self.time_error_max = max(self.time_error_max, step.time_error)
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
        """Per group the median of the steps' error estimates (0 before the first step)."""
        return {label: float(np.median(e)) if e else 0.0 for label, e in self.errors.items()}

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
