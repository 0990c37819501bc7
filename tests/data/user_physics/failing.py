"""User forms that fail during a run (tests/test_user_physics.py)."""
import numpy as np
from skfem import LinearForm
from skfem.helpers import dot


@LinearForm
def late_error(v, w):
    """A spring that raises once the time passes t_fail."""
    if w.t > w["t_fail"]:
        raise ValueError("the spring broke")
    return w["k"] * dot(w.r - w.r0, v)


@LinearForm
def late_nan(v, w):
    """A spring that gives NaN once the time passes t_fail."""
    factor = np.nan if w.t > w["t_fail"] else 1.0
    return factor * w["k"] * dot(w.r - w.r0, v)


@LinearForm
def deflection_error(v, w):
    """A spring that raises once the belt is deflected by more than d_fail [m] anywhere."""
    if np.max(np.abs(w.r[1] - w.r0[1])) > w["d_fail"]:
        raise RuntimeError("deflected too far")
    return w["k"] * dot(w.r - w.r0, v)
