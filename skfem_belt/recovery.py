"""Section forces of a belt state by element equilibrium: the axial force N [N] and the
bending moment M [N m] that profile.csv, the .vtu and the error estimate (``estimate``) use.

Why not the strain
------------------
N_h = EA (|r'| - 1) at a point carries the cubic Hermite (ANCF cable) element's parasitic
oscillation: under bending the axial and bending fields couple in the strain, and membrane
locking offsets it over whole spans (the cantilever under a tip load at EA L^2 / EI = 1e7:
N_h is off by several times the exact N, oscillating from node to node).  What the discrete
solution does get right are its nodal forces.  The elastica force of an element at the DOFs
of its end nodes (eq 39 with the element's shape functions) is what the rest of the belt
exerts there, up to the element's share of the distributed loads (contact, gravity, inertia,
transport inertia, damping: whatever the other terms apply) lumped at that node; with that
share subtracted, the nodal force is that of the exact solution for a linear problem (the
test function 1 on one side of the node, the Hermite value function on the element and 0
beyond is in the finite element space: Galerkin orthogonality).  So:

1. element end forces at the DOFs of element e's first and last node: its internal force
   vector (``Elastica.element_arrays``, and with material damping its viscous forces);
2. the nodal loads: the sums of the element forces at each node's value DOFs (the jump of
   the discrete force vector there) and at its slope DOFs, which equilibrium makes equal to
   the loads lumped there.  Their split between the two elements takes the load density
   linear on each element and free to jump at the nodes: two unknowns per element, two
   equations per node, the value and the slope moments (``load_density``).  The slope
   moments are what tell the two sides of a node apart: a density continuous at the nodes
   smears the jump of the friction where it reverses over the neighbouring elements.  At
   nodes where a point force acts (supports, nodal loads, a gauge spring, the ends of an
   open belt) the nodal loads hold it instead, and the density and its slope continue there
   (into an open end's element, its neighbour's slope);
3. at both ends of each element, its end force minus its share of the loads: the force n
   the rest of the belt exerts, N = n . t (t the unit tangent), and from the slope DOFs the
   moment: a change dr' of the slope turns the section by dtheta = (r'^perp . dr') / |r'|^2,
   so the moment m's generalised force there is m r'^perp / |r'|^2 and M = -(f - share) .
   r'^perp at an element's first node, +(f - share) . r'^perp at its last.  The two elements
   at a node agree unless a point force (or moment) acts;
4. between the nodes (``interpolant``): the cubic Hermite interpolant of the recovered end
   values with the slopes of the smoothest parabola through each node's mean value and two
   neighbours' (``nodal_slopes``: of the three stencils, the one with the smallest second
   divided difference, as ENO reconstructions choose, so that a slope is not averaged
   across the kink of N where the friction reverses; at a node that holds the kink itself
   each element takes its own side's slope).  C1 where the field is smooth, exact for
   parabolas.  Not the element's own equilibrium inside it (N*' = -f . t + Q kappa from the
   recovered density, or n* = n_a - int f projected on the discrete tangent): that follows
   what the discrete solution does inside a too long element (its density is fitted to that
   solution's own nodal loads), so it hides the error of a wrap's too long elements; the
   interpolant takes only nodal values, from three elements, and shows it.

What it cannot correct: an error of the state itself.  Where the stick/slip transition of a
coarse mesh sits a few millimetres off, the nodal forces are off along the slip zone by that
shift times N' (pollution; ``benchmarks/reports/forces.md``).
"""
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .element import hermite_shape
from .terms import GaugeSpring, MaterialDamping
from .terms.elastic import Elastica
from .terms.loads import NodalLoads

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
class SectionForces:
    """The recovered axial force [N] and bending moment [N m] at the first (``*_start``) and
    the last (``*_end``) node of every element of ``mesh``."""

    mesh: object
    axial_start: np.ndarray
    axial_end: np.ndarray
    moment_start: np.ndarray
    moment_end: np.ndarray

    def axial_force(self, x):
        """N at reference arc lengths x [N] (``interpolant``)."""
        return interpolant(self.mesh, self.axial_start, self.axial_end, x)

    def bending_moment(self, x):
        """M at reference arc lengths x [N m] (``interpolant``)."""
        return interpolant(self.mesh, self.moment_start, self.moment_end, x)


def section_forces(model, q_full, t=None, v_full=None, v0=None):
    """The ``SectionForces`` of the state q_full, v_full (full DOF vectors; v None: at rest)
    at time t (None: steady; the reference curvature in force then as
    ``Elastica.curvature_factor`` says) and transport speed v0 (None: the model's at t).
    The section's internal forces are the elastica's and, with material damping, its
    viscous ones (the strain rates' share of the stress resultants)."""
    mesh = model.mesh
    n = model.n_belt
    forces, _ = model.term_of(Elastica).element_arrays(model, q_full[:n], False, t)
    for damping in model.terms_of(MaterialDamping):
        rates = np.zeros(n) if v_full is None else v_full[:n]
        forces = forces + damping.element_arrays(model, q_full[:n], rates,
                                                 model.speed(t, v0)[0], False)[0]
    h = mesh.element_length
    start = np.arange(mesh.n_elements)
    end = (start + 1) % mesh.n_nodes
    loads = np.zeros((mesh.n_nodes, 4))                   # value x, y and slope x, y
    np.add.at(loads, start, forces[:, 0:4])
    np.add.at(loads, end, forces[:, 4:8])
    density = load_density(mesh, loads, point_nodes(model))

    def share(row, power):                                # the element's share at a DOF pair
        return h[:, None] ** power * (_MOMENTS[row, 0] * density[:, 0]
                                      + _MOMENTS[row, 1] * density[:, 1])

    slope = q_full[mesh.nodal_dofs[2:]].T                 # r' at the nodes, (n_nodes, 2)
    tangent = slope / np.hypot(slope[:, 0], slope[:, 1])[:, None]
    normal = np.stack((-slope[:, 1], slope[:, 0]), axis=1)          # r'^perp, not unit

    def along(a, b):
        return np.einsum("ec,ec->e", a, b)

    return SectionForces(
        mesh,
        axial_start=along(share(0, 1) - forces[:, 0:2], tangent[start]),
        axial_end=along(forces[:, 4:6] - share(2, 1), tangent[end]),
        moment_start=along(share(1, 2) - forces[:, 2:4], normal[start]),
        moment_end=along(forces[:, 6:8] - share(3, 2), normal[end]))


def point_nodes(model):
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
    and its slope are continuous (at an open end: the end element's density has its
    neighbour's slope; on a belt of one element it is constant)."""
    used, solve = _density_system(mesh, tuple(int(i) for i in point_nodes))
    point = np.zeros(mesh.n_nodes, dtype=bool)
    point[list(point_nodes)] = True
    rhs = loads.reshape(2 * mesh.n_nodes, 2)               # rows: value, slope of each node
    rhs = np.where(np.repeat(point, 2)[:, None], 0.0, rhs)[used]
    return solve(rhs).reshape(mesh.n_elements, 2, 2)


@lru_cache(maxsize=16)
def _density_system(mesh, point_nodes):
    """(the equations' rows among value and slope rows of the nodes, a solver of the system)
    of ``load_density``: the same for every state of a mesh (a history row needs it once per
    probe evaluation).  Where point nodes leave it singular (all nodes point nodes: a belt
    of one or two elements held at every node), the least-squares density of least norm."""
    h = mesh.element_length
    n = mesh.n_nodes
    element = np.arange(mesh.n_elements)
    ends = (element, (element + 1) % n)
    unknown = 2 * element[:, None] + np.arange(2)                   # (a, b) of each element
    point = np.zeros(n, dtype=bool)
    point[list(point_nodes)] = True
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
        elif mesh.n_elements > 1:                  # an open end: the neighbour's slope
            e = (before if before.size else after)[0]
            f = e - 1 if before.size else e + 1
            rows.append(np.full(4, 2 * i))
            cols.append(np.array([2 * e, 2 * e + 1, 2 * f, 2 * f + 1]))
            values.append(np.array([-1 / h[e], 1 / h[e], 1 / h[f], -1 / h[f]]))
        else:
            rows.append(np.array([2 * i, 2 * i]))
            cols.append(np.array([0, 1]))
            values.append(np.array([1.0, -1.0]))
    rows, cols, values = (np.concatenate(a) for a in (rows, cols, values))
    used, rows = np.unique(rows, return_inverse=True)      # an open end has no slope equation
    matrix = sp.csc_matrix((values, (rows, cols)), shape=(used.size, 2 * mesh.n_elements))
    try:
        return used, splu(matrix).solve
    except RuntimeError:                                   # exactly singular
        dense = matrix.toarray()
        return used, lambda rhs: np.linalg.lstsq(dense, rhs, rcond=None)[0]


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
    overshoot the V of N where the friction reverses)."""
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


def interpolant(mesh, start_values, end_values, x):
    """F* at reference arc lengths x: on each element the cubic Hermite interpolant of the
    values at its first and last node (``start_values``, ``end_values``, one per element)
    with the ``nodal_slopes`` of their nodal means; C1, but where a node holds a kink, each
    element with its own side's slope.  x at a node is on the element that starts there (the
    last node of an open belt: on the last element).  A mesh of one element: the line
    between its two values."""
    element, s = mesh.locate(x)
    if mesh.n_nodes < 3:
        return start_values[element] * (1.0 - s) + end_values[element] * s
    as_end, as_start = nodal_slopes(mesh, nodal_mean(mesh, start_values, end_values))
    following = (element + 1) % mesh.n_nodes
    H = hermite_shape(s, mesh.element_length[element])[0]
    return (start_values[element] * H[0] + as_start[element] * H[1]
            + end_values[element] * H[2] + as_end[following] * H[3])
