"""Friction laws by name and a user's own (``skfem_belt.friction_laws``, ``[contact] law``).

- a numpy re-implementation of eq 49 (tests/user_laws.py, derivatives by complex step) gives
  the built-in vector law's residual and consistent tangent (K and C with the free pulley's
  couplings) to round-off, on the law's own branches and frozen at random, and the same
  branches; the same with its hand-written law_tangent, and for the tangential law written
  without branches (its force reads the roll's tangent, whose derivative the tangent needs)
- complex-step derivatives of the Stribeck example law against central differences, on
  sticking and slipping points; |x|, sign, hypot and norm continued analytically
- bad input: a parameter not taken (the parameters given listed), one missing, a law that
  does not take the inputs; failing laws in ``check`` (exit 2) and in a run (exit 1, one line
  naming the law, the time and the analysis, summary.json says why)
- the example examples/user_friction_stribeck through the command line (short), and (slow)
  the re-implementation against the built-in law on the paper's drive over 0.3 s
"""
import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import user_laws
from helpers import contact_term
from skfem_belt.friction_laws import (LAWS, LawDefinitionError, LawError, UserLaw,
                                      _ComplexStep, friction_law)
from test_contact import moving_state, random_branches

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "user_friction_stribeck"
SCENE = EXAMPLE / "stribeck.toml"
LAW_FILE = Path(user_laws.__file__).resolve()
EXE = shutil.which("skfem-belt") or str(Path(sys.executable).with_name("skfem-belt"))


def cli(*args, cwd):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def drive():
    """A perturbed state of the paper's drive in motion (test_contact.moving_state), with
    points in contact that stick and that slip."""
    return moving_state("ale", law="vector")


def evaluate(model, q, v, a, t, active=None):
    R, J = model.evaluate(q, v, a, t, coefficients=(1.0, 0.3, 0.0), active=active)
    return R, J.toarray()


def assert_same(reference, other):
    """Residuals and Jacobians equal to round-off (1e-13 of the largest entry: the two sum
    the same products in other orders)."""
    for a, b in zip(reference, other):
        assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max()


@pytest.mark.parametrize("tangent", [None, user_laws.vector_tangent])
def test_eq_49_in_numpy_is_the_built_in_vector_law(drive, tangent):
    model, q, v, a, t = drive
    contact = contact_term(model)
    n = contact.n_pairs
    own = model.branches(q, v, a, t)
    frozen = random_branches(model, q, t, np.random.default_rng(3))[0]
    codes = frozen[:n]
    codes[codes == contact.SLIP_BACKWARD] = contact.SLIP_FORWARD    # the vector law's slip
    assert np.bincount(codes.astype(int), minlength=3).min() > 0
    built_in = [evaluate(model, q, v, a, t, active) for active in (None, own, frozen)]
    after = model.branches(q, v, a, t, previous=frozen)
    with contact.friction_law(UserLaw(user_laws.vector, tangent)):
        assert np.array_equal(model.branches(q, v, a, t), own)
        for reference, active in zip(built_in, (None, own, frozen)):
            assert_same(reference, evaluate(model, q, v, a, t, active))
        assert np.array_equal(model.branches(q, v, a, t, previous=frozen), after)


def test_tangential_law_in_numpy_without_branches(drive):
    """The law reads t_roll: the tangent is right only with dF_T/dt_roll in it."""
    model, q, v, a, t = drive
    contact = contact_term(model)
    with contact.friction_law("tangential"):
        reference = evaluate(model, q, v, a, t)
    with contact.friction_law(UserLaw(user_laws.tangential)):
        assert_same(reference, evaluate(model, q, v, a, t))
        codes = model.branches(q, v, a, t)[:contact.n_pairs]
    # no branches declared: every point in contact is on one piece
    assert set(np.unique(codes)) == {contact.OFF, contact.STICK}


def stribeck():
    sys.path.insert(0, str(EXAMPLE))
    try:
        from stribeck import stribeck as law
    finally:
        sys.path.remove(str(EXAMPLE))
    return UserLaw(law, mu_static=1.2, v_stribeck=0.01)


def inputs(n, seed=0):
    """Contact points of the paper's sizes: |F_N| ~ 5-15 N, A_c = 4e-4 m^2; slip speeds from
    1e-5 m/s (sticking: the creep c_cT A_c |w| is 40 N at 1e-5 m/s) to 0.05 m/s."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, 2 * np.pi, n)
    tangent = np.stack((np.cos(angle), np.sin(angle)), axis=1)
    speed = 10 ** rng.uniform(-7, -1.3, n)
    turn = rng.uniform(0, 2 * np.pi, n)
    relative = speed[:, None] * np.stack((np.cos(turn), np.sin(turn)), axis=1)
    normal = rng.uniform(5, 15, n)
    area = np.full(n, 4e-4)
    return dict(relative=relative, tangent=tangent, normal_force=normal, area=area,
                pressure=normal / area, mu=0.9, c_cT=1e7)


def test_complex_step_derivatives_of_the_stribeck_law():
    """Against central differences (``verify``; relative error of a smooth function's central
    differences ~ (eps^(1/3))^2 ~ 4e-11, here with mu(|w|) varying on 0.01 m/s and 1e-7-m/s
    speeds, below 1e-7) on sticking and slipping points."""
    law = stribeck()
    points = inputs(200)
    _, branch, _ = law.forces(points)
    assert 20 < np.count_nonzero(branch) < 180          # both pieces
    errors = law.verify(points)
    assert errors["relative"] <= 1e-7 and errors["normal_force"] <= 1e-7
    assert errors["tangent"] == 0.0                    # the law does not read it


def test_stribeck_slip_force_is_the_curve():
    law = stribeck()
    points = inputs(50, seed=1)
    force, branch, _ = law.forces(points)
    speed = np.linalg.norm(points["relative"], axis=1)
    slip = branch == 1
    mu = 0.9 + 0.3 * np.exp(-(speed / 0.01) ** 2)
    assert np.allclose(np.linalg.norm(force[slip], axis=1), mu[slip] * points["normal_force"][slip],
                       rtol=1e-12)
    assert np.allclose(force[~slip], 1e7 * 4e-4 * points["relative"][~slip], rtol=1e-12)
    # the creep force is within the bound where the point sticks, and beyond it where it slips
    creep = 1e7 * 4e-4 * speed
    assert np.all(creep[~slip] <= mu[~slip] * points["normal_force"][~slip])
    assert np.all(creep[slip] > mu[slip] * points["normal_force"][slip])


def test_analytic_continuations_keep_the_derivative():
    h = 1e-20
    x = np.array([-2.0, 3.0]) + 1j * h * np.array([1.0, 1.0])
    z = x.view(_ComplexStep)
    assert np.allclose(np.imag(np.abs(z)) / h, [-1.0, 1.0])
    assert np.all(np.imag(np.sign(z)) == 0.0)
    assert np.allclose(np.imag(np.hypot(z, 2 * z)) / h, np.sign([-2.0, 3.0]) * np.sqrt(5.0))
    w = np.array([[3.0 + 1j * h, 4.0]]).view(_ComplexStep)
    assert np.allclose(np.imag(np.linalg.norm(w, axis=1)) / h, [0.6])


def test_laws_by_name():
    assert friction_law("vector") is LAWS["vector"]
    assert LAWS["vector"].start_from == "tangential" and LAWS["vector"].held_direction
    assert not LAWS["tangential"].damps_normal
    with pytest.raises(ValueError, match="friction must be one of 'vector', 'tangential'"):
        friction_law("coulomb")


def law(relative, normal_force, mu, v_s, **inputs):
    return mu * normal_force[:, None] * relative / v_s


def takes_too_little(relative, normal_force):
    return relative


@pytest.mark.parametrize("function, parameters, message", [
    (law, {"v_s": 1.0, "v_ss": 2.0}, "parameter 'v_ss' is not an argument of law (its "
     "parameters: v_s; law_parameters given: v_s, v_ss)"),
    (law, {}, "law needs the parameter 'v_s', which it is not given (law_parameters given: "
     "none)"),
    (takes_too_little, {}, "takes_too_little must take every input"),
    (law, {"v_s": float("nan")}, "parameter v_s = nan must be a finite number"),
    (law, {"v_s": 1.0, "mu": 1.0}, "parameter 'mu' would hide the input"),
])
def test_bad_law_definitions(function, parameters, message):
    with pytest.raises(LawDefinitionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        UserLaw(function, **parameters)


@pytest.mark.parametrize("name, message", [
    ("failing", "ZeroDivisionError: the law divided by zero at t = 0 s in the dynamic analysis"),
    ("not_finite", "returns NaN or Inf at 68 of 68 contact points"),
    ("wrong_shape", "returns shape (68,) for 68 points; it must return the friction force on "
     "the belt, (points, 2) = (68, 2) [N]"),
    ("real_only", "leaves complex arithmetic (float(), math.*, np.real ...), so its derivatives "
     "cannot come by complex step"),
])
def test_check_evaluates_the_law_at_the_initial_contact_points(tmp_path, name, message):
    done = cli("check", SCENE, "--set", f'contact.law="{LAW_FILE}:{name}"', "--set",
               "contact.law_parameters={}", "--out", tmp_path / "out", cwd=tmp_path)
    assert done.returncode == 2, done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert f'friction law "{LAW_FILE}:{name}"' in lines[0]


def test_check_lists_the_parameters_given(tmp_path):
    done = cli("check", SCENE, "--set", "contact.law_parameters={mu_static=1.2, v_strib=0.01}",
               cwd=tmp_path)
    assert done.returncode == 2
    assert ("parameter 'v_strib' is not an argument of stribeck (its parameters: mu_static, "
            "v_stribeck; law_parameters given: mu_static, v_strib)") in done.stderr


@pytest.mark.parametrize("tangent, problem", [
    ("vector_tangent", None),
    ("vector_wrong_tangent", "its derivatives by law_tangent vector_wrong_tangent differ from "
     "central differences at the initial contact points (d/d normal_force by 2.0e+00"),
])
def test_check_compares_law_tangent_with_central_differences(tmp_path, tangent, problem):
    """At the initial state of the paper's drive the belt is at rest: every point sticks, and
    dF_T/d|F_N| = 0; the check sweeps the slip velocity too, and finds a slip's derivative."""
    done = cli("check", SCENE, "--set", f'contact.law="{LAW_FILE}:vector"', "--set",
               f'contact.law_tangent="{LAW_FILE}:{tangent}"', "--set",
               "contact.law_parameters={}", cwd=tmp_path)
    if problem is None:
        assert done.returncode == 0, done.stderr
        assert f"derivatives by {tangent}" in done.stdout
    else:
        assert done.returncode == 2 and problem in done.stderr, done.stderr


def test_law_parameters_without_a_law(tmp_path):
    scene = ROOT / "examples" / "paper_belt_drive_ale.toml"
    done = cli("check", scene, "--set", "contact.law_parameters={v_s=0.1}", cwd=tmp_path)
    assert done.returncode == 2
    assert "contact.law_parameters is given without contact.law" in done.stderr


def test_check_says_how_the_law_is_differentiated(tmp_path):
    done = cli("check", SCENE, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert ("user friction law stribeck.py:stribeck (branches declared; derivatives by complex "
            "step; mu_static = 1.2, v_stribeck = 0.05)") in done.stdout


@pytest.mark.parametrize("failure, message", [
    ("raise ValueError('moving')", "ValueError: moving"),
    ("return relative * float('nan')", "returns NaN or Inf at "),
])
def test_a_law_that_fails_during_a_run_stops_it_with_one_line(tmp_path, failure, message):
    """The law fails at its 200th call, some steps into the run (the start, its checks and
    its initial row call it a few tens of times): exit 1, the law, time and analysis named;
    summary.json says the same."""
    law_file = tmp_path / "late.py"
    law_file.write_text(
        "calls = []\n"
        "def late(relative, normal_force, area, mu, c_cT, **inputs):\n"
        "    calls.append(1)\n"
        "    if len(calls) >= 200:\n"
        f"        {failure}\n"
        "    return c_cT * area[:, None] * relative\n")
    out = tmp_path / "out"
    done = cli("run", SCENE, "--set", 'contact.law="late.py:late"', "--set",
               "contact.law_parameters={}", "--set", "analysis.t_end=0.4", "--out", out,
               "--quiet", cwd=tmp_path)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f'skfem-belt: friction law "late.py:late": {message}')
    assert " s in the dynamic analysis (partial results in " in lines[0]
    t = float(lines[0].split(" at t = ")[1].split(" s ")[0])
    assert 0.0 < t < 0.4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False and message in summary["error"]


def test_law_error_message():
    err = LawError('friction law "f.py:f"', "ValueError: no", 0.0125)
    assert err.in_analysis("dynamic") == ('friction law "f.py:f": ValueError: no at t = 0.0125 s in '
                                      "the dynamic analysis")


def test_stribeck_example_through_the_command_line(tmp_path):
    out = tmp_path / "out"
    done = cli("run", SCENE, "--set", "analysis.t_end=0.02", "--out", out, "--quiet",
               cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(out / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["t"]) == pytest.approx(0.02, abs=1e-12)
    # the belt settles on the pulleys slipping (the pre-tension's shift); friction only
    # dissipates: F_T . (v_roll - v_c) >= 0 at every point, so the sum too
    assert 0 < int(rows[-1]["slipping_points"]) <= int(rows[-1]["contact_points"])
    assert all(float(r["friction_power"]) >= 0.0 for r in rows)
    assert float(rows[-1]["friction_power"]) > 0.0


def history(folder):
    with open(folder / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return (np.array([float(r["t"]) for r in rows]),
            np.array([float(r["driven.omega"]) for r in rows]))


@pytest.mark.slow
def test_eq_49_in_numpy_drives_the_paper_belt_drive_as_the_built_in_law(tmp_path):
    """driven.omega within 1e-4 rad/s over 0.3 s (it reaches 5 rad/s), the time loop at most
    twice the built-in law's (summary.json stats, the faster of two runs each, alternated:
    on a shared machine one run's loop time varies by more than the law costs; the user's
    law costs a numpy call on 4 n points per Jacobian)."""
    scene = ROOT / "examples" / "paper_belt_drive_ale.toml"
    text = scene.read_text().replace('friction = "vector"', f'law = "{LAW_FILE}:vector"')
    user_scene = tmp_path / "user.toml"
    user_scene.write_text(text)
    loops = {"built_in": [], "user": []}
    for _ in range(2):
        for name, path in (("built_in", scene), ("user", user_scene)):
            done = cli("run", path, "--set", "analysis.t_end=0.3", "--out", tmp_path / name,
                       "--quiet", cwd=tmp_path)
            assert done.returncode == 0, done.stderr
            loops[name].append(json.loads((tmp_path / name / "summary.json").read_text())[
                "stats"]["wall_time_s"])
    t, omega = history(tmp_path / "built_in")
    t_user, omega_user = history(tmp_path / "user")
    assert np.array_equal(t, t_user)
    assert np.abs(omega).max() > 1.0
    assert np.abs(omega_user - omega).max() <= 1e-4
    assert min(loops["user"]) <= 2.0 * min(loops["built_in"]), loops


@pytest.mark.slow
def test_stationary_drive_with_the_tangential_law_in_numpy(tmp_path):
    """The stationary drive (tests/data/belt_drive_stationary.toml, the tangential law) with
    the law written in numpy: the same steady state, driver torque and v0 to 1e-9."""
    scene = ROOT / "tests" / "data" / "belt_drive_stationary.toml"
    text = scene.read_text().replace('friction = "tangential"',
                                     f'law = "{LAW_FILE}:tangential"')
    mesh = '"../../meshes/paper_ale_40.vtu"'
    assert mesh in text
    user_scene = tmp_path / "user.toml"
    user_scene.write_text(text.replace(mesh, f'"{ROOT / "meshes" / "paper_ale_40.vtu"}"'))
    summaries = {}
    for name, path in (("built_in", scene), ("user", user_scene)):
        done = cli("run", path, "--out", tmp_path / name, "--quiet", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        summaries[name] = json.loads((tmp_path / name / "summary.json").read_text())
    built_in, user = summaries["built_in"], summaries["user"]
    torque = built_in["pulleys"]["driver"]["torque"]
    assert abs(torque) > 1.0
    assert abs(user["pulleys"]["driver"]["torque"] - torque) <= 1e-9 * abs(torque)
    assert abs(user["v0"] - built_in["v0"]) <= 1e-9 * built_in["v0"]
