"""Studies: ``skfem-belt sweep`` in local processes and on a Dask cluster the test starts,
and ``sb.sweep`` from Python.  Tiny cases: static 8-element cantilevers, 4-step belt drives."""
import csv
import subprocess
import sys
from pathlib import Path

import pytest

import skfem_belt as sb
from skfem_belt.study import StudyError, cases, parse_param

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "examples" / "cantilever_tip_load.toml"
DRIVE = ROOT / "examples" / "paper_belt_drive_ale.toml"
SMALL = ["--set", "mesh.elements=8", "--set", "analysis.load_steps=2"]
COMMAND = [str(Path(sys.executable).parent / "skfem-belt")]


def cli(*args, timeout=300):
    return subprocess.run(COMMAND + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


def read_table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_parse_param_and_the_product():
    assert parse_param("contact.mu=0.3,0.6") == ("contact.mu", [0.3, 0.6])
    assert parse_param("pulley.driver.shift=[0, 0],[-0.001, 0]") == (
        "pulley.driver.shift", [[0, 0], [-0.001, 0]])
    assert parse_param("analysis.scheme=hht,newmark")[1] == ["hht", "newmark"]
    with pytest.raises(StudyError, match="key=v1,v2"):
        parse_param("contact.mu")
    product = cases({"a.b": [1, 2], "c.d": ["x", "y", "z"]})
    assert len(product) == 6 and product[1].values == {"a.b": 1, "c.d": "y"}
    assert len({case.name for case in product}) == 6


def test_local_sweep_2x2_through_the_command_line(tmp_path):
    out = tmp_path / "study"
    done = cli("sweep", STATIC, *SMALL, "--param", "load[0].force=[0.0, -1.0],[0.0, -2.0]",
               "--param", "belt.EI=1.0,2.0", "--out", out, "--workers", 2)
    assert done.returncode == 0, done.stderr
    rows = read_table(out / "sweep.csv")
    assert len(rows) == 4
    for column in ("case", "load[0].force", "belt.EI", "status", "wall_time_s", "converged",
                   "newton_iterations"):
        assert column in rows[0]
    assert all(r["status"] == "ok" for r in rows)
    assert [r["belt.EI"] for r in rows] == ["1.0", "2.0", "1.0", "2.0"]
    for row in rows:
        assert (out / row["case"] / "summary.json").exists()
        assert int(row["warnings"]) == (row["first_warning"] != "")
    # the study's folder: plot draws the study, render names a case to render instead
    plotted = cli("plot", out)
    assert plotted.returncode == 0, plotted.stderr
    assert (out / "sweep.png").stat().st_size > 10_000
    rendered = cli("render", out)
    assert rendered.returncode == 2 and len(rendered.stderr.splitlines()) == 1, rendered.stderr
    assert rows[0]["case"] in rendered.stderr


def test_a_failed_case_has_its_reason_and_the_others_run(tmp_path):
    """From Python: the table is a DataFrame; belt.EI = -1 fails the schema, the rest run."""
    table = sb.sweep(STATIC, {"belt.EI": [1.0, -1.0, 2.0]}, tmp_path / "study",
                     overrides=["mesh.elements=8", "analysis.load_steps=2"], workers=2)
    pandas = pytest.importorskip("pandas")
    assert isinstance(table, pandas.DataFrame)
    status = dict(zip(table["belt.EI"], table["status"]))
    assert status[1.0] == "ok" and status[2.0] == "ok"
    assert "belt.EI" in status[-1.0] and "\n" not in status[-1.0]
    assert len(read_table(tmp_path / "study" / "sweep.csv")) == 3


def test_scheduler_without_dask_is_one_line(tmp_path):
    script = ("import sys; sys.modules['distributed'] = None\n"
              "from skfem_belt.cli import main\n"
              f"sys.exit(main(['sweep', {str(STATIC)!r}, '--param', 'belt.EI=1.0', "
              f"'--out', {str(tmp_path / 'study')!r}, '--scheduler', 'tcp://127.0.0.1:1']))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert "pip install" in done.stderr and len(done.stderr.strip().splitlines()) == 1


CLUSTER = """
import sys, time
from distributed import LocalCluster
cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                       dashboard_address=None)
print(cluster.scheduler_address, flush=True)
sys.stdin.read()                     # until the test closes stdin
cluster.close()
"""


def test_sweep_on_a_local_dask_cluster(tmp_path):
    """Two 4-step belt-drive cases on a Dask cluster: the table has each pulley's omega and
    torque at the end."""
    pytest.importorskip("distributed")
    cluster = subprocess.Popen([sys.executable, "-c", CLUSTER], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, text=True)
    try:
        address = cluster.stdout.readline().strip()
        assert address.startswith("tcp://")
        out = tmp_path / "study"
        done = cli("sweep", DRIVE, "--param", "pulley.driven.inertia=0.25,0.5",
                   "--set", "analysis.t_end=0.01", "--set", "analysis.output_every=100",
                   "--out", out, "--scheduler", address)
        assert done.returncode == 0, done.stderr
        rows = read_table(out / "sweep.csv")
        assert [r["status"] for r in rows] == ["ok", "ok"]
        for name in ("driver", "driven"):
            for quantity in ("omega", "torque"):
                assert f"{name}.{quantity}" in rows[0]
        assert float(rows[0]["t"]) == pytest.approx(0.01)
    finally:
        cluster.stdin.close()
        cluster.wait(timeout=60)


TIP = (0.839358279, -0.493457480)    # the inextensible elastica's tip (the example's header)


def tip(folder):
    with open(folder / "nodes.csv") as f:
        last = list(csv.DictReader(f))[-1]
    return float(last["rx"]), float(last["ry"])


def test_variants_in_this_process_match_local_processes(tmp_path):
    """A list of variants (no product; ``mesh`` replaces the whole table) in this process
    (workers=0): each case has its own changes, and the numbers equal those of local
    processes."""
    variants = [{"mesh": {"elements": 32}}, {"load[0].force": [0.0, 0.0]}]
    here = sb.sweep(STATIC, variants, tmp_path / "here", workers=0, overrides=SMALL[1::2])
    there = sb.sweep(STATIC, variants, tmp_path / "there", workers=2, overrides=SMALL[1::2])
    rows = here.to_dict("records") if hasattr(here, "to_dict") else here
    others = there.to_dict("records") if hasattr(there, "to_dict") else there
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert [r["failure"] for r in rows] == ["", ""]
    assert [r["newton_iterations"] for r in rows] == [r["newton_iterations"] for r in others]
    assert all(r["cpu_time_s"] > 0 for r in rows)
    fine, unloaded = (tmp_path / "here" / r["case"] for r in rows)
    assert len(read_table(fine / "nodes.csv")) == 33          # the variant's own mesh
    assert len(read_table(unloaded / "nodes.csv")) == 9       # the overrides' 8 elements
    assert tip(fine) == pytest.approx(TIP, abs=1e-5)
    assert tip(unloaded) == pytest.approx((1.0, 0.0), abs=1e-12)
    assert tip(fine) == pytest.approx(tip(tmp_path / "there" / others[0]["case"]), abs=1e-12)


def test_failures_are_told_apart(tmp_path, monkeypatch):
    """``failure``: "refused" by the schema, "stopped" by the solver (a load beyond the
    capstan limit of the paper drive: no steady state), "crashed" (a bug)."""
    stopped = sb.sweep(DRIVE, [{"analysis": {"kind": "stationary"}, "contact.mu": 0.3,
                                "pulley.driven.load_torque": 10.0}, {"belt.E": -1.0}],
                       tmp_path / "study", workers=0)
    rows = stopped.to_dict("records") if hasattr(stopped, "to_dict") else stopped
    assert [r["failure"] for r in rows] == ["stopped", "refused"]
    assert "exceeds what friction transmits" in rows[0]["status"]

    def bug(scene, out):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("skfem_belt.study.run", bug)
    crashed = sb.sweep(STATIC, {"belt.EI": [1.0]}, tmp_path / "bug", workers=0)
    row = (crashed.to_dict("records") if hasattr(crashed, "to_dict") else crashed)[0]
    assert row["failure"] == "crashed" and row["status"] == "ZeroDivisionError: a bug"


def test_ctrl_c_in_this_process_stops_the_study(tmp_path, monkeypatch):
    """In this process the run takes the Ctrl-C (it stops after its step and says
    "interrupted"): the study stops too, with the interrupted case in the table."""
    from skfem_belt.analyses import Result, RunInterrupted

    def interrupted(scene, out):
        summary = {"kind": "static", "converged": False, "interrupted": True}
        raise RunInterrupted("interrupted", Result("static", False, summary, None, None,
                                                   out=Path(out)))

    monkeypatch.setattr("skfem_belt.study.run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sb.sweep(STATIC, {"belt.EI": [1.0, 2.0, 3.0]}, tmp_path / "study", workers=0)
    rows = read_table(tmp_path / "study" / "sweep.csv")
    assert [(r["belt.EI"], r["status"], r["failure"]) for r in rows] == [
        ("1.0", "interrupted", "stopped")]
