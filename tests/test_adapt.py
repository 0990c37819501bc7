"""Adaptive meshes: the error indicator's effectivity, the refinement and the transfer, and the
``[mesh] adapt`` loop of static, stationary and dynamic runs.

Effectivity = estimated max |N_h - N| / true max |N_h - N|, the true error against an exact
solution (statics) or a 630-element mesh (the paper's drive), within the issue's [1/3, 3];
the measured values are quoted at each test.
"""
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.adapt import GRADING, adapted_nodes, transfer_belt
from skfem_belt.beltpath import read_mesh
from skfem_belt.estimate import estimate, recovery_indicator
from skfem_belt.mesh import BeltMesh

from test_verification_statics import EI, L, NodalLoad, cantilever, solve_static, \
    tip_load_axial_force, tip_moment_solution

DRIVE = Path(__file__).resolve().parent.parent / "examples" / "paper_belt_drive_ale.toml"
CANTILEVER = DRIVE.with_name("cantilever_tip_load.toml")
REFERENCE_MESH = {"contact_size": 0.00125, "span_size": 0.00625}       # 630 elements
LOAD_TORQUE = 3.0                                                     # N m on the driven pulley


def drive_data(mesh=None, kind="stationary"):
    """The paper's drive (transport element, 12 rad/s, gravity) loaded by 3 N m, steady."""
    data = tomllib.loads(DRIVE.read_text())
    if kind != "dynamic":
        for key in ("t_end", "dt", "scheme", "rho_inf", "output_every", "initial"):
            data["analysis"].pop(key, None)
    data["analysis"]["kind"] = kind
    data["pulley"][1]["load_torque"] = LOAD_TORQUE
    if mesh is not None:
        data["mesh"] = dict(mesh)
    return data


def run(data, tmp_path, name):
    return sb.run(sb.Scene.from_dict(data, source=DRIVE), out=tmp_path / name)


def drive_reference(folder, torque):
    """(x, N) of the drive on 630 elements at 20000 arc lengths."""
    data = drive_data(REFERENCE_MESH)
    data["pulley"][1]["load_torque"] = torque
    result = run(data, folder, f"reference_{torque:g}")
    x = np.linspace(0.0, result.model.mesh.length, 20001)[:-1]
    return x, result.model.fields(result.q, x)["axial_force_strain"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return drive_reference(tmp_path_factory.mktemp("adapt"), LOAD_TORQUE)


def true_error(result, reference):
    x, N = reference
    return float(np.max(np.abs(result.model.fields(result.q, x)["axial_force_strain"] - N)))


# ---- transfer ---------------------------------------------------------------------------------

@pytest.mark.parametrize("closed", [False, True])
def test_hermite_insertion_is_exact(closed):
    """Nodes inserted into cubic Hermite elements carry the old r, r' (and so r'') exactly."""
    rng = np.random.default_rng(1)
    old = (BeltMesh(np.sort(rng.uniform(0.0, 1.3, 9)), closed=True, length=1.4)
           if closed else BeltMesh(np.concatenate(([0.0], np.sort(rng.uniform(0, 1, 7)), [1.0]))))
    q = rng.normal(size=old.n_dofs)
    inserted = old.element_start[:, None] + old.element_length[:, None] * [[0.0, 0.3, 0.75]]
    nodes = np.sort(inserted.ravel())
    new = (BeltMesh(nodes, closed=True, length=old.length) if closed
           else BeltMesh(np.append(nodes, old.x[-1])))
    q_new = transfer_belt(old, new, q)
    x = old.sample(37)
    for before, after in zip(old.evaluate(q, x), new.evaluate(q_new, x)):
        np.testing.assert_allclose(after, before, rtol=0.0, atol=1e-11 * np.abs(before).max())


def test_adapted_nodes_size_grade_keep_fixed_nodes_and_respect_max_elements():
    """One bad element among tiny indicators: one level sizes it for SAFETY x the target
    (eta ~ h^3: 10 -> 0.6 asks for h (0.06)^(1/3) = 0.039), coarsens the others (2x where
    8 eta stays below the goal) with a size field of slope 0.5 in between."""
    mesh = BeltMesh.uniform(1.0, 10)
    indicator = np.full(10, 1e-6)
    indicator[6] = 10.0
    nodes, limited = adapted_nodes(mesh, indicator, 1.0, 400, fixed=[0, 4, 10])
    h = np.diff(nodes)
    ratio = h[1:] / h[:-1]
    assert not limited and np.all(ratio <= 1.6) and np.all(1.0 / ratio <= 1.6) and GRADING >= 1.6
    assert np.isin([0.0, 0.4, 1.0], nodes).all()            # supports' and loads' nodes stay
    asked = 0.1 * (0.6 / 10.0) ** (1 / 3)
    inside = (nodes[:-1] >= 0.6) & (nodes[1:] <= 0.7)         # the old bad element
    assert np.all(h[inside] <= asked) and h[inside].min() >= 0.8 * asked
    assert h.max() > 0.1 and h.size == 12                     # coarsened away from it
    nodes, limited = adapted_nodes(mesh, indicator, 1.0, 9, fixed=[0, 4, 10])
    assert limited and nodes.size - 1 <= 9


def test_recovery_follows_a_kink_on_a_node():
    """The recovered field of a V with its tip on a node (the friction reversal's kink of N)
    is the V itself: the indicator of its exact values is round-off, where one slope at the
    node for both elements made it overshoot by a quarter of the slope jump times h."""
    x = np.linspace(0.0, 1.0, 11)
    mesh = BeltMesh(x)

    def field(s):
        return np.abs(s - x[5]) * np.where(s < x[5], 3.0, 1.0)
    indicator = recovery_indicator(mesh, field(x[:-1]), field(x[1:]), field)
    assert indicator.max() < 1e-12


# ---- effectivity ------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [8, 16, 32])
def test_effectivity_tip_moment(n):
    """Cantilever bent into a circle by a tip moment: N = 0 exactly, N_h is the element's
    spurious strain.  Measured effectivity 1.000 at 8, 16 and 32 elements."""
    mesh, model, q = tip_moment_solution(math.pi / 2, n)
    true = np.max(np.abs(model.fields(q, mesh.sample(32))["axial_force_strain"]))
    assert 1 / 3 <= estimate(model, q).largest / true <= 3.0


@pytest.mark.parametrize("fix", [("rx", "ry", "dry"), ("rx", "ry", "drx", "dry")])
@pytest.mark.parametrize("n", [8, 32, 64])
def test_effectivity_tip_load(n, fix):
    """Cantilever under a dead tip load (k = 2), clamped in direction only or fully (which
    forces N_h = 0 at the clamp).  EA L^2 / EI = 1e7 locks the element: N_h is off smoothly by
    up to several times the largest exact axial force, which the nodal forces of element
    equilibrium still get right.  Measured effectivity 1.000 (direction clamp) and 0.984-0.993
    (full clamp)."""
    k = 2.0
    mesh, model = cantilever(n, [NodalLoad(n, force=(0.0, -k * EI / L**2))], fix=fix)
    q = model.expand(solve_static(model, load_steps=10).final)
    x = mesh.sample(32)
    exact = k * EI / L**2 * tip_load_axial_force(k, x / L)
    true = np.max(np.abs(model.fields(q, x)["axial_force_strain"] - exact))
    assert 1 / 3 <= estimate(model, q).largest / true <= 3.0


@pytest.mark.parametrize("mesh", [
    None,                                                       # the paper's 40 elements
    {"contact_size": 0.01, "span_size": 0.0525},                # 78
    {"contact_size": 0.005, "span_size": 0.025},                # 158
    {"contact_size": 0.01, "span_size": 0.05, "grading": 1.5},  # 85
    {"contact_size": 0.02, "span_size": 0.04, "grading": 1.5},  # 51
    {"contact_size": 0.007, "span_size": 0.07, "grading": 1.5},  # 115
    {"contact_size": 0.0025, "span_size": 0.1},                 # 272: sizes jump 40x
    {"contact_size": 0.0085, "span_size": 0.05, "grading": 2.0},  # 94
    {"elements": 320},
    {"contact_size": 0.0025, "span_size": 0.00625},             # 366
    {"contact_size": 0.005, "span_size": 0.0125},               # 184: 1.82, a friction
                                                                # reversal on a node (was 3.71)
])
def test_effectivity_belt_drive(mesh, reference, tmp_path):
    """Stationary paper drive (3 N m) against 630 elements.  Measured: 1.02, 1.02, 1.04, 2.24,
    1.28, 0.80, 1.00, 2.34, 1.85, 1.88 (before the ENO slopes and the split of the loads by
    their slope moments: up to 5.1 on the finer meshes, the friction reversal smeared).  The
    meshes where it still leaves [1/3, 3] are in benchmarks/reports/adaptive.md."""
    result = run(drive_data(mesh), tmp_path, "run")
    effectivity = estimate(result.model, result.q).largest / true_error(result, reference)
    assert 1 / 3 <= effectivity <= 3.0


@pytest.fixture(scope="module")
def light_reference(tmp_path_factory):
    return drive_reference(tmp_path_factory.mktemp("adapt_light"), 1.0)


@pytest.mark.parametrize("mesh", [
    None,
    {"contact_size": 0.0085, "span_size": 0.05, "grading": 2.0},  # 94
    {"contact_size": 0.005, "span_size": 0.025},                # 158
    {"contact_size": 0.0025, "span_size": 0.00625},             # 366
])
def test_effectivity_belt_drive_light_load(mesh, light_reference, tmp_path):
    """The same drive loaded by 1 N m (the stick/slip zones elsewhere): measured 1.01, 2.75,
    0.70, 2.32 (2.10 on the 94 elements before the one-sided slopes at kinks)."""
    data = drive_data(mesh)
    data["pulley"][1]["load_torque"] = 1.0
    result = run(data, tmp_path, "run")
    effectivity = estimate(result.model, result.q).largest / true_error(result, light_reference)
    assert 1 / 3 <= effectivity <= 3.0


# ---- the loop -----------------------------------------------------------------------------------

def test_stationary_drive_adapts_to_the_tolerance(reference, tmp_path):
    """From the paper's 40 elements to an estimate below 1 %: levels in summary.json, meshes
    written with their indicators, the true error within the estimate's accuracy (measured:
    40 -> 73 -> 77 elements, estimates 11.9 %, 2.1 %, 0.95 %; true error 1.09 %, effectivity
    0.87; before the one-sided slopes at kinks 82 elements, 0.76 % estimated, 0.70 % true)."""
    data = drive_data()
    data["mesh"]["adapt"] = {"tolerance": 0.01, "max_elements": 400}
    result = run(data, tmp_path, "adapt")
    info = json.loads((tmp_path / "adapt" / "summary.json").read_text())["adapt"]
    assert info["levels"][0]["elements"] == 40 and len(info["levels"]) >= 2
    assert info["estimate"] <= 0.01 and "warning" not in info
    assert info["elements"] == result.model.mesh.n_elements <= 400
    last = tmp_path / "adapt" / info["levels"][-1]["mesh"]
    written = read_mesh(last)
    np.testing.assert_array_equal(written.x, result.model.mesh.x)
    import meshio
    cells = meshio.read(last).cell_data
    assert {"region", "indicator", "pressure_indicator"} <= set(cells)
    true = true_error(result, reference) / np.max(np.abs(reference[1]))
    assert 1 / 3 <= info["estimate"] / true <= 3.0
    # the transferred state keeps the drive's steady state: torque balance on the driven pulley
    assert result.summary["pulleys"]["driven"]["torque"] == pytest.approx(LOAD_TORQUE, rel=1e-4)


def test_max_elements_stops_with_a_warning(tmp_path, capsys):
    data = drive_data()
    data["mesh"]["adapt"] = {"tolerance": 0.001, "max_elements": 60}
    result = run(data, tmp_path, "capped")
    info = result.summary["adapt"]
    assert "max_elements" in info["warning"] and info["elements"] <= 60
    assert info["warning"] in result.summary["warnings"]
    assert "warning: [mesh] adapt" in capsys.readouterr().err


def test_static_drive_adapts(tmp_path):
    data = drive_data(kind="static")
    data["mesh"]["adapt"] = {"tolerance": 0.01, "max_elements": 400}
    result = run(data, tmp_path, "static")
    assert result.summary["adapt"]["estimate"] <= 0.01 and result.converged


def test_dynamic_run_starts_on_the_adapted_mesh(tmp_path):
    """A dynamic run adapts on the stationary state at full speed, then runs from its initial
    state (here: rest) on that mesh."""
    data = drive_data(kind="dynamic")
    data["analysis"].update(t_end=0.01, dt=2.5e-3)
    data["mesh"]["adapt"] = {"tolerance": 0.02, "max_elements": 400}
    result = run(data, tmp_path, "dynamic")
    info = result.summary["adapt"]
    assert info["estimate"] <= 0.02 and result.model.mesh.n_elements == info["elements"] > 40
    assert result.converged and result.summary["t"] == pytest.approx(0.01)


def test_adapt_refused_for_modes():
    data = drive_data()
    data["analysis"]["kind"] = "modes"
    data["mesh"]["adapt"] = {"tolerance": 0.01}
    with pytest.raises(sb.SceneError, match="mesh.adapt"):
        sb.Scene.from_dict(data, source=DRIVE)


def test_stationary_transfer_carries_pulleys_and_transport_speed(tmp_path):
    """The start on a bisected mesh holds the old shape exactly, the driven pulley's rate and
    the transport speed; Newton from there converges in a few iterations."""
    from skfem_belt.adapt import model_on_nodes
    from skfem_belt.analyses.stationary import StationaryProblem, target_speed

    scene = sb.Scene.from_dict(drive_data(), source=DRIVE)
    model = sb.build_model(scene)
    problem = StationaryProblem(scene, target_speed(model))
    solution, failure = problem.solve(model, None)
    assert failure is None
    mesh = model.mesh
    nodes = np.sort(np.concatenate((mesh.x, mesh.element_start + 0.5 * mesh.element_length)))
    new = model_on_nodes(scene, nodes, like=model)
    z, v0 = problem.start(model, new, solution)
    assert v0 == solution[1]["v0"]
    old_q = problem.state(model, solution)[0]
    np.testing.assert_array_equal(new.split_stationary(z)[1][new.cyclic],
                                  model.split_stationary(solution[0])[1][model.cyclic])
    x = mesh.sample(16)
    np.testing.assert_allclose(new.mesh.evaluate(new.expand(new.split_stationary(z)[0]), x)[0],
                               mesh.evaluate(old_q, x)[0], rtol=0, atol=1e-12)
    (z_new, info), failure = problem.solve(new, (z, v0))
    assert failure is None and info["newton_iterations"] <= 8    # measured 3


def test_static_cantilever_adapts_and_keeps_its_load_nodes(tmp_path):
    """An open belt: the clamp's node, a load's node inside and the tip stay; the loop reaches
    the tolerance and the true error (exact elastica) is close to the estimate."""
    k = 2.0
    scene = sb.Scene.from_dict({
        "belt": {"EA": 1e7, "EI": EI, "rhoA": 1.0},
        "path": {"kind": "line", "start": [0.0, 0.0], "end": [L, 0.0]},
        "mesh": {"elements": 8, "adapt": {"tolerance": 0.3, "max_elements": 400}},
        "support": [{"at": "start", "fix": ["rx", "ry", "dry"]}],
        "load": [{"at": "end", "force": [0.0, -k * EI / L**2]}, {"at": 0.375, "moment": 0.0}],
        "analysis": {"kind": "static", "load_steps": 10}})
    result = sb.run(scene, out=tmp_path / "cantilever")
    info = result.summary["adapt"]
    mesh = result.model.mesh
    assert info["estimate"] <= 0.3 and len(info["levels"]) > 2 and "warning" not in info
    assert mesh.x[0] == 0.0 and mesh.x[-1] == L and 0.375 in mesh.x
    x = mesh.sample(32)
    true = np.max(np.abs(result.model.fields(result.q, x)["axial_force_strain"]
                         - k * EI / L**2 * tip_load_axial_force(k, x / L)))
    assert true == pytest.approx(info["levels"][-1]["largest_indicator"], rel=0.05)
    # every level's solve counted; the final state is the last level's
    assert all(level["newton_iterations"] > 0 for level in info["levels"])
    assert info["levels"][-1]["newton_iterations"] == result.summary["newton_iterations"]


def test_the_final_line_counts_the_iterations_of_every_level(tmp_path, capsys):
    from skfem_belt.cli import main
    scene = tmp_path / "cantilever.toml"
    scene.write_text(CANTILEVER.read_text().replace(
        "elements = 32", "elements = 8\nadapt = { tolerance = 0.3, max_elements = 400 }"))
    assert main(["run", str(scene), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    levels = summary["adapt"]["levels"]
    assert len(levels) > 1
    assert (f"the mesh adaptation's {len(levels)} levels: "
            f"{sum(level['newton_iterations'] for level in levels)}") in line, line


def test_resumed_dynamic_run_continues_on_the_adapted_mesh(tmp_path):
    data = drive_data(kind="dynamic")
    data["analysis"].update(t_end=0.005, dt=2.5e-3)
    data["mesh"]["adapt"] = {"tolerance": 0.02, "max_elements": 400}
    first = run(data, tmp_path, "resumed")
    data["analysis"]["t_end"] = 0.01
    resumed = sb.run(sb.Scene.from_dict(data, source=DRIVE), out=tmp_path / "resumed",
                     resume=True)
    np.testing.assert_array_equal(resumed.model.mesh.x, first.model.mesh.x)
    assert resumed.converged and resumed.summary["t"] == pytest.approx(0.01)


def test_contact_points_per_element(tmp_path):
    """[contact] points_per_element: midpoints of equal parts, each with A_c = W L / points;
    2 is the paper's (s = 1/4, 3/4)."""
    from skfem_belt.contact import RollContact

    data = drive_data()
    data["contact"]["points_per_element"] = 4
    model = sb.build_model(sb.Scene.from_dict(data, source=DRIVE))
    contact = model.term_of(RollContact)
    np.testing.assert_allclose(contact.points, [0.125, 0.375, 0.625, 0.875])
    np.testing.assert_allclose(contact.area.reshape(-1, 4).sum(axis=1),
                               model.section.width * model.mesh.element_length)
    paper = sb.build_model(sb.Scene.from_dict(drive_data(), source=DRIVE)).term_of(RollContact)
    np.testing.assert_allclose(paper.points, RollContact.POINTS)
