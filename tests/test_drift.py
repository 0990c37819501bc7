"""Drift of a transport-element belt drive through its mesh: the control that keeps it put,
and the warning when contact reaches coarse elements."""
import csv
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.contact import RollContact
from skfem_belt.drift import ContactDriftWatch

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def read_history(path):
    with open(path) as file:
        rows = list(csv.DictReader(file))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def drift_free_speed(tmp_path_factory):
    """The paper drive's drift-free transport speed at 12 rad/s, from the stationary
    analysis (v0 an unknown with the condition that nothing drifts)."""
    data = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml").data
    keep = ("tolerance", "max_iterations", "active_set_passes", "load_steps", "assembly")
    data["analysis"] = {"kind": "stationary", **{k: data["analysis"][k] for k in keep}}
    scene = sb.Scene.from_dict(data, source=EXAMPLES / "paper_belt_drive_ale.toml")
    return sb.run(scene, out=tmp_path_factory.mktemp("stationary")).summary["v0"]


def test_drift_control_holds_the_belt_drive_in_its_mesh(tmp_path, drift_free_speed):
    """follow alone (v0 = R omega / stretch) is 2.4 mm/s faster than the drift-free speed, so
    the configuration would drift 2.4 mm per second (44 mm take the contact out of the fine
    mesh); steered, the drift stays under 2.5 mm through the spin-up and under 0.5 mm after
    it, and the speed at which nothing drifts in the run, the mean v0 over 2.5-3.5 s plus the
    drift's rate over that time, is the drift-free speed (earlier the drive is still settling
    from its spin-up: over 1.5-2.5 s the driven omega is 3e-4 above its final value, and the
    drift-free speed of that moment with it, which a control of a fraction of a second
    follows)."""
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml",
                          overrides=[("analysis.t_end", 3.5), ("analysis.output_every", 1000)])
    model = sb.build_model(scene)
    follow = model.transport.function.final
    assert follow - drift_free_speed > 2e-3
    result = sb.run(scene, out=tmp_path)
    history = read_history(tmp_path / "history.csv")
    drift, t = history["tangential_displacement"], history["t"]
    assert np.abs(drift).max() < 2.5e-3
    assert np.abs(drift[t >= 2.0]).max() < 5e-4
    late = t >= 2.5
    rate = np.polyfit(t[late], drift[late], 1)[0]
    assert np.abs(history["v0"][late].mean() + rate - drift_free_speed) < 3e-4
    assert result.summary["warnings"] == []


def shifted(model, q_full, shift):
    """The belt's configuration moved by ``shift`` [m] along its closed mesh: what a drift
    through the mesh does."""
    mesh = model.mesh
    q = q_full.copy()
    r, slope, _ = mesh.evaluate(q_full[:model.n_belt], np.mod(mesh.x + shift, mesh.length))
    q[mesh.nodal_dofs[:2]] = r
    q[mesh.nodal_dofs[2:]] = slope
    return q


def test_contact_reaching_coarse_elements_is_warned_about():
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml")
    model = sb.build_model(scene)
    q = model.expand(sb.solve_static(model, 4).final)
    contact = model.term_of(RollContact)
    watch = ContactDriftWatch(model, contact, q, np.zeros_like(q))
    assert watch.fine == pytest.approx(model.mesh.element_length.min())

    class Step:
        t, v = 1.0, np.zeros(model.n)

    Step.q = q[model.free]
    watch(Step)
    assert watch.warnings() == []
    Step.q = shifted(model, q, 0.07)[model.free]
    watch(Step)
    (message,) = watch.warnings()
    assert "contact reaches elements of 0.105 m" in message and "drifted" in message
