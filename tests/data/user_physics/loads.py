"""Loads written as user terms (tests/test_user_physics.py): on the left of
M q'' + f_int + lambda f_term = f_ext, a load f_ext is the term -f_ext."""
import numpy as np
from skfem import LinearForm
from skfem.helpers import dot


@LinearForm
def dead(v, w):
    """A dead load q [N/m] along -y per reference length."""
    return w["q"] * v[1]


@LinearForm
def follower(v, w):
    """A pressure p [N/m] on the belt's left side, per reference length: the force
    -p (-r'_y, r'_x) (down for a belt along +x), which turns with the belt."""
    slope = w.r.grad[:, 0]
    normal = np.stack((-slope[1], slope[0]))
    return w["p"] * dot(normal, v)
