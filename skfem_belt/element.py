"""Cubic Hermite line element in the element's own (reference) coordinate.

The paper's shape functions (eqs 11-13) interpolate the centreline position r and its slope
r' = dr/dx at both nodes of an element.  scikit-fem's ``ElementLineHermite`` builds the same
space from monomials in the *global* coordinate x, which loses digits once x is large compared
with the element size (a belt a few metres long with millimetre elements).  This element
evaluates the Hermite polynomials on the reference interval s in [0, 1] and scales the slope
basis functions by the Jacobian J = dx/ds, so its conditioning does not depend on where the
element sits.  It also needs only the mapping's Jacobian, which makes it usable on periodic
(``MeshLine1DG``) meshes for closed belts.
"""
import numpy as np
from skfem.element import DiscreteField, Element
from skfem.refdom import RefLine

# Cubic Hermite basis on s in [0, 1]: coefficients of (1, s, s^2, s^3) for the DOFs
# (value at s=0, slope at s=0, value at s=1, slope at s=1), slopes taken with respect to s.
_COEFFS = np.array([[1.0, 0.0, -3.0, 2.0],
                    [0.0, 1.0, -2.0, 1.0],
                    [0.0, 0.0, 3.0, -2.0],
                    [0.0, 0.0, -1.0, 1.0]])
_IS_SLOPE = np.array([False, True, False, True])


def hermite_shape(s, jacobian):
    """Shape functions and their x-derivatives up to third order.

    Parameters
    ----------
    s : array, reference coordinate in [0, 1]
    jacobian : array broadcastable with s, J = dx/ds of the element (its signed length)

    Returns
    -------
    (N, dN, ddN, dddN), each of shape (4,) + broadcast shape, ordered as the DOFs
    (r at node 0, r' at node 0, r at node 1, r' at node 1).
    """
    s = np.asarray(s, dtype=float)
    J = np.asarray(jacobian, dtype=float)
    c = _COEFFS.T.reshape((4, 4) + (1,) * np.broadcast(s, J).ndim)  # c[p]: power p, all DOFs
    value = c[0] + s * (c[1] + s * (c[2] + s * c[3]))
    d1 = c[1] + s * (2.0 * c[2] + 3.0 * s * c[3])
    d2 = 2.0 * c[2] + 6.0 * s * c[3]
    d3 = 6.0 * c[3] + 0.0 * s
    scale = np.where(_IS_SLOPE[(...,) + (None,) * (value.ndim - 1)], J, 1.0)
    return scale * value, scale * d1 / J, scale * d2 / J**2, scale * d3 / J**3


class ElementLineHermiteLocal(Element):
    """H2-conforming cubic Hermite element (DOFs u, u_x at both nodes), reference-coordinate based."""

    nodal_dofs = 2
    maxdeg = 3
    dofnames = ['u', 'u_x']
    doflocs = np.array([[0.0], [0.0], [1.0], [1.0]])
    refdom = RefLine

    def gbasis(self, mapping, X, i, tind=None):
        jacobian = mapping.DF(X, tind)[0, 0]
        value, d1, d2, d3 = (f[i] for f in hermite_shape(X[0], jacobian))
        return (DiscreteField(value=value,
                              grad=d1[None],
                              hess=d2[None, None],
                              grad3=d3[None, None, None]),)
