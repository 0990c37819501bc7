"""Air drag on the belt: f = c |v| v [N/m] with v the material velocity (tests/test_user_physics.py)."""
import numpy as np
from skfem import LinearForm
from skfem.helpers import dot


@LinearForm
def drag(v, w):
    speed = np.sqrt(dot(w.velocity, w.velocity))
    return w["c"] * speed * dot(w.velocity, v)
