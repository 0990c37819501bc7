"""Exact first derivatives of numpy code by the complex step (Squire & Trapp 1998).

For a function f that is real-analytic and written with numpy operations that extend to complex
arguments (+, -, *, /, **, sqrt, exp, log, sin, tanh, einsum, skfem.helpers.dot, ...),

    f(x + i h e_k) = f(x) + i h df/dx_k - (h^2 / 2) d2f/dx_k^2 + O(h^3),

so Re f is the value and Im f / h the derivative, both to round-off for any h small enough:
no difference of nearly equal numbers is taken, unlike finite differences.  Many directions k
go in one call along an extra axis of x: for inputs x (..., m),
x[..., None] + 1j * h * np.eye(m) gives (..., m, m) and Im f(...) / h the Jacobian, pointwise
(``terms.form_term`` does this for the components of the fields a user's form reads).

Operations that are not analytic in this sense give wrong derivatives without an error: np.abs
and np.linalg.norm (the complex modulus: write sqrt(dot(v, v)) or sqrt(x**2)), np.sign, and
conversions to real (float(), .real).  Callers compare with central differences once
(``agrees``) and fall back to them where the code is not analytic.
"""
import numpy as np

STEP = 1e-20                 # h relative to an input's size: h^2 terms vanish below round-off


def agrees(exact, differences, tolerance):
    """Whether two arrays (complex-step derivatives and central differences, say) agree to
    ``tolerance`` relative to the largest entry of either; False if either is not finite."""
    scale = max(np.abs(exact).max(initial=0.0), np.abs(differences).max(initial=0.0))
    if not np.isfinite(scale):
        return False
    return scale == 0.0 or bool(np.abs(exact - differences).max() <= tolerance * scale)
