"""Pointwise strain measures of the extensible elastica (paper eqs 35-38) and their derivatives.

Every derivative that ``elastica.py`` returns is checked against central differences of the
function it differentiates, at random generalised strains g = (r', r''), and the material
curvature against the geometry of eq 37.
"""
import numpy as np
import pytest

from skfem_belt.elastica import (axial_strain, cross, damping_density, elastica_density,
                                 generalised_strain, material_curvature, perp)
from skfem_belt.mesh import BeltMesh
from skfem_belt.path import circle

STEP = 1e-6
# Central differences with step h on O(1) data: truncation h^2 |f'''| / 6 ~ 1e-13 and round-off
# eps |f| / h ~ 1e-10; measured errors are 5e-11 .. 2e-10 relative.  1e-7 leaves a wide margin while
# still catching any wrong term (those give O(1) relative errors).
FD_TOL = 1e-7


def random_strains(seed, n=20, batch=(3, 5)):
    """Random g with |r'| in about [0.5, 1.5] (the physical range: no degenerate slopes)."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(-np.pi, np.pi, batch)
    stretch = rng.uniform(0.5, 1.5, batch)
    slope = stretch * np.array([np.cos(angle), np.sin(angle)])
    second = rng.uniform(-2.0, 2.0, (2,) + batch)
    return generalised_strain(slope, second)


def fd_gradient(fun, g, h=STEP):
    """Central-difference derivative of a function of g (4, ...) returning (...) or (k, ...)."""
    cols = []
    for i in range(4):
        e = np.zeros_like(g)
        e[i] = h
        cols.append((fun(g + e) - fun(g - e)) / (2 * h))
    return np.stack(cols, axis=0 if np.ndim(cols[0]) == g.ndim - 1 else 1)


def rel_err(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


MEASURES = {"axial_strain": axial_strain, "material_curvature": material_curvature,
            "elastica_density": lambda g: elastica_density(g, 3.0, 0.7, 0.4)}


@pytest.mark.parametrize("name", sorted(MEASURES))
def test_gradient_and_hessian_by_finite_differences(name):
    """grad = d f / d g and hess = d grad / d g (central differences) for eps, K and w."""
    fun = MEASURES[name]
    g = random_strains(1)
    f, grad, hess = fun(g)
    assert grad.shape == g.shape and hess.shape == (4,) + g.shape
    assert rel_err(fd_gradient(lambda x: fun(x)[0], g), grad) < FD_TOL
    # hess[i, j] = d grad_i / d g_j: the FD of grad (component i first) in direction j
    fd_hess = fd_gradient(lambda x: fun(x)[1], g)            # (4 i, 4 j, ...)
    assert rel_err(fd_hess, hess) < FD_TOL
    # Hessians of smooth scalar functions are symmetric (exactly, as written)
    assert np.abs(hess - np.swapaxes(hess, 0, 1)).max() <= 1e-14 * np.abs(hess).max()


def test_values_of_strain_measures():
    """eps = |r'| - 1 (eq 35), K = r' x r'' / |r'|^2 (eq 36), w = (EA eps^2 + EI (K-K0)^2) / 2 (eq 38)."""
    g = random_strains(2)
    a, b = g[:2], g[2:]
    eps = np.hypot(a[0], a[1]) - 1.0
    K = (a[0] * b[1] - a[1] * b[0]) / (a[0] ** 2 + a[1] ** 2)
    assert np.abs(axial_strain(g)[0] - eps).max() < 1e-15
    assert np.abs(material_curvature(g)[0] - K).max() < 1e-14 * np.abs(K).max()
    EA, EI, K0 = 3.0, 0.7, 0.4
    w, dw, _ = elastica_density(g, EA, EI, K0)
    assert np.allclose(w, 0.5 * (EA * eps**2 + EI * (K - K0) ** 2), rtol=1e-14, atol=0)
    # dw/dg = N deps/dg + M dK/dg with N = EA eps, M = EI (K - K0)
    expect = EA * eps * axial_strain(g)[1] + EI * (K - K0) * material_curvature(g)[1]
    assert rel_err(dw, expect) < 1e-14
    # K0 as an array at the points (a callable of x evaluated at quadrature points)
    K0_field = np.linspace(-1, 1, g[0].size).reshape(g.shape[1:])
    w2 = elastica_density(g, EA, EI, K0_field)[0]
    assert np.allclose(w2, 0.5 * (EA * eps**2 + EI * (K - K0_field) ** 2), rtol=1e-14, atol=0)


def test_helpers_cross_and_perp():
    """perp rotates by +90 degrees (eq 4) and the scalar cross product is a x b = perp(a) . b."""
    a, b = np.array([0.3, -1.2]), np.array([2.0, 0.5])
    assert np.array_equal(perp(a), np.array([1.2, 0.3]))
    assert cross(a, b) == pytest.approx(0.3 * 0.5 - (-1.2) * 2.0, abs=1e-15)
    assert cross(a, b) == pytest.approx(perp(a) @ b, abs=1e-15)


def test_curvature_is_stretch_times_geometric_curvature():
    """eq 37 for r = R (cos phi(x), sin phi(x)) with non-uniform stretch phi' R: K = |r'| / R = phi'."""
    R = 0.8
    x = np.linspace(0.0, 2.0, 25)
    phi = 0.3 + 1.1 * x + 0.2 * np.sin(2 * x)                # tangent angle rate phi' > 0
    dphi = 1.1 + 0.4 * np.cos(2 * x)
    ddphi = -0.8 * np.sin(2 * x)
    c, s = np.cos(phi), np.sin(phi)
    slope = R * dphi * np.array([-s, c])
    second = R * ddphi * np.array([-s, c]) - R * dphi**2 * np.array([c, s])
    K, _, _ = material_curvature(generalised_strain(slope, second))
    stretch = np.hypot(*slope)
    kappa = 1.0 / R                                           # the deformed line is this circle
    assert np.abs(K - stretch * kappa).max() < 1e-14
    assert np.abs(K - dphi).max() < 1e-14
    # uniformly stretched circle: |r'| = lam, kappa = 1 / (lam R), K = 1 / R for any stretch
    for lam in (0.7, 1.0, 1.3):
        slope = lam * np.array([-s, c])
        second = -lam / R * np.array([c, s])
        K = material_curvature(generalised_strain(slope, second))[0]
        assert np.abs(K - lam * (1.0 / (lam * R))).max() < 1e-14
        assert np.abs(axial_strain(generalised_strain(slope, second))[0] - (lam - 1)).max() < 1e-15


def test_curvature_of_stretched_circle_mesh():
    """On a mesh: a circle of radius R scaled by lam has K = 1 / R independent of lam (eq 37).

    Scaling every DOF by lam scales r' and r'' alike, so K is unchanged to round-off while the
    geometric curvature K / |r'| drops by 1 / lam and eps + 1 grows by lam.  Against the exact
    1 / R, K of the interpolated circle is off by the O(h^2) error of a cubic's second derivative
    (2e-3 at 32 elements), so that part is checked as a convergence rate.
    """
    R = 0.5

    def strains(n, lam):
        mesh = BeltMesh.uniform(2 * np.pi * R, n, closed=True)
        q = lam * mesh.nodal_values(circle([0.0, 0.0], R))
        r = mesh.basis.interpolate(q)
        g = generalised_strain(r.grad[:, 0], r.hess[:, 0, 0])
        return axial_strain(g)[0], material_curvature(g)[0], np.hypot(*g[:2])

    eps1, K1, st1 = strains(32, 1.0)
    # r'' sums O(R) nodal values times shape derivatives of 6 / h^2 (cancellation): its
    # round-off is about eps 6 R / h^2 = 7e-14 here; a factor 10 of margin
    h = 2 * np.pi * R / 32
    tol_K = 10 * np.finfo(float).eps * 6 * R / h**2
    for lam in (0.8, 1.2):
        eps, K, stretch = strains(32, lam)
        assert np.abs(K - K1).max() < tol_K
        assert np.abs((eps + 1) - lam * (eps1 + 1)).max() < 1e-15 * 4
        assert np.abs(K / stretch - K1 / (lam * st1)).max() < tol_K
        assert np.abs(eps - (lam - 1)).max() < 1e-5 * lam           # O(h^4) slope length error
    errors = [np.abs(strains(n, 1.2)[1] * R - 1.0).max() for n in (32, 64, 128)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[0] < 3e-3
    assert np.all(np.abs(rates - 2.0) < 0.1), rates


def test_damping_density_derivatives():
    """s = d Phi / d rate of Phi = (d_EA eps_dot^2 + d_EI K_dot^2) / 2; ds/drate, ds/dg by FD."""
    g = random_strains(3)
    rate = random_strains(4) - random_strains(5)                     # any rate, of both signs
    d_EA, d_EI = 2.5, 0.3
    s, ds_drate, ds_dg = damping_density(g, rate, d_EA, d_EI)

    # material rates as time derivatives along g(t) = g + t rate
    def strain_rates(gg):
        t = STEP
        eps_dot = (axial_strain(gg + t * rate)[0] - axial_strain(gg - t * rate)[0]) / (2 * t)
        K_dot = (material_curvature(gg + t * rate)[0] - material_curvature(gg - t * rate)[0]) / (2 * t)
        return eps_dot, K_dot

    eps_dot, K_dot = strain_rates(g)

    def potential(r):
        eps_dot = np.einsum("i...,i...->...", axial_strain(g)[1], r)
        K_dot = np.einsum("i...,i...->...", material_curvature(g)[1], r)
        return 0.5 * (d_EA * eps_dot**2 + d_EI * K_dot**2)

    # Phi is quadratic in the rate: s = dPhi/drate (FD truncation zero, round-off only)
    assert rel_err(fd_gradient(potential, rate), s) < FD_TOL
    # and s . rate = 2 Phi = d_EA eps_dot^2 + d_EI K_dot^2 with FD time rates
    dissipation = np.einsum("i...,i...->...", s, rate)
    assert rel_err(dissipation, d_EA * eps_dot**2 + d_EI * K_dot**2) < FD_TOL
    assert dissipation.min() >= 0.0
    assert rel_err(fd_gradient(lambda r: damping_density(g, r, d_EA, d_EI)[0], rate), ds_drate) < FD_TOL
    assert rel_err(fd_gradient(lambda x: damping_density(x, rate, d_EA, d_EI)[0], g), ds_dg) < FD_TOL
    # ds/drate is symmetric positive semi-definite (a viscous stress)
    assert np.abs(ds_drate - np.swapaxes(ds_drate, 0, 1)).max() <= 1e-15 * np.abs(ds_drate).max()
