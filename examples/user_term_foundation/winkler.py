"""A Winkler foundation under the belt: springs of stiffness k [N/m^2] (force per reference
length and per metre of deflection) acting normal to the reference line, so that the belt may
slide and stretch along it freely.  n0 is the unit normal of the reference configuration r0."""
import numpy as np
from skfem import BilinearForm, Functional, LinearForm
from skfem.helpers import dot


def normal(w):
    slope = w.r0.grad[:, 0]
    return np.stack((-slope[1], slope[0])) / np.sqrt(dot(slope, slope))


@LinearForm
def force(v, w):
    """k ((r - r0) . n0) (n0 . v): on the left of M q'' + f_int + f_term = f_ext, it resists."""
    n0 = normal(w)
    return w["k"] * dot(w.r - w.r0, n0) * dot(n0, v)


@BilinearForm
def tangent(u, v, w):
    n0 = normal(w)
    return w["k"] * dot(u, n0) * dot(n0, v)


@Functional
def energy(w):
    """The springs' energy k ((r - r0) . n0)^2 / 2 [J per metre]."""
    return 0.5 * w["k"] * dot(w.r - w.r0, normal(w)) ** 2
