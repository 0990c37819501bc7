"""Point loads at nodes (``loads.NodalLoad``) and the model's sparsity pattern (``pattern.Pattern``).

A moment M does the work M theta with theta = atan2(r'_y, r'_x), so its generalised force is
M dtheta/dr'; a follower force turns with the tangent.  Both derivatives enter the Newton
matrix and are checked by central differences; the pattern must reproduce J[free][:, free].
"""
import numpy as np
import pytest
import scipy.sparse as sp

import skfem_belt as sb
from skfem_belt.terms import NodalLoad
from skfem_belt.mesh import BeltMesh
from skfem_belt.model import BeltModel, Support
from skfem_belt.path import arc
from skfem_belt.pattern import Pattern
from skfem_belt.section import Section

# Central differences with h = 1e-6 on slopes of size O(1): truncation h^2 |f'''| ~ 1e-12,
# round-off eps |f| / h ~ 1e-10 relative; 1e-7 is far below the O(1) error of a wrong term.
STEP, FD_TOL = 1e-6, 1e-7


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def fd_jacobian(fun, x, h=STEP):
    """Central-difference Jacobian (columns j: d fun / d x_j)."""
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.stack(cols, axis=1)


SLOPES = [np.array([1.0, 0.0]), np.array([0.6, 0.9]), np.array([-1.3, -0.4]), np.array([0.05, -0.8])]


@pytest.mark.parametrize("slope", SLOPES, ids=range(len(SLOPES)))
def test_moment_is_M_dtheta_dslope(slope):
    """f = (0, 0, M dtheta/dr'), theta = atan2(r'_y, r'_x) by FD; df = d f / d(r, r') by FD."""
    M = 2.7
    load = NodalLoad(0, moment=M)
    slope0 = np.array([0.8, 0.6])
    f, df = load.generalised_force(slope, slope0)
    theta = lambda a: np.arctan2(a[1], a[0])                 # noqa: E731
    dtheta = fd_jacobian(lambda a: np.atleast_1d(theta(a)), slope)[0]
    assert np.array_equal(f[:2], np.zeros(2))                 # a moment acts on the slopes only
    assert np.abs(f[2:] - M * dtheta).max() < FD_TOL * np.abs(f[2:]).max()
    # analytic form M (r')^perp / |r'|^2
    assert np.allclose(f[2:], M * np.array([-slope[1], slope[0]]) / (slope @ slope), rtol=1e-15, atol=0)
    fd = fd_jacobian(lambda a: load.generalised_force(a, slope0)[0], slope)
    assert np.abs(df[:, 2:] - fd).max() < FD_TOL * np.abs(df).max()
    assert np.array_equal(df[:, :2], np.zeros((4, 2)))        # nothing depends on the position
    # conservative: the slope block is the Hessian of M theta, symmetric
    assert np.abs(df[2:, 2:] - df[2:, 2:].T).max() < 1e-15 * np.abs(df).max()


def test_moment_does_the_work_M_delta_theta():
    """The line integral of f along a path of slopes is M (theta_1 - theta_0), for any stretch."""
    M = -1.4
    load = NodalLoad(0, moment=M)
    a0, a1 = np.array([1.2, -0.3]), np.array([-0.2, 0.7])
    t = np.linspace(0.0, 1.0, 2001)
    path = a0[:, None] + (a1 - a0)[:, None] * t              # straight in slope space
    power = np.array([load.generalised_force(a, a0)[0][2:] @ (a1 - a0) for a in path.T])
    work = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))
    dtheta = np.arctan2(a1[1], a1[0]) - np.arctan2(a0[1], a0[0])
    # trapezoidal rule on 2000 steps of a smooth integrand: error ~ 1e-7 relative
    assert work == pytest.approx(M * dtheta, rel=1e-6)


@pytest.mark.parametrize("slope", SLOPES, ids=range(len(SLOPES)))
def test_follower_force_derivative(slope):
    """Follower force + moment: df = d f / d(r, r') by central differences."""
    slope0 = np.array([0.8, -0.6])
    load = NodalLoad(0, force=(1.5, -2.0), moment=0.3, follower=True)
    f, df = load.generalised_force(slope, slope0)
    fd = fd_jacobian(lambda a: load.generalised_force(a, slope0)[0], slope)
    assert np.abs(df[:, 2:] - fd).max() < FD_TOL * np.abs(df).max()
    assert np.array_equal(df[:, :2], np.zeros((4, 2)))


def test_follower_force_turns_with_the_tangent():
    """F at the reference slope; rotated by alpha when the slope is rotated (any stretch); dead force fixed."""
    F = np.array([1.5, -2.0])
    slope0 = np.array([0.8, -0.6])
    follower = NodalLoad(0, force=tuple(F), follower=True)
    dead = NodalLoad(0, force=tuple(F))
    f, _ = follower.generalised_force(slope0, slope0)
    assert np.abs(f[:2] - F).max() < 1e-15 * 4 and np.array_equal(f[2:], np.zeros(2))
    for alpha, stretch in ((0.4, 1.0), (-2.0, 1.3), (3.0, 0.7)):
        slope = stretch * rotation(alpha) @ slope0
        f, _ = follower.generalised_force(slope, slope0)
        assert np.abs(f[:2] - rotation(alpha) @ F).max() < 1e-14 * 4
        fd, dfd = dead.generalised_force(slope, slope0)
        assert np.array_equal(fd, np.concatenate((F, [0.0, 0.0])))
        assert np.array_equal(dfd, np.zeros((4, 4)))


# --- loads in the model ----------------------------------------------------------------------

def cantilever(loads):
    mesh = BeltMesh.uniform(2.0, 8)
    q0 = mesh.nodal_values(arc([0.0, 1.0], 1.0, -0.5 * np.pi, 2.0))
    section = Section(EA=1e4, EI=2.0, rhoA=1.0)
    return BeltModel(mesh, section, q0, supports=[Support(0, ("rx", "ry", "drx", "dry"))],
                     loads=loads), q0


def test_model_places_load_residual_and_jacobian_at_the_node():
    """R(load) - R(0) = -load f at the node's DOFs and J(load) - J(0) = -load df there, nowhere else."""
    node = 5
    load = NodalLoad(node, force=(1.0, -3.0), moment=0.8, follower=True)
    model, q0 = cantilever([load])
    bare, _ = cantilever([])
    rng = np.random.default_rng(1)
    q = (1.02 * q0 + 0.01 * rng.standard_normal(q0.size))[model.free]
    factor = 0.6
    R, J = model.evaluate(q, conditions=sb.Conditions(load=factor))
    R0, J0 = bare.evaluate(q, conditions=sb.Conditions(load=factor))
    full = model.expand(q, factor)
    dofs = model.mesh.nodal_dofs[:, node]
    f, df = load.generalised_force(full[dofs[2:]], q0[dofs[2:]])
    expect_R = np.zeros(model.n_full)
    expect_R[dofs] = -factor * f
    assert np.abs((R - R0) - expect_R[model.free]).max() < 1e-12 * np.abs(f).max()
    expect_J = sp.coo_matrix((-factor * df.ravel(), (np.repeat(dofs, 4), np.tile(dofs, 4))),
                             shape=(model.n_full,) * 2).toarray()[model.free][:, model.free]
    assert np.abs((J - J0).toarray() - expect_J).max() < 1e-12 * np.abs(df).max()


def test_model_jacobian_with_point_loads_by_finite_differences():
    """dR/dq of a cantilever with follower force and moments at several nodes, against FD."""
    loads = [NodalLoad(8, force=(0.5, 2.0), moment=-0.7, follower=True),
             NodalLoad(4, moment=1.1), NodalLoad(6, force=(0.0, -1.0))]
    model, q0 = cantilever(loads)
    rng = np.random.default_rng(2)
    q = (1.02 * q0 + 0.01 * rng.standard_normal(q0.size))[model.free]
    _, J = model.evaluate(q, conditions=sb.Conditions(load=0.9))
    d = rng.standard_normal(model.n)
    at = sb.Conditions(load=0.9)
    fd = (model.residual(q + STEP * d, conditions=at) - model.residual(q - STEP * d, conditions=at)) / (2 * STEP)
    # the elastic part dominates: same tolerance as in test_kernels (1e-6, measured ~1e-9)
    assert np.abs(fd - J @ d).max() < 1e-6 * np.abs(J @ d).max()


# --- the sparsity pattern --------------------------------------------------------------------

def _random_pattern_matrix(mesh, extra, seed):
    """A random sparse matrix whose non-zeros lie in the element blocks, an extra block and the diagonal."""
    rng = np.random.default_rng(seed)
    n_full = mesh.n_dofs + 2
    blocks = [mesh.element_dofs, extra]
    rows, cols, vals = [], [], []
    for b in blocks:
        k, nb = b.shape
        rows.append(np.repeat(b.T[:, :, None], k, axis=2).ravel())
        cols.append(np.repeat(b.T[:, None, :], k, axis=1).ravel())
        vals.append(rng.standard_normal(k * k * nb))
    rows.append(np.arange(n_full))
    cols.append(np.arange(n_full))
    vals.append(rng.standard_normal(n_full))
    A = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n_full, n_full))                # duplicates are summed
    return n_full, blocks, A


@pytest.mark.parametrize("closed", [False, True])
def test_pattern_reproduces_the_free_block(closed):
    """Pattern.data_of(A) then Pattern.matrix(data) equals A[free][:, free]; fixed DOFs are dropped."""
    mesh = BeltMesh.uniform(1.0, 6, closed=closed)
    # two extra DOFs (a pulley, say) coupled to node 2's DOFs
    extra = np.concatenate((mesh.nodal_dofs[:, 2], [mesh.n_dofs, mesh.n_dofs + 1]))[:, None]
    n_full, blocks, A = _random_pattern_matrix(mesh, extra, seed=3)
    fixed = np.array([mesh.dof("rx", 0), mesh.dof("ry", 0), mesh.dof("dry", 3), mesh.n_dofs + 1])
    free = np.setdiff1d(np.arange(n_full), fixed)
    pattern = Pattern(n_full, free, blocks)
    assert pattern.n == free.size
    Ad = A.toarray()
    expect = Ad[free][:, free]
    got = pattern.matrix(pattern.data_of(A))
    assert got.shape == (free.size, free.size)
    # sums of the same numbers, up to four at a node shared by blocks and the diagonal, in an
    # order that may differ: equal to the round-off of four terms
    assert np.allclose(got.toarray(), expect, rtol=0.0, atol=4 * np.finfo(float).eps
                       * np.abs(expect).max())
    assert np.array_equal(got.toarray() != 0.0, expect != 0.0)
    # the pattern holds every structural non-zero, and the free part of a full vector
    assert pattern.nnz >= np.count_nonzero(expect)
    v = np.arange(n_full, dtype=float)
    assert np.array_equal(pattern.restrict(v), v[free])
    # entries in fixed rows or columns go to the dump slot (position nnz)
    pos = pattern.positions(fixed, fixed)
    assert np.all(pos == pattern.nnz)
    # element blocks scattered with block_scatter give the same data as data_of of the matrix
    Ke = np.random.default_rng(4).standard_normal((mesh.n_elements, 8, 8))
    d = mesh.element_dofs.T
    K = sp.coo_matrix((Ke.ravel(), (np.repeat(d[:, :, None], 8, 2).ravel(),
                                    np.repeat(d[:, None, :], 8, 1).ravel())), shape=(n_full,) * 2)
    data = pattern.scatter(pattern.block_scatter(mesh.element_dofs), Ke)
    assert np.allclose(data, pattern.data_of(K), rtol=1e-15, atol=1e-15)
    assert np.allclose(pattern.matrix(data).toarray(), K.toarray()[free][:, free], rtol=1e-15, atol=1e-15)


def test_pattern_rejects_entries_outside_and_keeps_the_diagonal():
    """An entry coupling two distant nodes is outside the element pattern: ValueError; diagonal always present."""
    mesh = BeltMesh.uniform(1.0, 6)
    n_full = mesh.n_dofs + 1                              # one DOF in no block
    pattern = Pattern(n_full, np.arange(n_full), [mesh.element_dofs])
    far = sp.coo_matrix(([1.0], ([mesh.dof("rx", 0)], [mesh.dof("rx", 4)])), shape=(n_full,) * 2)
    with pytest.raises(ValueError):
        pattern.data_of(far)
    assert np.array_equal(pattern.matrix(pattern.data_of(sp.identity(n_full))).toarray(),
                          np.eye(n_full))
