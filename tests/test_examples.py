"""The verification examples: every examples/cantilever_*.toml and euler_*.toml run through the
command line, their nodes.csv / profile.csv / summary.json against closed-form values, and
examples/verify_statics.py run as a script.

The expected values are computed from each scene's own numbers (EI, L, load) with the closed
forms of ``test_verification_statics``; the tolerances are per scene, from the errors measured
at its mesh (quoted, with the package at commit a04a416) with a margin of about 1.5-3x.
"""
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skfem_belt.cli import main
from test_verification_statics import tip_load_axial_force, tip_load_exact

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCENES = sorted(p for p in EXAMPLES.glob("*.toml") if p.name.startswith(("cantilever_", "euler_")))

# Per scene: tolerances of the quantities its check compares, each a 1.5-3x margin on the
# value measured at the scene's mesh (quoted; more where that value is round-off).
TOLERANCES = {
    # tip moment: max nodal |r - r_exact| [m], |tip angle error| [rad], of the strain
    # pointwise max |EI (K - K0) / M - 1| (O(h^2)) and max |axial strain| (exact 0); of the
    # forces recovered from element equilibrium (exact: round-off) max |M / M_exact - 1| and
    # max |N| / EA
    # 16 elements; measured 3.58e-7, 6.1e-7, 8.0e-4, 1.7e-7; 3.5e-11, 6e-15
    "cantilever_tip_moment_quarter": dict(position=1e-6, angle=1.5e-6, moment=2e-3, strain=5e-7,
                                          recovered=1e-9),
    # 16 elements; measured 7.83e-6, 2.0e-5, 3.2e-3, 2.8e-6; 6.3e-12, 1.2e-15
    "cantilever_tip_moment": dict(position=2e-5, angle=5e-5, moment=7e-3, strain=6e-6,
                                  recovered=1e-9),
    # 32 elements; measured 6.15e-6, 3.9e-5, 3.2e-3, 2.7e-6; 1.7e-12, 1.2e-15
    "cantilever_tip_moment_ring": dict(position=1e-5, angle=8e-5, moment=7e-3, strain=6e-6,
                                       recovered=1e-9),
    # tip load P L^2/EI = 2: tip u/L, v/L [-] and rotation [rad] against the elastica; the
    # recovered axial force against P sin psi [N] and moment against -P (rx(L) - rx) [N m]
    # (the strain's axial force oscillates by +-21.5 N here, |N| <= P = 2 N exactly)
    # 32 elements; measured 2.76e-6, 5.93e-6, 3.56e-6; 1.42e-5, 9.9e-6
    "cantilever_tip_load": dict(displacement=1e-5, angle=1e-5, axial_force=3e-5, moment=2e-5),
    # Euler: relative error of P_cr, max |rx - x (1 - P/EA)| of the straight state [m]
    # 16 elements; measured 3.06e-6 (1.0e-6 of it the extensibility), 1e-16
    "euler_pinned": dict(critical=5e-6, straight=1e-10),
    # 16 elements; measured 3.8e-7, 2.2e-9 (the clamp holds |r'| = 1 at x = 0)
    "euler_clamped_free": dict(critical=1e-6, straight=1e-8),
}


def read_csv(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: data[name] for name in data.dtype.names}


def belt_length(scene):
    return float(np.hypot(*np.subtract(scene["path"]["end"], scene["path"]["start"])))


def tip_angle(nodes):
    return math.atan2(nodes["dry"][-1], nodes["drx"][-1])


def wrap(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def check_tip_moment(scene, nodes, profile, summary, tol):
    """Circle of radius EI/M: nodal positions, tip angle M L / EI, moment M, no axial force."""
    EI, EA, L = scene["belt"]["EI"], scene["belt"]["EA"], belt_length(scene)
    M = scene["load"][0]["moment"]
    R = EI / M
    x = nodes["x"]
    error = np.hypot(nodes["rx"] - R * np.sin(x / R), nodes["ry"] - R * (1.0 - np.cos(x / R)))
    assert error.max() < tol["position"]
    assert abs(wrap(tip_angle(nodes) - M * L / EI)) < tol["angle"]
    assert np.max(np.abs(profile["bending_moment_strain"] / M - 1.0)) < tol["moment"]
    assert np.max(np.abs(profile["axial_force_strain"])) / EA < tol["strain"]
    assert np.max(np.abs(profile["bending_moment"] / M - 1.0)) < tol["recovered"]
    assert np.max(np.abs(profile["axial_force"])) / EA < tol["recovered"]


def check_tip_load(scene, nodes, profile, summary, tol):
    """Tip of the elastica for k = P L^2 / EI (force (0, -P) at the tip); the axial force
    P sin psi (psi the tangent's angle below the horizontal) and the moment of the tip load
    about each section, -P (rx(L) - rx), along the belt."""
    EI, L = scene["belt"]["EI"], belt_length(scene)
    fx, fy = scene["load"][0]["force"]
    assert fx == 0.0 and fy < 0.0
    k = -fy * L**2 / EI
    u, v, alpha = tip_load_exact(k)
    assert abs((L - nodes["rx"][-1]) / L - u) < tol["displacement"]
    assert abs(-nodes["ry"][-1] / L - v) < tol["displacement"]
    assert abs(-tip_angle(nodes) - alpha) < tol["angle"]
    N = profile["axial_force"]
    assert np.max(np.abs(N)) <= 1.1 * -fy
    assert np.max(np.abs(N + fy * tip_load_axial_force(k, profile["x"] / L))) < tol["axial_force"]
    assert np.max(np.abs(profile["bending_moment"] - fy * (profile["rx"][-1] - profile["rx"]))) \
        < tol["moment"]


def check_euler(scene, nodes, profile, summary, tol):
    """Critical load factor = P_cr / P; below it the lowest eigenvalue is > 0, above < 0."""
    EI, EA, L = scene["belt"]["EI"], scene["belt"]["EA"], belt_length(scene)
    pinned = len(scene["support"]) == 2
    if pinned:
        assert scene["support"][0]["fix"] == ["rx", "ry"] and scene["support"][1]["fix"] == ["ry"]
    else:
        assert sorted(scene["support"][0]["fix"]) == ["drx", "dry", "rx", "ry"]
    P = -scene["load"][0]["force"][0]
    P_cr = math.pi**2 * EI / L**2 * (1.0 if pinned else 0.25)
    stability = summary["stability"]
    assert abs(stability["critical_load_factor"] * P / P_cr - 1.0) < tol["critical"]
    eigenvalues = np.array(stability["lowest_eigenvalue"])
    assert eigenvalues[0, 1] > 0.0 and eigenvalues[-1, 1] < 0.0
    # the perfect column stays straight, compressed to stretch 1 - P/EA
    assert np.max(np.abs(nodes["ry"])) < 1e-12
    assert np.max(np.abs(nodes["rx"] - nodes["x"] * (1.0 - P / EA))) < tol["straight"]


def check_for(stem):
    if stem.startswith("cantilever_tip_moment"):
        return check_tip_moment
    if stem.startswith("cantilever_tip_load"):
        return check_tip_load
    if stem.startswith("euler_"):
        return check_euler
    raise AssertionError(f"no check for examples/{stem}.toml: add one to tests/test_examples.py")


def test_verification_scenes_present():
    """The verification scenes exist and each has its tolerances here."""
    stems = {p.stem for p in SCENES}
    assert stems == set(TOLERANCES)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_example_scene(path, tmp_path):
    """Run the scene through the CLI and compare its output files with the closed form."""
    text = path.read_text()
    assert text.startswith("#"), "a verification scene opens with a comment saying what it checks"
    scene = tomllib.loads(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    # the load factor is accumulated from steps of 1/load_steps: 1 up to round-off
    assert summary["converged"] and abs(summary["load_factor"] - 1.0) < 1e-12
    check_for(path.stem)(scene, read_csv(out / "nodes.csv"), read_csv(out / "profile.csv"),
                         summary, TOLERANCES[path.stem])


def test_verify_statics_script():
    """examples/verify_statics.py runs, every row is within tolerance, its references are right."""
    script = EXAMPLES / "verify_statics.py"
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = [re.split(r"\s{2,}", line.strip()) for line in done.stdout.splitlines()[1:-1]]
    assert len(rows) == 17 and all(len(r) == 7 and r[-1] == "ok" for r in rows), done.stdout
    assert done.stdout.splitlines()[-1] == "17 of 17 within tolerance"
    # the script's own exact values agree with the tests' reference solutions
    exact = {(r[0], r[1]): float(r[3]) for r in rows}
    for k in (1, 2, 5, 10):
        u, v, _ = tip_load_exact(k)
        assert abs(exact[(f"tip load k={k}", "u/L")] - u) < 1e-9
        assert abs(exact[(f"tip load k={k}", "v/L")] - v) < 1e-9
    for row in rows:
        computed, reference, error, tol = map(float, row[2:6])
        # the columns are printed to 10 significant digits (error to 3)
        resolution = 1e-9 * max(abs(computed), abs(reference))
        assert abs(abs(computed - reference) - error) <= 1e-2 * error + resolution + 1e-12
        assert error <= tol
