"""A posteriori error indicator of a belt state: equilibrium recovery of the axial force.

What is estimated
-----------------
The error that ``[mesh] adapt`` controls is the largest error of the strain's axial force
along the belt, max_x |N_h(x) - N(x)|, relative to the largest axial force max_x |N_h(x)| [N].  The
indicator of an element is an estimate of max |N_h - N| over it [N].

What it compares
----------------
N_h is the pointwise force of the strain, ``axial_force_strain`` = EA (|r'| - 1): continuous
at the nodes of the cubic Hermite element (r' is), so its jumps say nothing, and where it is
wrong it is often wrong smoothly (membrane locking offsets it over whole spans), which no
comparison of N_h with its own neighbours sees.  N* is the force recovered from element
equilibrium (``recovery``: the nodal forces, which the discrete solution gets right, and
their interpolant), the ``axial_force`` that profile.csv and the .vtu hold.  The indicator
is max |N* - N_h| over the element, sampled at ``SAMPLES`` + 1 points: it estimates the error
of the strain's force, which the mesh has to resolve; the written, recovered force is more
accurate than that (``benchmarks/reports/forces.md``).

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

from .recovery import interpolant, section_forces

SAMPLES = 16            # points per element where N* - N_h is compared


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


def recovery_indicator(mesh, start_values, end_values, field, samples=SAMPLES):
    """max |F* - F| per element of a field ``field(x)`` (values at reference arc lengths),
    F* the ``recovery.interpolant`` of the recovered values at each element's first and
    last node, at ``samples`` + 1 points of each element."""
    if mesh.n_nodes < 3:
        raise ValueError("an error estimate needs at least three nodes")
    s = np.linspace(0.0, 1.0, samples + 1)
    s[-1] = 1.0 - 1e-12                   # stay on the element: x at its end locates the next
    x = mesh.element_start[:, None] + mesh.element_length[:, None] * s
    if mesh.closed:
        x = np.mod(x - mesh.x[0], mesh.length) + mesh.x[0]
    x = x.ravel()
    recovered = interpolant(mesh, start_values, end_values, x)
    return np.abs(recovered - field(x)).reshape(mesh.n_elements, -1).max(axis=1)


def estimate(model, q_full, t=None):
    """The ``Estimate`` of the state ``q_full`` (full DOF vector) of ``model``."""
    mesh = model.mesh

    def axial_force(x):
        return model.fields(q_full, x, t=t)["axial_force_strain"]

    forces = section_forces(model, q_full, t)
    element = recovery_indicator(mesh, forces.axial_start, forces.axial_end, axial_force)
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
