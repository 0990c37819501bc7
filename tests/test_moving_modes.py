"""Eigenfrequencies and stability of axially moving strings and beams.

The linearisation about a stationary state is the gyroscopic problem
(lambda^2 M + lambda C + K) x = 0 with C = 2 v0 G_1 (skew) and K the stationary tangent.
Closed forms (reference coordinates, see tests/test_moving_stationary.py for the conventions):

* moving string, pinned ends:  omega_n = n pi (c^2 - v0^2) / (c L),  c^2 = N / ((1 + eps) rhoA);
* pinned-pinned beam-string at rest: omega_n^2 = k_n^2 (N/(1 + eps) + EI k_n^2/(1 + eps)^2)/rhoA,
  k_n = n pi / L (the modes are exactly sin(k_n x));
* a beam loses stability by divergence at v_c (rhoA v_c^2 = N/(1 + eps) + k EI/((1 + eps)^2
  L^2)): the lowest frequency goes to zero like sqrt(v_c^2 - v0^2) and beyond v_c one real
  eigenvalue is positive (K has one negative eigenvalue: an odd count, which gyroscopic forces
  cannot stabilise).
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.solvers.eigen import classify, quadratic_eigenvalues

TIGHT = sb.NewtonSettings(tol=1e-12)
L, RHOA, EA, D = 1.0, 1.0, 1.0e4, 1.0e-3
EPS = D / L
N = EA * EPS


def span_model(elements, EI, fix=("rx", "ry")):
    mesh = sb.BeltMesh.uniform(L, elements)
    return sb.BeltModel(mesh, sb.Section(EA=EA, EI=EI, rhoA=RHOA),
                        mesh.nodal_values(sb.line([0.0, 0.0], [L, 0.0])),
                        supports=[sb.Support(0, fix), sb.Support(elements, fix, (D, 0.0))],
                        moving=True)


def eigenvalues(model, q, v0, count):
    _, mats = model.evaluate(q, conditions=sb.Conditions(v0=v0), separate=True)
    return quadratic_eigenvalues(mats["K"], mats["C"], mats["M"], count)


@pytest.fixture(scope="module")
def string():
    model = span_model(40, 1e-9)
    return model, sb.solve_static(model, 1, settings=TIGHT).final


@pytest.mark.parametrize("ratio", [0.0, 0.3, 0.5, 0.9])
def test_moving_string_frequencies(string, ratio):
    """40 elements, eps = 1e-3, EI = 1e-9: the first four frequencies to 2e-6.

    Measured errors: <= 1.4e-6 (mode 4 at 0.9 c), from the spatial discretisation; the bending
    correction EI k_n^2 / (2 T (1 - v0^2/c^2)) is below 1e-8 here.  With c^2 = N/rhoA (no
    stretch factor) the frequencies would be off by eps/2 = 5e-4: resolved 250 times over.
    """
    model, q = string
    c = np.sqrt(N / ((1 + EPS) * RHOA))
    v0 = ratio * c
    lam = eigenvalues(model, q, v0, 4)
    n = np.arange(1, 5)
    exact = n * np.pi * (c**2 - v0**2) / (c * L)
    assert classify(lam) == "stable"
    assert np.abs(lam.real).max() < 1e-9 * exact[0]              # conservative: no growth
    assert np.abs(lam.imag / exact - 1).max() < 2e-6
    naive_c = np.sqrt(N / RHOA)
    naive = n * np.pi * (naive_c**2 - v0**2) / (naive_c * L)
    assert np.abs(lam.imag / naive - 1).min() > 2e-4


def test_pinned_beam_string_frequencies_at_rest():
    """EI = 0.1 (bending 10-90 % of the stiffness of modes 1-3): exact sine modes.

    40 elements; measured errors 2.4e-9, 1.2e-7, 1.0e-6 for n = 1, 2, 3 (h^4 convergence).
    Dropping the (1 + eps)^2 of the bending term misses by 0.9e-4, 2.8e-4, 4.7e-4 (checked).
    """
    EI = 0.1
    model = span_model(40, EI)
    q = sb.solve_static(model, 1, settings=TIGHT).final
    lam = eigenvalues(model, q, 0.0, 3)
    k = np.arange(1, 4) * np.pi / L
    exact = np.sqrt(k**2 * (N / (1 + EPS) + EI * k**2 / (1 + EPS) ** 2) / RHOA)
    assert np.abs(lam.imag / exact - 1).max() < 3e-6
    first_order = np.sqrt(k**2 * (N / (1 + EPS) + EI * k**2) / RHOA)
    assert np.abs(lam.imag / first_order - 1).max() > 1e-4


BEAM_SCENE = {
    "belt": {"EA": EA, "EI": 0.1, "rhoA": RHOA},
    "path": {"kind": "line", "start": [0.0, 0.0], "end": [L, 0.0]},
    "mesh": {"elements": 20},
    "transport": {"v0": 0.0},
}


@pytest.mark.parametrize("fix, k", [(["rx", "ry"], np.pi**2), (["rx", "ry", "dry"], 4 * np.pi**2)],
                         ids=["pinned", "clamped"])
def test_beam_frequency_vanishes_at_critical_speed_then_diverges(tmp_path, fix, k):
    """The modes analysis (a scene run) over a sweep through v_c.

    * below v_c every mode is stable and the lowest frequency falls monotonically; between
      0.99 v_c and 0.999 v_c it follows omega_1^2 ~ (v_c^2 - v0^2): the linear extrapolation of
      omega_1^2 in v0^2 vanishes at v_c to 2e-4 (measured 6e-5: the law has O(v_c^2 - v0^2)
      corrections) and the ratio of the two frequencies is sqrt(0.002001/0.0199) = 0.317 to 3 %;
    * just beyond v_c (1.001 and 1.1 v_c) the lowest eigenvalue is real and positive (omega =
      0, growth > 0): divergence, reported as summary["divergence"] at the first such speed;
      the other modes stay oscillatory.
    """
    EI = BEAM_SCENE["belt"]["EI"]
    vc = np.sqrt((N / (1 + EPS) + k * EI / ((1 + EPS) ** 2 * L**2)) / RHOA)
    factors = [0.0, 0.5, 0.9, 0.99, 0.999, 1.001, 1.1]
    data = dict(BEAM_SCENE)
    data["support"] = [{"at": "start", "fix": fix},
                       {"at": "end", "fix": fix, "displacement": [D, 0.0]}]
    data["analysis"] = {"kind": "modes", "modes": 3, "tolerance": 1e-12,
                        "v0_values": [f * vc for f in factors]}
    result = sb.run(sb.Scene.from_dict(data), out=tmp_path)
    rows = result.extra["modes"]
    summary = result.summary
    table = {}
    for v0, mode, omega, growth in zip(rows["v0"], rows["mode"], rows["omega"], rows["growth"]):
        table.setdefault(round(v0 / vc, 6), []).append((int(mode), omega, growth))
    first = {f: table[round(f, 6)][0] for f in factors}

    below = [f for f in factors if f < 1]
    omegas = [first[f][1] for f in below]
    assert all(b < a for a, b in zip(omegas, omegas[1:]))
    assert all(abs(first[f][2]) < 1e-8 * omegas[0] for f in below)
    w1, w2 = first[0.99][1], first[0.999][1]
    v1, v2 = (0.99 * vc) ** 2, (0.999 * vc) ** 2
    zero = v1 + (v2 - v1) * w1**2 / (w1**2 - w2**2)
    assert np.sqrt(zero) == pytest.approx(vc, rel=2e-4)
    assert w2 / w1 == pytest.approx(np.sqrt((1 - 0.999**2) / (1 - 0.99**2)), rel=3e-2)

    for f in (1.001, 1.1):
        mode, omega, growth = first[f]
        assert omega == 0.0 and growth > 0.0
        assert all(w > 0.0 for _, w, _ in table[round(f, 6)][1:])
    stability = {round(s["v0"] / vc, 6): s["stability"] for s in summary["speeds"]}
    assert [stability[round(f, 6)] for f in factors] == ["stable"] * 5 + ["divergence"] * 2
    assert summary["divergence"] is True
    assert summary["divergence_v0"] == pytest.approx(1.001 * vc, rel=1e-12)
    assert summary["flutter"] is False


@pytest.mark.parametrize("friction, mu, load, stability", [
    ("vector", 1.2, 0.0, "stable"), ("tangential", 0.3, 3.5, "flutter")],
    ids=["paper drive", "tangential law near its limit"])
def test_modes_of_a_drive_agree_with_its_dynamic_runs(tmp_path, friction, mu, load, stability):
    """Modes of a belt drive, run as a user runs them: about the drive's own steady state
    (its drift-free transport speed, 1.25208 m/s on the paper drive, not the speed that
    ``follow`` prescribes), with the contact law's own derivative.  The paper's drive is
    stable, as every dynamic run of it (60 s in the hard cases); the tangential law at
    mu = 0.3 and 3.5 N m flutters (0.8 1/s at 256 rad/s), and a dynamic run leaves that state
    (11.85 -> 11.24 rad/s, issue 9's notes).  Linearised on the frozen branches of a Newton
    pass instead (a slip that holds its direction, no damping from the slip velocity), the
    paper drive had growth rates up to 14,040 1/s.  Either way the summary warns that the
    law is linearised on one side of its switches."""
    scene = Path(__file__).resolve().parents[1] / "examples" / "paper_belt_drive_ale.toml"
    done = subprocess.run([sys.executable, "-m", "skfem_belt.cli", "run", str(scene), "--out",
                           str(tmp_path), "--set", 'analysis={kind="modes", modes=12}',
                           "--set", f'contact.friction="{friction}"', "--set",
                           f"contact.mu={mu}", "--set", f"pulley.driven.load_torque={load}"],
                          capture_output=True, text=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert done.returncode == 0, done.stderr
    assert [s["stability"] for s in summary["speeds"]] == [stability]
    if friction == "vector":
        assert summary["speeds"][0]["v0"] == pytest.approx(1.25208, abs=1e-5)
    assert any("friction contact" in w and "dynamic run" in w for w in summary["warnings"])
    assert "friction contact" in done.stderr
