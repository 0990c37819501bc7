"""A dynamic run that meets NaN or Inf stops at once and says where (issue 9).

A user's term (``[[term]]``, tests/test_form_term.py) whose force turns NaN on one element
from a given time on: the run exits 1 with one line naming the time, the step, the belt DOFs
(node and component) and the term; summary.json keeps the last finite state.  The integrator
itself (``solvers.dynamics``) stops with a ``NonFiniteState`` naming the unknowns, where a
failed Newton solve would only have shortened the step down to dt_min.  A saved state with
NaN in it is refused before the run starts.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import skfem_belt as sb
from skfem_belt.solvers.dynamics import NonFiniteState, StepControl, integrate
from skfem_belt.solvers.schemes import Scheme

from helpers import scene_with_term

ROOT = Path(__file__).resolve().parents[1]
SPAN = ROOT / "benchmarks" / "hard" / "moving_span.toml"      # 40 elements of 0.025 m
COMMAND = [str(Path(sys.executable).parent / "skfem-belt")]

TERM = '''
import numpy as np
from skfem import BilinearForm, LinearForm


@LinearForm
def force(v, w):
    """NaN on the element whose midpoint is at x = x_bad, from t = t_bad on."""
    bad = (w.t > w["t_bad"]) & (np.abs(w.x[0] - w["x_bad"]) < 0.01)
    return np.where(bad, np.nan, 0.0) * v[1]


@BilinearForm
def tangent(u, v, w):
    return 0.0 * u[1] * v[1]
'''


def scene(tmp_path, t_bad, x_bad=0.5125):
    """The moving span with the term blows_up (run it with ``SETTINGS``: v0 = 1 m/s, 0.05 s
    in steps of 5 ms)."""
    return scene_with_term(tmp_path, SPAN, TERM, t_bad=t_bad, x_bad=x_bad)


SETTINGS = {"transport.v0": 1.0, "analysis.kind": "dynamic", "analysis.t_end": 0.05,
            "analysis.dt": 0.005, "analysis.scheme": "newmark"}


def test_nan_in_a_term_stops_the_run_at_once_naming_time_step_and_dofs(tmp_path):
    """The NaN appears at t > 0.02 s: the step from 0.02 to 0.025 s (step 5) meets it at its
    start.  Element 20 (x = 0.5-0.525 m) has nodes 20 and 21, all their components."""
    sets = [arg for key, value in SETTINGS.items()
            for arg in ("--set", f"{key}={json.dumps(value)}")]
    done = subprocess.run(COMMAND + ["run", str(scene(tmp_path, 0.02)), "--out",
                                     str(tmp_path / "out"), "--quiet", *sets],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr
    errors = [line for line in done.stderr.splitlines() if not line.startswith("warning:")]
    assert "Traceback" not in done.stderr and len(errors) == 1, done.stderr
    line = errors[0]
    assert "the residual is not finite at t = 0.025 s (step 5)" in line
    assert "node 20 ry" in line and "node 21 ry" in line and "node 19" not in line
    assert 'not finite in the term "blows_up"' in line
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["converged"] is False and summary["t"] == pytest.approx(0.02)
    assert summary["stats"]["steps"] == 4 and summary["stats"]["rejected_steps"] == 0
    assert np.all(np.isfinite(np.load(tmp_path / "out" / "state.npz")["q"]))


def test_nan_from_the_start_stops_at_step_0(tmp_path):
    """NaN from the first instant on (t > 0): the start's acceleration, solved from the
    equations of motion just after t = 0, meets it."""
    data = sb.load_scene(scene(tmp_path, 0.0), overrides=list(SETTINGS.items()))
    with pytest.raises(sb.AnalysisFailed) as failed:
        sb.run(data, out=tmp_path / "out")
    message = str(failed.value)
    assert message.startswith("the residual is not finite at t = 0 s (step 0), at node 20 ")
    assert "\n" not in message and failed.value.result.summary["t"] == 0.0


class Oscillators:
    """q'' + q = 0 for three unknowns; the residual of the second is NaN after ``t_bad``."""

    dof_scale, force_scale = 1.0, 0.0

    def __init__(self, t_bad=np.inf):
        self.t_bad = t_bad

    def evaluate(self, q, v, a, t, coefficients=(1.0, 0.0, 0.0), jacobian=True):
        R = a + q
        if t > self.t_bad:
            R[1] = np.nan
        return R, sp.identity(q.size, format="csr") * (coefficients[0] + coefficients[2])


def test_integrator_names_the_unknowns_of_a_nan_state():
    """A NaN in the velocity handed to the integrator: a ``NonFiniteState`` at step 0 naming
    that unknown, before any step is tried."""
    v0 = np.array([0.0, np.nan, 0.0])
    with pytest.raises(NonFiniteState) as stopped:
        integrate(Oscillators(), np.zeros(3), v0, 0.0, 1.0, Scheme.trapezoidal(),
                  StepControl(0.1))
    err = stopped.value
    assert (err.what, list(err.dofs), err.step) == ("velocity", [1], 0)
    assert str(err) == "the velocity is not finite at t = 0 s (step 0), at unknown 1"


def test_integrator_stops_at_the_first_step_that_meets_a_nan():
    """NaN in the residual from t = 0.25 s on: the step from 0.2 to 0.3 s (step 3) meets it
    at once; nothing is rejected or shortened, and ``last`` is the state at 0.2 s."""
    with pytest.raises(NonFiniteState) as stopped:
        integrate(Oscillators(t_bad=0.25), np.ones(3), np.zeros(3), 0.0, 1.0,
                  Scheme.trapezoidal(), StepControl(0.1))
    err = stopped.value
    assert (err.what, list(err.dofs), err.step) == ("residual", [1], 3)
    assert err.t == pytest.approx(0.3)
    assert err.last.t == pytest.approx(0.2) and err.last.stats.rejected_steps == 0


def test_a_saved_state_with_nan_is_refused_naming_the_dof(tmp_path):
    """[analysis] initial = "file" with a NaN in node 5's ry: a one-line scene error."""
    from skfem_belt.analyses.common import save_state
    scene = sb.load_scene(SPAN, overrides=list(SETTINGS.items()))
    model = sb.build_model(scene)
    q = model.prescribed()
    q[model.mesh.dof("ry", 5)] = np.nan
    save_state(tmp_path / "nan.npz", q)
    started = sb.load_scene(SPAN, overrides=list(SETTINGS.items()) + [
        ("analysis.initial", "file"), ("analysis.initial_state", str(tmp_path / "nan.npz"))])
    with pytest.raises(sb.SceneError, match=r"initial_state = .*: NaN or Inf at node 5 ry$"):
        sb.run(started, out=tmp_path / "out")


def test_a_nan_in_a_pulley_dof_is_named_by_the_pulley(tmp_path):
    """The paper's drive, a saved state whose free pulley (driven) has a NaN angle: the
    refusal names "pulley driven angle", not the term's DOF number."""
    from skfem_belt.analyses.common import save_state
    from skfem_belt.pulleys import Pulleys
    paper = ROOT / "examples" / "paper_belt_drive_ale.toml"
    model = sb.build_model(sb.load_scene(paper))
    pulleys = model.term_of(Pulleys)
    assert pulleys.dof_names() == ["pulley driven angle"]
    q = model.prescribed()
    q[pulleys.dofs()[0]] = np.nan
    save_state(tmp_path / "nan.npz", q)
    started = sb.load_scene(paper, overrides=[
        ("analysis.initial", "file"), ("analysis.initial_state", str(tmp_path / "nan.npz"))])
    with pytest.raises(sb.SceneError, match=r": NaN or Inf at pulley driven angle$"):
        sb.run(started, out=tmp_path / "out")
