"""The gyroscopic quadratic eigenproblem (lambda^2 M + lambda C + K) x = 0.

Solved in first-order form A z = lambda B z with z = (x, lambda x), A = [[0, I], [-K, -C]] and
B = diag(I, M): densely for small systems, by shift-invert Arnoldi (scipy ``eigs``) near zero
for large ones.  A motion x exp(lambda t) has angular frequency |Im lambda| [rad/s] and growth
rate Re lambda [1/s]: Re > 0 with Im = 0 is divergence (static buckling), Re > 0 with Im != 0
is flutter.
"""
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

DENSE_LIMIT = 600       # first-order size 2n up to which a dense QZ is cheaper


def quadratic_eigenvalues(K, C, M, count):
    """The ``count`` eigenvalues nearest zero, one per complex-conjugate pair (Im >= 0).

    A real pair +-mu (a divergent mode of a conservative system) is reported once, as +mu.
    Sorted by angular frequency |Im|, then by real part.
    """
    n = K.shape[0]
    eye = sp.identity(n, format="csr")
    A = sp.bmat([[None, eye], [-K, -C]], format="csc")
    B = sp.bmat([[eye, None], [None, M]], format="csc")
    if 2 * n <= DENSE_LIMIT:
        values = sla.eig(A.toarray(), B.toarray(), right=False)
        values = values[np.isfinite(values)]
    else:
        k = min(2 * n - 2, 4 * count + 8)
        shift = -1e-6 * np.sqrt(abs(K.diagonal()).max() / abs(M.diagonal()).max())
        values = spla.eigs(A, k=k, M=B, sigma=shift, which="LM", return_eigenvectors=False)
    return _one_per_pair(values, count)


def _one_per_pair(values, count):
    scale = max(float(np.max(np.abs(values), initial=0.0)), 1e-300)
    tol = 1e-9 * scale
    upper = values[values.imag > tol]
    real = np.sort(values[np.abs(values.imag) <= tol].real)
    kept_real = []
    for mu in real:
        partner = [k for k, r in enumerate(kept_real) if abs(r + mu) <= 1e-6 * max(abs(mu), tol)]
        if partner and mu > 0:
            kept_real[partner[0]] = mu          # +-mu: keep the growing one
        elif not partner:
            kept_real.append(mu)
    out = np.concatenate((upper, np.array(kept_real, dtype=complex)))
    order = np.lexsort((out.real, np.abs(out.imag)))
    out = out[order]
    near_zero = np.argsort(np.abs(out), kind="stable")[:count]
    return out[np.sort(near_zero)]


def classify(values, tol=1e-7):
    """'stable', 'divergence' or 'flutter' from eigenvalues (relative tolerance on Re)."""
    scale = max(float(np.max(np.abs(values), initial=0.0)), 1e-300)
    unstable = values[values.real > tol * scale]
    if unstable.size == 0:
        return "stable"
    return "flutter" if np.any(np.abs(unstable.imag) > tol * scale) else "divergence"
