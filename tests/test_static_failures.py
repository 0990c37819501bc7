"""A static solve that meets NaN or Inf stops at once and says where (issue 9).

The moving span of benchmarks/hard (1 m, 40 elements, its end support displaced by 1 mm) solved
static in 10 load steps, with a user's term (``[[term]]``) whose force turns NaN on the element
at x = 0.5-0.525 m once the belt there has moved more than ``u_bad`` along the span.  The axial
displacement grows with the load factor (rx(x) = 1 mm x / L times it): with u_bad = 0.27 mm the
step from 0.5 to 0.6 starts (the state extrapolated to 0.6) where the force is NaN, and the
solve stops there, at once, instead of halving the step down to its minimum; what was solved
(up to 0.5) is kept.  See tests/test_dynamic_failures.py for the dynamic version.
"""
import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.analyses.common import non_finite_message
from skfem_belt.solvers.statics import NonFiniteLoadStep, solve_static

from helpers import scene_with_term
from test_dynamic_failures import SPAN

TERM = '''
import numpy as np
from skfem import BilinearForm, LinearForm


@LinearForm
def force(v, w):
    """NaN on the element at x = x_bad once its axial displacement exceeds u_bad."""
    bad = (w.r[0] - w.r0[0] > w["u_bad"]) & (np.abs(w.x[0] - w["x_bad"]) < 0.01)
    return np.where(bad, np.nan, 0.0) * v[0]


@BilinearForm
def tangent(u, v, w):
    return 0.0 * u[0] * v[0]
'''

SETTINGS = [("analysis.kind", "static"), ("analysis.load_steps", 10)]


def scene(tmp_path, u_bad=2.7e-4, x_bad=0.5125):
    path = scene_with_term(tmp_path, SPAN, TERM, u_bad=u_bad, x_bad=x_bad)
    return sb.load_scene(path, overrides=SETTINGS)


def test_load_stepping_stops_at_the_first_step_that_meets_a_nan(tmp_path):
    """The step to 0.6 meets the NaN at its start: no shorter step is tried, the path ends
    at 0.5, and what the solver hands on names the DOFs of element 20 (nodes 20 and 21) and
    the term in the message of the dynamic runs."""
    model = sb.build_model(scene(tmp_path))
    with pytest.raises(NonFiniteLoadStep) as stopped:
        solve_static(model, 10, v0=0.0)
    err = stopped.value
    assert err.what == "residual" and err.load == pytest.approx(0.6)
    assert err.last.load == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    names = model.dof_names(err.dofs)
    assert {name.split()[1] for name in names} == {"20", "21"}
    assert "node 20 rx" in names and "node 21 rx" in names
    message = non_finite_message(model, err.what, err.dofs, f"at load factor {err.load:.6g}",
                                 err.state, err.conditions)
    assert message.startswith("the residual is not finite at load factor 0.6, at node 20 ")
    assert message.endswith('; not finite in the term "blows_up"')


def test_a_static_run_that_meets_a_nan_keeps_what_was_solved(tmp_path):
    """The analysis: one line, the load factor 0.6 where it stopped, the state of 0.5 (finite)
    in summary.json and state.npz."""
    with pytest.raises(sb.AnalysisFailed) as failed:
        sb.run(scene(tmp_path), out=tmp_path / "out")
    message = str(failed.value)
    assert message.startswith("the residual is not finite at load factor 0.6, at ")
    assert "\n" not in message
    summary = failed.value.result.summary
    assert summary["converged"] is False and summary["load_factor"] == pytest.approx(0.5)
    assert summary["error"] == message
    assert np.all(np.isfinite(np.load(tmp_path / "out" / "state.npz")["q"]))
