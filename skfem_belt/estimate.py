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
2. the nodal loads: P_i = b_(e-1) + a_e is the jump of the discrete force vector across node
   i (axial and shear force together), which equilibrium makes equal to the loads lumped there;
   their split between the two elements assumes the load density linear between nodes
   (solved from the consistent load matrix), except at nodes where a point force acts
   (supports, nodal loads, a gauge spring, the ends of an open belt): there the nodal load
   is that force and the density is interpolated from the neighbours;
3. N = n . t at both ends of each element, n its end force minus its share of the loads: the
   recovered axial force there (the two elements at a node agree unless a point force acts);
4. N* on each element: the cubic Hermite interpolant of the recovered end values with the
   slopes of the parabola through each node's mean value and its neighbours'; the indicator is
   max |N* - N_h| over the element, sampled at ``SAMPLES`` + 1 points.

Measured effectivity (estimate / true error; ``tests/test_adapt.py``,
``benchmarks/reports/adaptive.md``): 1.00 on the cantilever under a tip moment and under a tip
load (exact solutions, 8-64 elements, also where locking puts N_h off by 100 times N); on the
paper's drive against 630 elements, 0.46-4.5 over 77 uniform, piecewise-uniform, graded and
adapted meshes (median 1.26).  Above 3 it is where the wraps' elements set a floor to the
estimate: just before the belt leaves the driver the friction reverses, N' jumps by about
1000 N/m within a few millimetres, and neither the linear load density of step 2 nor the
C1 interpolant of step 4 follows that kink inside an element.  The floor is about 1.8 N with
8.5 mm elements on the wraps, 0.5 N with 5 mm and 0.13 N with 2.5 mm, up to 3.6x the true
error there: conservative, it makes the adaptive meshes finer on the wraps than they need.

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
# consistent load matrix of a linear load density against the Hermite value functions:
# int_0^1 (1 - s) H0 ds = 0.35, int_0^1 s H0 ds = 0.15 (and mirrored for H1), times h
_NEAR, _FAR = 0.35, 0.15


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
    loads = np.zeros((mesh.n_nodes, 2))
    np.add.at(loads, start, first)
    np.add.at(loads, end, last)
    density = _load_density(mesh, loads, _point_nodes(model))
    share_first = h[:, None] * (_NEAR * density[start] + _FAR * density[end])
    share_last = h[:, None] * (_FAR * density[start] + _NEAR * density[end])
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


def _load_density(mesh, loads, point_nodes):
    """Nodal values of a load density linear between nodes whose consistent nodal loads are
    ``loads``; at ``point_nodes`` the nodal load is a point force and the density is
    interpolated from the neighbours (extrapolated as constant at an open end)."""
    h = mesh.element_length
    n = mesh.n_nodes
    start = np.arange(mesh.n_elements)
    end = (start + 1) % n
    rows = [start, start, end, end]
    cols = [start, end, start, end]
    values = [_NEAR * h, _FAR * h, _FAR * h, _NEAR * h]
    point = np.zeros(n, dtype=bool)
    point[point_nodes] = True
    keep = [~point[r] for r in rows]
    rows, cols, values = ([a[k] for a, k in zip(arrays, keep)] for arrays in (rows, cols, values))
    rhs = np.where(point[:, None], 0.0, loads)
    for i in np.flatnonzero(point):
        if not mesh.closed and i in (0, n - 1):
            rows.append(np.array([i, i]))
            cols.append(np.array([i, 1 if i == 0 else n - 2]))
            values.append(np.array([1.0, -1.0]))
            continue
        h_before, h_after = h[(i - 1) % mesh.n_elements], h[i % mesh.n_elements]
        w = h_after / (h_before + h_after)          # linear interpolation at x_i
        rows.append(np.array([i, i, i]))
        cols.append(np.array([i, (i - 1) % n, (i + 1) % n]))
        values.append(np.array([1.0, -w, w - 1.0]))
    matrix = sp.csc_matrix((np.concatenate(values), (np.concatenate(rows),
                                                      np.concatenate(cols))), shape=(n, n))
    return spsolve(matrix, rhs).reshape(n, 2)


def nodal_slopes(mesh, values):
    """Slopes at the nodes of the parabola through each node and its two neighbours (the
    nearest three at the ends of an open belt)."""
    x = mesh.x
    if mesh.closed:
        gaps = mesh.element_length                         # gaps[i] = x[i+1] - x[i]
        before, after = np.roll(gaps, 1), gaps
        back = (values - np.roll(values, 1)) / before
        ahead = (np.roll(values, -1) - values) / after
        return (back * after + ahead * before) / (before + after)
    gaps = np.diff(x)
    steps = np.diff(values) / gaps
    inner = (steps[:-1] * gaps[1:] + steps[1:] * gaps[:-1]) / (gaps[:-1] + gaps[1:])
    h1, h2 = gaps[0], gaps[1]
    first = (steps[0] * (2 * h1 + h2) - steps[1] * h1) / (h1 + h2)
    h1, h2 = gaps[-2], gaps[-1]
    final = (steps[-1] * (2 * h2 + h1) - steps[-2] * h2) / (h1 + h2)
    return np.concatenate(([first], inner, [final]))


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
    F* the C1 cubic Hermite interpolant of the recovered values at each element's first and
    last node with the ``nodal_slopes`` of their nodal means."""
    if mesh.n_nodes < 3:
        raise ValueError("an error estimate needs at least three nodes")
    h = mesh.element_length
    s = np.linspace(0.0, 1.0, samples + 1)
    s[-1] = 1.0 - 1e-12                   # stay on the element: x at its end locates the next
    x = mesh.element_start[:, None] + h[:, None] * s
    if mesh.closed:
        x = np.mod(x - mesh.x[0], mesh.length) + mesh.x[0]
    values = field(x.ravel()).reshape(x.shape)
    slopes = nodal_slopes(mesh, nodal_mean(mesh, start_values, end_values))
    start = np.arange(mesh.n_elements)
    end = (start + 1) % mesh.n_nodes
    H = hermite_shape(s[None, :], h[:, None])[0]
    recovered = (start_values[:, None] * H[0] + slopes[start, None] * H[1]
                 + end_values[:, None] * H[2] + slopes[end, None] * H[3])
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
