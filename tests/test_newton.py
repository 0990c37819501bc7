"""Newton's method and its semi-smooth finisher on problems with closed-form roots.

The convergence test of both ends a solve on the simplified Newton correction, the update
that the last factors give at the new iterate: below the tolerance, the solve returns the
iterate plus that correction without factorising again.  Checked here: the root to the
tolerance, the costs booked (iterations = factorisations, one more solve than
factorisations), and the semi-smooth finisher on a saturating (stick/slip-like) law.
"""
import numpy as np
import pytest
import scipy.sparse as sp

from skfem_belt.solvers.newton import NewtonSettings, newton, semismooth

ROOTS = np.array([1.0, 2.0, 3.0])


def cubic(x, jacobian=True):
    """R_i = x_i^3 - r_i^3: the root r, quadratic convergence from x = 2 r."""
    R = x**3 - ROOTS**3
    return R, sp.diags(3.0 * x**2, format="csr") if jacobian else None


def test_newton_on_a_linear_problem_ends_on_the_simplified_correction():
    """One update solves a linear problem; the correction at its end (one more solve with the
    same factors) is round-off, so the solve ends without a second factorisation."""
    A = sp.csr_matrix(np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]]))
    b = np.array([1.0, 2.0, 3.0])
    result = newton(lambda x, jacobian=True: (A @ x - b, A if jacobian else None),
                    np.zeros(3), NewtonSettings(tol=1e-12))
    assert result.converged
    assert np.abs(A @ result.x - b).max() < 1e-14
    w = result.work
    assert (w.iterations, w.factorizations, w.solves) == (1, 1, 2)
    assert result.updates[-1] <= 1e-12 < result.updates[0]


def test_newton_converges_to_the_root_of_a_cubic():
    """Quadratic convergence from twice the root; the correction after the first update is
    checked once (one solve more than factorisations), the rest by the contraction rate."""
    settings = NewtonSettings(tol=1e-10)
    result = newton(cubic, 2.0 * ROOTS, settings)
    assert result.converged
    assert np.abs(result.x - ROOTS).max() <= 1e-10
    w = result.work
    assert w.factorizations == w.iterations == result.iterations > 3
    assert w.solves == w.iterations + 1
    rates = np.array(result.updates[2:]) / np.array(result.updates[1:-1]) ** 2
    assert np.all(rates < 2.0)                      # |dx_k+1| <= C |dx_k|^2


# a spring k x against a stick/slip law: c x inside |x| <= s, c s sign(x) outside (the
# regularised Coulomb law's shape, c >> k as the stick penalty), loaded by F
K, C, S = 1.0, 1e4, 1e-3


def saturating(load):
    def evaluate(x, jacobian=True):
        sticks = np.abs(x) <= S
        law = np.where(sticks, C * x, C * S * np.sign(x))
        R = K * x + law - load
        J = sp.diags(K + np.where(sticks, C, 0.0), format="csr") if jacobian else None
        return R, J
    return evaluate


@pytest.mark.parametrize("load, root", [
    (np.array([5.0, 20.0]), np.array([5.0 / (K + C), 10.0])),        # sticks, slips
    (np.array([-30.0, 9.0]), np.array([-20.0, 9.0 / (K + C)])),
])
def test_semismooth_finds_the_root_of_a_saturating_law(load, root):
    """From the other branch of each unknown (slipping where the root sticks and the other way
    round) the finisher reaches the closed-form root: stick x = F / (k + c), slip
    x = (F - c s sign F) / k."""
    start = np.where(np.abs(root) <= S, 50.0 * S, 0.5 * S) * np.sign(root)
    result = semismooth(saturating(load), start, NewtonSettings(tol=1e-12))
    assert result.converged, result.reason
    assert np.abs(result.x - root).max() <= 1e-12 * max(1.0, np.abs(root).max())
