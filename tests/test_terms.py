"""The term protocol: every term's tangents by finite differences, the forms path equal to the
compiled one term by term, and a scene's model holding only the terms it needs."""
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.contact import RollContact
from skfem_belt.mesh import BeltMesh
from skfem_belt.model import BeltModel, Support
from skfem_belt.path import arc
from skfem_belt.pulleys import Pulleys
from skfem_belt.section import Section
from skfem_belt.terms import (Accumulator, BeltInertia, Elastica, GaugeSpring, Gravity,
                              MaterialDamping, NodalLoad, NodalLoads, TransportInertia)
from skfem_belt.transport import Transport

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SECTION = Section(EA=1e4, EI=2.0, rhoA=1.3, damping_EA=3.0, damping_EI=0.5)


def curved_model(assembly="fast"):
    """An open arc with every belt term: inertia, elastica with K0(x), transport (with a
    time-dependent speed, so dv0/dt G r acts), damping, gravity, dead and follower loads."""
    mesh = BeltMesh(np.linspace(0.0, 3.0, 13))
    q0 = mesh.nodal_values(arc([0.0, 1.0], 1.0, -0.5 * np.pi, 3.0))
    loads = [NodalLoad(6, force=(3.0, -2.0), moment=0.4, follower=True),
             NodalLoad(12, force=(0.0, -1.0))]
    speed = sb.PiecewiseLinear((0.0, 1.0), (0.5, 2.0))
    return BeltModel(mesh, SECTION, q0, K0=lambda x: 0.5 + 0.3 * np.sin(x), loads=loads,
                     supports=[Support(0, ("rx", "ry", "drx"))], gravity=(0.0, -9.81),
                     transport=Transport(speed), assembly=assembly)


def contribution(model, term, q, v, a, t, kind=None, conditions=None):
    """What one term adds: its residual on the free DOFs, and with ``kind`` its matrix."""
    state = model.state(q, v, a, t, conditions)
    coefficients = {"K": (1.0, 0.0, 0.0), "C": (0.0, 1.0, 0.0), "M": (0.0, 0.0, 1.0)}
    acc = Accumulator(model.n_full, model.pattern.nnz, kind is not None,
                      coefficients.get(kind, (1.0, 0.0, 0.0)))
    term.add(model, state, acc)
    R = acc.residual[model.free]
    return R if kind is None else (R, model.pattern.matrix(acc.data["K"][:-1]).toarray())


def random_state(model, seed=3):
    rng = np.random.default_rng(seed)
    q = 1.05 * model.initial() + 0.02 * rng.standard_normal(model.n)
    return q, rng.standard_normal(model.n), rng.standard_normal(model.n)


@pytest.mark.parametrize("kind, position", [("K", 0), ("C", 1), ("M", 2)])
def test_every_term_tangent_by_central_differences(kind, position):
    """dR/dq, dR/dq_t and dR/dq_tt of each term alone against central differences."""
    model = curved_model()
    q, v, a = random_state(model)
    rng = np.random.default_rng(7)
    step = 1e-6
    for term in model.terms:
        _, J = contribution(model, term, q, v, a, 0.3, kind)
        for _ in range(3):
            d = rng.standard_normal(model.n)
            plus, minus = [list((q, v, a)) for _ in range(2)]
            plus[position] = plus[position] + step * d
            minus[position] = minus[position] - step * d
            fd = (contribution(model, term, *plus, 0.3) - contribution(model, term, *minus, 0.3)) / (2 * step)
            scale = max(np.abs(J @ d).max(), 1e-12 * max(1.0, np.abs(fd).max()))
            assert np.abs(J @ d - fd).max() <= 1e-6 * scale + 1e-9, (term.name, kind)


def test_forms_assembly_equals_the_compiled_kernels_term_by_term():
    """Each term assembled from its scikit-fem form in forms.py gives what its kernel gives:
    an edit of forms.py without the matching kernel change fails here, naming the form."""
    fast, forms = curved_model("fast"), curved_model("forms")
    q, v, a = random_state(fast)
    form_of = {"elastica": "forms.elastic_force / forms.elastic_tangent",
               "damping": "forms.damping_force / damping_stiffness / damping_matrix",
               "inertia": "forms.mass", "transport": "forms.gyroscopic / transport_stiffness",
               "gravity": "forms.gravity", "loads": "loads.NodalLoad"}
    for term_fast, term_forms in zip(fast.terms, forms.terms):
        for kind in "KCM":
            Rf, Jf = contribution(fast, term_fast, q, v, a, 0.3, kind)
            Rs, Js = contribution(forms, term_forms, q, v, a, 0.3, kind)
            name = form_of[term_fast.name]
            assert np.abs(Rf - Rs).max() <= 1e-12 * max(np.abs(Rs).max(), 1e-300), name
            assert np.abs(Jf - Js).max() <= 1e-12 * max(np.abs(Js).max(), 1e-300), (name, kind)


def test_the_model_residual_is_the_sum_of_its_terms():
    model = curved_model()
    q, v, a = random_state(model)
    total = sum(contribution(model, term, q, v, a, 0.3) for term in model.terms)
    assert np.allclose(model.residual(q, v, a, 0.3), total, rtol=0.0, atol=1e-12)


def test_steady_only_terms_take_part_in_steady_evaluations_only():
    mesh = BeltMesh(np.linspace(0.0, 1.0, 5))
    q0 = mesh.nodal_values(sb.line([0, 0], [1, 0]))
    gauge = GaugeSpring(2, 10.0)
    model = BeltModel(mesh, SECTION, q0, terms=[gauge])
    q = model.initial()
    q[model.pattern.reduced[mesh.dof("rx", 2)]] += 1e-3
    bare = BeltModel(mesh, SECTION, q0)
    assert np.abs(model.residual(q) - bare.residual(q)).max() == pytest.approx(1e-2)
    assert np.array_equal(model.residual(q, t=0.1), bare.residual(q, t=0.1))


SCENES = {
    "cantilever_tip_moment": ["elastica", "loads"],
    "moving_string_sag": ["elastica", "transport", "gravity"],
    "moving_string_modes": ["inertia", "elastica", "transport"],
    "paper_belt_drive_ale": ["inertia", "elastica", "transport", "gravity", "pulleys", "contact",
                             "gauge"],
    "paper_belt_drive_standard": ["inertia", "elastica", "gravity", "pulleys", "contact",
                                  "gauge"],
}


@pytest.mark.parametrize("name", sorted(SCENES))
def test_a_scene_builds_only_the_terms_it_needs(name):
    """No inertia in static and stationary analyses, no transport terms without a transport
    speed, no gravity without [gravity], no contact without [contact]."""
    scene = sb.load_scene(EXAMPLES / f"{name}.toml")
    model = sb.build_model(scene)
    assert [term.name for term in model.terms] == SCENES[name]
    described = "\n".join(model.describe())
    for term in model.terms:
        assert term.describe() in described


def test_static_analysis_of_a_moving_scene_has_no_inertia():
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml")
    data = scene.data
    data["analysis"] = {k: v for k, v in data["analysis"].items()
                        if k in ("tolerance", "max_iterations", "active_set_passes",
                                 "load_steps", "assembly")}
    data["analysis"]["kind"] = "static"
    model = sb.build_model(sb.Scene.from_dict(data))
    assert model.term_of(BeltInertia) is None
    assert model.term_of(RollContact) is not None and model.term_of(Pulleys) is not None


def test_terms_are_found_by_type():
    model = curved_model()
    assert isinstance(model.term_of(Elastica), Elastica)
    assert isinstance(model.term_of(MaterialDamping), MaterialDamping)
    assert isinstance(model.term_of(TransportInertia), TransportInertia)
    assert isinstance(model.term_of(Gravity), Gravity)
    assert isinstance(model.term_of(NodalLoads), NodalLoads)
    assert model.term_of(RollContact) is None


@pytest.mark.parametrize("name", ["moving_string_sag", "cantilever_tip_moment"])
def test_a_scene_assembled_from_the_forms_gives_the_same_result(name, tmp_path):
    """[analysis] assembly = "forms" runs every built-in term from its scikit-fem form."""
    results = {}
    for assembly in ("fast", "forms"):
        data = sb.load_scene(EXAMPLES / f"{name}.toml").data
        data["analysis"]["assembly"] = assembly
        scene = sb.Scene.from_dict(data, source=EXAMPLES / f"{name}.toml")
        model = sb.build_model(scene)
        assert model.term_of(Elastica).assembly == assembly
        results[assembly] = sb.run(scene, out=tmp_path / assembly).q
    scale = np.abs(results["fast"]).max()
    assert np.abs(results["fast"] - results["forms"]).max() <= 1e-9 * scale



@pytest.mark.parametrize("elements", [40, 1000])
def test_the_wrapped_start_is_stress_free_on_meshes_that_miss_the_tangent_points(elements):
    """``stress_free = "released"`` starts from the wrapped configuration free of bending
    stress on any mesh: K0 is the curvature of the interpolated path (equal to the belt's own
    K at every quadrature point), not the path's, whose jump where a span meets a wrap a cubic
    element cannot follow.  Measured max |elastica residual| at t = 0 with K0 from the path /
    now: 4.0 / 1.6 N on 40 equal elements, 108 / 1.4e-4 N on 1,000; what is left is the axial
    force of the interpolation's |r'| - 1 (EA max| |r'| - 1 | = 5.6 N and 3.6e-4 N)."""
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_standard.toml",
                          [f"mesh={{elements = {elements}}}"])
    model = sb.build_model(scene)
    elastica = model.term_of(Elastica)
    g = model.tables.strain(model.reference)
    K = (g[0] * g[3] - g[1] * g[2]) / (g[0] ** 2 + g[1] ** 2)
    assert np.abs(K - elastica.K0).max() < 1e-9 * np.abs(K).max()
    state = model.state(model.initial(), np.zeros(model.n), np.zeros(model.n), 0.0)
    acc = Accumulator(model.n_full, model.pattern.nnz, False)
    elastica.add(model, state, acc)
    stretch = np.sqrt(g[0] ** 2 + g[1] ** 2)
    assert np.abs(acc.residual).max() < 2.0 * model.section.EA * np.abs(stretch - 1.0).max()


def test_the_accumulators_compiled_adds_check_their_shapes():
    """The adds run loops that do not check indices: a term's wrong shapes are refused with
    a message, and right ones add what numpy would."""
    import scipy.sparse as sp
    acc = Accumulator(6, 10, True, coefficients=(2.0, 0.0, 0.0))
    positions = np.array([[0, 3], [3, 9]])
    acc.add("K", positions, np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert np.array_equal(acc.data["K"][[0, 3, 9]], [2.0, 10.0, 8.0])
    with pytest.raises(ValueError, match="tangent values of shape"):
        acc.add("K", positions, np.ones(4))
    M = sp.random(6, 6, density=0.5, format="csr", random_state=1)
    x = np.arange(6.0)
    acc.add_product(M, x, 0.5)
    assert np.allclose(acc.residual, 0.5 * (M @ x), rtol=1e-15, atol=0.0)
    with pytest.raises(ValueError, match="CSR matrix of shape"):
        acc.add_product(M.tocsc(), x)
    with pytest.raises(ValueError, match="CSR matrix of shape"):
        acc.add_product(M, np.ones(5))
    before = acc.residual.copy()
    acc.add_element_forces(np.array([[0, 1], [1, 5]]), np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert np.allclose(acc.residual - before, [1.0, 5.0, 0.0, 0.0, 0.0, 4.0], rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="element forces of shape"):
        acc.add_element_forces(np.array([[0, 1]]), np.ones(3))
    acc.add_data("K", np.ones(10), 3.0)
    assert acc.data["K"][0] == 8.0 and acc.data["K"][10] == 0.0   # the dump slot untouched
    with pytest.raises(ValueError, match="a data vector of 10 entries"):
        acc.add_data("K", np.ones(11))
