"""The balance laws on the outputs of a dynamic run (``skfem_belt.balance``), read as a user
reads them: history.csv with the csv module, summary.json with json, the run a subprocess of
the CLI.

The run: the paper's standard-element drive (examples/paper_belt_drive_standard.toml, dt =
0.5 ms) with a load torque ramped 0 -> 3 N m and a bearing damping of 0.05 N m s on the driven
pulley (I = 0.25 kg m^2), the driver's shift, spin-up and the release of the stress-free
curvature all ramped over 0-1 s, so that no kink restarts the scheme within the 0.1 s run
(a restart replaces the acceleration the scheme carries, which the pulley's impulse identity
below does not see).
"""
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
INERTIA = 0.25
DRIVE = ["--set", "analysis.t_end=0.1",
         "--set", "pulley.driver.omega={times = [0.0, 1.0], values = [0.0, 20.0]}",
         "--set", "pulley.driver.shift_times=[0.0, 1.0]",
         "--set", "path.release_times=[0.0, 1.0]",
         "--set", "pulley.driven.load_torque={times = [0.0, 1.0], values = [0.0, 30.0]}",
         "--set", "pulley.driven.damping=0.05"]


def run(out, *options):
    subprocess.run([sys.executable, "-m", "skfem_belt.cli", "run",
                    str(ROOT / "examples" / "paper_belt_drive_standard.toml"), "--out", str(out),
                    "--quiet", *options], check=False, capture_output=True, text=True)
    with open(out / "history.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    history = {name: np.array([float(row[name]) for row in rows]) for name in rows[0]}
    return history, json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    return run(tmp_path_factory.mktemp("balance"), *DRIVE)


def test_the_driven_pulley_obeys_its_equation_on_the_history(drive):
    """I (omega_N - omega_0) = sum over the steps of dt (torque - load_torque -
    damping_torque): the columns hold what the scheme applied over each step (its
    evaluation point), the identity holds up to h I |a_N - a_0| (the scheme's accelerations at
    the ends).  The torque sampled at the step's end (torque_end) misses it by far more."""
    h, _ = drive
    applied = h["driven.torque"] - h["driven.load_torque"] - h["driven.damping_torque"]
    impulse = np.sum(h["dt"][1:] * applied[1:])
    change = INERTIA * (h["driven.omega"][-1] - h["driven.omega"][0])
    assert change > 0.05
    assert abs(impulse - change) < 1e-3 * change
    ends = np.sum(h["dt"][1:] * (h["driven.torque_end"] - h["driven.load_torque"]
                                 - h["driven.damping_torque"])[1:])
    assert abs(ends - change) > 3e-3 * change        # the column this replaces, for scale
    assert np.max(h["driven.load_torque"]) > 2.0     # a load that matters (ramp to 3 N m)


def test_the_energy_balance_closes_at_every_row(drive):
    """sum of the *_energy columns - its initial value = sum of the *_work columns at every
    row, to 1e-4 of the input work; every named work is there."""
    h, summary = drive
    energy = sum(v for k, v in h.items() if k.endswith("_energy"))
    work = sum(v for k, v in h.items() if k.endswith("_work"))
    for name in ("drive_work", "shift_work", "load_work", "damping_work", "friction_work",
                 "release_work", "numerical_work"):
        assert name in h
    input_work = summary["balance"]["input_work_J"]
    assert input_work > 0.1
    assert np.max(np.abs(energy - energy[0] - work)) < 1e-4 * input_work
    assert h["friction_work"][-1] < 0.0 and h["damping_work"][-1] < 0.0
    assert h["load_work"][-1] < 0.0 and h["release_work"][-1] > 0.0
    assert np.all(np.diff(h["friction_work"]) <= 0.0)      # dissipation, at every step


def test_the_powers_integrate_to_the_works(drive):
    """Each power column integrates to its work within 1 % (friction_power is the dissipated
    power, load_power the load's and the bearing's together, both taken out): summed over the
    steps (a row holds its step's value), and by the trapezoid rule, which differs from that
    sum by (dt_N P_N - dt_1 P_0) / 2, half a step at the ends (1.4 % for the friction power
    here, which grows over this short run)."""
    h, _ = drive
    t, dt = h["t"], h["dt"]
    pairs = [("drive_power", h["drive_work"]), ("shift_power", h["shift_work"]),
             ("friction_power", -h["friction_work"]),
             ("load_power", h["load_work"] + h["damping_work"])]
    for power, work in pairs:
        P = h[power]
        assert abs(work[-1]) > 1e-3
        assert np.sum(dt[1:] * P[1:]) == pytest.approx(work[-1], rel=1e-2), power
        ends = 0.5 * (dt[-1] * abs(P[-1]) + dt[1] * abs(P[0]))
        assert abs(np.trapezoid(P, t) - work[-1]) < 1e-2 * abs(work[-1]) + ends, power


def test_the_summary_reports_the_balance(drive):
    """summary.json "balance": final energies and works as in the last history row, the
    residual (energies' change less works) far below the input, and the numerical share; the
    warning on a numerical work above 1 % of the input exactly when it is."""
    h, summary = drive
    balance = summary["balance"]
    for name, value in balance["energies_J"].items():
        assert value == pytest.approx(h[name][-1], rel=1e-9, abs=1e-12)
    for name, value in balance["works_J"].items():
        assert value == pytest.approx(h[name][-1], rel=1e-9, abs=1e-12)
    assert abs(balance["residual_J"]) < 1e-4 * balance["input_work_J"]
    share = balance["works_J"]["numerical_work"] / balance["input_work_J"]
    assert balance["numerical_share"] == pytest.approx(share, rel=1e-9)
    warned = any("numerical_work" in w for w in summary["warnings"])
    assert warned == (abs(share) > 0.01)


UNSTABLE = ["--set", 'analysis.scheme="newmark"', "--set", "analysis.beta=0.05",
            "--set", "analysis.t_end=0.005"]


def test_a_step_that_adds_energy_is_rejected(tmp_path):
    """Newmark with beta = 0.05 is stable only for omega h < 1 / sqrt(1/4 - beta) = 2.2; the
    belt's axial modes (about 1e4 rad/s on the 60-element mesh) at dt = 0.5 ms are beyond it,
    and without the check the energy grew to 1e15 J within 0.005 s (1.7e16 J by 0.01 s), Newton converging at
    every step.  The steps that add energy are retried shorter: the stored energy stays
    within the work put in and the scheme's own share, which the summary warns about."""
    h, summary = run(tmp_path, *UNSTABLE)
    assert summary["converged"]
    assert summary["stats"]["rejections"].get("energy_gain", 0) > 0
    energy = sum(v for k, v in h.items() if k.endswith("_energy"))
    put_in = sum(np.maximum(v, 0.0) for k, v in h.items()
                 if k.endswith("_work") and k != "numerical_work")
    assert np.max(energy - energy[0]) < 2.0 * np.max(put_in)
    assert any("numerical_work" in w for w in summary["warnings"])


def test_a_run_that_cannot_go_on_without_adding_energy_says_why(tmp_path):
    """The same scheme with dt_min = dt / 2: no step it may take is stable, so the run stops
    at once, with one line that says the scheme adds energy (exit status 1, partial
    results)."""
    done = subprocess.run([sys.executable, "-m", "skfem_belt.cli", "run",
                           str(ROOT / "examples" / "paper_belt_drive_standard.toml"), "--out",
                           str(tmp_path), "--quiet", *UNSTABLE, "--set", "analysis.dt_min=2.5e-4"],
                          capture_output=True, text=True)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "adds energy from nowhere" in lines[0]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "adds energy from nowhere" in summary["error"]
