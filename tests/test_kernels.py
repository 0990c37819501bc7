"""The fast kernels (``kernels.py``) against the scikit-fem forms (``forms.py``), and FD checks.

Both paths integrate the same pointwise functions of ``elastica.py`` with the same quadrature,
so they must agree to round-off.  The finite-difference checks then tie force to energy and
tangent to force, and rigid-body motions test the invariance the elastica must have.
"""
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import Functional

from skfem_belt import forms
from skfem_belt.functions import PiecewiseLinear
from skfem_belt.elastica import damping_density, elastica_density, material_curvature
from skfem_belt.kernels import DampingKernel, ElasticKernel, ElementTables, material_velocity
import skfem_belt as sb
from skfem_belt.terms import NodalLoad
from skfem_belt.mesh import BeltMesh
from skfem_belt.model import BeltModel, Support
from skfem_belt.path import arc, circle, line
from skfem_belt.section import Section
from skfem_belt.transport import Transport

from helpers import graded_nodes

EPS = np.finfo(float).eps
SECTION = Section(EA=1e4, EI=2.0, rhoA=1.3, damping_EA=3.0, damping_EI=0.5)
L_OPEN, L_CLOSED = 3.0, 2.0 * np.pi * 0.5


def make_case(kind):
    """A graded mesh and a curved, stretched, non-uniform configuration on it."""
    rng = np.random.default_rng({"open": 11, "closed": 12, "random": 13}[kind])
    if kind == "random":
        # strongly graded: uniformly random nodes, element sizes from 1e-3 to 0.6 of 2 pi
        x = np.sort(np.random.default_rng(0).uniform(0.0, 2 * np.pi, 15))
        mesh = BeltMesh(np.concatenate(([0.0], x[1:], [2 * np.pi])))
        path = line([0.0, 0.0], [2 * np.pi, 0.0])
        q0 = mesh.nodal_values(path)
        return mesh, path, q0, 1.1 * q0 + 0.01 * rng.standard_normal(mesh.n_dofs)
    if kind == "open":
        mesh = BeltMesh(graded_nodes(0.0, L_OPEN, 14, seed=1))
        path = arc([0.0, 1.0], 1.0, -0.5 * np.pi, L_OPEN)          # an arc of 172 degrees
    else:
        mesh = BeltMesh(graded_nodes(0.0, L_CLOSED, 14, seed=2)[:-1], closed=True, length=L_CLOSED)
        path = circle([0.2, -0.1], 0.5)
    q0 = mesh.nodal_values(path)
    # stretch by 8 % and add a smooth-ish perturbation of 2 % of the size of the belt
    q = 1.08 * q0 + 0.02 * rng.standard_normal(mesh.n_dofs)
    return mesh, path, q0, q


def K0_of(name, mesh):
    """Reference curvature at the quadrature points: none, a constant, a callable of x."""
    if name == "zero":
        return 0.0, 0.0
    if name == "constant":
        return 0.7, 0.7
    fun = lambda x: 0.5 + 0.3 * np.sin(2 * np.pi * x / mesh.length)    # noqa: E731
    return fun, fun(np.asarray(mesh.basis.global_coordinates())[0])


def full(mesh, elements):
    """Global dense matrix of element matrices (nel, 8, 8) on the mesh's DOFs."""
    d = mesh.element_dofs.T
    rows = np.broadcast_to(d[:, :, None], elements.shape)
    cols = np.broadcast_to(d[:, None, :], elements.shape)
    return sp.coo_matrix((elements.ravel(), (rows.ravel(), cols.ravel())),
                         shape=(mesh.n_dofs,) * 2).toarray()


def rel_diff(a, b):
    """max |a - b| / max |b|: the measure used throughout."""
    a, b = np.asarray(a), np.asarray(b)
    return np.abs(a - b).max() / np.abs(b).max()


def rigid(mesh, q, angle, shift=(0.0, 0.0)):
    """q rotated by ``angle`` about the origin and translated by ``shift`` (slopes only rotate)."""
    c, s = np.cos(angle), np.sin(angle)
    Q = np.array([[c, -s], [s, c]])
    out = q.copy()
    for rows, t in ((mesh.nodal_dofs[:2], np.asarray(shift)), (mesh.nodal_dofs[2:], np.zeros(2))):
        out[rows] = Q @ q[rows] + t[:, None]
    return out


def rotate_vector(mesh, f, angle):
    """A generalised force rotated like the DOFs (both position and slope parts rotate)."""
    return rigid(mesh, f, angle)


def rotation_matrix(mesh, angle):
    """The DOF-space rotation R with rigid(mesh, q, angle) = R q."""
    return np.stack([rigid(mesh, e, angle) for e in np.eye(mesh.n_dofs)], axis=1)


# --- kernels vs forms ------------------------------------------------------------------------

@pytest.mark.parametrize("K0_name", ["zero", "constant", "callable"])
@pytest.mark.parametrize("kind", ["open", "closed", "random"])
def test_elastic_kernel_matches_forms(kind, K0_name):
    """ElasticKernel force, tangent and energy equal the scikit-fem forms to 1e-12 relative.

    Both evaluate the same expressions at the same points; only the summation order differs, so
    the agreement is at round-off (measured: up to 6e-16 force, 2e-15 tangent).
    """
    mesh, _, _, q = make_case(kind)
    _, K0 = K0_of(K0_name, mesh)
    tables = ElementTables(mesh)
    kernel = ElasticKernel(tables, SECTION, K0)
    fe, Ke = kernel.force_and_tangent(q)
    f, K = tables.gather(fe, mesh.n_dofs), full(mesh, Ke)
    w = dict(r=mesh.basis.interpolate(q), EA=SECTION.EA, EI=SECTION.EI, K0=K0)
    f_forms = forms.elastic_force.assemble(mesh.basis, **w)
    K_forms = forms.elastic_tangent.assemble(mesh.basis, **w).toarray()
    assert rel_diff(f, f_forms) < 1e-12
    assert rel_diff(K, K_forms) < 1e-12
    # force without the tangent is the same vector
    fe2, none = kernel.force_and_tangent(q, tangent=False)
    assert none is None and np.array_equal(fe2, fe)

    @Functional
    def energy(w):
        return elastica_density(forms.strain_of(w['r']), w['EA'], w['EI'], w['K0'])[0]

    E_forms = energy.assemble(mesh.basis, **w)
    assert abs(kernel.energy(q) - E_forms) < 1e-13 * abs(E_forms)
    # the configuration is really strained and curved (otherwise the test says little)
    assert np.abs(f_forms).max() > 10.0 and abs(E_forms) > 1.0


def test_elastic_kernel_overwrites_its_reused_arrays():
    """force_and_tangent reuses its arrays: a call gives the same fe and Ke whatever the call
    before left in them, and Ke (summed as an upper triangle and mirrored) is exactly symmetric."""
    mesh, _, _, q = make_case("random")
    kernel = ElasticKernel(ElementTables(mesh), SECTION, 0.7)
    fe, Ke = (a.copy() for a in kernel.force_and_tangent(q))
    assert np.array_equal(Ke, Ke.transpose(0, 2, 1))
    kernel.force_and_tangent(1.3 * q + 0.1)
    fe2, Ke2 = kernel.force_and_tangent(q)
    assert np.array_equal(fe2, fe) and np.array_equal(Ke2, Ke)
    kernel.force_and_tangent(1.3 * q + 0.1)
    fe3, none = kernel.force_and_tangent(q, tangent=False)
    assert none is None and np.array_equal(fe3, fe)


def damping_scale(tables, q, qdot, v0, d_EA, d_EI):
    """Element-wise sums of |terms| of the damping integrals: the size round-off scales with.

    The damping stiffness sums products B^T (ds/dg) B (+ v0 B^T ds/drate B') whose terms cancel
    strongly (the shift operator B' carries r''' ~ 1 / h^3); the kernel and the forms sum them in
    a different order, so they can only agree to eps times the sum of absolute values.
    """
    rate = tables.strain(qdot) + v0 * tables.shift(q)
    s, ds_drate, ds_dg = damping_density(tables.strain(q), rate, d_EA, d_EI)
    B, Bs, W = np.abs(tables.strain_operator), np.abs(tables.shift_operator), tables.weights
    vec = np.einsum("eqai,aeq,eq->ei", B, np.abs(s), W)
    C = np.einsum("eqai,abeq,eqbj,eq->eij", B, np.abs(ds_drate), B, W)
    K = (np.einsum("eqai,abeq,eqbj,eq->eij", B, np.abs(ds_dg), B, W)
         + abs(v0) * np.einsum("eqai,abeq,eqbj,eq->eij", B, np.abs(ds_drate), Bs, W))
    return vec, K, C


@pytest.mark.parametrize("v0", [0.0, 0.7, -2.0])
@pytest.mark.parametrize("kind", ["open", "closed", "random"])
def test_damping_kernel_matches_forms(kind, v0):
    """DampingKernel force, velocity matrix and stiffness equal forms.damping_* (v0 = 0 and not).

    Measured max diff / max value: on the mildly graded meshes 1e-16 .. 3e-16 for all three; on
    the strongly graded "random" mesh (elements from 1e-3 to 1.7) with v0 != 0 up to 8e-14
    (force) and 1.6e-13 (stiffness).  The reason is cancellation, not a discrepancy: entry by
    entry the difference is at most 2.2 eps times the sum of |terms| of that entry, and that
    sum is up to 1000 (force) and 8600 (stiffness) times the largest entry, because the v0
    terms carry the third derivative r''' ~ 1 / h^3 of the tiny elements.  Asserted: 16 eps
    times that sum entry by entry, and globally 1e-12 (force, velocity matrix) and 1e-11
    (stiffness).
    """
    mesh, _, _, q = make_case(kind)
    qdot = np.random.default_rng(3).standard_normal(mesh.n_dofs)
    tables = ElementTables(mesh)
    kernel = DampingKernel(tables, SECTION)
    fe, Ke, Ce = kernel.force_and_matrices(q, qdot, v0)
    f, K, C = tables.gather(fe, mesh.n_dofs), full(mesh, Ke), full(mesh, Ce)
    w = dict(r=mesh.basis.interpolate(q), rdot=mesh.basis.interpolate(qdot), v0=v0,
             d_EA=SECTION.damping_EA, d_EI=SECTION.damping_EI)
    f_forms = forms.damping_force.assemble(mesh.basis, **w)
    C_forms = forms.damping_matrix.assemble(mesh.basis, **w).toarray()
    K_forms = forms.damping_stiffness.assemble(mesh.basis, **w).toarray()
    assert rel_diff(f, f_forms) < 1e-12
    assert rel_diff(C, C_forms) < 1e-12
    assert rel_diff(K, K_forms) < 1e-11
    vec_s, K_s, C_s = damping_scale(tables, q, qdot, v0, SECTION.damping_EA, SECTION.damping_EI)
    for got, ref, scale in ((f, f_forms, tables.gather(vec_s, mesh.n_dofs)),
                            (C, C_forms, full(mesh, C_s)), (K, K_forms, full(mesh, K_s))):
        assert np.all(np.abs(got - ref) <= 16 * EPS * scale)


@pytest.mark.parametrize("kind", ["open", "closed", "random"])
def test_model_fast_and_forms_assembly_agree(kind):
    """BeltModel(assembly="fast") and ("forms"): same residual and Jacobians through evaluate.

    With damping, transport, gravity, K0(x), supports and point loads.  The Jacobian includes
    the damping terms, whose cancellation on the strongly graded mesh (see above) is what
    approaches 1e-12: measured 2e-16 .. 3e-16 (residual and Jacobian) on the mildly graded
    meshes, 1e-13 (residual) and 2e-13 (Jacobian) on the "random" one.
    """
    mesh, path, q0, q = make_case(kind)
    K0, _ = K0_of("callable", mesh)
    supports = [Support(0, ("rx", "ry", "drx"))] if not mesh.closed else [Support(0, ("rx", "ry"))]
    loads = [NodalLoad(mesh.n_nodes // 2, force=(3.0, -2.0), moment=0.4, follower=True),
             NodalLoad(mesh.n_nodes - 1, force=(0.0, -1.0))]
    models = {a: BeltModel(mesh, SECTION, q0, K0=K0, supports=supports, loads=loads,
                           gravity=(0.0, -9.81), transport=Transport.constant(1.5), assembly=a)
              for a in ("fast", "forms")}
    rng = np.random.default_rng(4)
    fast, slow = models["fast"], models["forms"]
    qf = q[fast.free]
    v, a = rng.standard_normal(fast.n), rng.standard_normal(fast.n)
    Rf, Jf = fast.evaluate(qf, v, a, 0.3, sb.Conditions(load=0.8), coefficients=(1.0, 40.0, 900.0))
    Rs, Js = slow.evaluate(qf, v, a, 0.3, sb.Conditions(load=0.8), coefficients=(1.0, 40.0, 900.0))
    assert rel_diff(Rf, Rs) < 1e-12
    assert rel_diff(Jf.toarray(), Js.toarray()) < 1e-12
    _, parts_f = fast.evaluate(qf, v, a, separate=True)
    _, parts_s = slow.evaluate(qf, v, a, separate=True)
    for name in "KCM":
        assert rel_diff(parts_f[name].toarray(), parts_s[name].toarray()) < 1e-12, name
    assert np.array_equal(fast.residual(qf, v, a), fast.evaluate(qf, v, a)[0])


# --- finite-difference checks ----------------------------------------------------------------

# Central differences with step h = 1e-6 on DOFs of size O(1): truncation h^2 |f'''| is about
# 1e-12 of the force, round-off eps |E| / h about 1e-10 relative; measured errors 1e-10..1e-8.
# 1e-6 is far below the O(1) error any wrong term gives.
STEP, FD_TOL = 1e-6, 1e-6


@pytest.mark.parametrize("K0_name", ["zero", "callable"])
@pytest.mark.parametrize("kind", ["open", "closed"])
def test_elastic_force_and_tangent_by_finite_differences(kind, K0_name):
    """Force = d energy / dq along random directions; tangent = d force / dq (central FD)."""
    mesh, _, _, q = make_case(kind)
    _, K0 = K0_of(K0_name, mesh)
    tables = ElementTables(mesh)
    kernel = ElasticKernel(tables, SECTION, K0)

    def force(x):
        return tables.gather(kernel.force_and_tangent(x, tangent=False)[0], mesh.n_dofs)

    fe, Ke = kernel.force_and_tangent(q)
    f, K = tables.gather(fe, mesh.n_dofs), full(mesh, Ke)
    rng = np.random.default_rng(5)
    for _ in range(3):
        d = rng.standard_normal(mesh.n_dofs)
        dE = (kernel.energy(q + STEP * d) - kernel.energy(q - STEP * d)) / (2 * STEP)
        assert abs(dE - f @ d) < FD_TOL * abs(f @ d)
        df = (force(q + STEP * d) - force(q - STEP * d)) / (2 * STEP)
        assert rel_diff(df, K @ d) < FD_TOL
    # the tangent of a conservative force is symmetric
    assert np.abs(K - K.T).max() < 1e-14 * np.abs(K).max()


@pytest.mark.parametrize("v0", [0.0, 0.9])
@pytest.mark.parametrize("kind", ["open", "closed"])
def test_damping_matrices_by_finite_differences(kind, v0):
    """Damping stiffness = d f_damp / dq at fixed qdot; velocity matrix = d f_damp / dqdot."""
    mesh, _, _, q = make_case(kind)
    tables = ElementTables(mesh)
    kernel = DampingKernel(tables, SECTION)
    qdot = np.random.default_rng(6).standard_normal(mesh.n_dofs)

    def force(x, xd):
        return tables.gather(kernel.force_and_matrices(x, xd, v0, tangent=False)[0], mesh.n_dofs)

    _, Ke, Ce = kernel.force_and_matrices(q, qdot, v0)
    K, C = full(mesh, Ke), full(mesh, Ce)
    d = np.random.default_rng(7).standard_normal(mesh.n_dofs)
    dfq = (force(q + STEP * d, qdot) - force(q - STEP * d, qdot)) / (2 * STEP)
    dfv = (force(q, qdot + STEP * d) - force(q, qdot - STEP * d)) / (2 * STEP)
    assert rel_diff(dfq, K @ d) < FD_TOL
    # the damping force is linear in qdot: the FD is exact up to round-off
    assert rel_diff(dfv, C @ d) < FD_TOL
    assert np.abs(C - C.T).max() < 1e-14 * np.abs(C).max()
    # damping dissipates: qdot^T f_damp(q, qdot) >= 0 when v0 = 0 (the material rate is qdot's)
    if v0 == 0.0:
        assert qdot @ force(q, qdot) > 0.0
        assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()


@pytest.mark.parametrize("speed", ["constant", "ramp"])
@pytest.mark.parametrize("kind", ["open", "closed"])
def test_model_jacobian_by_finite_differences(kind, speed):
    """The model's dR/dq, dR/dqdot and dR/dqddot (separate=True) against FD of the residual.

    With damping, follower load, gravity and transport at constant or accelerating speed
    (the dv0/dt G1 q term of ``transport.py``).
    """
    mesh, path, q0, q = make_case(kind)
    supports = [Support(0, ("rx", "ry"))]
    loads = [NodalLoad(3, force=(2.0, 1.0), moment=-0.3, follower=True)]
    transport = (Transport.constant(-1.2) if speed == "constant"
                 else Transport(PiecewiseLinear.ramp(-1.2, 0.0, 1.0, initial=0.5)))
    model = BeltModel(mesh, SECTION, q0, K0=0.4, supports=supports, loads=loads,
                      gravity=(0.0, -9.81), transport=transport)
    t = 0.3
    assert (model.speed(t)[1] != 0.0) == (speed == "ramp")
    rng = np.random.default_rng(8)
    x, v, a = q[model.free], rng.standard_normal(model.n), rng.standard_normal(model.n)
    _, J = model.evaluate(x, v, a, t, separate=True)

    def R(x, v, a):
        return model.residual(x, v, a, t)

    d = rng.standard_normal(model.n)
    fd = {"K": R(x + STEP * d, v, a) - R(x - STEP * d, v, a),
          "C": R(x, v + STEP * d, a) - R(x, v - STEP * d, a),
          "M": R(x, v, a + STEP * d) - R(x, v, a - STEP * d)}
    for name, diff in fd.items():
        assert rel_diff(diff / (2 * STEP), J[name] @ d) < FD_TOL, name


# --- rigid-body motions ----------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["open", "closed"])
def test_energy_and_force_are_invariant_under_rigid_motion(kind):
    """W(Q q + t) = W(q), f(Q q + t) = Q f(q), K(Q q + t) = Q K(q) Q^T for any configuration.

    Rotating the DOFs changes the summation of every quantity at round-off only: 1e-13
    relative for the O(1e3) force and energy, same for the tangent.
    """
    mesh, _, _, q = make_case(kind)
    _, K0 = K0_of("callable", mesh)
    tables = ElementTables(mesh)
    kernel = ElasticKernel(tables, SECTION, K0)
    fe, Ke = kernel.force_and_tangent(q)
    f, K = tables.gather(fe, mesh.n_dofs), full(mesh, Ke)
    E = kernel.energy(q)
    for angle, shift in ((0.3, (1.0, -2.0)), (2.5, (0.0, 0.0)), (-1.1, (10.0, 5.0))):
        qr = rigid(mesh, q, angle, shift)
        fer, Ker = kernel.force_and_tangent(qr)
        assert abs(kernel.energy(qr) - E) < 1e-13 * E
        assert rel_diff(tables.gather(fer, mesh.n_dofs), rotate_vector(mesh, f, angle)) < 1e-13
        R = rotation_matrix(mesh, angle)
        assert rel_diff(full(mesh, Ker), R @ K @ R.T) < 1e-13


def test_straight_stress_free_belt_has_zero_force_under_rigid_motion():
    """An unstretched straight line (exactly representable) is stress free in any rigid position."""
    mesh = BeltMesh(graded_nodes(0.0, L_OPEN, 14, seed=9))
    q0 = mesh.nodal_values(line([0.0, 0.0], [L_OPEN, 0.0]))
    tables = ElementTables(mesh)
    kernel = ElasticKernel(tables, SECTION, 0.0)
    # Round-off: r' and r'' sum nodal positions |r| times shape derivatives of 1 / h and 6 / h^2,
    # so eps of the positions makes a strain d_eps = eps max|r| / h_min and a curvature
    # d_K = 6 eps max|r| / h_min^2, i.e. forces of EA d_eps + EI d_K / h_min (7e-11 .. 2e-10 N
    # here).  Measured: 0.7 .. 1.4 times that; asserted below 10 times.  The energy is of order
    # (EA d_eps^2 + EI d_K^2) L / 2 (measured 0.02 .. 0.06 of it).
    h = mesh.element_length.min()
    for angle, shift in ((0.0, (0.0, 0.0)), (0.7, (0.3, -0.4)), (np.pi, (2.0, 1.0)), (-2.2, (0.0, 7.0))):
        q = rigid(mesh, q0, angle, shift)
        r_max = np.abs(q[mesh.nodal_dofs[:2]]).max()
        d_eps, d_K = EPS * r_max / h, 6 * EPS * r_max / h**2
        fe, _ = kernel.force_and_tangent(q, tangent=False)
        f = tables.gather(fe, mesh.n_dofs)
        bound = SECTION.EA * d_eps + SECTION.EI * d_K / h
        assert np.abs(f).max() < 10 * bound, (angle, np.abs(f).max(), bound)
        assert kernel.energy(q) < 0.5 * (SECTION.EA * d_eps**2 + SECTION.EI * d_K**2) * L_OPEN
    # for scale: a strain of 1e-6 gives forces of EA 1e-6 = 1e-2 N, eight orders above
    stretched = tables.gather(kernel.force_and_tangent((1 + 1e-6) * q0, tangent=False)[0],
                              mesh.n_dofs)
    assert np.abs(stretched).max() > 0.5 * SECTION.EA * 1e-6


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_curved_belt_with_consistent_K0_has_no_bending_force(kind):
    """With K0 = the discrete curvature of a curved configuration, bending is stress free under rigid motion.

    A cubic cannot keep |r'| = 1 along an arc, so the axial part is not zero; the bending part
    alone (EA = 0) must vanish in every rigid position, to round-off.  Round-off: r'' sums
    nodal positions |r| times 6 / h^2, so K of the moved belt differs from K0 by up to
    dK = eps 6 max|r| / h_min^2 (1e-13 here); the force it causes is at most dK times the force
    of a unit curvature error, EI sum |B^T dK/dg| w.  Measured: 0.06-0.18 of that bound.
    """
    mesh, path, q0, _ = make_case(kind)
    tables = ElementTables(mesh)
    K_ref, dK_ref, _ = material_curvature(tables.strain(q0))
    bending = SimpleNamespace(EA=0.0, EI=SECTION.EI)
    kernel = ElasticKernel(tables, bending, K_ref)
    unit = SECTION.EI * tables.gather(np.einsum("eqai,aeq,eq->ei", np.abs(tables.strain_operator),
                                                np.abs(dK_ref), tables.weights), mesh.n_dofs)
    for angle, shift in ((0.0, (0.0, 0.0)), (1.3, (0.5, 0.5)), (-3.0, (-1.0, 4.0))):
        qr = rigid(mesh, q0, angle, shift)
        dK = EPS * 6 * np.abs(qr[mesh.nodal_dofs[:2]]).max() / mesh.element_length.min() ** 2
        assert np.abs(material_curvature(tables.strain(qr))[0] - K_ref).max() < 2 * dK
        f = tables.gather(kernel.force_and_tangent(qr, tangent=False)[0], mesh.n_dofs)
        assert np.abs(f).max() < dK * unit.max(), (angle, np.abs(f).max(), dK * unit.max())
        # while the same belt with K0 = 0 carries a real bending force
    f_bent = tables.gather(ElasticKernel(tables, bending, 0.0).force_and_tangent(q0, False)[0],
                           mesh.n_dofs)
    assert np.abs(f_bent).max() > 1e-3


def test_material_velocity():
    """material_velocity = r_t + v0 r' at the quadrature points (eq 6), as interpolated by scikit-fem."""
    mesh, _, _, q = make_case("closed")
    qdot = np.random.default_rng(10).standard_normal(mesh.n_dofs)
    tables = ElementTables(mesh)
    v0 = 1.7
    got = material_velocity(tables, qdot, q, v0)
    rt, r = mesh.basis.interpolate(qdot), mesh.basis.interpolate(q)
    expect = np.asarray(rt) + v0 * r.grad[:, 0]
    assert rel_diff(got, expect) < 1e-14
    assert rel_diff(tables.values(q), np.asarray(r)) < 1e-14
