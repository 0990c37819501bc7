"""A static load path whose end does not depend on its steps.

``solve_static`` accepts every load step that converges, but a step that passes contact
switches (points landing on a small pulley) can converge to another equilibrium than the one
the path leads to: a frictionless belt loop, held along its path only by the soft gauge spring,
slides around its pulleys by centimetres to a state that the discretisation's own unbalance
holds.  Such a step stands out: it changes the state by far more per unit load than the path
does elsewhere, or its Newton iteration needs more than one pass's iterations (the contact
branches changed pass after pass).  ``resolved_static`` then solves the path again with twice
the steps, until no step stands out.  A step that still does after ``REFINEMENTS`` doublings
is a jump however short the step: the path snaps through (an equilibrium branch ends), and the
state beyond depends on the steps; a warning says so.
"""
import numpy as np

from .newton import SolverError
from .statics import NonFiniteLoadStep, solve_static

# A step whose change of state per unit load exceeds JUMP times the path's median
# stands out; the path is solved with twice the steps up to REFINEMENTS times.
JUMP = 4.0
REFINEMENTS = 2


def suspect_steps(model, path, settings):
    """Load factors of the steps of ``path`` (a ``LoadPath``) that may have jumped (see the
    module docstring); the first step, from the reference configuration into contact, is
    exempt from the rate test."""
    states, load = np.array(path.states), np.array(path.load)
    rates = np.max(np.abs(np.diff(states, axis=0)) / model.dof_scale, axis=1) / np.diff(load)
    steep = np.zeros(len(rates), dtype=bool)
    if len(rates) > 2:
        steep[1:] = rates[1:] > JUMP * np.median(rates[1:])
    passes = np.array(path.iterations[1:]) > settings.max_iterations
    return [float(l) for l in load[1:][steep | passes]]


def resolved_static(model, load_steps, settings, progress=None):
    """``solve_static`` from the reference configuration with ``load_steps`` steps, solved
    again with twice the steps while a step stands out (``suspect_steps``).  Returns (path,
    warning or None); raises ``SolverError`` as ``solve_static`` does on the first attempt (a
    refined attempt that fails leaves the last path solved, and the warning)."""
    path = solve_static(model, load_steps, settings=settings, v0=0.0, progress=progress)
    steps, suspect = load_steps, suspect_steps(model, path, settings)
    for _ in range(REFINEMENTS):
        if not suspect:
            break
        if progress is not None:
            progress(f"the load step to {suspect[0]:.4g} may have jumped: solving the path "
                     f"again with {2 * steps} steps")
        try:
            path = solve_static(model, 2 * steps, settings=settings, v0=0.0,
                                progress=progress)
        except NonFiniteLoadStep:
            raise                     # NaN or Inf: the refined path would meet it too
        except SolverError:
            break
        steps, suspect = 2 * steps, suspect_steps(model, path, settings)
    if not suspect:
        return path, None
    return path, (f"the static state may depend on the load steps: the load path jumps at "
                  f"load factor {suspect[0]:.4g} even with {steps} steps (a snap-through, or "
                  "contact switches that the mesh cannot resolve)")
