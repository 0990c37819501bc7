"""The balance laws on the outputs of the paper's transport-element drive, for several time
steps and spectral radii: the driven pulley's impulse identity on its history columns, the
energy balance of the work columns, the time scheme's own share (``skfem_belt.balance``).

The scene: examples/paper_belt_drive_ale.toml with a load torque ramped to 3 N m over
0.05-0.6 s and a bearing damping of 0.05 N m s on the driven pulley (I = 0.25 kg m^2), 1 s;
the same with a 4 N m load; and the shipped scene itself at its own step.

    python benchmarks/balance.py        writes benchmarks/reports/balance.md (a few minutes)
"""
import sys
import tempfile
from pathlib import Path

import numpy as np

from studies import elapsed, log, machine, run_variants, table

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "paper_belt_drive_ale.toml"
REPORT = Path(__file__).resolve().parent / "reports" / "balance.md"
INERTIA = 0.25
LOADED = {"pulley.driven.load_torque": {"times": [0.05, 0.6], "values": [0.0, 3.0]},
          "pulley.driven.damping": 0.05}
CASES = ([("loaded", dt, 0.8) for dt in (5e-3, 2.5e-3, 1.25e-3)]
         + [("loaded", 2.5e-3, rho) for rho in (0.5, 1.0)]
         + [("4 N m", 2.5e-3, 0.8), ("shipped", 2.5e-3, 0.8)])


def variant(kind, dt, rho_inf):
    out = {"analysis.dt": dt, "analysis.rho_inf": rho_inf}
    if kind == "4 N m":
        out["pulley.driven.load_torque"] = {"times": [0.05, 0.6], "values": [0.0, 4.0]}
    return dict(LOADED, **out) if kind == "loaded" else out


def measures(run):
    """What a row reports of one finished run."""
    h = run.tables["history"]
    t, dt = h["t"], h["dt"]
    change = INERTIA * (h["driven.omega"][-1] - h["driven.omega"][0])
    applied = h["driven.torque"] - h["driven.load_torque"] - h["driven.damping_torque"]
    at_end = h["driven.torque_end"] - h["driven.load_torque"] - h["driven.damping_torque"]
    energy = sum(v for k, v in h.items() if k.endswith("_energy"))
    work = sum(v for k, v in h.items() if k.endswith("_work"))
    balance = run.summary["balance"]
    input_work = balance["input_work_J"]
    # over 0.8-1 s, each row weighted by its step (a row holds its step's value): the
    # torque column's mean, and what the pulley's equation says it is
    first = np.flatnonzero(t >= 0.8)[0]

    def mean(y):
        return np.sum(dt[first + 1:] * y[first + 1:]) / (t[-1] - t[first])

    expected = (mean(h["driven.load_torque"] + h["driven.damping_torque"])
                + INERTIA * (h["driven.omega"][-1] - h["driven.omega"][first]) / (t[-1] - t[first]))
    return {"impulse": np.trapezoid(applied, t) / change - 1.0,
            "impulse_sum": np.sum(dt[1:] * applied[1:]) / change - 1.0,
            "impulse_end": np.trapezoid(at_end, t) / change - 1.0,
            "energy": np.max(np.abs(energy - energy[0] - work)) / input_work,
            "numerical": balance["numerical_share"], "input": input_work,
            "drive": np.trapezoid(h["drive_power"], t) / h["drive_work"][-1] - 1.0,
            "late": (mean(h["driven.torque"]), mean(h["driven.torque_end"]), expected,
                     np.std(h["driven.torque"][first:])),
            "rejections": run.summary["stats"]["rejections"].get("energy_gain", 0),
            "steps": run.summary["steps"], "wall": run.wall}


def main():
    with tempfile.TemporaryDirectory() as workdir:
        runs = run_variants(SCENE, [variant(*case) for case in CASES], workdir,
                            tables=("history",))
    rows = []
    for (kind, dt, rho), done in zip(CASES, runs):
        run = done[-1]
        if not run.finished:
            rows.append([kind, f"{1e3 * dt:g}", f"{rho:g}", run.message] + [""] * 10)
            continue
        m = measures(run)
        log(f"{kind} dt {dt:g} rho_inf {rho:g}: {m}")
        rows.append([kind, f"{1e3 * dt:g}", f"{rho:g}", m["steps"], m["rejections"],
                     f"{m['impulse']:.2e}", f"{m['impulse_sum']:.2e}", f"{m['impulse_end']:.2e}",
                     f"{m['energy']:.1e}", f"{m['numerical']:.2e}", f"{m['input']:.2f}",
                     f"{m['drive']:.1e}", "%.4f (%.4f) / %.4f, %.2f" % m["late"], f"{m['wall']:.0f}"])
    lines = ["# Balance laws on the history of the paper's transport-element drive", "",
             "`python benchmarks/balance.py` (`skfem_belt/balance.py`; README: Energy, works and "
             "powers). Scene: examples/paper_belt_drive_ale.toml, 1 s; *loaded*: a load torque "
             "ramped to 3 N m over 0.05-0.6 s and 0.05 N m s bearing damping on the driven "
             "pulley (I = 0.25 kg m^2); *shipped*: the scene as it is.", "",
             "- impulse: trapz(torque - load_torque - damping_torque, t) / (I delta omega) - 1 on "
             "history.csv; *sum*: the same as sum of dt times the row (the steps' own values); "
             "*end*: with torque_end, the torque sampled at the steps' ends (the old column)",
             "- energy: max over the rows of |sum of *_energy - its start - sum of *_work| / "
             "input work; numerical: numerical_work / input work (negative: dissipated)",
             "- drive: trapz(drive_power, t) / drive_work - 1; energy_gain: steps rejected "
             "for adding energy (none expected here); torque: the driven pulley's torque column "
             "averaged over 0.8-1 s (the rows weighted by dt; in brackets torque_end), against "
             "what its equation says: the mean load_torque + damping_torque plus I delta omega "
             "/ 0.2 s, and the torque column's standard deviation there (the driven pulley "
             "still oscillates: a window's mean is not the load)", "",
             table(["scene", "dt [ms]", "rho_inf", "steps", "energy_gain", "impulse",
                    "impulse (sum)", "impulse (end)", "energy", "numerical", "input [J]",
                    "drive", "torque 0.8-1 s (end) / equation, std", "wall [s]"], rows), "",
             f"Run time {elapsed():.0f} s.  Machine: " + ", ".join(
                 f"{k} {v}" for k, v in machine().items()), ""]
    REPORT.write_text("\n".join(lines))
    log(f"wrote {REPORT}")


if __name__ == "__main__":
    sys.exit(main())
