"""Scene checking and the command line: bad input is refused before anything runs (exit 2)."""
import csv
import json

import meshio
import numpy as np
import pytest

from skfem_belt import Scene, SceneError
from skfem_belt.cli import main

GOOD = """
[belt]
E = 2.07e11
density = 7850.0
width = 0.1
thickness = 0.1

[path]
kind = "line"
start = [0.0, 0.0]
end = [2.0, 0.0]

[mesh]
elements = 4

[[support]]
at = "start"
fix = ["rx", "ry", "drx", "dry"]

[[load]]
at = "end"
force = [0.0, -1.0e6]
moment = 0.0

[gravity]
g = [0.0, -9.81]

[analysis]
kind = "static"
load_steps = 4

[output]
dir = "out"
"""


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def run_cli(tmp_path, text, capsys):
    code = main(["run", write(tmp_path, text), "--out", str(tmp_path / "out"), "--quiet"])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("old, new, key, value", [
    ("E = 2.07e11", "E = -1.0", "belt.E", "-1.0"),
    ("thickness = 0.1", "thickness = 0.0", "belt.thickness", "0.0"),
    ("width = 0.1", "width = 0.1\ncolour = 3", "belt.colour", "3"),
    ("elements = 4", "elements = 4.5", "mesh.elements", "4.5"),
    ("elements = 4", "elements = 0", "mesh.elements", "0"),
    ('end = [2.0, 0.0]', 'end = [0.0, 0.0]', "path", "distinct"),
    ('end = [2.0, 0.0]', 'end = [2.0]', "path.end", "[2.0]"),
    ('fix = ["rx", "ry", "drx", "dry"]', 'fix = ["rx", "rz"]', "support[0].fix", "rz"),
    ('kind = "static"', 'kind = "transient"', "analysis.kind", "transient"),
    ("load_steps = 4", 'load_steps = "four"', "analysis.load_steps", "four"),
    ('at = "end"', 'at = 0.3', "load[0].at", "0.3"),
    ("density = 7850.0\n", "", "belt.density", "missing"),
    ("[gravity]\ng = [0.0, -9.81]", "[gravity]\ng = [0.0, nan]", "gravity.g[1]", "nan"),
    ("[output]", "[outputs]", "outputs", "unknown table"),
])
def test_bad_scene_exits_2_naming_key_and_value(tmp_path, capsys, old, new, key, value):
    """Each kind of mistake gives one line naming the key and the value, exit code 2."""
    assert old in GOOD
    code, err = run_cli(tmp_path, GOOD.replace(old, new, 1), capsys)
    assert code == 2
    assert key in err and value in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_invalid_toml_and_missing_file(tmp_path, capsys):
    code, err = run_cli(tmp_path, "[belt\nE = 1", capsys)
    assert code == 2 and "not valid TOML" in err
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read scene" in capsys.readouterr().err


def test_help_documents_the_scene_format(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for name in ("[belt]", "[path]", "[mesh]", "[[support]]", "[[load]]", "[gravity]",
                 "[analysis]", "[output]", "thickness", "displacement", "load_steps", "Pa"):
        assert name in text


def test_run_writes_the_contract_files(tmp_path, capsys):
    """summary.json, nodes.csv, profile.csv and a meshio-readable .vtu with the fixed names."""
    code, _ = run_cli(tmp_path, GOOD, capsys)
    assert code == 0
    out = tmp_path / "out"
    summary = json.loads((out / "summary.json").read_text())
    for key in ("kind", "converged", "wall_time_s", "newton_iterations", "scene"):
        assert key in summary
    assert summary["kind"] == "static" and summary["converged"] is True
    assert summary["scene"]["belt"]["E"] == 2.07e11
    with open(out / "nodes.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["x", "rx", "ry", "drx", "dry"]
    x = np.array([float(r[0]) for r in rows[1:]])
    assert x.size == 5 and np.all(np.diff(x) > 0) and x[-1] == pytest.approx(2.0)
    with open(out / "profile.csv") as f:
        header = next(csv.reader(f))
    assert header[:8] == ["x", "rx", "ry", "axial_force", "bending_moment", "curvature",
                          "axial_force_strain", "bending_moment_strain"]
    vtu = meshio.read(out / "belt.vtu")
    assert vtu.points.shape[0] > 4 * 8
    assert "axial_force" in vtu.point_data


def test_tip_load_beam_theory_small_deflection(tmp_path, capsys):
    """Units end to end: a steel cantilever 2 m long, 0.1 x 0.1 m, under a 10 kN tip load
    deflects P L^3 / (3 EI) = 15.46 mm by linear theory; the elastica agrees to 0.1 %."""
    text = GOOD.replace("[gravity]\ng = [0.0, -9.81]\n", "").replace("-1.0e6", "-1.0e4")
    code, _ = run_cli(tmp_path, text, capsys)
    assert code == 0
    tip = np.loadtxt(tmp_path / "out" / "nodes.csv", delimiter=",", skiprows=1)[-1]
    EI = 2.07e11 * 0.1 * 0.1**3 / 12
    linear = 1.0e4 * 2.0**3 / (3 * EI)
    assert -tip[2] == pytest.approx(linear, rel=1e-3)
    assert -tip[2] < linear        # the large-deflection elastica is stiffer than linear theory


def test_scene_from_dict_and_errors_in_python():
    data = {"belt": {"EA": 1.0, "EI": 1.0, "rhoA": 1.0}, "path": {"kind": "line",
            "start": [0, 0], "end": [1, 0]}, "mesh": {"elements": 2}}
    scene = Scene.from_dict(data)
    assert scene["analysis"]["kind"] == "static" and scene["support"] == []
    with pytest.raises(SceneError, match="mesh: give exactly one"):
        Scene.from_dict({**data, "mesh": {"elements": 2, "element_size": 0.1}})


def test_solver_failure_keeps_last_state_and_exits_1(tmp_path, capsys):
    """A belt that is not held has a singular tangent: exit 1, message, files on disk."""
    text = GOOD.replace('fix = ["rx", "ry", "drx", "dry"]', 'fix = ["ry"]')
    code, err = run_cli(tmp_path, text, capsys)
    assert code == 1
    assert "singular" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["converged"] is False and "error" in summary
    assert (tmp_path / "out" / "nodes.csv").exists()


def test_switching_the_analysis_kind_drops_the_keys_of_the_old_kind(capsys):
    """The paper's dynamic drive as a stationary analysis: its time-stepping keys are dropped
    with one note; a key set alongside that the new kind does not use is still refused."""
    from pathlib import Path
    drive = Path(__file__).resolve().parents[1] / "examples" / "paper_belt_drive_ale.toml"
    scene = Scene.from_file(drive, overrides=[("analysis.kind", "stationary")])
    assert scene["analysis"]["kind"] == "stationary" and "t_end" not in scene["analysis"]
    notes = capsys.readouterr().err.splitlines()
    assert len(notes) == 1 and "analysis.kind" in notes[0] and "t_end" in notes[0]
    assert main(["check", str(drive), "--set", "analysis.kind=stationary",
                 "--set", "analysis.dt=0.1"]) == 2
    assert "analysis.dt = 0.1: unknown key" in capsys.readouterr().err
    with pytest.raises(SceneError, match="analysis.t_end = 1: unknown key"):
        Scene.from_dict({**Scene.from_file(drive).data, "analysis": {"kind": "static",
                                                                     "t_end": 1}})


def test_a_missing_file_names_each_folder_looked_in_once(tmp_path, monkeypatch, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(GOOD.replace("[mesh]\nelements = 4", '[mesh]\nfile = "nope.vtu"'))
    monkeypatch.chdir(tmp_path)                 # the scene's folder is the working directory
    assert main(["check", "scene.toml"]) == 2
    line = capsys.readouterr().err.strip()
    looked = line.split("looked in ")[1].rstrip(")").split(", ")
    assert len(looked) == len(set(looked)) == 2 and str(tmp_path.resolve()) in looked, line
