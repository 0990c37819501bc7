"""The bordered band solver (solvers/linear.py) against SuperLU."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from skfem_belt.solvers.band_kernels import small_inverse
from skfem_belt.solvers.linear import BandedBordered, SingularMatrix, solver_for
from skfem_belt.solvers.newton import newton


def bordered_band(n=300, kl=3, ku=5, m=2, seed=0):
    """A band (kl + 1, ku + 1) of n unknowns with m border unknowns coupled to all, unknowns
    of scales 1e-3..1e3, in shuffled order.  The band is a diagonally dominant one with its
    rows swapped in pairs: well conditioned, but LU must pivot at every second row."""
    rng = np.random.default_rng(seed)
    N = n + m
    offsets = range(-kl, ku + 1)
    dominant = sp.diags([rng.standard_normal(n - abs(k)) + (k == 0) * 2 * (kl + ku + 1)
                         for k in offsets], offsets)
    pairs = np.arange(n).reshape(-1, 2)[:, ::-1].ravel()
    A = dominant.tocsr()[pairs].tolil()
    A.resize((N, N))
    A[n:, :] = rng.standard_normal((m, N))
    A[:, n:] = rng.standard_normal((N, m))
    A[range(n, N), range(n, N)] = 10.0 + rng.random(m)
    scale = sp.diags(10.0 ** rng.uniform(-3, 3, N))
    shuffle = sp.eye(N, format="csr")[rng.permutation(N)]
    return (shuffle @ scale @ A.tocsr() @ scale @ shuffle.T).tocsr()


def test_bordered_band_equals_superlu():
    J = bordered_band()
    solver = solver_for(J.indptr, J.indices, J.shape[0])
    assert isinstance(solver, BandedBordered)
    assert solver.m == 2 and max(solver.kl, solver.ku) <= 6      # RCM finds the band back
    factors = solver.factor(J.data)
    assert np.count_nonzero(factors.piv != np.arange(factors.piv.size)) > 100  # it pivots
    b = np.random.default_rng(1).standard_normal(J.shape[0])
    x = factors.solve(b)
    reference = spla.splu(J.tocsc()).solve(b)
    assert np.linalg.norm(x - reference) <= 1e-12 * np.linalg.norm(reference)


def test_zero_band_column_is_singular():
    J = bordered_band(m=0)
    data = J.data.copy()
    data[J.indices == 7] = 0.0
    with pytest.raises(SingularMatrix, match="band factorisation failed"):
        solver_for(J.indptr, J.indices, J.shape[0]).factor(data)


def test_unknowns_of_one_node_stay_together_in_order():
    """A closed chain of 50 nodes of 4 unknowns each, numbered node by node in shuffled node
    order: the band order takes each node's unknowns in a block, in their given order."""
    nodes, rng = 50, np.random.default_rng(3)
    label = rng.permutation(nodes)
    chain = sp.diags([1.0, 1.0, 1.0], [-1, 0, 1], shape=(nodes, nodes)).tolil()
    chain[0, nodes - 1] = chain[nodes - 1, 0] = 1
    P = sp.eye(nodes, format="csr")[label]
    J = sp.kron(P @ chain.tocsr() @ P.T, np.ones((4, 4)), format="csr")
    J.data[:] = rng.random(J.nnz)
    solver = solver_for(J.indptr, J.indices, J.shape[0])
    blocks = solver.inner_order.reshape(nodes, 4)
    assert np.array_equal(blocks, blocks[:, :1] + np.arange(4))
    assert np.array_equal(np.sort(blocks[:, 0]), 4 * np.arange(nodes))
    assert solver.kl == solver.ku == 11                  # RCM's two-sided walk of the loop


def border_rows_alike(relative_difference):
    """The bordered band with its two border rows made alike (and so alike after
    equilibration), the second's off-diagonal entries then changed by a relative amount."""
    J = bordered_band(m=2)
    i, j = solver_for(J.indptr, J.indices, J.shape[0]).border
    J = J.tolil()
    J[j, :] = J[i, :]
    J[i, j] = J[j, j] = J[i, i]
    J = J.tocsr()
    row = slice(J.indptr[j], J.indptr[j + 1])
    off_diagonal = J.indices[row] != j
    J.data[row][off_diagonal] *= 1.0 + relative_difference
    return J, (i, j)


@pytest.mark.parametrize("relative_difference", [0.0, 4e-16, -1e-15])
def test_schur_complement_of_alike_border_rows_is_singular(relative_difference):
    """Border rows equal, or equal to a few ulps: the Schur complement is singular to working
    precision whatever the last bits of its elimination (its pivot is judged against the size
    of the terms that cancelled in it), which the factorisation says rather than inverting."""
    J, (i, j) = border_rows_alike(relative_difference)
    solver = solver_for(J.indptr, J.indices, J.shape[0])
    assert sorted(solver.border) == sorted((i, j))
    with pytest.raises(SingularMatrix, match="Schur complement"):
        solver.factor(J.data)


def test_schur_complement_of_border_rows_a_millionth_apart_is_regular():
    """The same rows 1e-6 apart: ill-conditioned (about 1e6 times the band's), not singular;
    it factors and solves as SuperLU does, to the accuracy its condition allows."""
    J, _ = border_rows_alike(1e-6)
    b = np.random.default_rng(2).standard_normal(J.shape[0])
    x = solver_for(J.indptr, J.indices, J.shape[0]).factor(J.data).solve(b)
    reference = spla.splu(J.tocsc()).solve(b)
    assert np.linalg.norm(x - reference) <= 1e-6 * np.linalg.norm(reference)


def test_small_inverse_of_the_border():
    rng = np.random.default_rng(4)
    for m in (1, 2, 5):
        S = rng.standard_normal((m, m)) + np.diag(np.full(m, 0.1))
        inverse, regular = small_inverse(S)
        assert regular and np.allclose(inverse @ S, np.eye(m), atol=1e-12)
    assert not small_inverse(np.zeros((1, 1)))[1]
    # a pivot at or below the stated size of round-off is no pivot; one above it is
    alike = np.array([[1.0, 1.0], [1.0, 1.0 + 2.0 ** -52]])
    assert not small_inverse(alike, zero=1e-12)[1]
    assert small_inverse(alike + np.diag([0.0, 1e-9]), zero=1e-12)[1]


def test_newton_refuses_an_update_of_a_matrix_singular_to_working_precision():
    """[[0.1, 0.7], [0.3, 2.1]] is singular, but its LU's last pivot rounds to 4e-16, not to
    zero: the update (1e15) is refused with a reason instead of "converging" on it."""
    J = sp.csr_matrix([[0.1, 0.7], [0.3, 2.1]])
    b = np.array([1.0, 2.0])
    result = newton(lambda x, jacobian: (J @ x - b, J if jacobian else None), np.zeros(2))
    assert not result.converged
    assert "singular to working precision" in result.reason
