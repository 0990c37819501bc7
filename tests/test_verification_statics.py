"""Verification of the statics against closed-form solutions of the elastica.

EI = 1 N m^2, L = 1 m and EA = 1e7 N (EA L^2 / EI = 1e7: the belt is effectively inextensible,
its axial strain under these loads is <= 2e-6) throughout.  Expected numbers are computed here:
the circle of a tip moment, the elliptic-integral solutions of the cantilever under a dead tip
load and of the buckled (pinned-pinned and clamped-free) column, the Euler loads.  The elliptic
formulas are themselves checked against an independent shooting integration of the elastica
ODE and against Mattiasson's published table.

Every tolerance below was set from the errors measured at the mesh it applies to (quoted in the
comments, with the package at commit a04a416) with a margin of about 1.5-3x (more where the
measured value is round-off).

Two properties of the element that shape the meshes used here:

- membrane locking: with EA h^2 / EI large the fully integrated cubic cable element has spurious
  axial strains that stiffen the bending response.  With EA = 1e7 the tip-load and post-buckling
  errors are pre-asymptotic (observed orders 3-5) until about 32 elements per half wave.
- an all-DOF clamp fixes the slope *vector* r' = (1, 0), so also the stretch |r'| = 1 at the
  clamp: a compressed clamped column has N = 0 at the clamp instead of -P, an O(P) axial-force
  error over the first element at every mesh size.  Fixing only rx, ry, dry (the slope
  direction) has N = -P exactly (``test_direction_clamp_compressed_column_is_exact``).
"""
import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipj, ellipk, ellipkinc

from skfem_belt import (BeltMesh, BeltModel, NodalLoad, Section, Support, line, run,
                        solve_static)
from skfem_belt.solvers.stability import lowest_eigenvalue

from helpers import example

EI = 1.0          # N m^2
L = 1.0           # m
EA = 1.0e7        # N
SECTION = Section(EA=EA, EI=EI, rhoA=1.0)
CLAMP = ("rx", "ry", "drx", "dry")


# ---- closed-form and reference solutions ---------------------------------------------------

def tip_moment_shape(x, M):
    """Cantilever (clamped at x = 0 along +x) under a tip moment M: a circle of radius EI/M."""
    R = EI / M
    return np.array([R * np.sin(x / R), R * (1.0 - np.cos(x / R))])


def tip_load_exact(k):
    """Inextensible cantilever under a dead transverse tip load, k = P L^2 / EI.

    Returns (u/L, v/L, alpha): horizontal and vertical tip displacement and tip rotation.
    With psi the (downward) tangent angle, psi'' = -k cos psi, psi(0) = 0, psi'(L) = 0; the
    substitution 1 + sin psi = 2 p^2 sin^2 phi gives sqrt(k) = K(p) - F(phi0, p) with
    sin phi0 = 1 / (sqrt(2) p), tip angle sin alpha = 2 p^2 - 1, horizontal tip position
    sqrt(2 sin alpha / k) L and v / L = 1 - 2 (E(p) - E(phi0, p)) / sqrt(k) (Bisshopp-Drucker).
    scipy's elliptic functions take the parameter m = p^2.
    """
    p = tip_load_modulus(k)
    m, phi0 = p * p, np.arcsin(1.0 / (np.sqrt(2.0) * p))
    alpha = np.arcsin(2.0 * m - 1.0)
    v = 1.0 - 2.0 * (ellipe(m) - ellipeinc(phi0, m)) / np.sqrt(k)
    return 1.0 - np.sqrt(2.0 * np.sin(alpha) / k), v, alpha


def tip_load_axial_force(k, s):
    """The same cantilever's axial force over the tip load, N / P = sin psi, at s = x / L:
    along the belt the substitution above gives sqrt(k) s = F(phi, p) - F(phi0, p), so that
    sin phi = sn(F(phi0, p) + sqrt(k) s) and sin psi = 2 p^2 sn^2 - 1 (0 at the clamp, sin
    alpha at the tip)."""
    p = tip_load_modulus(k)
    m = p * p
    sn = ellipj(ellipkinc(np.arcsin(1.0 / (np.sqrt(2.0) * p)), m) + np.sqrt(k) * np.asarray(s),
                m)[0]
    return 2.0 * m * sn**2 - 1.0


def tip_load_modulus(k):
    """p of ``tip_load_exact``: the root of sqrt(k) = K(p) - F(phi0, p)."""
    def length(p):
        phi0 = np.arcsin(1.0 / (np.sqrt(2.0) * p))
        return ellipk(p * p) - ellipkinc(phi0, p * p)

    return brentq(lambda p: length(p) - np.sqrt(k), (1.0 + 1e-15) / np.sqrt(2.0), 1.0 - 1e-16,
                  xtol=1e-16, rtol=1e-15)


def tip_load_shooting(k):
    """The same by shooting on psi'(0) with an adaptive ODE integrator (independent check)."""
    def integrate(c):
        rhs = lambda s, y: [y[1], -k * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]
        return solve_ivp(rhs, (0.0, 1.0), [0.0, c, 0.0, 0.0], method="DOP853", rtol=1e-13,
                         atol=1e-14).y[:, -1]

    c = brentq(lambda c: integrate(c)[1], 1e-6, k, xtol=1e-15, rtol=1e-15)   # psi'(0) = k x_tip
    psi, _, x, y = integrate(c)
    return 1.0 - x, y, psi


def column_exact(ratio, kind):
    """Buckled inextensible column at P / P_cr = ratio: (deflection/L, shortening/L, angle).

    Pinned-pinned (length L): sqrt(P/EI) L = 2 K(k), k = sin(alpha/2), alpha the end rotation;
    midspan deflection k L / K, end shortening L (2 - 2 E/K).  Clamped-free is half of a pinned
    column of length 2L: the same k, tip deflection 2 k L / K, tip shortening L (2 - 2 E/K),
    tip rotation alpha.  P / P_cr = (2 K(k) / pi)^2 in both.
    """
    m = brentq(lambda m: 2.0 * ellipk(m) / np.pi - np.sqrt(ratio), 0.0, 1.0 - 1e-15,
               xtol=1e-16, rtol=1e-15)
    k, K, E = np.sqrt(m), ellipk(m), ellipe(m)
    deflection = (k / K if kind == "pinned" else 2.0 * k / K)
    return deflection, 2.0 - 2.0 * E / K, 2.0 * np.arcsin(k)


def column_shooting(ratio):
    """Pinned-pinned column by shooting (independent check of ``column_exact``).

    From a pinned end (theta = alpha, theta' = 0) integrate theta'' = -lambda^2 sin theta with
    lambda = 1 to the first zero of theta, the midspan, at s*: the column has L = 2 s*,
    P / P_cr = (lambda L / pi)^2; alpha is found so that this is ``ratio``.
    """
    def quarter(alpha):
        rhs = lambda s, y: [y[1], -np.sin(y[0]), np.cos(y[0]), np.sin(y[0])]
        midspan = lambda s, y: y[0]
        midspan.terminal, midspan.direction = True, -1
        sol = solve_ivp(rhs, (0.0, 100.0), [alpha, 0.0, 0.0, 0.0], method="DOP853", rtol=1e-13,
                        atol=1e-14, events=midspan)
        return sol.t_events[0][0], sol.y_events[0][0]

    alpha = brentq(lambda a: (2.0 * quarter(a)[0] / np.pi) ** 2 - ratio, 1e-3, 3.1, xtol=1e-15)
    s, (_, _, x, y) = quarter(alpha)
    return y / (2.0 * s), 1.0 - x / s, alpha


def euler_load(kind):
    """Euler load [N]: pi^2 EI / L^2 pinned-pinned, pi^2 EI / (4 L^2) clamped-free."""
    return math.pi**2 * EI / L**2 * (1.0 if kind == "pinned" else 0.25)


def extensible_euler_load(kind):
    """Bifurcation load of the straight extensible column of this formulation.

    The pre-buckled column is compressed to stretch 1 - P/EA and the bending energy uses the
    material curvature (per reference length), so P (1 - P/EA) = P_E: the critical load is
    above the Euler load by the relative amount ~ P_E / EA (1e-6 pinned, 2.5e-7 clamped-free).
    """
    PE = euler_load(kind)
    return 0.5 * EA * (1.0 - math.sqrt(1.0 - 4.0 * PE / EA))


def rates(errors):
    """Observed orders between meshes that halve h."""
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


# ---- models ----------------------------------------------------------------------------------

def cantilever(n, loads, fix=CLAMP):
    mesh = BeltMesh.uniform(L, n)
    model = BeltModel(mesh, SECTION, mesh.nodal_values(line([0.0, 0.0], [L, 0.0])),
                      supports=[Support(0, fix)], loads=loads)
    return mesh, model


def column(kind, n, P, imperfection=0.0):
    """Column along +x compressed by P at x = L; a transverse imperfection force +y (N)."""
    mesh = BeltMesh.uniform(L, n)
    if kind == "pinned":
        supports = [Support(0, ("rx", "ry")), Support(n, ("ry",))]
        loads = [NodalLoad(n, force=(-P, 0.0)), NodalLoad(n // 2, force=(0.0, imperfection))]
    else:
        supports = [Support(0, CLAMP)]
        loads = [NodalLoad(n, force=(-P, imperfection))]
    model = BeltModel(mesh, SECTION, mesh.nodal_values(line([0.0, 0.0], [L, 0.0])),
                      supports=supports, loads=loads)
    return mesh, model


@lru_cache(maxsize=None)
def tip_moment_solution(phi, n):
    """Full DOF vector of the cantilever under M = phi EI / L (phi = tip rotation)."""
    M = phi * EI / L
    mesh, model = cantilever(n, [NodalLoad(n, moment=M)])
    path = solve_static(model, load_steps=math.ceil(4 * phi))      # ~15 degrees per step
    return mesh, model, model.expand(path.final)


@lru_cache(maxsize=None)
def tip_load_solution(k, n):
    mesh, model = cantilever(n, [NodalLoad(n, force=(0.0, -k * EI / L**2))])
    q = model.expand(solve_static(model, load_steps=10).final)
    return (L - q[mesh.dof("rx", n)]) / L, -q[mesh.dof("ry", n)] / L, \
        -math.atan2(q[mesh.dof("dry", n)], q[mesh.dof("drx", n)])


def critical_load(kind, n, tmp_path, fix=CLAMP):
    """P_cr [N] from ``[analysis] stability = true``: load to 1.2 P_E in 12 steps."""
    P = 1.2 * euler_load(kind)
    scene = example("verify_statics").column_scene(kind, n, P, fix)
    result = run(scene, out=tmp_path / f"{kind}_{n}_{len(fix)}")
    factor = result.summary["stability"]["critical_load_factor"]
    assert factor is not None and 0.75 < factor < 1.0
    return factor * P


# ---- the reference solutions themselves ------------------------------------------------------

# Mattiasson (1981), u/L and v/L of the cantilever tip under P L^2/EI = k, 5 decimals
MATTIASSON = {1: (0.05643, 0.30172), 2: (0.16064, 0.49346), 5: (0.38763, 0.71379),
              10: (0.55500, 0.81061)}


@pytest.mark.parametrize("k", sorted(MATTIASSON))
def test_tip_load_reference(k):
    """Elliptic-integral tip displacements = shooting to 1e-10 and Mattiasson's table to 5e-6."""
    exact, shot = tip_load_exact(k), tip_load_shooting(k)
    np.testing.assert_allclose(exact, shot, rtol=0.0, atol=1e-10)
    # the table is rounded to 5 decimals: half a unit of the last place plus float slack
    np.testing.assert_allclose(exact[:2], MATTIASSON[k], rtol=0.0, atol=5.01e-6)


@pytest.mark.parametrize("ratio", [1.2, 1.5, 2.0])
def test_column_reference(ratio):
    """Elliptic post-buckling relations of the pinned column = shooting to 1e-10."""
    np.testing.assert_allclose(column_exact(ratio, "pinned"), column_shooting(ratio),
                               rtol=0.0, atol=1e-10)


# ---- 1. tip moment: a circle -----------------------------------------------------------------

PHIS = {"quarter": math.pi / 2, "half": math.pi, "ring": 2 * math.pi}
MESHES = (8, 16, 32, 64)
# max position error [m] at 64 elements, measured: 1.30e-9, 3.17e-8, 3.95e-7
POSITION_TOL = {"quarter": 3e-9, "half": 7e-8, "ring": 1e-6}


def position_error(phi, n):
    mesh, model, q = tip_moment_solution(phi, n)
    f = model.fields(q, mesh.sample(8))
    exact = tip_moment_shape(f["x"], phi * EI / L)
    return float(np.max(np.hypot(f["rx"] - exact[0], f["ry"] - exact[1])))


@pytest.mark.parametrize("case", PHIS)
def test_tip_moment_circle(case):
    """Deformed shape = circle of radius EI/M to POSITION_TOL; positions converge like h^4."""
    phi = PHIS[case]
    errors = [position_error(phi, n) for n in MESHES]
    assert errors[-1] < POSITION_TOL[case]
    # measured orders over 8-16-32-64: quarter 4.35 4.10 4.01, half 4.86 3.98 3.98,
    # ring 6.11 3.97 3.96.  Cubic Hermite interpolation is O(h^4) in positions and the FE
    # solution of this smooth problem converges at that order; 3.7 fails anything like h^3.
    assert np.all(rates(errors) > 3.7), rates(errors)


@pytest.mark.parametrize("case", PHIS)
def test_tip_moment_stress_resultants(case):
    """Bending moment = M along the belt: recovered from element equilibrium exactly (no
    distributed load, so every element's end moments are M), from the curvature pointwise
    O(h^2); axial force 0: recovered exactly, from the strain -> 0 like h^4."""
    phi = PHIS[case]
    M = phi * EI / L
    moment_errors, strains = [], []
    for n in MESHES:
        mesh, model, q = tip_moment_solution(phi, n)
        f = model.fields(q, mesh.sample(8))
        # round-off: of nodal forces that cancel terms of size EA eps (EA = 1e7 N); measured
        # up to 2.8e-11 M and 1.1e-7 M / L
        assert np.max(np.abs(f["bending_moment"] - M)) < 1e-9 * M
        assert np.max(np.abs(f["axial_force"])) < 1e-6 * M / L
        moment_errors.append(np.max(np.abs(f["bending_moment_strain"] - M)) / M)
        strains.append(np.max(np.abs(f["axial_force_strain"])) / EA)
    # M = EI K needs second derivatives of the cubic: pointwise O(h^2).  Measured at 64
    # elements 5.0e-5, 2.0e-4, 8.0e-4 of M; orders 2.00 +- 0.03 over 8-16-32-64.
    assert moment_errors[-1] < 2e-3
    assert np.all(rates(moment_errors) > 1.9), rates(moment_errors)
    # The exact axial force is zero; the computed one is EA times a spurious strain that
    # converges like the positions.  Measured max strain at 64 elements: 6.9e-10, 1.1e-8,
    # 1.75e-7 (EA = 1e7 amplifies it to 0.007, 0.11, 1.75 N); orders 3.91-4.14.
    assert strains[-1] < 4e-7
    assert np.all(rates(strains) > 3.5), rates(strains)


def test_tip_moment_ring_closes():
    """phi = 2 pi: the tip returns to the origin with slope (1, 0) (64 elements)."""
    mesh, model, q = tip_moment_solution(2 * math.pi, 64)
    n = mesh.n_nodes - 1
    tip = np.array([q[mesh.dof(d, n)] for d in ("rx", "ry", "drx", "dry")])
    # measured: |r(L)| = 3.9e-7 m, |r'(L) - (1, 0)| = 2.4e-6
    assert np.hypot(tip[0], tip[1]) < 1e-6
    assert np.hypot(tip[2] - 1.0, tip[3]) < 5e-6


# ---- 2. dead tip load: the elastica ------------------------------------------------------------

@pytest.mark.parametrize("k", [1, 2, 5, 10])
def test_tip_load_elastica(k):
    """Tip u/L, v/L and rotation within 1e-4 of the exact elastica at 32 elements."""
    exact = np.array(tip_load_exact(k))
    fine = np.abs(np.array(tip_load_solution(k, 32)) - exact)
    coarse = np.abs(np.array(tip_load_solution(k, 16)) - exact)
    # measured at 32 elements (u, v, alpha): k=1 3.9e-7 1.3e-6 9.3e-7, k=2 2.8e-6 5.9e-6
    # 3.6e-6, k=5 1.5e-5 2.4e-5 8.0e-6, k=10 3.7e-5 5.5e-5 7.9e-6: the target of 1e-4 holds
    # with a margin of 1.8 in the worst case (membrane locking is what costs the elements).
    assert np.all(fine < 1e-4), fine
    # 16 -> 32 elements reduces the displacement errors by 9-47x (pre-asymptotic because of
    # locking); 8x (order 3) is the bound.  The tip rotation gains 4.9-44x (its error changes
    # sign between 16 and 32 elements for k = 10); 4x is its bound.
    assert np.all(coarse[:2] / fine[:2] > 8.0), coarse / fine
    assert coarse[2] / fine[2] > 4.0, coarse / fine


# ---- 3. Euler buckling -------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["pinned", "clamped_free"])
def test_euler_critical_load(kind, tmp_path):
    """Bifurcation load from the tangent's lowest eigenvalue vs pi^2 EI/L^2 (/4): 16 elements."""
    PE = euler_load(kind)
    error = critical_load(kind, 16, tmp_path) / PE - 1.0
    # measured: pinned 3.0e-6 (2.0e-6 discretisation + 1.0e-6 extensibility, see
    # extensible_euler_load), clamped-free 1.1e-7
    assert abs(error) < 5e-6


def test_euler_critical_load_convergence(tmp_path):
    """P_cr converges like h^4 (pinned-pinned and clamped-free, 2-4-8 and 1-2-4 elements)."""
    # Errors are taken against the extensible bifurcation load so that they are pure
    # discretisation error.  Cubic Hermite buckling loads converge like h^(2(p-1)) = h^4.
    pinned = [critical_load("pinned", n, tmp_path) / extensible_euler_load("pinned") - 1.0
              for n in (2, 4, 8)]
    # measured 7.52e-3, 5.12e-4, 3.27e-5: orders 3.88, 3.97; Rayleigh-Ritz upper bounds
    assert np.all(np.array(pinned) > 0.0)
    assert np.all(rates(pinned) > 3.8), rates(pinned)
    free = [critical_load("clamped_free", n, tmp_path) / extensible_euler_load("clamped_free")
            - 1.0 for n in (1, 2, 4)]
    # measured -1.34e-2, -8.67e-4, -2.84e-5: orders 3.95, 4.93.  *Below* the exact load: the
    # all-DOF clamp forces N = 0 at the clamp (see the module docstring), which unloads the
    # geometric stiffness of the first element.
    assert np.all(rates(np.abs(free)) > 3.8), rates(np.abs(free))


def test_direction_clamp_compressed_column_is_exact(tmp_path):
    """Clamping only rx, ry, dry: N = -P everywhere and P_cr converges from above like h^4."""
    P = 1.0
    mesh, model = cantilever(4, [NodalLoad(4, force=(-P, 0.0))], fix=("rx", "ry", "dry"))
    q = model.expand(solve_static(model, load_steps=1).final)
    f = model.fields(q, mesh.sample(8))
    # a uniform strain is in the cubic space, so this is exact up to round-off
    assert np.max(np.abs(f["axial_force"] + P)) < 1e-6 * P
    assert abs(q[mesh.dof("rx", 4)] - L * (1.0 - P / EA)) < 1e-12
    errors = [critical_load("clamped_free", n, tmp_path, fix=("rx", "ry", "dry")) /
              extensible_euler_load("clamped_free") - 1.0 for n in (1, 2, 4)]
    # measured 7.52e-3, 5.12e-4, 3.28e-5 (the pinned column of twice the length): orders 3.9
    assert np.all(np.array(errors) > 0.0)
    assert np.all(rates(errors) > 3.8), rates(errors)


def buckled_state(kind, n, ratio):
    """Equilibrium of the perfect column at P = ratio P_cr on the buckled branch (+y).

    Load stepping cannot leave the straight branch by itself: with a tiny imperfection Newton
    lands on the unstable near-straight equilibrium (or on the mirrored branch) after the
    bifurcation.  So a transverse force of 1% P_cr steers 40 load steps onto the buckled
    branch, and Newton then removes it (one step at full load from that state): the state
    compared is an equilibrium of the perfect column and the imperfection has no effect on it.
    """
    P = ratio * euler_load(kind)
    _, model = column(kind, n, P, imperfection=0.01 * euler_load(kind))
    guess = solve_static(model, load_steps=40).final
    mesh, model = column(kind, n, P)
    q = solve_static(model, load_steps=1, q0=guess).final
    # a stable equilibrium: the symmetric tangent is positive definite
    assert lowest_eigenvalue(model.evaluate(q)[1]) > 0.0
    q = model.expand(q)
    node = n // 2 if kind == "pinned" else n                   # midspan or tip
    slope = 0 if kind == "pinned" else n                       # end rotation measured there
    return np.array([q[mesh.dof("ry", node)] / L, (L - q[mesh.dof("rx", n)]) / L,
                     math.atan2(q[mesh.dof("dry", slope)], q[mesh.dof("drx", slope)])])


# meshes (coarse, fine) and tolerance: the pinned column has the curvature of the clamped-free
# column of half its length, so it needs twice the elements for the same accuracy.  Measured at
# the fine mesh (deflection, shortening, rotation), worst over the three loads: pinned 2.9e-6,
# 1.8e-5, 1.4e-5; clamped-free 1.7e-5, 5.8e-5, 4.2e-5.  The extensibility of the model
# (P/EA <= 2e-6) is far below this.
POST = {"pinned": ((32, 64), 4e-5), "clamped_free": ((16, 32), 1e-4)}


@pytest.mark.parametrize("kind", ["pinned", "clamped_free"])
@pytest.mark.parametrize("ratio", [1.2, 1.5, 2.0])
def test_post_buckled_elastica(kind, ratio):
    """Deflection, end shortening and end rotation of the buckled column vs the elastica."""
    exact = np.array(column_exact(ratio, kind))
    meshes, tol = POST[kind]
    coarse, fine = (np.abs(buckled_state(kind, n, ratio) - exact) for n in meshes)
    assert np.all(fine < tol), fine
    # halving h gains 9.5-43x (pre-asymptotic, locking); 8x (order 3) is the bound
    assert np.all(coarse / fine > 8.0), coarse / fine
