"""A static or steady state in which the belt has left its pulleys is no solution (issue 21,
item 4; issue 22's soft belt): ``diagnostics.off_pulleys`` names it, the static phase solves
the load path again another way, and stops naming it if every way ends there; a failed
steady solve says what the contact of its last iterate makes singular.

The paper drive (examples/paper_belt_drive_ale.toml) solved static, its belt then moved 7 m
down: off both pulleys, 7 m from its path.
"""
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt import diagnostics
from skfem_belt.analyses import static as static_analysis
from skfem_belt.analyses.common import newton_settings
from skfem_belt.analyses.stationary import iterate_contact
from skfem_belt.contact import RollContact

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper_belt_drive_ale.toml"
DROP = 7.0                               # m


@pytest.fixture(scope="module")
def static_drive():
    """(model, the static load path, Newton settings) of the paper drive."""
    scene = sb.load_scene(PAPER, [("analysis", {"kind": "static"})])
    model = sb.build_model(scene)
    settings = newton_settings(scene["analysis"])
    path = static_analysis.static_equilibrium(model, scene["analysis"]["load_steps"],
                                              settings)
    return model, path, settings


def dropped(model, z):
    """The unknowns z with the belt's positions moved DROP metres down."""
    q = model.expand(z)
    q[model.mesh.nodal_dofs[1]] -= DROP
    return q[model.free]


def test_the_solved_drive_is_on_its_pulleys(static_drive):
    model, path, settings = static_drive
    assert diagnostics.off_pulleys(model, model.expand(path.final)) == ""


def test_a_belt_below_its_pulleys_is_named(static_drive):
    model, path, settings = static_drive
    message = diagnostics.off_pulleys(model, model.expand(dropped(model, path.final)))
    assert "has left pulleys driver, driven" in message
    distance = float(message.split("up to ")[1].split(" m")[0])
    assert distance == pytest.approx(DROP, rel=0.01)


def fallen_first(monkeypatch, model, path, falls):
    """``resolved_static`` of the static analysis made to end off the pulleys on its first
    ``falls`` calls; returns the load steps it was called with."""
    solve, steps = static_analysis.resolved_static, []

    def resolved(model_, load_steps, *args, **kwargs):
        steps.append(load_steps)
        result, warning = solve(model_, load_steps, *args, **kwargs)
        if len(steps) <= falls:
            result.states[-1] = dropped(model, result.final)
        return result, warning

    monkeypatch.setattr(static_analysis, "resolved_static", resolved)
    return steps


def test_a_path_that_ends_off_the_pulleys_is_solved_again_with_more_steps(static_drive,
                                                                          monkeypatch):
    model, path, settings = static_drive
    steps = fallen_first(monkeypatch, model, path, falls=1)
    again = static_analysis.static_equilibrium(model, 10, settings)
    assert steps == [10, 10 * static_analysis.MORE_STEPS]
    assert np.max(np.abs(again.final - path.final) / model.dof_scale) < 1e-6


def test_a_static_state_off_the_pulleys_on_every_path_stops_naming_it(static_drive,
                                                                      monkeypatch):
    model, path, settings = static_drive
    fallen_first(monkeypatch, model, path, falls=1000)
    with pytest.raises(sb.SolverError, match="static state: the belt has left pulleys"):
        static_analysis.static_equilibrium(model, 10, settings)


def test_a_failed_steady_solve_names_the_contact_of_its_last_iterate(static_drive):
    """The last iterate off the pulleys: the tangent is singular because the belt floats."""
    model, path, settings = static_drive
    contact = model.term_of(RollContact)
    z = model.steady(model.conditions()).guess(path.final)
    assert "touches no point" not in iterate_contact(model, contact, (z, 1.25))
    said = iterate_contact(model, contact, (dropped(model, z), 1.25))
    assert "touches no point of driver, driven" in said
