"""The moving-belt example scenes, run through the command line, checked against their exact
answers (stated in each scene's header) and for the files a run writes.

examples/moving_string_modes.toml      modes of a moving string, v0 = 0, 1, 2, 3 m/s
examples/moving_string_sag.toml        stationary catenary of a moving string under gravity
examples/moving_string_steady_run.toml dynamic run started in that stationary state
"""
import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

from skfem_belt.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# the scenes' common data: 1 m span, pinned, end moved 1 mm, EA = 1e4 N, rhoA = 1 kg/m
L, D, EA, RHOA = 1.0, 1.0e-3, 1.0e4, 1.0
EPS = D / L
C_WAVE = np.sqrt(EA * EPS / ((1 + EPS) * RHOA))       # 3.160697706 m/s

# exact elastic catenary of moving_string_sag.toml (v0 = 10 m/s, g = 9.81), from the closed
# form of tests/test_moving_stationary.py::moving_catenary
SAG_MID = -0.06459707044            # m, midspan ry
SAG_MID_RX = 0.5005                 # m, midspan rx (symmetry: half the span)
SAG_MID_FORCE = 120.099562          # N, midspan axial force
SAG_MID_SPEED = 10.12009956         # m/s, v0 (1 + eps) at midspan


def run(name, tmp_path):
    out = tmp_path / name
    code = main(["run", str(EXAMPLES / f"{name}.toml"), "--out", str(out), "--quiet"])
    assert code == 0
    return out


def read_csv(path):
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = np.array([[float(v) for v in row] for row in reader])
    return header, {name: rows[:, k] for k, name in enumerate(header)}


def test_examples_state_their_exact_answers():
    for name in ("moving_string_modes", "moving_string_sag", "moving_string_steady_run"):
        text = (EXAMPLES / f"{name}.toml").read_text()
        assert text.startswith("#")
        assert "exact" in text.lower()


def test_moving_string_modes_example(tmp_path):
    """modes.csv: header v0,mode,omega,growth; rows sorted by omega per v0; the values are
    omega_n = n pi (c^2 - v0^2)/(c L) to 1e-5 (measured: <= 8e-8 up to v0 = 1, 2.0e-6 for mode
    4 at v0 = 3 = 0.95 c, the spatial error growing with n and v0/c; EI = 1e-9) and the growth
    rates vanish (conservative system; round-off 1e-12 of omega_1)."""
    out = run("moving_string_modes", tmp_path)
    header, data = read_csv(out / "modes.csv")
    assert header == ["v0", "mode", "omega", "growth"]
    speeds = sorted(set(data["v0"]))
    assert speeds == [0.0, 1.0, 2.0, 3.0]
    for v0 in speeds:
        sel = data["v0"] == v0
        omega = data["omega"][sel]
        assert list(data["mode"][sel]) == [1, 2, 3, 4]
        assert np.all(np.diff(omega) > 0)
        n = np.arange(1, 5)
        exact = n * np.pi * (C_WAVE**2 - v0**2) / (C_WAVE * L)
        assert np.abs(omega / exact - 1).max() < 1e-5
        assert np.abs(data["growth"][sel]).max() < 1e-9 * exact[0]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("kind", "converged", "speeds", "divergence", "divergence_v0", "flutter",
                "newton_iterations", "wall_time_s", "scene"):
        assert key in summary
    assert summary["kind"] == "modes" and summary["converged"] is True
    assert [s["stability"] for s in summary["speeds"]] == ["stable"] * 4
    assert summary["divergence"] is False and summary["divergence_v0"] is None
    assert summary["flutter"] is False


def test_moving_string_sag_example(tmp_path):
    """Stationary catenary at v0 = 10 m/s: midspan sag to 1e-6 relative (measured 2e-8),
    axial force to 1e-5, material speed v0 (1 + eps) in the profile's speed column."""
    out = run("moving_string_sag", tmp_path)
    header, profile = read_csv(out / "profile.csv")
    assert header[:6] == ["x", "rx", "ry", "axial_force", "bending_moment", "curvature"]
    assert "speed" in header
    mid = np.argmin(np.abs(profile["x"] - 0.5 * L))
    assert profile["x"][mid] == pytest.approx(0.5 * L)
    assert profile["ry"][mid] == pytest.approx(SAG_MID, rel=1e-6)
    assert profile["rx"][mid] == pytest.approx(SAG_MID_RX, abs=1e-9)
    assert profile["axial_force"][mid] == pytest.approx(SAG_MID_FORCE, rel=1e-5)
    assert profile["speed"][mid] == pytest.approx(SAG_MID_SPEED, rel=1e-6)
    eps = profile["axial_force_strain"] / EA                  # the stretch of the element
    assert np.allclose(profile["speed"], 10.0 * (1 + eps), rtol=1e-9)
    # the sag is the lowest point and the shape is symmetric
    assert profile["ry"].min() == pytest.approx(SAG_MID, rel=1e-6)
    assert np.allclose(profile["ry"], profile["ry"][::-1], atol=1e-9)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("kind", "converged", "v0", "v0_target", "newton_iterations", "wall_time_s"):
        assert key in summary
    assert summary["kind"] == "stationary" and summary["converged"] is True
    assert summary["v0"] == summary["v0_target"] == 10.0
    assert summary["lowest_eigenvalue"] > 0.0


def test_steady_run_example_stays_in_its_stationary_state(tmp_path):
    """(d): started from the stationary state (v0 = 10 m/s, gravity), 50 trapezoidal steps
    leave the probe at midspan where it was to round-off (measured: identical digits), at
    the exact catenary sag; the energies are constant; the frames and the .pvd series exist
    and parse."""
    out = run("moving_string_steady_run", tmp_path)
    header, history = read_csv(out / "history.csv")
    assert header[0] == "t"
    assert {"mid.rx", "mid.ry", "mid.speed", "kinetic_energy", "strain_energy",
            "gravity_energy"} <= set(header)
    t = history["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.1) and len(t) == 51
    for name in ("mid.rx", "mid.ry", "mid.speed"):
        values = history[name]
        assert np.ptp(values) <= 1e-12 * max(1.0, np.abs(values).max())
    assert history["mid.ry"][0] == pytest.approx(SAG_MID, rel=1e-6)
    assert history["mid.rx"][0] == pytest.approx(SAG_MID_RX, abs=1e-9)
    assert history["mid.speed"][0] == pytest.approx(SAG_MID_SPEED, rel=1e-6)
    for name in ("kinetic_energy", "strain_energy", "gravity_energy"):
        assert np.ptp(history[name]) <= 1e-10 * np.abs(history[name]).max()
    # kinetic energy of the material flowing through at |v0 r'|: 1/2 rhoA int (v0 (1+eps))^2 dx
    assert history["kinetic_energy"][0] == pytest.approx(0.5 * RHOA * SAG_MID_SPEED**2 * L,
                                                          rel=2e-3)
    # nothing moves: the round-off of the time-error estimate is no oversized step
    assert json.loads((out / "summary.json").read_text())["warnings"] == []

    root = ET.parse(out / "belt.pvd").getroot()
    datasets = root.findall("./Collection/DataSet")
    assert len(datasets) >= 6
    times = [float(d.get("timestep")) for d in datasets]
    assert times == sorted(times) and times[0] == 0.0 and times[-1] == pytest.approx(0.1)
    frames = sorted((out / "frames").glob("*.vtu"))
    assert len(frames) == len(datasets)
    for d in datasets:                      # relative to the .pvd, as ParaView reads them
        assert (out / d.get("file")).is_file()
    first, final = meshio.read(frames[0]), meshio.read(frames[-1])
    assert np.abs(first.points - final.points).max() < 1e-12
    assert final.points[:, 1].min() == pytest.approx(SAG_MID, rel=1e-6)
    for frame in frames:
        ET.parse(frame)                                   # well-formed XML
    summary = json.loads((out / "summary.json").read_text())
    for key in ("kind", "converged", "t", "steps", "newton_iterations", "scheme"):
        assert key in summary
    assert summary["kind"] == "dynamic" and summary["converged"] is True
    assert summary["steps"] == 50 and summary["t"] == pytest.approx(0.1)
    header, profile = read_csv(out / "profile.csv")
    assert "speed" in header
