"""Section forces recovered from element equilibrium (``skfem_belt.recovery``): the load
density's fit, the interpolant's slopes, the cantilever under a dead tip load against its
closed form (where the strain's force oscillates by many times the exact one), and the paper's
drive against a refined mesh."""
import tomllib
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.mesh import BeltMesh
from skfem_belt.recovery import load_density, nodal_slopes, section_forces

from test_verification_statics import EI, L, NodalLoad, cantilever, solve_static, \
    tip_load_axial_force

DRIVE = Path(__file__).resolve().parent.parent / "examples" / "paper_belt_drive_ale.toml"


def test_load_density_is_exact_for_densities_linear_on_each_element():
    """The nodal value and slope moments of a load density that is linear on each element and
    jumps at the nodes (the friction reversing at a node) give that density back; at a point
    node (a support's reaction in its loads) the density continues instead."""
    rng = np.random.default_rng(3)
    for closed in (True, False):
        nodes = np.sort(rng.uniform(0.0, 1.0, 9))
        mesh = (BeltMesh(nodes, closed=True, length=1.2) if closed
                else BeltMesh(np.concatenate(([0.0], nodes, [1.2]))))
        density = rng.normal(size=(mesh.n_elements, 2, 2))     # element, end, component
        point = [] if closed else [0, 5, mesh.n_nodes - 1]
        if point:                                   # continuous in value and slope at node 5
            slope = (density[4, 1] - density[4, 0]) / mesh.element_length[4]
            density[5, 0] = density[4, 1]
            density[5, 1] = density[5, 0] + slope * mesh.element_length[5]
            for e, f in ((0, 1), (mesh.n_elements - 1, mesh.n_elements - 2)):
                # an open end's element has its neighbour's slope
                slope = (density[f, 1] - density[f, 0]) / mesh.element_length[f]
                density[e, 1] = density[e, 0] + slope * mesh.element_length[e]
        h = mesh.element_length[:, None]
        moments = np.array([[0.35, 0.15], [1 / 20, 1 / 30], [0.15, 0.35], [-1 / 30, -1 / 20]])
        local = np.einsum("mk,ekc->emc", moments, density)   # H0, H1, H2, H3 moments
        local[:, [0, 2]] *= h[:, None]
        local[:, [1, 3]] *= h[:, None] ** 2
        loads = np.zeros((mesh.n_nodes, 4))
        start = np.arange(mesh.n_elements)
        np.add.at(loads, start, local[:, :2].reshape(-1, 4))
        np.add.at(loads, (start + 1) % mesh.n_nodes, local[:, 2:].reshape(-1, 4))
        loads[point] += rng.normal(size=(len(point), 4))       # point forces and moments
        np.testing.assert_allclose(load_density(mesh, loads, point), density, atol=1e-9)


def test_load_density_of_a_belt_held_at_every_node_is_zero_not_singular():
    """One element (or two) held at every node: nothing tells the density apart from the
    point forces, and the fit returns the density of least norm, zero, without a warning."""
    for nodes in ([0.0, 1.0], [0.0, 0.4, 1.0]):
        mesh = BeltMesh(np.array(nodes))
        loads = np.random.default_rng(5).normal(size=(mesh.n_nodes, 4))
        with np.errstate(all="raise"):
            density = load_density(mesh, loads, list(range(mesh.n_nodes)))
        np.testing.assert_allclose(density, 0.0, atol=1e-12)


def test_nodal_slopes_are_exact_for_parabolas_and_do_not_average_across_a_kink():
    """ENO stencils: a parabola's slopes exactly at every node (the ends of an open belt
    included); a kink between two nodes leaves each neighbour's slope that of its own side;
    at a kink on a node the element ending there gets the left slope, the one starting
    there the right one."""
    rng = np.random.default_rng(4)
    x = np.sort(np.concatenate(([0.0, 1.0], rng.uniform(0.0, 1.0, 14))))
    mesh = BeltMesh(x)
    for slopes in nodal_slopes(mesh, 2 * x**2 - x + 3):
        np.testing.assert_allclose(slopes, 4 * x - 1, atol=1e-9)
    kink = 0.5 * (x[7] + x[8])
    for slopes in nodal_slopes(mesh, np.abs(x - kink) + x**2):
        np.testing.assert_allclose(slopes[[7, 8]], [2 * x[7] - 1, 2 * x[8] + 1], atol=1e-9)
    as_end, as_start = nodal_slopes(mesh, np.abs(x - x[8]) + x**2)
    np.testing.assert_allclose([as_end[8], as_start[8]], [2 * x[8] - 1, 2 * x[8] + 1],
                               atol=1e-9)
    smooth = np.arange(x.size) != 8
    np.testing.assert_array_equal(as_end[smooth], as_start[smooth])
    loop = np.sort(np.concatenate([rng.uniform(a, a + 0.2, 4) for a in (0.03, 0.28, 0.53, 0.78)]))
    closed = BeltMesh(loop, closed=True, length=1.0)
    phase = np.mod(loop - 0.25, 1.0) - 0.5                   # a triangle wave, kinks at 1/4, 3/4
    as_end, as_start = nodal_slopes(closed, np.abs(phase))
    # every element without a kink gets the exact slopes at both its nodes
    smooth = np.sign(phase) == np.sign(np.roll(phase, -1))    # element i: nodes i, i + 1
    assert smooth.sum() == loop.size - 2
    np.testing.assert_allclose(as_start[smooth], np.sign(phase)[smooth], atol=1e-9)
    np.testing.assert_allclose(np.roll(as_end, -1)[smooth], np.sign(np.roll(phase, -1))[smooth],
                               atol=1e-9)


# ---- the cantilever under a dead tip load ------------------------------------------------------

K = 2.0                                   # P L^2 / EI
P = K * EI / L**2                         # N


def tip_load(n):
    mesh, model = cantilever(n, [NodalLoad(n, force=(0.0, -P))])
    return mesh, model, model.expand(solve_static(model, load_steps=10).final)


@pytest.mark.parametrize("n", [8, 16, 32, 64])
def test_tip_load_forces_against_the_elastica(n):
    """No distributed load: the force the tip exerts on every section is the tip load itself,
    so N = P sin psi (|N| <= P) and M = -P (rx(L) - rx), which element equilibrium recovers at
    the nodes to round-off and between them to the interpolant's error, while the strain's N
    oscillates by many times P (EA L^2 / EI = 1e7 locks the element)."""
    mesh, model, q = tip_load(n)
    x = mesh.sample(16)
    f = model.fields(q, x)
    tangent = np.stack((f["drx"], f["dry"])) / np.hypot(f["drx"], f["dry"])
    forces = section_forces(model, q)
    # at the nodes: the tip load along the discrete tangent (measured 4.8e-8 N at 32)
    along = -P * tangent[1][::16]
    assert np.max(np.abs(forces.axial_start - along[:-1])) < 1e-6 * P
    assert np.max(np.abs(forces.axial_end - along[1:])) < 1e-6 * P
    # along the belt against the closed form; measured 7.8e-3, 1.2e-3, 5.5e-5, 2.7e-6 N
    error = np.max(np.abs(f["axial_force"] - P * tip_load_axial_force(K, x / L)))
    assert error < {8: 1.5e-2, 16: 2.5e-3, 32: 1.5e-4, 64: 1e-5}[n]
    assert np.max(np.abs(f["axial_force"])) <= 1.01 * P
    assert np.max(np.abs(f["axial_force_strain"])) > 1.4 * P       # 113, 79, 21.9, 3.0 N
    # the moment of the tip load about each (discrete) section; measured 4.5e-4, 7.2e-5,
    # 1.0e-5, 1.3e-6 N m, the curvature's EI (K - K0) 0.115, 0.036, 2.5e-3, 1.4e-4
    moment = -P * (f["rx"][-1] - f["rx"])
    assert np.max(np.abs(f["bending_moment"] - moment)) < 2.5 * {
        8: 4.5e-4, 16: 7.2e-5, 32: 1.0e-5, 64: 1.3e-6}[n]
    assert np.max(np.abs(f["bending_moment"] - moment)) < 0.05 * np.max(
        np.abs(f["bending_moment_strain"] - moment))


# ---- the paper's drive against a refined mesh --------------------------------------------------

def stationary_drive(mesh=None):
    """The paper's drive (transport elements, 12 rad/s) loaded by 3 N m, steady."""
    data = tomllib.loads(DRIVE.read_text())
    for key in ("t_end", "dt", "scheme", "rho_inf", "output_every", "initial"):
        data["analysis"].pop(key, None)
    data["analysis"]["kind"] = "stationary"
    data["pulley"][1]["load_torque"] = 3.0
    if mesh is not None:
        data["mesh"] = dict(mesh)
    return sb.Scene.from_dict(data, source=DRIVE)


def test_drive_forces_against_a_refined_mesh(tmp_path):
    """The stationary drive on the paper's 40 elements against 158 elements (5 mm on the wraps,
    25 mm in the spans), the two against each other at 4000 arc lengths, relative to the
    largest force: the recovered N is off by 6.5 % of it where the strain's is off by 12.0 %
    (what remains is the coarse state's own error: its slip zone on the driver sits a few mm
    off, which moves the nodal forces too), and between the nodes it stays within their
    range.  Against 630 elements: 6.7 % and 12.0 %; 158 elements 0.53 % and 0.89 %."""
    coarse = sb.run(stationary_drive(), out=tmp_path / "coarse")
    fine = sb.run(stationary_drive({"contact_size": 0.005, "span_size": 0.025}),
                  out=tmp_path / "fine")
    x = np.linspace(0.0, fine.model.mesh.length, 4001)[:-1]
    reference = fine.model.fields(fine.q, x, fine.v)["axial_force"]
    scale = np.max(np.abs(reference))
    f = coarse.model.fields(coarse.q, x, coarse.v)
    recovered = np.max(np.abs(f["axial_force"] - reference)) / scale
    strain = np.max(np.abs(f["axial_force_strain"] - reference)) / scale
    assert recovered < 0.08 and recovered < 0.65 * strain
    nodal = coarse.model.fields(coarse.q, coarse.model.mesh.x, coarse.v)["axial_force"]
    spread = nodal.max() - nodal.min()
    assert f["axial_force"].max() < nodal.max() + 1e-3 * spread
    assert f["axial_force"].min() > nodal.min() - 1e-3 * spread
