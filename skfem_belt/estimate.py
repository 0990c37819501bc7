"""A posteriori error indicator of a belt state: equilibrium recovery of the axial force.

What is estimated
-----------------
The error that ``[mesh] adapt`` controls is the largest error of the axial force along the
belt, max_x |N_h(x) - N(x)|, relative to the largest axial force max_x |N_h(x)| [N].  The
indicator of an element is an estimate of max |N_h - N| over it [N].

Why an equilibrium recovery
---------------------------
N_h = EA (|r'| - 1) is continuous at the nodes of the cubic Hermite element (r' is), so its
jumps say nothing, and where it is wrong it is often wrong smoothly: membrane locking offsets
it over whole spans (the cantilever under a tip load at EA L^2 / EI = 1e7: N_h is off by
several times the exact N, smoothly), which no comparison of N_h with its own neighbours
sees.  What the discrete solution does get right are its nodal forces.  The elastica force
of an element at the position DOFs of its end nodes (eq 39 with the element's shape
functions) is the force vector n = N t + Q nu that the rest of the belt exerts there, up to
the element's share of the distributed loads (contact, gravity, transport inertia) lumped at
that node; with that share subtracted, the nodal force is that of the exact solution for a
linear problem (the test function 1 on one side of the node, the Hermite value function on
the element and 0 beyond is in the finite element space: Galerkin orthogonality).  So:

1. element end forces a_e, b_e at the position DOFs of element e's first and last node;
2. the nodal loads: the sums of the element forces at each node's value DOFs (the jump of
   the discrete force vector there, axial and shear force together) and at its slope DOFs,
   which equilibrium makes equal to the loads lumped there.  Their split between the two
   elements takes the load density linear on each element and free to jump at the nodes:
   two unknowns per element, two equations per node, the value and the slope moments
   (``load_density``).  The slope moments are what tell the two sides of a node apart: a
   density continuous at the nodes (the one equation per node of the value DOFs alone)
   smears the jump of the friction where it reverses over the neighbouring elements.  At
   nodes where a point force acts (supports, nodal loads, a gauge spring, the ends of an
   open belt) the nodal loads hold it instead, and the density and its slope continue there;
3. N = n . t at both ends of each element, n its end force minus its share of the loads: the
   recovered axial force there (the two elements at a node agree unless a point force acts);
4. N* on each element: the cubic Hermite interpolant of the recovered end values with the
   slopes of the smoothest parabola through each node's mean value and two neighbours'
   (``nodal_slopes``: of the three stencils, the one with the smallest second divided
   difference, as ENO reconstructions choose, so that a slope is not averaged across the
   kink of N where the friction reverses; at a node that holds the kink itself each element
   takes its own side's slope); the indicator is max |N* - N_h| over the element, sampled at
   ``SAMPLES`` + 1 points.

Why not the element's own equilibrium inside it (N*' = -f . t + Q kappa from the recovered
density, or n* = n_a - int f projected on the discrete tangent): measured, it follows what
the discrete solution does inside a too long element (its density is fitted to that
solution's own nodal loads) and misses errors of 10 % of the largest force where elements
are 30 mm long on a wrap; the interpolant of step 4 takes only nodal values, from three
elements, and sees them.

Measured effectivity (estimate / true error; ``tests/test_adapt.py``,
``benchmarks/reports/adaptive.md``): 1.00 on the cantilever under a tip moment and under a tip
load (exact solutions, 8-64 elements, also where locking puts N_h off by 100 times N); on the
paper's drive against 630 elements, loaded by 3 N m and by 1 N m, see the report for each
mesh (0.28-2.8 on the 92 meshes of the 3 N m drive; before the one-sided slopes at kinks up
to 3.75, where the friction reverses just before the belt leaves the driver and N' jumps by
about 1000 N/m on a node of 5 mm elements).  Where it leaves [1/3, 3]:

- meshes whose stick/slip transition on the driver sits a few millimetres off (uniform 8 mm
  elements: 0.28, the one mesh of 92): N_h is off along the whole slip zone by the shift
  times N', but locally in equilibrium, which no local indicator sees (pollution).

The contact pressure gets an indicator of its resolution (``pressure``, [Pa]): the same
interpolant of its own nodal values against the pressure itself, reported with each level's
mesh, not part of the tolerance.
"""
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from .element import hermite_shape
from .terms import GaugeSpring
from .terms.elastic import Elastica
from .terms.loads import NodalLoads

SAMPLES = 16            # points per element where N* - N_h is compared
# a node holds a kink of the field where its centred stencil's second divided difference is
# this many times both one-sided ones' (a smooth field: all three about equal).  On the 92
# meshes of the paper's drive (benchmarks/adaptive.py) 3 to 4 give the same three friction
# reversals (effectivity 3.7 -> 1.8-2.0) and a range 0.28-2.8; 8 finds none of them; 2 raises
# the 14 mm / 35 mm mesh from 2.3 to 3.6
KINK = 4.0
# moments of a linear load density (value a at s = 0, b at s = 1) against the Hermite shape
# functions of eqs 11-13, per element length h (values H0, H2) and h^2 (slopes H1, H3):
# rows H0, H1, H2, H3, columns a, b; e.g. int_0^1 (1 - s) s (1 - s)^2 ds = 1/20
_MOMENTS = np.array([[0.35, 0.15], [1 / 20, 1 / 30], [0.15, 0.35], [-1 / 30, -1 / 20]])


@dataclass(frozen=True)
class Estimate:
    """Element indicators [N] (and of the contact pressure [Pa], or None) of one state."""

    element: np.ndarray
    scale: float                    # max |N_h| along the belt [N]
    pressure: np.ndarray = None

    @property
    def relative(self):
        """The estimate of max |N_h - N| relative to the largest axial force."""
        return float(self.element.max() / self.scale) if self.scale > 0 else 0.0

    @property
    def largest(self):
        return float(self.element.max())


def end_axial_forces(model, q_full, t=None):
    """Axial force [N] at the first and the last node of every element, recovered from
    element equilibrium (steps 1-3 above): two arrays of n_elements."""
    mesh = model.mesh
    forces, _ = model.term_of(Elastica).element_arrays(model, q_full[:model.n_belt], False, t)
    first, last = forces[:, 0:2], forces[:, 4:6]          # local DOF order of eq 10
    h = mesh.element_length
    start = np.arange(mesh.n_elements)
    end = (start + 1) % mesh.n_nodes
    loads = np.zeros((mesh.n_nodes, 4))                   # value x, y and slope x, y
    np.add.at(loads, start, forces[:, 0:4])
    np.add.at(loads, end, forces[:, 4:8])
    density = load_density(mesh, loads, _point_nodes(model))
    share_first = h[:, None] * (_MOMENTS[0, 0] * density[:, 0] + _MOMENTS[0, 1] * density[:, 1])
    share_last = h[:, None] * (_MOMENTS[2, 0] * density[:, 0] + _MOMENTS[2, 1] * density[:, 1])
    slope = q_full[mesh.nodal_dofs[2:]]
    tangent = (slope / np.hypot(slope[0], slope[1])).T
    return (np.einsum("ec,ec->e", share_first - first, tangent[start]),
            np.einsum("ec,ec->e", last - share_last, tangent[end]))


def _point_nodes(model):
    """Nodes where a point force acts: supports (their reactions), nodal loads, a gauge."""
    nodes = {s.node for s in model.supports}
    for term in model.terms_of(NodalLoads):
        nodes.update(load.node for load in term.loads)
    nodes.update(term.node for term in model.terms_of(GaugeSpring))
    if not model.mesh.closed:
        nodes.update((0, model.mesh.n_nodes - 1))
    return sorted(nodes)


def load_density(mesh, loads, point_nodes):
    """The load density, linear on each element and free to jump at the nodes, whose moments
    against the Hermite functions are the nodal ``loads`` (n_nodes, 4: value x, y, slope x,
    y): (n_elements, 2, 2), its value at the first and the last node of each element per
    component.  Two equations per node (value and slope) for two unknowns per element.  At
    ``point_nodes`` the nodal loads hold a point force or moment instead: there the density
    and its slope are continuous (at an open end: constant on the end element)."""
    h = mesh.element_length
    n = mesh.n_nodes
    element = np.arange(mesh.n_elements)
    ends = (element, (element + 1) % n)
    unknown = 2 * element[:, None] + np.arange(2)                   # (a, b) of each element
    point = np.zeros(n, dtype=bool)
    point[point_nodes] = True
    rows, cols, values = [], [], []
    for moment, (node, row, length) in enumerate(((ends[0], 0, h), (ends[0], 1, h**2),
                                                   (ends[1], 0, h), (ends[1], 1, h**2))):
        keep = ~point[node]
        for k in range(2):
            rows.append(2 * node[keep] + row)
            cols.append(unknown[keep, k])
            values.append(length[keep] * _MOMENTS[moment, k])
    for i in np.flatnonzero(point):
        before, after = np.flatnonzero(ends[1] == i), np.flatnonzero(ends[0] == i)
        if before.size and after.size:
            b, a = before[0], after[0]
            rows.append(np.array([2 * i, 2 * i] + [2 * i + 1] * 4))
            cols.append(np.array([2 * b + 1, 2 * a, 2 * b, 2 * b + 1, 2 * a, 2 * a + 1]))
            values.append(np.array([1.0, -1.0, -1 / h[b], 1 / h[b], 1 / h[a], -1 / h[a]]))
        else:
            e = (before if before.size else after)[0]
            rows.append(np.array([2 * i, 2 * i]))
            cols.append(np.array([2 * e, 2 * e + 1]))
            values.append(np.array([1.0, -1.0]))
    rows, cols, values = (np.concatenate(a) for a in (rows, cols, values))
    used, rows = np.unique(rows, return_inverse=True)      # an open end has no slope equation
    rhs = loads.reshape(2 * n, 2)                          # rows: value, slope of each node
    rhs = np.where(np.repeat(point, 2)[:, None], 0.0, rhs)[used]
    matrix = sp.csc_matrix((values, (rows, cols)), shape=(used.size, 2 * mesh.n_elements))
    return spsolve(matrix, rhs).reshape(mesh.n_elements, 2, 2)


def nodal_slopes(mesh, values):
    """Slopes at the nodes of the smoothest parabola through the node and two neighbours: of
    the stencils (i-2, i-1, i), (i-1, i, i+1) and (i, i+1, i+2), the one with the smallest
    second divided difference (ENO, essentially non-oscillatory; the centred one on a tie,
    only those inside an open belt), so that a slope is not averaged across a kink of the
    field next to its node (the friction reversals in the wraps).

    Returns two arrays, the slope each node gives the element that ends there and the one
    that starts there: equal, but at a node that holds a kink itself, where the centred
    stencil is ``KINK`` times rougher than both one-sided ones, each element takes its own
    side's (a single slope there, either side's, makes the interpolant of the other element
    overshoot the V of N where the friction reverses: the estimate was 3.7 times the true
    error on 5 mm elements)."""
    x = mesh.x
    if mesh.closed:                          # two nodes of the neighbouring laps on each side
        x = np.concatenate((x[-2:] - mesh.length, x, x[:2] + mesh.length))
        values = np.concatenate((values[-2:], values, values[:2]))
    else:                                    # stencils reaching beyond the ends do not count
        x = np.concatenate(([np.nan] * 2, x, [np.nan] * 2))
        values = np.concatenate(([np.nan] * 2, values, [np.nan] * 2))
    node = np.arange(2, x.size - 2)
    slopes, roughness = [], []
    for first in (node - 1, node - 2, node):                   # centred, behind, ahead
        x0, x1, x2 = (x[first + k] for k in range(3))
        v0, v1, v2 = (values[first + k] for k in range(3))
        d01, d12 = (v1 - v0) / (x1 - x0), (v2 - v1) / (x2 - x1)
        d012 = (d12 - d01) / (x2 - x0)
        slopes.append(d01 + d012 * (2 * x[node] - x0 - x1))
        roughness.append(np.where(np.isnan(d012), np.inf, np.abs(d012)))
    centred, behind, ahead = roughness
    smoothest = np.choose(np.argmin(np.array(roughness), axis=0), slopes)
    kink = np.isfinite(behind) & np.isfinite(ahead) & (centred > KINK * np.maximum(behind, ahead))
    return np.where(kink, slopes[1], smoothest), np.where(kink, slopes[2], smoothest)


def nodal_mean(mesh, start_values, end_values):
    """One value per node: the mean of what the elements meeting there say."""
    total = np.zeros(mesh.n_nodes)
    count = np.zeros(mesh.n_nodes)
    start = np.arange(mesh.n_elements)
    end = (start + 1) % mesh.n_nodes
    np.add.at(total, start, start_values)
    np.add.at(total, end, end_values)
    np.add.at(count, start, 1)
    np.add.at(count, end, 1)
    return total / count


def recovery_indicator(mesh, start_values, end_values, field, samples=SAMPLES):
    """max |F* - F| per element of a field ``field(x)`` (values at reference arc lengths),
    F* the cubic Hermite interpolant of the recovered values at each element's first and
    last node with the ``nodal_slopes`` of their nodal means: C1, but where a node holds a
    kink, each element with its own side's slope."""
    if mesh.n_nodes < 3:
        raise ValueError("an error estimate needs at least three nodes")
    h = mesh.element_length
    s = np.linspace(0.0, 1.0, samples + 1)
    s[-1] = 1.0 - 1e-12                   # stay on the element: x at its end locates the next
    x = mesh.element_start[:, None] + h[:, None] * s
    if mesh.closed:
        x = np.mod(x - mesh.x[0], mesh.length) + mesh.x[0]
    values = field(x.ravel()).reshape(x.shape)
    as_end, as_start = nodal_slopes(mesh, nodal_mean(mesh, start_values, end_values))
    start = np.arange(mesh.n_elements)
    end = (start + 1) % mesh.n_nodes
    H = hermite_shape(s[None, :], h[:, None])[0]
    recovered = (start_values[:, None] * H[0] + as_start[start, None] * H[1]
                 + end_values[:, None] * H[2] + as_end[end, None] * H[3])
    return np.abs(recovered - values).max(axis=1)


def estimate(model, q_full, t=None):
    """The ``Estimate`` of the state ``q_full`` (full DOF vector) of ``model``."""
    mesh = model.mesh

    def axial_force(x):
        return model.fields(q_full, x, t=t)["axial_force"]

    element = recovery_indicator(mesh, *end_axial_forces(model, q_full, t), axial_force)
    scale = float(np.max(np.abs(axial_force(mesh.sample(SAMPLES)))))
    pressure = None
    if "contact_pressure" in model.term_fields(q_full, mesh.x[:1], t):
        def contact_pressure(x):
            return model.term_fields(q_full, x, t)["contact_pressure"]
        nodal = contact_pressure(mesh.x)
        following = np.roll(nodal, -1) if mesh.closed else nodal[1:]
        pressure = recovery_indicator(mesh, nodal[:mesh.n_elements], following,
                                      contact_pressure)
    return Estimate(element, scale, pressure)
