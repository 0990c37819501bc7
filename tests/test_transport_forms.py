"""Transport terms of the axially moving belt: eq 29 against eq 30, symmetry, and signs.

G1 = int rhoA S_j' . S_i (``forms.gyroscopic``) and T1 = int rhoA S_j'' . S_i
(``forms.transport_stiffness``) are the eq 30 matrices; eq 29 writes them with S_i' and surface
terms at the open ends.  Integration by parts relates the two exactly (the element is C1, so the
interface terms cancel), which the assembled matrices must show to round-off.
"""
import numpy as np
import pytest
from skfem import FacetBasis, LinearForm
from skfem.helpers import dot

from skfem_belt import forms
from skfem_belt.functions import PiecewiseLinear
from skfem_belt.kernels import ElementTables, ElasticKernel
from skfem_belt.mesh import BeltMesh
from skfem_belt.model import BeltModel, Support
from skfem_belt.path import arc, circle
from skfem_belt.section import Section
from skfem_belt.terms import TransportInertia
from skfem_belt.transport import Transport

from helpers import graded_nodes

RHOA = 1.3
SECTION = Section(EA=1e4, EI=2.0, rhoA=RHOA, damping_EA=3.0, damping_EI=0.5)


def make_mesh(kind):
    if kind == "open":
        return BeltMesh(graded_nodes(0.5, 3.0, 15, seed=1))
    return BeltMesh(graded_nodes(0.0, np.pi, 15, seed=2)[:-1], closed=True, length=np.pi)


def reference_of(mesh):
    if mesh.closed:
        return mesh.nodal_values(circle([0.1, 0.2], mesh.length / (2 * np.pi)))
    return mesh.nodal_values(arc([0.0, 1.0], 1.0, -0.5 * np.pi, mesh.length))


def dense(form, basis, **w):
    return form.assemble(basis, **w).toarray()


def surface(mesh):
    facets = FacetBasis(mesh.skfem_mesh, mesh.element)
    return (dense(forms.gyroscopic_eq29_surface, facets, rhoA=RHOA),
            dense(forms.transport_stiffness_eq29_surface, facets, rhoA=RHOA))


def rel(a, scale):
    return np.abs(a).max() / np.abs(scale).max()


# Tolerances: each entry is a Gauss sum of O(1) (G) or O(1/h) (T) products; G + G^T and T - T^T
# cancel such sums exactly in exact arithmetic, so what is left is a few eps of the entries:
# 1e-14 relative to the largest entry (measured: 2e-16 .. 1e-15).
TOL = 1e-14


def test_gyroscopic_skew_and_transport_symmetric_on_closed_loop():
    """On a loop G1 + G1^T = 0 and T1 = T1^T (no ends: every boundary term cancels)."""
    mesh = make_mesh("closed")
    G = dense(forms.gyroscopic, mesh.basis, rhoA=RHOA)
    T = dense(forms.transport_stiffness, mesh.basis, rhoA=RHOA)
    assert rel(G + G.T, G) < TOL
    assert rel(T - T.T, T) < TOL
    # not trivially so: G is far from zero, T from skew
    assert np.abs(G).max() > 0.1 and rel(T + T.T, T) > 0.1
    # T1 = -int rhoA S_j' . S_i' on a loop: negative semi-definite, with the 2 translations
    # (and only them) in its null space
    eig = np.linalg.eigvalsh(0.5 * (T + T.T))
    assert eig.max() < 1e-12 * np.abs(eig).max()
    assert np.sum(np.abs(eig) < 1e-10 * np.abs(eig).max()) == 2


def test_open_span_boundary_terms_of_integration_by_parts():
    """On a span G1 + G1^T = [S_i . S_j] at the ends and T1 - T1^T = [S_j' . S_i - S_i' . S_j]."""
    mesh = make_mesh("open")
    G = dense(forms.gyroscopic, mesh.basis, rhoA=RHOA)
    T = dense(forms.transport_stiffness, mesh.basis, rhoA=RHOA)
    SG, ST = surface(mesh)
    assert rel(G + G.T - SG, G) < TOL
    assert rel(T - T.T - (ST - ST.T), T) < TOL
    # the surface matrices live on the two end nodes only, with a.t = -1 (inflow), +1 (outflow)
    ends = np.concatenate((mesh.nodal_dofs[:, 0], mesh.nodal_dofs[:, -1]))
    inner = np.setdiff1d(np.arange(mesh.n_dofs), ends)
    assert np.abs(SG[inner]).max() == 0.0 and np.abs(ST[:, inner]).max() == 0.0
    for row, sign in ((mesh.nodal_dofs[0, 0], -1.0), (mesh.nodal_dofs[0, -1], 1.0)):
        assert SG[row, row] == pytest.approx(sign * RHOA, abs=1e-15)


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_eq29_and_eq30_matrices_agree(kind):
    """2 G1 = gyroscopic_eq29 (+ surface), T1 = transport_stiffness_eq29 (+ surface)."""
    mesh = make_mesh(kind)
    G = dense(forms.gyroscopic, mesh.basis, rhoA=RHOA)
    T = dense(forms.transport_stiffness, mesh.basis, rhoA=RHOA)
    G29 = dense(forms.gyroscopic_eq29, mesh.basis, rhoA=RHOA)
    T29 = dense(forms.transport_stiffness_eq29, mesh.basis, rhoA=RHOA)
    if kind == "open":
        SG, ST = surface(mesh)
        # without the surface terms they differ by O(1): the ends matter on a span
        assert rel(2 * G - G29, G) > 0.1 and rel(T - T29, T) > 0.01
        G29, T29 = G29 + SG, T29 + ST
    assert rel(2 * G - G29, G) < TOL
    assert rel(T - T29, T) < TOL


def _models(mesh, transport, **kwargs):
    q0 = reference_of(mesh)
    supports = [] if mesh.closed else [Support(0, ("rx", "ry", "drx", "dry")),
                                       Support(mesh.n_nodes - 1, ("ry",))]
    return {f: BeltModel(mesh, SECTION, q0, K0=0.3, supports=supports, transport=transport,
                         transport_form=f, **kwargs) for f in ("eq29", "eq30")}, q0


@pytest.mark.parametrize("speed", ["constant", "ramp"])
@pytest.mark.parametrize("kind", ["open", "closed"])
def test_model_eq29_and_eq30_give_the_same_equations(kind, speed):
    """BeltModel(transport_form="eq29") and "eq30": same residual and Jacobians (v0 const or ramped).

    The two models hold the transport matrices assembled in the two ways (equal to 1e-14, see
    above); elastic and damping parts are identical, so residual and Jacobian agree to 1e-12
    relative (measured below 1e-17: the transport part is small next to the elastic one).
    """
    mesh = make_mesh(kind)
    transport = (Transport.constant(2.5) if speed == "constant"
                 else Transport(PiecewiseLinear.ramp(3.0, 0.0, 1.0)))
    models, q0 = _models(mesh, transport)
    m29, m30 = models["eq29"], models["eq30"]
    rng = np.random.default_rng(3)
    q = (1.05 * q0 + 0.01 * rng.standard_normal(mesh.n_dofs))[m30.free]
    v, a = rng.standard_normal(m30.n), rng.standard_normal(m30.n)
    t = 0.4
    assert m30.speed(t)[0] != 0.0 and (m30.speed(t)[1] != 0.0) == (speed == "ramp")
    R29, J29 = m29.evaluate(q, v, a, t, coefficients=(1.0, 30.0, 500.0))
    R30, J30 = m30.evaluate(q, v, a, t, coefficients=(1.0, 30.0, 500.0))
    assert rel(R29 - R30, R30) < 1e-12
    assert rel((J29 - J30).toarray(), J30.toarray()) < 1e-12
    _, P29 = m29.evaluate(q, v, a, t, separate=True)
    _, P30 = m30.evaluate(q, v, a, t, separate=True)
    for name in "KC":
        assert rel((P29[name] - P30[name]).toarray(), P30[name].toarray()) < 1e-12, name


# --- signs: which index is the test function -------------------------------------------------

@LinearForm
def _rate_slope_load(v, w):
    """int rhoA r_t' . S_i for a given velocity field r_t."""
    return w['rhoA'] * dot(w['u'].grad[:, 0], v)


@LinearForm
def _curvature_load(v, w):
    """int rhoA r'' . S_i."""
    return w['rhoA'] * dot(w['u'].hess[:, 0, 0], v)


@LinearForm
def _value_load(v, w):
    """int rhoA r . S_i."""
    return w['rhoA'] * dot(w['u'], v)


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_matrices_multiply_the_trial_field(kind):
    """G1 qdot = int rhoA r_t' . S_i, T1 q = int rhoA r'' . S_i, M a = int rhoA r_tt . S_i.

    A[i, j] must take i from the test function: G1^T qdot (and on a span T1^T q) is a different
    vector (checked), so a transposed assembly would fail here.  Round-off: 1e-13 relative.
    """
    mesh = make_mesh(kind)
    rng = np.random.default_rng(4)
    q = 1.05 * reference_of(mesh) + 0.01 * rng.standard_normal(mesh.n_dofs)
    qdot = rng.standard_normal(mesh.n_dofs)
    G = forms.gyroscopic.assemble(mesh.basis, rhoA=RHOA)
    T = forms.transport_stiffness.assemble(mesh.basis, rhoA=RHOA)
    M = forms.mass.assemble(mesh.basis, rhoA=RHOA)
    for matrix, load, field in ((G, _rate_slope_load, qdot), (T, _curvature_load, q),
                                (M, _value_load, qdot), (G, _rate_slope_load, q)):
        expect = load.assemble(mesh.basis, rhoA=RHOA, u=mesh.basis.interpolate(field))
        assert rel(matrix @ field - expect, expect) < 1e-13
        if matrix is G or (matrix is T and not mesh.closed):    # T1 is symmetric on a loop
            assert rel(matrix.T @ field - expect, expect) > 1e-3


def test_model_residual_is_eq30():
    """On a free loop the model residual is int rhoA (r_tt + 2 v0 r_t' + v0^2 r'') . S_i + f_int."""
    mesh = make_mesh("closed")
    section = Section(EA=1e4, EI=2.0, rhoA=RHOA)
    q0 = reference_of(mesh)
    v0 = 1.7
    model = BeltModel(mesh, section, q0, K0=0.3, transport=Transport.constant(v0))
    rng = np.random.default_rng(5)
    q = 1.05 * q0 + 0.01 * rng.standard_normal(mesh.n_dofs)
    v, a = rng.standard_normal(mesh.n_dofs), rng.standard_normal(mesh.n_dofs)
    R = model.residual(q, v, a)
    basis = mesh.basis
    tables = ElementTables(mesh)
    f_int = tables.gather(ElasticKernel(tables, section, 0.3).force_and_tangent(q, False)[0],
                          mesh.n_dofs)
    inertia = (_value_load.assemble(basis, rhoA=RHOA, u=basis.interpolate(a))
               + 2 * v0 * _rate_slope_load.assemble(basis, rhoA=RHOA, u=basis.interpolate(v))
               + v0**2 * _curvature_load.assemble(basis, rhoA=RHOA, u=basis.interpolate(q)))
    assert rel(R - (inertia + f_int), R) < 1e-13


def test_moving_ring_tension_balances_transport():
    """A free circular ring moving at v0 is in equilibrium when EA (lam - 1) = rhoA v0^2 lam.

    Stationary transport: rhoA v0^2 r'' = (N t)' with r = lam R (cos, sin) gives N = rhoA v0^2
    lam.  The discrete residual at that stretch is only the interpolation error of the ring,
    converging at h^4 (measured 2.3e-4, 1.5e-5, 9.2e-7 of the transport force for 16, 32, 64
    elements), while the unstretched ring (lam = 1) or the wrong sign of the transport term
    leave an O(1) residual (0.88 and 2.0).
    """
    R_ring, v0 = 0.5, 30.0
    section = Section(EA=1e4, EI=1e-6, rhoA=RHOA)
    lam = section.EA / (section.EA - RHOA * v0**2)
    balanced = []
    for n in (16, 32):
        mesh = BeltMesh.uniform(2 * np.pi * R_ring, n, closed=True)
        q0 = mesh.nodal_values(circle([0.0, 0.0], R_ring))
        model = BeltModel(mesh, section, q0, K0=1.0 / R_ring, transport=Transport.constant(v0))
        transport = v0**2 * (model.term_of(TransportInertia).stiffness_matrix @ (lam * q0))
        scale = np.abs(transport).max()
        R = model.residual(lam * q0)
        balanced.append(np.abs(R).max() / scale)
        assert np.abs(model.residual(q0)).max() / scale > 0.5
        assert np.abs(R - 2 * transport).max() / scale > 1.5
    assert balanced[1] < 5e-5
    assert balanced[0] / balanced[1] > 12.0                     # h^4: 16 up to a few percent
