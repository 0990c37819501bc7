"""Continuation in a coefficient of the contact law: a hard value reached from an easier one's
solution.

Two coefficients of the law (paper section 5) make its equations hard when they are large, and
the solution depends smoothly on both:
- the penalty c_c (eq 43): the stiffer, the smaller Newton's basin (a micrometre of
  penetration is a large force), while the penetration itself falls like 1 / c_c;
- the creep coefficient c_cT (eq 49): the slope of the regularised Coulomb law
  F_T = sat(c_cT A_c s, mu |F_N|).  The larger, the sharper the saturation, and near the
  transmissible torque, where most of a wrap slips, the few sticking points that fix a free
  pulley's speed make the equations nearly singular; a smaller slope smooths the law (more
  creep), so that the stiff law is a homotopy away.
``stiffen`` solves at a softer value (a decade lower at a time until that succeeds) and raises
the coefficient back in geometric steps, each solve starting from the previous solution; a
step that fails is shortened, and lengthened again after it succeeds.
"""
from contextlib import contextmanager

import numpy as np

from .newton import SolverError

# Start at most SOFTER decades below the value; raise by FACTOR per
# step, after a failed step by the square root of the factor it tried (down to SHORTEST),
# after a success by its square again (up to FACTOR).
SOFTER = 3
FACTOR = np.sqrt(10.0)
SHORTEST = 1.05


@contextmanager
def coefficient(contact, name, value):
    """Evaluate ``contact`` (a ``RollContact``) with its coefficient ``name`` ("c_c" or
    "c_cT") at ``value`` inside the block."""
    saved = getattr(contact, name)
    setattr(contact, name, float(value))
    try:
        yield contact
    finally:
        setattr(contact, name, saved)


def stiffen(contact, name, solve, resolve):
    """Solve with the contact coefficient ``name`` at its value by continuation from softer ones.

    ``solve()`` solves from scratch at the coefficient in force, ``resolve(state)`` from a
    nearby solution ``state``; both raise ``SolverError`` when they fail.  Returns (state,
    the coefficients solved at, softest first); raises ``SolverError`` if no softer value
    down to ``SOFTER`` decades solves, or if a step up shorter than ``SHORTEST`` fails."""
    target = getattr(contact, name)
    for decades in range(1, SOFTER + 1):
        value = target * 10.0 ** -decades
        try:
            with coefficient(contact, name, value):
                state = solve()
            break
        except SolverError as err:
            failure = err
    else:
        raise SolverError(f"no solution with {name} down to {value:g} either ({failure})")
    values, factor = [value], FACTOR
    while value < target:
        # rounded to 12 digits: two steps of sqrt(10) from 1e8 make 1e9, not 1.0000000000000001e9
        trial = min(float(f"{value * factor:.12g}"), target)
        try:
            with coefficient(contact, name, trial):
                state = resolve(state)
        except SolverError as err:
            factor = np.sqrt(factor)
            if factor < SHORTEST:
                raise SolverError(f"continuation in {name} stopped at {value:g} on the way "
                                  f"to {target:g} ({err})") from None
            continue
        value = trial
        values.append(value)
        factor = min(factor ** 2, FACTOR)          # a shortened step grows back
    return state, values
