"""The table of output columns (``skfem_belt.columns``): every column and value a run writes
is in it, docs/columns.md is made from it, and the command line prints it.  Read as a user's
tools read the files: csv and json readers, pyvista, the CLI in a subprocess."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import pyvista as pv

from skfem_belt import columns
from skfem_belt.columns import (BELT_VTU, HISTORY, NODES, PROFILE, PULLEYS_VTU, SUMMARY, SWEEP,
                                find)

ROOT = Path(__file__).resolve().parents[1]
COMMAND = [str(Path(sys.executable).parent / "skfem-belt")]


def cli(*args):
    return subprocess.run(COMMAND + [str(a) for a in args], capture_output=True, text=True,
                          timeout=300)


def header(path):
    with open(path) as file:
        return next(csv.reader(file))


def unknown(names, file):
    return [name for name in names if find(name, file) is None]


def assert_run_registered(out):
    """Every column of the run's CSV files, value of its summary and array of its .vtu files
    is in the table for that file."""
    for file in (HISTORY, PROFILE, NODES):
        if (out / file).exists():
            assert unknown(header(out / file), file) == [], file
    summary = json.loads((out / SUMMARY).read_text())
    assert unknown(summary, SUMMARY) == []
    for file in (BELT_VTU, PULLEYS_VTU):
        if (out / file).exists():
            assert unknown(pv.read(out / file).point_data.keys(), file) == [], file


def test_the_docs_table_is_made_from_the_registry():
    assert (ROOT / "docs" / "columns.md").read_text() == columns.markdown(), \
        "docs/columns.md is out of date: skfem-belt columns --markdown > docs/columns.md"
    assert "docs/columns.md" in (ROOT / "README.md").read_text()


def test_the_command_line_prints_the_table():
    done = cli("columns")
    assert done.returncode == 0, done.stderr
    for column in columns.COLUMNS:
        assert column.name in done.stdout
    assert "skfem-belt columns" in cli("--help").stdout


def test_placeholders_match_what_a_scene_names_and_exact_names_come_first():
    assert find("driver.omega", HISTORY).name == "<pulley>.omega"
    assert find("tip.axial_force", HISTORY).name == "<probe>.<quantity>"
    assert find("kinetic_energy", HISTORY).name == "kinetic_energy"
    assert find("foundation_energy", HISTORY).name == "<term>_energy"
    assert find("axial_force", PROFILE).unit == "N"
    assert find("axial_force", NODES) is None          # a name is known per file
    assert columns.label("axial_force") == "axial force [N]"


@pytest.mark.parametrize("override", ["analysis.t_end=0.0075", "analysis.kind=stationary"])
def test_a_belt_drive_run_writes_only_registered_columns(tmp_path, override):
    """The paper drive, a few dynamic steps and its stationary state."""
    out = tmp_path / "drive"
    done = cli("run", ROOT / "examples" / "paper_belt_drive_ale.toml", "--out", out, "--quiet",
               "--set", override)
    assert done.returncode == 0, done.stderr
    assert_run_registered(out)
    assert (out / HISTORY).exists() == override.startswith("analysis.t_end")
    if (out / HISTORY).exists():
        assert len(header(out / HISTORY)) > 20


def test_a_static_run_and_a_sweep_write_only_registered_columns(tmp_path):
    scene = ROOT / "examples" / "cantilever_tip_moment.toml"
    done = cli("sweep", scene, "--param", "belt.EI=1.0,2.0", "--set", "mesh.elements=8",
               "--set", "analysis.load_steps=2", "--out", tmp_path / "study", "--workers", 0,
               "--quiet")
    assert done.returncode == 0, done.stderr
    names = header(tmp_path / "study" / SWEEP)
    swept = [name for name in names if find(name, SWEEP).name == "<parameter>"]
    assert swept == ["belt.EI"]
    with open(tmp_path / "study" / SWEEP) as file:
        rows = list(csv.DictReader(file))
    assert all(int(row["warnings"]) >= 0 for row in rows)
    for row in rows:
        assert_run_registered(tmp_path / "study" / row["case"])
