"""User physics for moving belts (issue 23): the material rates in w, user loads, automatic
derivatives in the solvers, clean failures of a user's code.

- ``w.velocity`` and ``w.acceleration`` against the transport terms' matrices (eq 30):
  c int velocity . S_i = c (M q_t + v0 G q), c int acceleration . S_i = c (M q_tt + 2 v0 G q_t
  + v0^2 T q + dv0 G q) with rhoA = 1; the automatic d/dq_tt is c M
- a drag c |v| v on the stationary paper drive: the driver's torque rises by its power
  c int |v|^3 dx over omega (a power balance of the steady state), and Newton converges
- ``load = true``: a dead load as a term gives gravity's cantilever; a follower pressure
  converges where it did not
- failures through the command line: one line naming the term, time, analysis and message,
  exit 1, summary.json, history.csv of accepted steps, plot and render on the folder; a bad
  parameter name lists the parameters; --resume of a scene with a term
"""
import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from skfem import LinearForm
from skfem.helpers import dot

import skfem_belt as sb
from skfem_belt import forms
from skfem_belt.terms import Accumulator
from skfem_belt.terms.form_term import FormTerm

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data" / "user_physics"
DRIVE = ROOT / "examples" / "paper_belt_drive_ale.toml"
FOUNDATION = ROOT / "examples" / "user_term_foundation" / "foundation.toml"
COMMAND = [str(Path(sys.executable).parent / "skfem-belt")]


def cli(*args, timeout=300):
    return subprocess.run(COMMAND + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


def errors(done):
    """The lines of stderr that are not warnings; no traceback."""
    assert "Traceback" not in done.stderr, done.stderr
    return [line for line in done.stderr.splitlines() if not line.startswith("warning:")]


def history(out):
    with open(out / "history.csv", newline="") as f:
        return list(csv.DictReader(f))


# ---- the material rates -----------------------------------------------------------------------

@LinearForm
def viscous(v, w):
    return w["c"] * dot(w.velocity, v)


@LinearForm
def inert(v, w):
    return w["c"] * dot(w.acceleration, v)


def _moving_string(*terms):
    data = tomllib.loads(FOUNDATION.read_text())
    data.pop("term")
    data["transport"] = {"v0": 3.0}
    data["analysis"] = {"kind": "dynamic", "t_end": 0.1, "dt": 0.01}
    return sb.build_model(sb.Scene.from_dict(data, FOUNDATION), terms=terms)


@pytest.mark.parametrize("form", [viscous, inert], ids=["velocity", "acceleration"])
def test_material_rates_are_the_transport_terms(form):
    c, v0, dv0 = 2.5, 3.0, 7.0
    term = FormTerm(form, name="rate", c=c)
    model = _moving_string(term)
    rng = np.random.default_rng(2)
    q, v, a = (model.expand(model.initial()) + 1e-2 * rng.standard_normal(model.n_full),
               rng.standard_normal(model.n_full), rng.standard_normal(model.n_full))
    state = model.state(q[model.free], v[model.free], a[model.free], 0.05)
    state.v0, state.dv0 = v0, dv0
    acc = Accumulator(model.n_full, model.pattern.nnz, True, separate=True)
    term.add(model, state, acc)
    M, G, T = (model.belt_matrix(f, rhoA=1.0) for f in (forms.mass, forms.gyroscopic,
                                                       forms.transport_stiffness))
    q, v, a = state.q, state.v, state.a
    if form is viscous:
        expected = c * (M @ v + v0 * G @ q)
        matrices = {"K": c * v0 * G, "C": c * M, "M": 0 * M}
    else:
        expected = c * (M @ a + 2 * v0 * G @ v + v0**2 * T @ q + dv0 * G @ q)
        matrices = {"K": c * (v0**2 * T + dv0 * G), "C": 2 * c * v0 * G, "M": c * M}
    scale = np.abs(expected).max()
    assert np.abs(acc.residual - expected).max() <= 1e-12 * scale
    largest = max(abs(matrix).max() for matrix in matrices.values())
    for kind, matrix in matrices.items():
        got = model.pattern.matrix(acc.data[kind][:-1]).toarray()
        wanted = matrix.toarray()[np.ix_(model.free, model.free)]
        assert np.abs(got - wanted).max() <= 1e-12 * largest, kind


def _stationary_drive(tmp_path, name, **term):
    data = tomllib.loads(DRIVE.read_text())
    data["analysis"] = {"kind": "stationary"}
    if term:
        data["term"] = [{"name": "drag", "force": str(DATA / "drag.py") + ":drag",
                         "parameters": term}]
    return sb.run(sb.Scene.from_dict(data, DRIVE), out=tmp_path / name)


def test_drag_on_the_stationary_drive_costs_its_power_in_driver_torque(tmp_path):
    """In a steady state the driver supplies what the drag dissipates, c int |v|^3 dx with v
    = v0 r' (the belt stands still at the mesh points): Delta T omega = c int |v|^3 dx."""
    c = 1.0                                                      # N s^2/m^3
    plain = _stationary_drive(tmp_path, "plain")
    dragged = _stationary_drive(tmp_path, "drag", c=c)
    assert plain.summary["converged"] and dragged.summary["converged"]
    model, v0 = dragged.model, dragged.summary["v0"]
    slope = model.mesh.basis.interpolate(dragged.q[:model.n_belt]).grad[:, 0]
    speed = v0 * np.sqrt(np.sum(slope**2, axis=0))
    power = c * float(np.sum(speed**3 * model.mesh.basis.dx))
    driver = [p["driver"] for p in (plain.summary["pulleys"], dragged.summary["pulleys"])]
    rise = abs(driver[1]["torque"]) - abs(driver[0]["torque"])
    assert rise == pytest.approx(power / driver[1]["omega"], rel=0.05)
    # the automatic tangent holds v0 r': Newton needs hardly more iterations than without
    assert dragged.summary["newton_iterations"] <= 1.2 * plain.summary["newton_iterations"]


# ---- loads ----------------------------------------------------------------------------------

def _cantilever(elements, *, gravity=None, term=None):
    data = tomllib.loads((ROOT / "examples" / "cantilever_tip_load.toml").read_text())
    data.pop("load")
    data["mesh"] = {"elements": elements}
    if gravity is not None:
        data["gravity"] = {"g": [0.0, -gravity]}
    if term is not None:
        data["term"] = [term]
    return data


def test_a_dead_load_term_is_gravity(tmp_path):
    """2 N/m as gravity (rhoA = 1 kg/m) and as a term with load = true: the same load path,
    the same tip (the Newton tolerance 1e-12 of the belt length)."""
    tips = []
    for name, data in (("gravity", _cantilever(4, gravity=2.0)),
                       ("term", _cantilever(4, term={"name": "dead", "load": True,
                                                     "force": str(DATA / "loads.py") + ":dead",
                                                     "parameters": {"q": 2.0}}))):
        data["analysis"]["tolerance"] = 1e-12
        result = sb.run(sb.Scene.from_dict(data), out=tmp_path / name)
        assert result.summary["converged"]
        tips.append(np.array([result.nodes["rx"][-1], result.nodes["ry"][-1]]))
    assert tips[0][1] < -0.1                                     # a large deflection
    assert np.abs(tips[1] - tips[0]).max() <= 1e-8


@pytest.mark.parametrize("elements", [2, 4])
def test_a_follower_pressure_term_converges(tmp_path, elements):
    """p = 2 N/m normal to the bent belt, stepped with the load factor: the tip bends further
    than under the dead load of the same size (the pressure turns with the belt)."""
    data = _cantilever(elements, term={"name": "pressure", "load": True,
                                       "force": str(DATA / "loads.py") + ":follower",
                                       "parameters": {"p": 2.0}})
    result = sb.run(sb.Scene.from_dict(data), out=tmp_path / "pressure")
    assert result.summary["converged"]
    dead = sb.run(sb.Scene.from_dict(_cantilever(elements, gravity=2.0)), out=tmp_path / "g")
    assert result.nodes["ry"][-1] < dead.nodes["ry"][-1] < 0.0


# ---- failures of a user's code, through the command line --------------------------------------

def _failing_scene(tmp_path, form, analysis, **parameters):
    data = FOUNDATION.read_text().replace('force = "winkler.py:force"',
                                          f'force = "{DATA / "failing.py"}:{form}"')
    data = data.replace('tangent = "winkler.py:tangent"\n', "").replace(
        'energy = "winkler.py:energy"\n', "").replace(
        "parameters = { k = 2.5e4 }", "parameters = { " + ", ".join(
            f"{k} = {v}" for k, v in parameters.items()) + " }")
    data = data[:data.index("[analysis]")] + analysis + f'\n[output]\ndir = "{tmp_path}/out"\n'
    path = tmp_path / "scene.toml"
    path.write_text(data)
    return path


DYNAMIC = '[analysis]\nkind = "dynamic"\nt_end = 0.02\ndt = 0.002\ninitial = "static"\n'


def test_an_exception_in_a_dynamic_run_stops_it_cleanly(tmp_path):
    scene = _failing_scene(tmp_path, "late_error", DYNAMIC, k=2.5e4, t_fail=0.0075)
    out = tmp_path / "out"
    done = cli("run", scene, "--out", out, "--quiet")
    assert done.returncode == 1
    line, = errors(done)
    assert 'term[0] (foundation): force' in line and "failing.py:late_error" in line
    assert "raised ValueError: the spring broke (at t = 0.008 s, dynamic analysis)" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False and "the spring broke" in summary["error"]
    t = [float(row["t"]) for row in history(out)]
    assert t == pytest.approx([0.0, 0.002, 0.004, 0.006])       # accepted steps, once each
    assert summary["t"] == pytest.approx(0.006)
    assert cli("plot", out).returncode == 0
    assert cli("render", out).returncode == 0


def test_an_exception_in_a_static_solve_stops_it_cleanly(tmp_path):
    scene = _failing_scene(tmp_path, "late_error", '[analysis]\nkind = "modes"\n', k=2.5e4,
                           t_fail=-1.0)
    done = cli("check", scene)
    assert done.returncode == 2                      # the reference evaluation meets it
    line, = errors(done)
    assert "raised ValueError: the spring broke" in line
    scene = _failing_scene(tmp_path, "deflection_error", '[analysis]\nkind = "static"\n',
                           k=2.5e4, d_fail=1e-4)
    out = tmp_path / "out"
    done = cli("run", scene, "--out", out, "--quiet")
    assert done.returncode == 1
    line, = errors(done)
    assert "raised RuntimeError: deflected too far (in a steady state, static analysis)" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False and "deflected too far" in summary["error"]
    assert cli("plot", out).returncode == 0


def test_a_bad_parameter_name_lists_the_parameters_given(tmp_path):
    scene = _failing_scene(tmp_path, "late_error", DYNAMIC, k=2.5e4, t_fails=0.0075)
    done = cli("check", scene)
    assert done.returncode == 2
    line, = errors(done)
    assert "KeyError: 't_fail': the parameters given are k, t_fails" in line


def test_resume_of_a_scene_with_a_term(tmp_path):
    """Ctrl-C and --resume: the history goes on where it stopped, with the term's column."""
    scene = _failing_scene(tmp_path, "late_error", DYNAMIC.replace("0.02", "2.0").replace(
        "0.002", "0.001"), k=2.5e4, t_fail=10.0)
    out = tmp_path / "out"
    process = subprocess.Popen(COMMAND + ["run", str(scene), "--out", str(out), "--quiet"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not ((out / "history.csv").exists()
               and len((out / "history.csv").read_text().splitlines()) > 5):
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    done = cli("run", scene, "--out", out, "--resume", "--quiet")
    assert done.returncode == 0, done.stderr
    rows = history(out)
    t = np.array([float(row["t"]) for row in rows])
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(2.0)
    assert "foundation.power" in rows[-1]


def test_check_says_which_derivatives_are_automatic(tmp_path):
    scene = _failing_scene(tmp_path, "late_error", DYNAMIC, k=2.5e4, t_fail=10.0)
    done = cli("check", scene)
    assert done.returncode == 0, done.stderr
    assert "tangent automatic (complex steps of the force: exact)" in done.stdout
    assert done.stderr == ""                                    # no Python warning
