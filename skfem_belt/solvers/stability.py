"""Where a tangent matrix becomes singular: buckling loads, limit points, critical speeds.

A state is stable (for conservative loading) while the symmetric part of its tangent is
positive definite.  ``lowest_eigenvalue`` follows the eigenvalue that crosses zero; between two
states on either side of the crossing ``locate_crossing`` finds the parameter by the Illinois
(regula falsi) method on that eigenvalue.
"""
import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

DENSE_LIMIT = 1500


def lowest_eigenvalue(J):
    """Smallest (algebraic) eigenvalue of the symmetric part of J."""
    K = 0.5 * (J + J.T)
    if K.shape[0] <= DENSE_LIMIT:
        return float(sla.eigvalsh(K.toarray(), subset_by_index=[0, 0])[0])
    shift = -1e-8 * float(abs(K.diagonal()).max())
    value = spla.eigsh(K.tocsc(), k=1, sigma=shift, which="LM", return_eigenvectors=False)
    return float(value[0])


def locate_crossing(evaluate, a, b, fa, fb, tol=1e-9, max_iterations=60):
    """Parameter p in [a, b] where ``evaluate(p)`` (a continuous scalar) vanishes.

    fa, fb = evaluate(a), evaluate(b) must differ in sign.  Returns p.
    """
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if np.sign(fa) == np.sign(fb):
        raise ValueError("locate_crossing needs values of opposite sign at the ends")
    side, previous = 0, None
    for _ in range(max_iterations):
        p = (a * fb - b * fa) / (fb - fa)
        if previous is not None and abs(p - previous) <= tol * max(abs(p), 1e-300):
            return p
        fp = evaluate(p)
        previous = p
        if fp == 0.0 or abs(b - a) <= tol * max(abs(a), abs(b), 1e-300):
            return p
        if np.sign(fp) == np.sign(fb):
            b, fb = p, fp
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = p, fp
            if side == 1:
                fb *= 0.5
            side = 1
    return p
