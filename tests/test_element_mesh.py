"""Verification of the local Hermite element, the belt mesh and the nodal DOFs of paths.

The element must reproduce cubics exactly wherever the mesh sits (scikit-fem's global
``ElementLineHermite`` loses every digit on [1000, 1001]); the mesh must put the exact r and r'
of a path into its nodal DOFs, close loops periodically, and integrate the mass exactly.
"""
import numpy as np
import pytest
from numpy.polynomial import Polynomial

from skfem_belt import forms
from skfem_belt.element import hermite_shape
from skfem_belt.mesh import BeltMesh
from skfem_belt.path import Arc, Chain, Line, arc, circle, line

from helpers import graded_nodes

EPS = np.finfo(float).eps


def dofs_of(mesh, fx, fy, dfx, dfy):
    """DOF vector with nodal values r = (fx, fy)(x) and slopes r' = (dfx, dfy)(x)."""
    q = np.zeros(mesh.n_dofs)
    for row, f in enumerate((fx, fy, dfx, dfy)):
        q[mesh.nodal_dofs[row]] = f(mesh.x)
    return q


# --- the element reproduces cubics far from the origin ----------------------------------------

FAR_MESHES = {
    "uniform10": lambda: BeltMesh.uniform(1.0, 10, start=1000.0),
    "uniform100": lambda: BeltMesh.uniform(1.0, 100, start=1000.0),
    "graded100": lambda: BeltMesh(graded_nodes(1000.0, 1.0, 100, seed=1)),
}


def cubic_tolerance(mesh, derivative):
    """Round-off bound for the d-th derivative of an O(1) cubic, relative to O(1).

    The d-th derivative sums nodal values multiplied by shape derivatives of size 6 / h^d, so
    the O(eps) rounding of the nodal values is amplified by about 6 / h_min^d (cancellation);
    a factor 5 of margin over eps * 6 / h_min^d, and never below 1e-13 (1e-12 for d <= 1 is the
    target; the measured values are 4e-16 (d=0), 2e-14 (d=1), 4e-14 (d=2, 10 elements) and
    4e-12 (d=2, 100 elements)).
    """
    return max(1e-13, 30.0 * EPS / mesh.element_length.min() ** derivative)


@pytest.mark.parametrize("name", sorted(FAR_MESHES))
def test_local_element_reproduces_cubics_far_from_origin(name):
    """mesh.evaluate and the scikit-fem basis give a cubic and its derivatives exactly on [1000, 1001]."""
    mesh = FAR_MESHES[name]()
    rng = np.random.default_rng(7)
    # O(1) cubics in the local coordinate: a global-monomial element fails on exactly these
    px = Polynomial(rng.uniform(-1, 1, 4))
    py = Polynomial(rng.uniform(-1, 1, 4))
    shift = 1000.37

    def deriv(p, d):
        return lambda x: p.deriv(d)(x - shift) if d else p(x - shift)

    q = dofs_of(mesh, deriv(px, 0), deriv(py, 0), deriv(px, 1), deriv(py, 1))
    xs = np.sort(rng.uniform(1000.0, 1001.0, 500))
    xs = np.concatenate((xs, mesh.x))
    values = mesh.evaluate(q, xs, derivatives=2)
    for d in range(3):
        exact = np.array([deriv(px, d)(xs), deriv(py, d)(xs)])
        err = np.abs(values[d] - exact).max() / np.abs(exact).max()
        assert err < cubic_tolerance(mesh, d), (d, err)
        if d <= 1:
            assert err < 1e-12

    # the same through scikit-fem's basis (gbasis on the mesh mapping), up to third derivatives;
    # the reference p(X) is taken at quadrature points X that the mapping computes with an
    # absolute rounding of about eps * 1000 = 2e-13, which bounds the attainable agreement
    field = mesh.basis.interpolate(q)
    X = np.asarray(mesh.basis.global_coordinates())[0]
    fields = (np.asarray(field), field.grad[:, 0], field.hess[:, 0, 0], field.grad3[:, 0, 0, 0])
    for d, val in enumerate(fields):
        exact = np.array([deriv(px, d)(X), deriv(py, d)(X)])
        err = np.abs(val - exact).max() / np.abs(exact).max()
        tol = max(cubic_tolerance(mesh, d), 1e-12 if d <= 1 else 0.0)
        assert err < tol, (d, err, tol)


def test_hermite_shape_nodal_interpolation():
    """The shape functions take the DOF values at s = 0, 1: N_k and dN_k/dx form the identity."""
    J = 0.37
    N, dN, _, _ = hermite_shape(np.array([0.0, 1.0]), J)
    # rows: (r0, r0', r1, r1'); values at s=0,1 and slopes at s=0,1
    got = np.array([N[:, 0], dN[:, 0], N[:, 1], dN[:, 1]]).T
    assert np.abs(got - np.eye(4)).max() < 1e-15


def test_hermite_shape_derivatives_finite_difference():
    """dN, ddN, dddN are the x-derivatives of N (central differences, step 1e-5 of the element)."""
    J = 0.25
    s = np.linspace(0.05, 0.95, 7)
    ds = 1e-5
    shapes = hermite_shape(s, J)
    plus, minus = hermite_shape(s + ds, J), hermite_shape(s - ds, J)
    for d in range(3):
        fd = (plus[d] - minus[d]) / (2 * ds * J)
        # truncation: ds^2 * |4th derivative| = 0 for cubics (3rd derivative constant);
        # round-off about eps * |N^(d)| / (ds J) ~ 1e-10 * 4^d
        assert np.abs(fd - shapes[d + 1]).max() < 1e-9 * 4.0 ** d


# --- nodal DOFs from paths ----------------------------------------------------------------

def _line_exact():
    a, b = np.array([0.3, -0.2]), np.array([2.3, 1.3])      # length 2.5, direction (0.8, 0.6)
    u = np.array([0.8, 0.6])
    return line(a, b), lambda s: (a[:, None] + np.outer(u, s), np.outer(u, np.ones_like(s)))


def _arc_exact():
    c, R, phi0, sweep = np.array([1.0, 2.0]), 0.7, 0.4, -2.5     # clockwise
    def exact(s):
        phi = phi0 - s / R
        return (c[:, None] + R * np.array([np.cos(phi), np.sin(phi)]),
                np.array([np.sin(phi), -np.cos(phi)]))
    return arc(c, R, phi0, sweep), exact


def _circle_exact():
    c, R = np.array([-0.5, 0.25]), 0.5
    def exact(s):
        phi = -0.5 * np.pi + s / R
        return (c[:, None] + R * np.array([np.cos(phi), np.sin(phi)]),
                np.array([-np.sin(phi), np.cos(phi)]))
    return circle(c, R), exact


def _chain_exact():
    # line (0,0)->(1,0), half circle about (1, 0.5), line (1,1)->(0,1): total 2 + pi/2
    path = Chain([Line([0.0, 0.0], [1.0, 0.0]), Arc([1.0, 0.5], 0.5, -0.5 * np.pi, np.pi),
                  Line([1.0, 1.0], [0.0, 1.0])])
    L1, L2 = 1.0, 0.5 * np.pi
    def exact(s):
        s = np.asarray(s, dtype=float)
        r, t = np.zeros((2, s.size)), np.zeros((2, s.size))
        a = s < L1
        r[:, a], t[:, a] = np.array([s[a], 0 * s[a]]), np.array([1 + 0 * s[a], 0 * s[a]])
        b = (s >= L1) & (s < L1 + L2)
        phi = -0.5 * np.pi + (s[b] - L1) / 0.5
        r[:, b] = np.array([1 + 0.5 * np.cos(phi), 0.5 + 0.5 * np.sin(phi)])
        t[:, b] = np.array([-np.sin(phi), np.cos(phi)])
        c = s >= L1 + L2
        r[:, c] = np.array([1 - (s[c] - L1 - L2), 1 + 0 * s[c]])
        t[:, c] = np.array([-1 + 0 * s[c], 0 * s[c]])
        return r, t
    return path, exact


PATHS = {"line": _line_exact, "arc": _arc_exact, "circle": _circle_exact, "chain": _chain_exact}


@pytest.mark.parametrize("start", [0.0, 5.0])
@pytest.mark.parametrize("name", sorted(PATHS))
def test_nodal_values_are_exact(name, start):
    """nodal_values puts the exact r, r' of the path at the nodes; evaluate reproduces them there."""
    path, exact = PATHS[name]()
    L = path.length
    nodes = graded_nodes(start, L, 13, seed=3)
    if path.closed:
        mesh = BeltMesh(nodes[:-1], closed=True, length=L)
    else:
        mesh = BeltMesh(nodes)
    q = mesh.nodal_values(path)
    r, t = exact(mesh.x - start)
    # both sides are direct formulas in double precision: a few ulp of the O(1) coordinates
    for row, ref in enumerate((r[0], r[1], t[0], t[1])):
        assert np.abs(q[mesh.nodal_dofs[row]] - ref).max() < 1e-14
    values = mesh.evaluate(q, mesh.x, derivatives=1)
    assert np.abs(values[0] - r).max() < 1e-14
    assert np.abs(values[1] - t).max() < 1e-14
    assert path.closed == (name == "circle")


@pytest.mark.parametrize("name", ["arc", "circle"])
def test_hermite_interpolation_of_arcs_converges_at_fourth_order(name):
    """Between nodes the interpolated reference deviates from the path by O(h^4)."""
    path, exact = PATHS[name]()
    errors = []
    for n in (8, 16, 32):
        mesh = (BeltMesh.uniform(path.length, n, closed=True) if path.closed
                else BeltMesh.uniform(path.length, n))
        q = mesh.nodal_values(path)
        xs = mesh.sample(7)
        errors.append(np.abs(mesh.evaluate(q, xs, 0)[0] - exact(xs)[0]).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # cubic Hermite interpolation: error ratio 2^4 = 16 per halving, within a few percent
    assert np.all(np.abs(rates - 4.0) < 0.1), rates


def test_closed_mesh_topology_and_periodicity():
    """A closed graded mesh: N nodes, N elements, last element ends at node 0, fields periodic."""
    path, exact = PATHS["circle"]()
    L = path.length
    nodes = graded_nodes(0.0, L, 11, seed=4)[:-1]
    mesh = BeltMesh(nodes, closed=True, length=L)
    assert mesh.n_nodes == mesh.n_elements == 11
    assert mesh.n_dofs == 4 * 11
    assert np.isclose(mesh.element_length.sum(), L, rtol=1e-15)
    # local DOF order (r0, r0', r1, r1') x (x, y): the last element's node 1 is node 0
    assert np.array_equal(mesh.element_dofs[4:, -1], mesh.nodal_dofs[:, 0])
    assert np.array_equal(mesh.element_dofs[:4, -1], mesh.nodal_dofs[:, -1])
    for e in range(mesh.n_elements - 1):
        assert np.array_equal(mesh.element_dofs[4:, e], mesh.nodal_dofs[:, e + 1])

    rng = np.random.default_rng(5)
    q = rng.standard_normal(mesh.n_dofs)            # any field, not only the circle
    xs = rng.uniform(0.0, L, 50)
    a, b, c = (mesh.evaluate(q, xs + shift) for shift in (0.0, L, -2 * L))
    for d in range(3):
        # x + L differs from x by rounding of |x| ~ L eps before the mod; the fields are smooth
        # inside elements, so the difference is O(eps L |f'|), far below 1e-10
        assert np.abs(a[d] - b[d]).max() < 1e-10
        assert np.abs(a[d] - c[d]).max() < 1e-10

    # C1 across the seam: the last element's end (s = 1) has the DOFs of node 0
    J = mesh.element_length[-1]
    N, dN, _, _ = hermite_shape(np.array([1.0]), J)
    local = q[mesh.element_dofs[:, -1]].reshape(4, 2)
    assert np.allclose(np.einsum("kc,k->c", local, N[:, 0]), q[mesh.nodal_dofs[:2, 0]],
                       rtol=0, atol=1e-14)
    assert np.allclose(np.einsum("kc,k->c", local, dN[:, 0]), q[mesh.nodal_dofs[2:, 0]],
                       rtol=0, atol=1e-13)


def test_uniform_closed_mesh():
    """BeltMesh.uniform(L, n, closed=True): n nodes without the end node, elements of L / n."""
    L, n = 2.0, 9
    mesh = BeltMesh.uniform(L, n, closed=True)
    assert mesh.closed and mesh.n_nodes == n and mesh.n_elements == n
    assert np.allclose(mesh.element_length, L / n, rtol=1e-14, atol=0)
    assert mesh.x[-1] < L
    assert np.array_equal(mesh.element_dofs[4:, -1], mesh.nodal_dofs[:, 0])
    path = circle([0.0, 0.0], L / (2 * np.pi))
    q = mesh.nodal_values(path)
    # includes nodes (x = 0, 2L/3, ...) and x = L itself; r and r' are continuous there, r'' of a
    # C1 Hermite field jumps at nodes, so it is compared away from the nodes only
    xs = np.linspace(0.0, L, 40)
    a, b = mesh.evaluate(q, xs, 1), mesh.evaluate(q, xs + L, 1)
    assert max(np.abs(u - v).max() for u, v in zip(a, b)) < 1e-10
    xs = xs[:-1] + 0.5 * L / 39
    a, b = mesh.evaluate(q, xs), mesh.evaluate(q, xs + L)
    assert max(np.abs(u - v).max() for u, v in zip(a, b)) < 1e-10
    # node_at finds node 0 from either side of the seam
    assert mesh.node_at(0.0) == 0 and mesh.node_at(L) == 0


# --- mass ------------------------------------------------------------------------------------

MASS_MESHES = {
    "closed_graded": lambda: BeltMesh(graded_nodes(0.0, 3.0, 17, seed=6)[:-1], closed=True, length=3.0),
    "open_graded": lambda: BeltMesh(graded_nodes(0.25, 2.75, 17, seed=8)),
    "closed_uniform": lambda: BeltMesh.uniform(3.0, 12, closed=True),
}


@pytest.mark.parametrize("name", sorted(MASS_MESHES))
def test_total_mass_and_rigid_translation(name):
    """1^T M 1 over rx (and ry) DOFs is rhoA L; a rigid translation t has q^T M q = rhoA L |t|^2."""
    mesh = MASS_MESHES[name]()
    rhoA = 1.7
    M = forms.mass.assemble(mesh.basis, rhoA=rhoA)
    expected = rhoA * mesh.length
    # the default rule (intorder 7, exact for the degree-6 products of cubics) makes every entry
    # exact up to rounding: relative 1e-14 is a sum of ~100 O(h) entries
    for row in (0, 1):
        ones = np.zeros(mesh.n_dofs)
        ones[mesh.nodal_dofs[row]] = 1.0
        assert abs(ones @ M @ ones - expected) < 1e-14 * expected
    # a rigid translation is the constant field t (slopes zero); the x and y components do not
    # couple at all (the x-y blocks of M are exactly zero)
    tx, ty = 0.6, -1.3
    q = np.zeros(mesh.n_dofs)
    q[mesh.nodal_dofs[0]], q[mesh.nodal_dofs[1]] = tx, ty
    assert abs(q @ M @ q - rhoA * mesh.length * (tx**2 + ty**2)) < 1e-14 * expected * (tx**2 + ty**2)
    x_dofs = mesh.nodal_dofs[[0, 2]].ravel()
    y_dofs = mesh.nodal_dofs[[1, 3]].ravel()
    assert abs(M[x_dofs][:, y_dofs]).max() == 0.0
    # symmetric and positive definite
    Md = M.toarray()
    assert np.abs(Md - Md.T).max() < 1e-15 * np.abs(Md).max()
    assert np.linalg.eigvalsh(Md).min() > 0.0


def test_mass_of_reference_motion_is_kinetic_energy():
    """For an exactly represented linear velocity field v(x) = a + b x: q^T M q = rhoA int |v|^2 dx."""
    mesh = BeltMesh(graded_nodes(0.0, 2.0, 9, seed=9))
    rhoA = 0.8
    a, b = np.array([0.3, -0.5]), np.array([1.1, 0.4])
    q = dofs_of(mesh, lambda x: a[0] + b[0] * x, lambda x: a[1] + b[1] * x,
                lambda x: b[0] + 0 * x, lambda x: b[1] + 0 * x)
    M = forms.mass.assemble(mesh.basis, rhoA=rhoA)
    L = 2.0
    # int_0^L |a + b x|^2 dx = |a|^2 L + a.b L^2 + |b|^2 L^3 / 3
    exact = rhoA * (a @ a * L + a @ b * L**2 + b @ b * L**3 / 3)
    assert abs(q @ M @ q - exact) < 1e-14 * exact


def test_node_at_inside_the_loop():
    """node_at finds nodes by arc length in [x0, x0 + L] and rejects arc lengths between nodes."""
    mesh = BeltMesh.uniform(1.0, 4, closed=True)
    assert [mesh.node_at(x) for x in (0.0, 0.25, 0.5, 0.75, 1.0)] == [0, 1, 2, 3, 0]
    with pytest.raises(ValueError):
        mesh.node_at(0.4)


def test_node_at_wraps_around_a_closed_loop():
    """On a loop x and x + k L are the same point: node_at must agree with locate()."""
    mesh = BeltMesh.uniform(1.0, 4, closed=True)
    assert mesh.node_at(1.25) == 1
    assert mesh.node_at(-0.75) == 1
    with pytest.raises(ValueError):
        mesh.node_at(-0.6)                      # no node at 0.4
