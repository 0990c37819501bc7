"""Strain measures of the extensible elastica (paper eqs 35-38) at points of the centreline.

Everything here is pointwise in the *generalised strain* g = (r'_x, r'_y, r''_x, r''_y), the
quantities the energy depends on.  A strain measure comes back with its first and second
derivatives with respect to g, so that the weak forms (``forms.py``) and the fast kernels
(``kernels.py``) are both built from this one place:

    axial strain        eps = |r'| - 1                                   (eq 35)
    material curvature  K   = (r' x r'') / |r'|^2                        (eq 36)

K is the rate of change of the tangent angle per unit *reference* length; the geometric
curvature of the deformed line is K / |r'| (eq 37).

Arrays carry the components first: g has shape (4, ...), gradients (4, ...), Hessians
(4, 4, ...), with any trailing shape (elements, quadrature points).
"""
import numpy as np


def cross(a, b):
    """Scalar cross product a x b of planar vectors with components first."""
    return a[0] * b[1] - a[1] * b[0]


def perp(a):
    """Rotation by +90 degrees, the a^perp of eq 4."""
    return np.stack((-a[1], a[0]))


def generalised_strain(slope, second):
    """Stack r' and r'' (each (2, ...)) into g (4, ...)."""
    return np.concatenate((slope, second), axis=0)


def _outer(u, v):
    return u[:, None] * v[None, :]


def axial_strain(g):
    """eps = |r'| - 1 and its derivatives with respect to g."""
    a = g[:2]
    stretch = np.sqrt(a[0] ** 2 + a[1] ** 2)
    t = a / stretch
    grad = np.zeros_like(g)
    grad[:2] = t
    hess = np.zeros((4,) + g.shape)
    hess[:2, :2] = -_outer(t, t) / stretch
    hess[0, 0] += 1.0 / stretch
    hess[1, 1] += 1.0 / stretch
    return stretch - 1.0, grad, hess


def material_curvature(g):
    """K = (r' x r'') / |r'|^2 and its derivatives with respect to g."""
    a, b = g[:2], g[2:]
    m = a[0] ** 2 + a[1] ** 2
    K = cross(a, b) / m
    pa_m = perp(a) / m
    grad = np.concatenate((-(perp(b) + 2.0 * K * a) / m, pa_m))
    hess = np.zeros((4,) + g.shape)
    # d2K/da2 = 2 (b^perp a^T + a b^perp^T) / m^2 - 2 K I / m + 8 K a a^T / m^2
    u = 2.0 * perp(b) / m + 4.0 * K * a / m
    hess[:2, :2] = (_outer(u, a) + _outer(a, u)) / m
    hess[0, 0] -= 2.0 * K / m
    hess[1, 1] -= 2.0 * K / m
    # d2K/da db = -R / m - 2 a (a^perp)^T / m^2 with R the +90 degree rotation
    hess[:2, 2:] = -2.0 * _outer(a / m, pa_m)
    hess[0, 3] += 1.0 / m
    hess[1, 2] -= 1.0 / m
    hess[2:, :2] = np.swapaxes(hess[:2, 2:], 0, 1)
    return K, grad, hess


def elastica_density(g, EA, EI, K0=0.0):
    """Strain energy density w = (EA eps^2 + EI (K - K0)^2) / 2 of eq 38 and its g-derivatives.

    Returns (w, dw/dg, d2w/dg2); the second is the stress resultant conjugate to g:
    dw/dg = N deps/dg + M dK/dg with axial force N = EA eps and bending moment M = EI (K - K0).
    """
    eps, deps, ddeps = axial_strain(g)
    K, dK, ddK = material_curvature(g)
    N = EA * eps
    M = EI * (K - K0)
    w = 0.5 * (N * eps + M * (K - K0))
    dw = N * deps + M * dK
    ddw = N * ddeps + M * ddK
    ddw[:2, :2] += EA * _outer(deps[:2], deps[:2])
    ddw += EI * _outer(dK, dK)
    return w, dw, ddw


def damping_density(g, rate, d_EA, d_EI):
    """Viscous stress of strain-rate damping and its derivatives.

    ``rate`` is the material rate of g (4, ...).  The dissipative generalised stress is
    s = d_EA eps_dot deps/dg + d_EI K_dot dK/dg with eps_dot = deps/dg . rate and
    K_dot = dK/dg . rate.  Returns (s, ds/drate, ds/dg at fixed rate).
    """
    eps, deps, ddeps = axial_strain(g)
    K, dK, ddK = material_curvature(g)
    eps_dot = np.einsum("i...,i...->...", deps, rate)
    K_dot = np.einsum("i...,i...->...", dK, rate)
    s = d_EA * eps_dot * deps + d_EI * K_dot * dK
    ds_drate = d_EA * deps[:, None] * deps[None, :] + d_EI * dK[:, None] * dK[None, :]
    ds_dg = (d_EA * (deps[:, None] * np.einsum("ji...,i...->j...", ddeps, rate)[None, :]
                     + eps_dot * ddeps)
             + d_EI * (dK[:, None] * np.einsum("ji...,i...->j...", ddK, rate)[None, :]
                       + K_dot * ddK))
    return s, ds_drate, ds_dg
