"""A user's own weak form as a model term (``skfem_belt.terms.form_term``, ``batched``).

- batched evaluation of scikit-fem forms == scikit-fem's own assembly, to round-off, for the
  package's forms and user forms (an asymmetric tangent catches a row/column layout error);
  a form that does not broadcast falls back to scikit-fem's loop and says so
- tangents: a user's tangent and damping and the finite-difference ones against central
  differences of the term's residual
- the example examples/user_term_foundation against its closed forms (static sag, first
  frequency, stationary sag of the moving string) through the Python API and the command line
- bad input: one line naming the [[term]] (or the FormTerm) and the problem
"""
import csv
import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from skfem import BilinearForm, Functional, LinearForm
from skfem.helpers import dot

import skfem_belt as sb
from skfem_belt import forms
from skfem_belt.mesh import BeltMesh
from skfem_belt.schema import SceneError
from skfem_belt.terms import Accumulator
from skfem_belt.terms.batched import BasisBatch, ElementForm, NotBatchable
from skfem_belt.terms.form_term import FormTerm, TangentMismatch, TermError

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "user_term_foundation"
SCENE = EXAMPLE / "foundation.toml"

# the example's data (see its header): 1 m span, pre-stretch 1e-2, EA = 1e5 N, k = 2.5e4 N/m^2
L, EA, EI, RHOA, G, K, EPS = 1.0, 1.0e5, 1.0e-4, 1.0, 9.81, 2.5e4, 1.0e-2
T = EA * EPS / (1 + EPS)                     # tension per reference length [N]


def exact_sag(tension=T):
    lam = math.sqrt(K / tension)
    return -(RHOA * G / K) * (1.0 - 1.0 / math.cosh(lam * L / 2))


OMEGA_1 = math.sqrt((T * math.pi**2 / L**2 + K + EI * math.pi**4 / L**4) / RHOA)


# ---- forms used by the tests -------------------------------------------------------------------

@LinearForm
def shear_follower(v, w):
    """A nonlinear force with an asymmetric tangent: c r'_y r_y pushes along x."""
    return w["c"] * w.r.grad[1, 0] * w.r[1] * v[0]


@BilinearForm
def shear_follower_tangent(u, v, w):
    return w["c"] * (u.grad[1, 0] * w.r[1] + w.r.grad[1, 0] * u[1]) * v[0]


@LinearForm
def soft_dashpot(v, w):
    """A viscous force whose coefficient grows with the deflection: c (1 + d_y^2) rdot . v."""
    d = w.r - w.r0
    return w["c"] * (1.0 + d[1] ** 2) * dot(w.rdot, v)


@BilinearForm
def soft_dashpot_stiffness(u, v, w):
    d = w.r - w.r0
    return w["c"] * 2.0 * d[1] * u[1] * dot(w.rdot, v)


@BilinearForm
def soft_dashpot_damping(u, v, w):
    d = w.r - w.r0
    return w["c"] * (1.0 + d[1] ** 2) * dot(u, v)


@LinearForm
def cubic_foundation(v, w):
    d = w.r - w.r0
    return (w["k"] + w["k3"] * dot(d, d)) * dot(d, v)


@BilinearForm
def cubic_foundation_tangent(u, v, w):
    d = w.r - w.r0
    return (w["k"] + w["k3"] * dot(d, d)) * dot(u, v) + 2.0 * w["k3"] * dot(d, u) * dot(d, v)


@LinearForm
def elementwise_mean(v, w):
    """Broadcasts when batched but means something else: a mean over axis 0 (the elements
    when called by scikit-fem, the batch axis when batched)."""
    return np.mean(w.r[1], axis=0) * v[1] + w["k"] * v[0]


@LinearForm
def reshaping(v, w):
    return (w.r[1] - w.r0[1]).reshape(v.shape[1:]) * v[1]


def a_state(mesh, scale=1e-2, seed=0):
    """A straight reference along x and a smooth perturbation of it (full DOF vectors)."""
    q0 = np.zeros(mesh.n_dofs)
    q0[mesh.nodal_dofs[0]] = mesh.x
    q0[mesh.nodal_dofs[2]] = 1.0
    rng = np.random.default_rng(seed)
    return q0, q0 + scale * rng.standard_normal(q0.size), rng.standard_normal(q0.size)


# ---- batched evaluation --------------------------------------------------------------------------

@pytest.mark.parametrize("form, w", [
    (forms.elastic_force, {"EA": 1e4, "EI": 2.0, "K0": 0.5}),
    (forms.elastic_tangent, {"EA": 1e4, "EI": 2.0, "K0": 0.5}),
    (forms.gravity, {"rhoA": 2.0, "gx": 0.3, "gy": -9.81}),
    (forms.mass, {"rhoA": 2.0}),
    (forms.gyroscopic, {"rhoA": 2.0}),
    (forms.damping_force, {"d_EA": 3.0, "d_EI": 0.2, "v0": 4.0}),
    (forms.damping_stiffness, {"d_EA": 3.0, "d_EI": 0.2, "v0": 4.0}),
    (shear_follower, {"c": 7.0}),
    (shear_follower_tangent, {"c": 7.0}),
])
def test_batched_forms_equal_scikit_fem_assembly(form, w):
    """Element arrays and the assembled global vector/matrix (rows from the test function:
    the asymmetric gyroscopic and follower matrices catch a transposed layout)."""
    mesh = BeltMesh.uniform(1.3, 12)
    basis = mesh.basis
    _, q, v = a_state(mesh)
    batch = BasisBatch(basis)
    r = batch.interpolate(q[mesh.element_dofs.T])
    for a, b in zip(r.astuple, basis.interpolate(q).astuple):
        assert (a is None) == (b is None)
        assert a is None or np.abs(a - b).max() <= 1e-14 * np.abs(b).max()
    w = dict(w, r=r, rdot=batch.interpolate(v[mesh.element_dofs.T]))
    element = ElementForm(form, batch)
    got, expected = element(w), element.looped(w)
    assert got.shape == expected.shape
    assert np.abs(got - expected).max() <= 1e-13 * np.abs(expected).max()
    dofs = mesh.element_dofs.T
    full = form.assemble(basis, **w)
    if isinstance(form, LinearForm):
        gathered = np.bincount(dofs.ravel(), weights=got.ravel(), minlength=basis.N)
        assert np.abs(gathered - full).max() <= 1e-13 * np.abs(full).max()
    else:
        dense = np.zeros((basis.N, basis.N))
        np.add.at(dense, (dofs[:, :, None], dofs[:, None, :]), got)
        assert np.abs(dense - full.toarray()).max() <= 1e-13 * np.abs(full.toarray()).max()
    assert element.verify(w) and element.batched


@pytest.mark.parametrize("form", [elementwise_mean, reshaping])
def test_a_form_that_does_not_batch_falls_back_to_scikit_fem(form):
    mesh = BeltMesh.uniform(1.0, 6)
    q0, q, _ = a_state(mesh)
    batch = BasisBatch(mesh.basis)
    w = dict(r=batch.interpolate(q[mesh.element_dofs.T]),
             r0=batch.interpolate(q0[mesh.element_dofs.T]), k=2.0)
    element = ElementForm(form, batch)
    with pytest.warns(NotBatchable, match="not batched"):
        assert not element.verify(w)
    assert np.array_equal(element(w), form.elemental(mesh.basis, **w).tolocal())


def test_a_term_with_a_form_that_does_not_batch_says_so():
    with pytest.warns(NotBatchable):
        model = _model(FormTerm(elementwise_mean, name="odd", k=1.0))
    assert "scikit-fem loop for force" in _term(model).describe()


# ---- tangents against central differences -------------------------------------------------------

def _scene(**analysis):
    data = tomllib.loads(SCENE.read_text())
    data.pop("term")
    data["analysis"] = {"kind": "static", **analysis}
    return data


def _model(*terms, **analysis):
    return sb.build_model(sb.Scene.from_dict(_scene(**analysis)), terms=terms)


def _term(model):
    return model.terms_of(FormTerm)[0]


def _term_only(model, term, q, v, jacobian=True):
    """The term's residual and separate K, C on the free DOFs at free vectors q, v."""
    state = model.state(q, v, None, 0.3)
    acc = Accumulator(model.n_full, model.pattern.nnz, jacobian, separate=True)
    term.add(model, state, acc)
    mats = {k: model.pattern.matrix(acc.data[k][:-1]).toarray() for k in "KC"} if jacobian \
        else None
    return acc.residual[model.free], mats


def _differences(model, term, q, v, wrt):
    h = 1e-7
    columns = []
    for e in np.eye(q.size):
        if wrt == "q":
            plus, minus = _term_only(model, term, q + h * e, v, False)[0], \
                _term_only(model, term, q - h * e, v, False)[0]
        else:
            plus, minus = _term_only(model, term, q, v + h * e, False)[0], \
                _term_only(model, term, q, v - h * e, False)[0]
        columns.append((plus - minus) / (2 * h))
    return np.array(columns).T


def _check_tangents(term, rtol):
    model = _model(term)
    rng = np.random.default_rng(3)
    q = model.initial() + 0.02 * rng.standard_normal(model.n)
    v = rng.standard_normal(model.n)
    _, mats = _term_only(model, term, q, v)
    for kind, wrt in (("K", "q"), ("C", "v")):
        expected = _differences(model, term, q, v, wrt)
        scale = max(np.abs(expected).max(), 1e-300)
        assert np.abs(mats[kind] - expected).max() <= rtol * scale, kind
    return model, mats


def test_user_tangent_of_an_asymmetric_force():
    term = FormTerm(shear_follower, shear_follower_tangent, name="follower", c=5e3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", TangentMismatch)
        _, mats = _check_tangents(term, 1e-7)
    assert np.abs(mats["K"] - mats["K"].T).max() > 0.1 * np.abs(mats["K"]).max()
    assert not mats["C"].any()


@pytest.mark.parametrize("tangent, damping, role", [
    (BilinearForm(lambda u, v, w: shear_follower_tangent.form(v, u, w)), None, "tangent"),
    (soft_dashpot_stiffness, soft_dashpot_stiffness, "damping")])
def test_a_tangent_that_is_not_the_derivative_is_reported(tangent, damping, role):
    """Rows and columns swapped (the layout trap), or the wrong form as damping."""
    force = shear_follower if damping is None else soft_dashpot
    with pytest.warns(TangentMismatch, match=f'term "mine": {role} .* differs from the '
                                             "derivative of the force"):
        _model(FormTerm(force, tangent, damping, name="mine", c=5.0))


def test_user_tangent_and_damping_of_a_velocity_dependent_force():
    term = FormTerm(soft_dashpot, soft_dashpot_stiffness, soft_dashpot_damping, name="dashpot",
                    c=40.0)
    _check_tangents(term, 1e-7)


def test_automatic_tangent_and_damping():
    """Complex steps of the force: the hand-written derivatives to round-off, central
    differences of the residual to their own error; check says so."""
    term = FormTerm(soft_dashpot, name="dashpot", c=40.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                # no Python warning about it
        _model(term)
    assert "tangent automatic (complex steps of the force: exact)" in term.describe()
    assert "damping automatic (complex steps" in term.describe()
    _check_tangents(FormTerm(soft_dashpot, name="dashpot", c=40.0), 1e-7)
    _check_tangents(FormTerm(cubic_foundation, name="cubic", k=1e3, k3=1e8), 1e-7)
    _check_tangents(FormTerm(shear_follower, name="follower", c=5e3), 1e-7)
    rng = np.random.default_rng(8)
    for automatic, given in ((FormTerm(cubic_foundation, name="cubic", k=1e3, k3=1e8),
                              FormTerm(cubic_foundation, cubic_foundation_tangent, name="cubic",
                                       k=1e3, k3=1e8)),
                             (FormTerm(soft_dashpot, name="dashpot", c=40.0),
                              FormTerm(soft_dashpot, soft_dashpot_stiffness,
                                       soft_dashpot_damping, name="dashpot", c=40.0))):
        model = _model(automatic, given)
        q = model.initial() + 0.02 * rng.standard_normal(model.n)
        v = rng.standard_normal(model.n)
        exact, hand = (_term_only(model, term, q, v)[1] for term in (automatic, given))
        for kind in "KC":
            scale = np.abs(hand[kind]).max()
            assert np.abs(exact[kind] - hand[kind]).max() <= 1e-12 * scale, kind


def test_a_force_that_is_not_complex_analytic_gets_central_differences():
    @LinearForm
    def abs_spring(v, w):
        return w["k"] * np.abs(w.r[1] - w.r0[1]) * v[1]

    term = FormTerm(abs_spring, name="abs", k=10.0)
    _check_tangents(term, 1e-6)
    assert "central differences of the force: approximate (the force is not " \
           "complex-analytic" in term.describe()


def test_power_and_energy_of_a_term():
    """<name>.power = -f_term . q_t; the energy functional becomes <name> in energies()."""
    @Functional
    def spring_energy(w):
        return 0.5 * w["k"] * dot(w.r - w.r0, w.r - w.r0)

    @BilinearForm
    def spring_tangent(u, v, w):
        return w["k"] * dot(u, v)

    @LinearForm
    def spring(v, w):
        return w["k"] * dot(w.r - w.r0, v)

    term = FormTerm(spring, spring_tangent, name="spring", energy=spring_energy, k=3.0)
    model = _model(term)
    rng = np.random.default_rng(5)
    q = model.expand(model.initial() + 1e-3 * rng.standard_normal(model.n))
    v = model.expand_rate(rng.standard_normal(model.n))
    f, _ = _term_only(model, term, q[model.free], v[model.free], False)
    power = term.applied(model, q, v, 0.0)["spring.power"]
    assert np.isclose(power, -f @ v[model.free], rtol=1e-12)
    d = q[:model.n_belt] - model.reference
    mass = model.belt_matrix(forms.mass, rhoA=1.0)[:model.n_belt, :model.n_belt]
    assert np.isclose(term.energies(model, q, v, 0.0)["spring"], 1.5 * d @ (mass @ d),
                      rtol=1e-12)


# ---- the example's closed forms ---------------------------------------------------------------

def _mid(result):
    x = np.asarray(result.nodes["x"])
    return int(np.argmin(np.abs(x - L / 2)))


def test_example_sag_through_the_python_api(tmp_path):
    result = sb.run(sb.load_scene(SCENE), out=tmp_path / "sag")
    assert result.summary["converged"]
    sag = result.nodes["ry"][_mid(result)]
    assert abs(sag / exact_sag() - 1) < 3e-5
    assert "foundation: user forms (force winkler.py:force; tangent winkler.py:tangent; " \
           "energy winkler.py:energy; batched; k = 25000)" in "\n".join(result.model.describe())


def test_example_first_frequency(tmp_path):
    data = tomllib.loads(SCENE.read_text())
    data["analysis"] = {"kind": "modes", "modes": 2, "tolerance": 1e-12}
    result = sb.run(sb.Scene.from_dict(data, SCENE), out=tmp_path / "modes")
    with open(tmp_path / "modes" / "modes.csv", newline="") as f:
        omega = [float(row["omega"]) for row in csv.DictReader(f)]
    assert result.summary["converged"]
    assert abs(omega[0] / OMEGA_1 - 1) < 1e-4        # measured 1.4e-5: the sag's own stretch
    assert abs(omega[1] / math.sqrt(4 * T * math.pi**2 + K) - 1) < 1e-4


def test_example_stationary_sag_of_the_moving_string(tmp_path):
    """At v0 the transverse stiffness is the effective tension T - rhoA v0^2 (see
    examples/moving_string_sag.toml); the foundation term is the same in the steady solve."""
    v0 = 20.0
    data = tomllib.loads(SCENE.read_text())
    data["transport"] = {"v0": v0}
    data["analysis"] = {"kind": "stationary", "tolerance": 1e-12}
    result = sb.run(sb.Scene.from_dict(data, SCENE), out=tmp_path / "stationary")
    sag = result.nodes["ry"][_mid(result)]
    assert abs(sag / exact_sag(T - RHOA * v0**2) - 1) < 1e-4


def test_example_through_the_command_line(tmp_path):
    """``skfem-belt run`` of the scene; then a dynamic run started in the static state keeps
    it (power 0) and writes the term's columns to history.csv."""
    exe = shutil.which("skfem-belt") or str(Path(sys.executable).with_name("skfem-belt"))
    out = tmp_path / "cli"
    done = subprocess.run([exe, "run", str(SCENE), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(out / "nodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    mid = min(rows, key=lambda row: abs(float(row["x"]) - L / 2))
    assert abs(float(mid["ry"]) / exact_sag() - 1) < 3e-5

    data = tomllib.loads(SCENE.read_text())
    data["analysis"] = {"kind": "dynamic", "t_end": 2e-3, "dt": 1e-3, "initial": "static",
                        "tolerance": 1e-12}
    result = sb.run(sb.Scene.from_dict(data, SCENE), out=tmp_path / "dynamic")
    with open(tmp_path / "dynamic" / "history.csv", newline="") as f:
        history = list(csv.DictReader(f))
    assert {"foundation_energy", "foundation.power"} <= set(history[0])
    d = np.asarray(result.nodes["ry"])
    x = np.asarray(result.nodes["x"])
    assert float(history[-1]["foundation_energy"]) > 0.0
    assert abs(float(history[-1]["foundation.power"])) < 1e-6
    assert np.abs(d).max() < 2 * abs(exact_sag()) and x.size == 41


# ---- bad input ---------------------------------------------------------------------------------

BAD_FORMS = '''
import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import dot

@LinearForm
def force(v, w):
    return w["k"] * dot(w.r - w.r0, v)

@BilinearForm
def tangent(u, v, w):
    return w["k"] * dot(u, v)

def plain(v, w):
    return dot(w.r, v)

@LinearForm
def raises(v, w):
    return w["kk"] * v[0]

@LinearForm
def vector(v, w):
    return w["k"] * (w.r - w.r0) * v[0]

@LinearForm
def not_finite(v, w):
    return w["k"] * v[0] / (w.r[1] - w.r0[1])
'''


def _bad_scene(tmp_path, **term):
    (tmp_path / "bad.py").write_text(BAD_FORMS)
    (tmp_path / "broken.py").write_text("import numpy as np\n1 / 0\n")
    data = _scene()
    data["term"] = [dict({"name": "foundation", "force": "bad.py:force",
                          "parameters": {"k": 1.0}}, **term)]
    return data, tmp_path / "scene.toml"


@pytest.mark.parametrize("term, message", [
    ({"force": "missing.py:force"}, 'force = "missing.py:force": no file missing.py'),
    ({"force": "bad.py:forse"}, "bad.py has no 'forse' (its forms: force, not_finite, raises, "
                                "tangent, vector)"),
    ({"force": "bad.py"}, 'give "file.py:name" or "package.module:name"'),
    ({"force": "bad.py:plain"}, "is a plain function, not a scikit-fem LinearForm"),
    ({"tangent": "bad.py:force"}, "tangent = \"bad.py:force\" is a LinearForm, not a "
                                  "scikit-fem BilinearForm"),
    ({"force": "broken.py:force"}, "broken.py raised ZeroDivisionError: division by zero"),
    ({"force": "no_such_package.forms:force"}, "cannot import no_such_package.forms"),
    ({"force": "bad.py:raises"}, "force bad.py:raises raised KeyError: 'kk'"),
    ({"force": "bad.py:vector"}, "force bad.py:vector returns shape (2, 40, 4); a form "
                                 "returns one number per element and quadrature point"),
    ({"force": "bad.py:not_finite"}, "force bad.py:not_finite returns NaN or Inf"),
    ({"parameters": {"k": 1.0, "c": 2.0}}, "parameter 'c' is read by no form"),
    ({"parameters": {"k": 1.0, "EA": 2.0}}, "parameter 'EA' would hide the w['EA']"),
])
def test_bad_terms_give_one_line_naming_the_term(tmp_path, term, message):
    data, source = _bad_scene(tmp_path, **term)
    with pytest.raises(SceneError) as err:
        sb.build_model(sb.Scene.from_dict(data, source))
    text = str(err.value)
    assert text.startswith("term[0] (foundation): ") and "\n" not in text
    assert message in text


def test_forms_from_the_working_directory_and_from_a_module(tmp_path, monkeypatch):
    """A file not next to the scene is looked for in the working directory; a module name is
    imported."""
    (tmp_path / "here").mkdir()
    shutil.copy(EXAMPLE / "winkler.py", tmp_path / "here" / "winkler.py")
    shutil.copy(EXAMPLE / "winkler.py", tmp_path / "my_winkler_module.py")
    monkeypatch.chdir(tmp_path / "here")
    monkeypatch.syspath_prepend(str(tmp_path))
    for force, tangent in (("winkler.py:force", "winkler.py:tangent"),
                           ("my_winkler_module:force", "my_winkler_module:tangent")):
        data = _scene()
        data["term"] = [{"name": "foundation", "force": force, "tangent": tangent,
                         "parameters": {"k": K}}]
        model = sb.build_model(sb.Scene.from_dict(data, tmp_path / "scene.toml"))
        assert f"force {force}; tangent {tangent}; batched" in _term(model).describe()


def test_bad_term_keys_are_scene_errors(tmp_path):
    data, source = _bad_scene(tmp_path, forse="bad.py:force")
    with pytest.raises(SceneError, match=r"term\[0\]\.forse .*unknown key; allowed keys of "
                                         r"\[term\] are name, force, tangent, damping"):
        sb.Scene.from_dict(data, source)
    data, source = _bad_scene(tmp_path, parameters={"k": "stiff"})
    with pytest.raises(SceneError, match=r"term\[0\]\.parameters\.k = \"stiff\": must be a "
                                         "number"):
        sb.Scene.from_dict(data, source)
    assert "[[term]]" in sb.scene.reference()


def test_check_reports_a_bad_term_with_exit_code_2(tmp_path, capsys):
    from skfem_belt.cli import main
    scene = tmp_path / "foundation.toml"
    scene.write_text(SCENE.read_text().replace("k = 2.5e4", "k = 2.5e4, c = 1.0"))
    shutil.copy(EXAMPLE / "winkler.py", tmp_path / "winkler.py")
    assert main(["check", str(scene)]) == 2
    err = capsys.readouterr().err.strip()
    assert "term[0] (foundation): parameter 'c' is read by no form" in err
    assert len(err.splitlines()) == 1


def test_form_term_from_python_checks_its_arguments():
    with pytest.raises(TermError, match='term "mine": force is a plain function'):
        FormTerm(lambda v, w: v[0], name="mine")
    with pytest.raises(TermError, match='term "mine": damping is a LinearForm'):
        FormTerm(cubic_foundation, damping=cubic_foundation, name="mine", k=1.0, k3=0.0)
    with pytest.raises(TermError, match="parameter k = 'soft' must be a finite number"):
        FormTerm(cubic_foundation, name="mine", k="soft", k3=0.0)
    with pytest.raises(TermError, match="name 'two words' must be a word"):
        FormTerm(cubic_foundation, name="two words", k=1.0, k3=0.0)
    with pytest.raises(TermError, match=r'^term "mine": force cubic_foundation raised '
                                        r"KeyError: 'k3': the parameters given are k; w "):
        _model(FormTerm(cubic_foundation, cubic_foundation_tangent, name="mine", k=1.0))
