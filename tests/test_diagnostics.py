"""Warnings for results that may be wrong although every solver converged."""
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt import diagnostics
from skfem_belt.solvers.statics import solve_static

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def pressed_span(depth):
    """A pinned 1 m span (H = 10 mm) with a pulley whose rim starts ``depth`` [m] inside the
    belt's upper surface."""
    radius = 0.05
    return sb.Scene.from_dict({
        "belt": {"E": 1e7, "density": 1000.0, "width": 0.05, "thickness": 0.01},
        "path": {"kind": "line", "start": [0.0, 0.0], "end": [1.0, 0.0]},
        "mesh": {"elements": 40},
        "support": [{"at": "start", "fix": ["rx", "ry"]},
                    {"at": "end", "fix": ["rx", "ry"], "displacement": [1e-3, 0.0]}],
        "pulley": [{"name": "roll", "center": [0.5, 0.005 + radius - depth], "radius": radius,
                    "omega": 0.0}],
        "contact": {"c_c": 1e8, "c_cT": 1e6, "mu": 0.3},
        "analysis": {"kind": "static"}})


def test_an_initial_penetration_is_warned_about(tmp_path):
    model = sb.build_model(pressed_span(2e-3))
    q = model.expand(model.initial())
    (message,) = diagnostics.initial_penetration(model, q)
    assert "the belt starts 2 mm inside a pulley" in message
    assert diagnostics.initial_penetration(sb.build_model(pressed_span(-1e-3)),
                                           model.expand(model.initial())) == []
    result = sb.run(pressed_span(2e-3), out=tmp_path)
    assert any("inside a pulley" in w for w in result.summary["warnings"])


@pytest.mark.parametrize("fraction, warned", [(0.5, False), (0.96, True), (0.99, True)])
def test_a_transport_speed_near_the_critical_speed_is_warned_about(fraction, warned):
    """The string's critical speed sqrt(N / ((1 + eps) rhoA)) with N its mean axial force
    (38 N at rest, under its weight) and eps = N / EA: the reference arc length's."""
    model = sb.build_model(sb.load_scene(EXAMPLES / "moving_string_sag.toml"))
    q = model.expand(solve_static(model, 1, v0=0.0).final)
    x = np.linspace(0.0, 1.0, 33)[1:-1]
    tension = np.mean(model.fields(q, x)["axial_force"])
    critical = np.sqrt(tension / ((1.0 + tension / model.section.EA) * model.section.rhoA))
    messages = diagnostics.near_critical_speed(model, q, fraction * critical)
    assert bool(messages) == warned
    if warned:
        assert f"{fraction:.3g} of the critical speed {critical:.4g} m/s" in messages[0]


def paper_model(mesh=None, **overrides):
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml", overrides=list(overrides.items()))
    if mesh is not None:
        data = scene.data
        data["mesh"] = mesh
        scene = sb.Scene.from_dict(data, source=EXAMPLES / "paper_belt_drive_ale.toml")
    return sb.build_model(scene)


def test_an_undamped_contact_vibration_the_step_misses_is_warned_about():
    """omega_n = sqrt(c_c W / rhoA) = 3107 rad/s in the paper's drive."""
    tangential = paper_model(**{"contact.friction": "tangential"})
    (message,) = diagnostics.unresolved_contact_vibration(tangential, 2.5e-3)
    assert "3107 rad/s" in message
    assert diagnostics.unresolved_contact_vibration(tangential, 2e-4) == []
    assert diagnostics.unresolved_contact_vibration(paper_model(), 2.5e-3) == []


def test_a_mesh_too_coarse_for_the_contact_is_warned_about():
    """A roll pressed 2 mm into the span touches it over 2 sqrt(2 R d) = 28 mm: two or three
    contact points on 25 mm elements, a dozen on 2.5 mm ones."""
    for elements, warned in ((40, True), (400, False)):
        data = pressed_span(2e-3).data
        data["mesh"] = {"elements": elements}
        model = sb.build_model(sb.Scene.from_dict(data))
        q = model.expand(model.initial())
        messages = diagnostics.coarse_contact(model, q, np.zeros_like(q), 0.0)
        assert bool(messages) == warned, elements
        if warned:
            assert "pulley roll touches the belt at only" in messages[0]


SPAN = Path(__file__).resolve().parent.parent / "benchmarks" / "hard" / "moving_span.toml"
STRAIGHT_CRITICAL = np.sqrt(10.0 / ((1.0 + 1e-3) * 1.0))     # the span's N = 10 N, rhoA = 1


@pytest.mark.parametrize("fraction", [0.95, 0.97])
def test_every_analysis_of_a_moving_span_gives_the_same_near_critical_warning(tmp_path,
                                                                              fraction):
    """The moving span under a little weight (g = 0.01 m/s^2) at a fraction of the straight
    string's critical speed: its sag stretches it (N = 10.04 N at 0.95, 10.1 N at 0.97), so
    its own critical speed is higher, 0.95 of the straight string's is 0.948 of it and
    0.97 is 0.966.  The stationary, modes and dynamic analyses (the last started in the
    stationary state) judge that state alike: no warning at 0.948, the same one at 0.966."""
    v0 = fraction * STRAIGHT_CRITICAL
    analyses = {"stationary": {}, "modes": {"modes": 2, "v0_values": [v0]},
                "dynamic": {"initial": "stationary", "t_end": 0.05, "dt": 0.005}}
    said = {}
    for kind, settings in analyses.items():
        data = sb.load_scene(SPAN).data
        data["transport"]["v0"] = v0
        data["gravity"] = {"g": [0.0, -0.01]}
        data["analysis"] = {"kind": kind, "tolerance": 1e-12, **settings}
        result = sb.run(sb.Scene.from_dict(data, source=SPAN), out=tmp_path / kind)
        said[kind] = [w for w in result.summary["warnings"] if "critical speed" in w]
    if fraction == 0.95:
        assert said == {kind: [] for kind in analyses}
    else:
        assert said["stationary"] and said["modes"] == said["stationary"]
        assert said["dynamic"] == said["stationary"]
        assert "is 0.966 of the critical speed" in said["dynamic"][0]
