"""A watch over the time loop that says when a step did not resolve the belt landing on a pulley.

The oversized-step watch (``solvers.oversized_steps``) judges the typical step: the median of
the local error estimate over stretches of steps, so that the few steps after a restart of
the scheme's acceleration do not count.  A landing is as short, but its estimate is no
outlier: the contact force rises from nothing to the belt's load within a step or two, the
velocity jumps, and the scheme's error of such a step is of first order in h, not third, and
stays in the motion (it is not averaged out by the steps around it).  So every landing is
judged on its own, by the rule of the typical step: its local displacement error (the
largest over the belt's positions, ``Step.error``) must stay below ``fraction`` (1 %) of the
range of the belt's displacement.  A landing is a step in which a pulley's contact points
grow by at least ``diagnostics.MIN_CONTACT_POINTS`` and by at least half of what they were: a
contact region forms (or re-forms), where a region that spreads at its edges (a large pulley
taking its load: 180 -> 189 points) grows by a little of itself.

On the slack belt of benchmarks/hard.py (the paper's drive with the driver shifted 5 mm
towards the driven pulley: the belt lifts off and lands again; 0.6 s) the warning comes at
the landing.  Its driven omega at dt = 2.5 ms is 0.34 rad/s off the converged run (0.078 ms
steps, which a run with time_tolerance = 1e-5 matches to 0.003 rad/s), and still 0.12 at
0.625 ms: the landing is not the only error of a slack belt, whose gross slip during the
spin-up amplifies small differences, so the warning says a run is wrong, its silence does not
prove it right.  The paper's drive, whose belt bounces at its start (68 -> 35 -> 62 contact
points at 0.005-0.0075 s), gives no warning over its 1 s run (it is right within 0.016
rad/s) and one over runs of a few hundredths of a second, whose displacement's range is
smaller (a warning of its start that does not spoil its omega).
"""
import numpy as np

from .diagnostics import MIN_CONTACT_POINTS


class LandingWatch:
    """Observer (called with each accepted ``Step``) of the contact points per pulley of the
    model's ``contact`` term and of the error estimate on the belt's ``positions`` (free
    indices) in the steps where a contact region forms."""

    def __init__(self, model, contact, names, positions, q0, v0, fraction=0.01):
        self.model, self.contact, self.names = model, contact, names
        self.positions = np.asarray(positions, dtype=np.int64)
        self.fraction = fraction
        self.points = contact.points_per_pulley(model, model.expand(q0), model.expand_rate(v0),
                                                0.0)
        self.landings = []              # (error, t, pulley, points before, points after)

    def __call__(self, step):
        points = self.contact.points_per_pulley(self.model, self.model.expand(step.q),
                                                self.model.expand_rate(step.v), step.t)
        if step.error is not None:
            rise = points - self.points
            for k in np.flatnonzero((rise >= MIN_CONTACT_POINTS) & (2 * rise >= self.points)):
                error = float(np.max(np.abs(step.error[self.positions]), initial=0.0))
                self.landings.append((error, step.t, self.names[k], int(self.points[k]),
                                      int(points[k])))
        self.points = points

    def warnings(self, displacement_range):
        """One line for the worst landing whose error exceeds the fraction of the range of
        the belt's displacement (``OversizedSteps.ranges``), with a count of the others."""
        unresolved = sorted((landing for landing in self.landings
                             if landing[0] > self.fraction * displacement_range), reverse=True)
        if not unresolved:
            return []
        error, t, name, before, after = unresolved[0]
        more = (f"; {len(unresolved) - 1} more like it" if len(unresolved) > 1 else "")
        return [f"the belt lands on pulley {name} at t = {t:.4g} s ({before} -> {after} contact "
                f"points in one step) with a local displacement error of {error:.3g} m, "
                f"{error / displacement_range:.1%} of the displacement's range "
                f"{displacement_range:.3g} m (more than {self.fraction:.0%}): the step does not "
                f"resolve the impact{more}; shorten dt or set [analysis] time_tolerance"]
