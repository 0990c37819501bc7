"""The weak forms of the paper, as scikit-fem forms.  This is where to read (and edit) the math.

Test functions v are the shape-function columns S_i of eq 14; trial functions u are S_j.  In a
``BilinearForm`` A[i, j] takes i from v and j from u, so ``dot(u.grad[:, 0], v)`` assembles
the integral of r'_j . S_i: the matrix that multiplies r' in the equation of DOF i.

Names in ``w`` (pass them to ``assemble``; floats, arrays at quadrature points, or callables of
the reference coordinate x):
    r       the current configuration (``basis.interpolate(q)``)
    rdot    its time derivative (damping only)
    EA, EI, rhoA, K0   section data [N, N m^2, kg/m] and reference curvature [1/m]
    gx, gy  gravity [m/s^2];  v0  axial transport speed [m/s];  d_EA, d_EI  damping [N s, N m^2 s]

Equation of motion (eq 30 with the elastica forces of eq 39), for every DOF i:
    int rhoA (r_tt + 2 v0 r'_t + v0^2 r'') . S_i dx + dW_I/dq_i = int rhoA g . S_i dx + ...
"""
import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import dot

from .elastica import damping_density, elastica_density, generalised_strain


def strain_of(field):
    """g = (r', r'') of a scikit-fem field (a basis function or an interpolated state)."""
    return generalised_strain(field.grad[:, 0], field.hess[:, 0, 0])


def strain_shift_of(field):
    """(r'', r''') of a field: the x-derivative of g, needed for material rates when v0 != 0."""
    return generalised_strain(field.hess[:, 0, 0], field.grad3[:, 0, 0, 0])


def dot4(a, b):
    return np.einsum("i...,i...->...", a, b)


def quad4(a, D, b):
    return np.einsum("i...,ij...,j...->...", a, D, b)


# --- inertia and transport (section 3) -------------------------------------------------------

@BilinearForm
def mass(u, v, w):
    """rhoA S_j . S_i: multiplies r_tt in eq 30."""
    return w['rhoA'] * dot(u, v)


@BilinearForm
def gyroscopic(u, v, w):
    """rhoA S_j' . S_i: times 2 v0 it multiplies r_t (eq 30); times dv0/dt it multiplies r."""
    return w['rhoA'] * dot(u.grad[:, 0], v)


@BilinearForm
def transport_stiffness(u, v, w):
    """rhoA S_j'' . S_i: times v0^2 it multiplies r (eq 30)."""
    return w['rhoA'] * dot(u.hess[:, 0, 0], v)


@BilinearForm
def gyroscopic_eq29(u, v, w):
    """rhoA (S_j' . S_i - S_j . S_i'): times v0 the interior r_t terms of eq 29."""
    return w['rhoA'] * (dot(u.grad[:, 0], v) - dot(u, v.grad[:, 0]))


@BilinearForm
def transport_stiffness_eq29(u, v, w):
    """-rhoA S_j' . S_i': times v0^2 the interior r term of eq 29."""
    return -w['rhoA'] * dot(u.grad[:, 0], v.grad[:, 0])


@BilinearForm
def gyroscopic_eq29_surface(u, v, w):
    """(a . t) rhoA S_j . S_i at the end cross-sections (eq 28); assemble on a FacetBasis.

    a . t is -1 at the inflow end and +1 at the outflow end: the outward normal ``w.n`` of
    the 1D mesh for material that flows towards increasing x.
    """
    return w.n[0] * w['rhoA'] * dot(u, v)


@BilinearForm
def transport_stiffness_eq29_surface(u, v, w):
    """(a . t) rhoA S_j' . S_i at the end cross-sections (eq 28); assemble on a FacetBasis."""
    return w.n[0] * w['rhoA'] * dot(u.grad[:, 0], v)


# --- external loads -------------------------------------------------------------------------

@LinearForm
def gravity(v, w):
    """rhoA g . S_i: generalised gravity force (dW_E/dq_i of the weight)."""
    return w['rhoA'] * (w['gx'] * v[0] + w['gy'] * v[1])


# --- elastic forces (section 4) ---------------------------------------------------------------

@LinearForm
def elastic_force(v, w):
    """dW_I/dq_i = int (EA eps deps/dq_i + EI (K - K0) dK/dq_i) dx, eq 39."""
    _, dw, _ = elastica_density(strain_of(w['r']), w['EA'], w['EI'], w['K0'])
    return dot4(dw, strain_of(v))


@BilinearForm
def elastic_tangent(u, v, w):
    """d2W_I/dq_i dq_j, the consistent tangent of eq 39."""
    _, _, ddw = elastica_density(strain_of(w['r']), w['EA'], w['EI'], w['K0'])
    return quad4(strain_of(v), ddw, strain_of(u))


# --- material damping (not in the paper; as in peer codes) ------------------------------------

def _material_rate(w):
    """Material rate of g: its time derivative at a fixed mesh point plus v0 times its x-derivative."""
    return strain_of(w['rdot']) + w['v0'] * strain_shift_of(w['r'])


@LinearForm
def damping_force(v, w):
    """int (d_EA eps_dot deps/dq_i + d_EI K_dot dK/dq_i) dx with material rates eps_dot, K_dot."""
    s, _, _ = damping_density(strain_of(w['r']), _material_rate(w), w['d_EA'], w['d_EI'])
    return dot4(s, strain_of(v))


@BilinearForm
def damping_matrix(u, v, w):
    """Derivative of ``damping_force`` with respect to the DOF velocities."""
    _, ds_drate, _ = damping_density(strain_of(w['r']), _material_rate(w), w['d_EA'], w['d_EI'])
    return quad4(strain_of(v), ds_drate, strain_of(u))


@BilinearForm
def damping_stiffness(u, v, w):
    """Derivative of ``damping_force`` with respect to the DOFs (at fixed DOF velocities)."""
    _, ds_drate, ds_dg = damping_density(strain_of(w['r']), _material_rate(w),
                                         w['d_EA'], w['d_EI'])
    return (quad4(strain_of(v), ds_dg, strain_of(u))
            + w['v0'] * quad4(strain_of(v), ds_drate, strain_shift_of(u)))
