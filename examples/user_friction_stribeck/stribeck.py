"""A Stribeck friction law for the roll contact ([contact] law = "stribeck.py:stribeck").

The friction coefficient falls from its static value mu_static at rest to the Coulomb value
mu (the scene's [contact] mu) as the slip speed |w| grows past the Stribeck speed v_stribeck:

    mu(|w|) = mu + (mu_static - mu) exp(-(|w| / v_stribeck)^2)

and eq 49's regularisation is kept: the point sticks, F_T = c_cT A_c w, while
c_cT A_c |w| <= mu(|w|) |F_N|, and slips, F_T = mu(|w|) |F_N| w / |w|, beyond (w = v_roll - v_c,
the whole relative velocity).  The two pieces are declared as branches (0 stick, 1 slip), so
that the solver can hold them while it solves and check them after.  Derivatives: by complex
step (no law_tangent), which is why the law is written in numpy functions only.
"""
import numpy as np

STICK, SLIP = 0, 1


def stribeck(relative, normal_force, area, mu, c_cT, mu_static, v_stribeck, branch=None,
             direction=None, **inputs):
    speed = np.linalg.norm(relative, axis=1)
    friction = mu + (mu_static - mu) * np.exp(-(speed / v_stribeck) ** 2)
    creep = c_cT * area
    slips = creep * speed > friction * normal_force if branch is None else branch == SLIP
    # the slip along w / |w|, or on frozen branches along the direction held (w / |w| is
    # singular at w = 0, which the solver's iterates may cross)
    along = relative / np.maximum(speed, 1e-300)[:, None] if direction is None else direction
    force = np.where(slips[:, None], (friction * normal_force)[:, None] * along,
                     creep[:, None] * relative)
    return force, np.where(slips, SLIP, STICK)
