"""Self-checks that flag a wrong state (``skfem_belt.diagnostics``, issue 21): each triggered
on a scene built for it and absent on the paper's drive, read back from summary.json and
history.csv as a user's tools do.

- the deepest penetration (history column max_penetration, summary value, warning above
  10 % of the thickness naming the pulley and the time);
- the regularised stick law's creep against Euler's elastic creep;
- the vector law's normal friction;
- friction power with no load to transmit and a free pulley faster than kinematics allows
  (a dynamic run's steady window)."""
import csv
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt import diagnostics

DRIVE = Path(__file__).resolve().parent.parent / "examples" / "paper_belt_drive_ale.toml"


def drive_data(kind="stationary", torque=3.0, mesh=None):
    """The paper's drive (transport elements, 12 rad/s), steady, loaded by ``torque``."""
    data = tomllib.loads(DRIVE.read_text())
    if kind == "stationary":
        for key in ("t_end", "dt", "scheme", "rho_inf", "output_every", "initial"):
            data["analysis"].pop(key, None)
    data["analysis"]["kind"] = kind
    if torque:
        data["pulley"][1]["load_torque"] = torque
    if mesh is not None:
        data["mesh"] = dict(mesh)
    return data


def run(data, out):
    sb.run(sb.Scene.from_dict(data, source=DRIVE), out=out)
    return json.loads((out / "summary.json").read_text())


def history(out):
    with open(out / "history.csv") as file:
        rows = list(csv.DictReader(file))
    return {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The paper's stationary drive at 3 N m: none of the new checks fires."""
    return run(drive_data(), tmp_path_factory.mktemp("clean"))


def test_the_paper_drive_gives_none_of_the_new_warnings(clean):
    assert clean["warnings"] == []
    # 0.11 mm into the driven pulley, 1.1 % of the 10 mm belt
    assert 0.0 < clean["max_penetration"] < 0.02 * 0.01
    assert clean["max_penetration_at"]["pulley"] in ("driver", "driven")


def test_a_soft_penalty_is_a_deep_penetration(tmp_path):
    """c_c 100 times softer: the belt sinks 10 times the paper's depth into its pulleys, 11 %
    of its thickness (the pressure p = c_c g stays)."""
    data = drive_data()
    data["contact"]["c_c"] = 1e6
    summary = run(data, tmp_path)
    depth = summary["max_penetration"]
    assert depth > 0.1 * 0.01
    (message,) = [w for w in summary["warnings"] if "penetrates" in w]
    assert f"pulley {summary['max_penetration_at']['pulley']}" in message
    assert f"{1e3 * depth:.3g} mm in the solved state" in message


def test_a_dynamic_run_records_and_warns_its_deepest_penetration(tmp_path):
    """The history column holds each row's deepest penetration; summary.json its largest,
    with the pulley and time, and the warning names them.  A short run of the paper's drive
    with a soft penalty (c_c = 1e6: the belt sinks in as the shift pretensions it)."""
    data = drive_data("dynamic", torque=0.0)
    data["analysis"].update(t_end=0.05, output_every=100)
    data["contact"]["c_c"] = 1e6
    out = tmp_path / "soft"
    summary = run(data, out)
    h = history(out)
    deepest = int(np.argmax(h["max_penetration"]))
    assert summary["max_penetration"] == pytest.approx(h["max_penetration"][deepest], rel=1e-9)
    assert summary["max_penetration_at"]["t"] == pytest.approx(h["t"][deepest], rel=1e-9)
    assert summary["max_penetration"] > 0.1 * 0.01
    where = summary["max_penetration_at"]
    (message,) = [w for w in summary["warnings"] if "penetrates" in w]
    assert f"pulley {where['pulley']}" in message and f"t = {where['t']:.4g} s" in message
    paper = drive_data("dynamic", torque=0.0)
    paper["analysis"].update(t_end=0.05, output_every=100)
    clean = run(paper, tmp_path / "paper")
    assert not any("penetrates" in w for w in clean["warnings"])
    assert 0.0 < clean["max_penetration"] < 0.1 * 0.01


def steel_band(c_cT):
    """A thin steel band (E = 2e11 Pa, H = 0.5 mm) on the paper's pulleys, 2 N m, pretensioned
    by a 3.2 um shift, the penalty 1e9 N/m^3: a belt 1000 times stiffer along its length,
    whose elastic creep (3e-6 m/s) the regularised stick law at c_cT = 1e7 exceeds 30 times."""
    data = drive_data(torque=2.0, mesh={"contact_size": 0.01, "span_size": 0.05})
    data["belt"].update(E=2e11, thickness=0.5e-3)
    data["pulley"][0]["shift"] = [-3.2e-6, 0.0]
    data["contact"].update(c_c=1e9, c_cT=c_cT)
    return data


def test_a_creep_set_by_the_regularisation_is_warned_about(tmp_path, clean):
    summary = run(steel_band(1e7), tmp_path)
    messages = [w for w in summary["warnings"] if "regularised stick law" in w]
    assert len(messages) == 2                               # both pulleys pass the load
    for message in messages:
        assert "c_cT = 1e+07" in message and "raise c_cT above" in message
        ratio = float(message.split(" times the elastic creep")[0].split(", ")[-1])
        assert ratio > 10.0                                  # measured 29 and 30
        assert float(message.split("raise c_cT above ")[1].split(" ")[0]) > 1e9
    assert not any("regularised stick law" in w for w in clean["warnings"])


def test_the_vector_laws_normal_friction_on_a_fast_drive_is_warned_about(tmp_path, clean):
    """Driver at 50 rad/s, unloaded: the normal friction is -19 % and -26 % of the normal
    force on driver and driven pulley (at 12 rad/s and 3 N m: -4.7 % and -6.8 %); the
    tangential law has none."""
    data = drive_data(torque=0.0)
    data["pulley"][0]["omega"] = {"times": [0.05, 0.6], "values": [0.0, 50.0]}
    summary = run(data, tmp_path / "vector")
    messages = [w for w in summary["warnings"] if "normal part" in w]
    assert len(messages) == 2
    shares = [float(m.split(" is ")[1].split("%")[0]) for m in messages]
    assert all(share < -10.0 for share in shares)
    data["contact"]["friction"] = "tangential"
    tangential = run(data, tmp_path / "tangential")
    assert not any("normal part" in w for w in tangential["warnings"])
    assert not any("normal part" in w for w in clean["warnings"])


def overspeeding_start(tmp_path, omega_driven):
    """The paper's drive, unloaded, from its steady state at 12 rad/s with the driven pulley
    set turning at ``omega_driven``: the belt slips on it until friction has brought it
    back, dissipating the difference's kinetic energy."""
    data = drive_data(torque=0.0)
    data["path"]["stress_free"] = "straight"
    data["pulley"][0].update(omega=12.0, shift_times=[0.0, 0.0])
    steady = tmp_path / "steady"
    run(data, steady)
    state = dict(np.load(steady / "state.npz"))
    model = sb.build_model(sb.Scene.from_dict(data, source=DRIVE))
    drive = model.term_of(sb.pulleys.Pulleys)
    state["v"][drive.dofs()[0]] = omega_driven
    np.savez(tmp_path / "start.npz", **state)
    data["analysis"] = {**tomllib.loads(DRIVE.read_text())["analysis"], "t_end": 0.05,
                        "initial": "file", "initial_state": str(tmp_path / "start.npz")}
    out = tmp_path / f"run_{omega_driven:g}"
    return run(data, out), history(out)


def test_a_free_pulley_faster_than_the_belt_is_warned_about(tmp_path):
    """(The friction it dissipates while slowing down, 2.6 W by its work column, stays below
    the idle bound, 0.1 of tension times belt speed: the kinetic energy it gives up goes mostly
    into the belt; the sampled power column, aliased, read 10.5 W.)"""
    summary, h = overspeeding_start(tmp_path, 14.0)
    assert np.mean(h["driven.omega"]) > 13.0
    assert any("the free pulley driven turns at" in w for w in summary["warnings"])


def test_the_same_start_at_the_belts_speed_is_clean(tmp_path):
    summary, h = overspeeding_start(tmp_path, 12.0)
    assert not any("free pulley" in w or "spurious" in w for w in summary["warnings"])


def test_the_steady_window_starts_at_the_last_change_of_a_prescribed_input():
    """The paper's drive: after its spin-up (0.05-0.6 s) a free pulley lagging or catching up
    is no spurious state; the same rows with the driven pulley 5 % fast for the last 0.4 s
    are."""
    model = sb.build_model(sb.load_scene(DRIVE))
    q = model.expand(model.initial())
    t = np.linspace(0.0, 1.0, 401)
    driver = np.interp(t, [0.05, 0.6], [0.0, 12.0])
    rows = {"t": t, "driver.omega": driver, "driven.omega": np.interp(t, [0.05, 0.7], [0.0, 12.0]),
            "friction_work": -0.7 * t, "load_work": np.zeros(t.size),
            "damping_work": np.zeros(t.size)}

    class History(dict):
        def __len__(self):
            return t.size

    assert diagnostics.steady_window(model, History(rows), q) == []
    rows["driven.omega"] = np.where(t > 0.6, 12.6, rows["driven.omega"])
    rows["friction_work"] = np.zeros(t.size)         # the reference state has no tension
    (message,) = diagnostics.steady_window(model, History(rows), q)
    mean = np.mean(rows["driven.omega"][t >= 0.6])
    assert f"from t = 0.6 s to 1 s the free pulley driven turns at {mean:.4g} rad/s" in message
    # 20 W of friction sustained with no load: a belt slipping with nothing to transmit
    rows["driven.omega"] = np.where(t > 0.6, 12.0, rows["driven.omega"])
    rows["friction_work"] = -20.0 * t
    (message,) = diagnostics.steady_window(model, History(rows), q)
    assert "dissipates 20 W of friction power on average" in message
    assert "spurious dissipative state" in message
