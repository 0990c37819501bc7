"""The hard-case suite of issue 9: scenes where a solver may give a wrong answer silently.

Every case is data (``CASES``): a scene (a file in ``benchmarks/hard/`` or an example), one or
more variants of it as ``--set``-style overrides (a key naming a whole table, ``"analysis"`` or
``"mesh"``, replaces that table), the warnings that are due, and a check of the outcome against
an answer known independently of the run: a closed form (the moving string's critical speed and
modes, speed ratios (r + H/2) of the pulleys up to creep), a balance law (a steady drive's
torque balance: the belt's torque on the loaded pulley equals the load), a refined or otherwise
independent run (a shorter step, a finer mesh, the converged reference of
benchmarks/belt_drive.py, the stationary analysis against a long dynamic run).  The first
variant is the case; the others are its references.  A case also names the warnings that are
due (a near-critical speed, an initial penetration) and those that would be false alarms.
A case's variants run as one study (``sb.sweep`` in this process, ``benchmarks/studies.py``).

Verdicts (strict):
- right: every run finished, the check holds, and every warning that is due was given;
- stopped: the run stopped, or the scene was refused, with a one-line message (exit 1 or 2):
  as required where the case has no answer (gross slip), where a case accepts a named stop
  (the critical speed reached, dt > t_end refused), a failure of the package elsewhere;
- wrong: a run finished but its numbers disagree with the known answer, a due warning is
  missing, or it raised something other than a clean stop (a traceback).

Run:  python benchmarks/hard.py [--only SUBSTRING ...] [--out DIR] [--list]
Writes DIR/hard.md and DIR/hard.json (DIR defaults to benchmarks/reports).  A full run takes
about 15 minutes on two cores, 5 of them for the 60 s run.
"""
import os

# One BLAS thread, as the other benchmarks: the machine is shared.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from machine import commit  # noqa: E402
from studies import log, read_columns, run_variants, table  # noqa: E402

from skfem_belt.diagnostics import NEAR_CRITICAL as NEAR_CRITICAL_FRACTION  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCENES = HERE / "hard"
PAPER = ROOT / "examples" / "paper_belt_drive_ale.toml"
REFERENCE = HERE / "reports" / "belt_drive_reference_transport_finer_dt0.0001.csv"

# The moving span: N = EA eps, its critical speed in the mesh's reference coordinates
_SPAN = tomllib.loads((SCENES / "moving_span.toml").read_text())
SPAN_LENGTH = _SPAN["path"]["end"][0] - _SPAN["path"]["start"][0]                 # m
SPAN_EPS = _SPAN["support"][1]["displacement"][0] / SPAN_LENGTH
SPAN_TENSION = _SPAN["belt"]["EA"] * SPAN_EPS                                    # N


def span_critical_speed(tension):
    """sqrt(N / ((1 + eps) rhoA)) of the span at axial force N, eps = N / EA [m/s]."""
    return np.sqrt(tension / ((1 + tension / _SPAN["belt"]["EA"]) * _SPAN["belt"]["rhoA"]))


SPAN_CRITICAL = span_critical_speed(SPAN_TENSION)                                 # m/s
_LONG = tomllib.loads((SCENES / "long_spans.toml").read_text())
_SOFT = tomllib.loads((SCENES / "soft_belt.toml").read_text())
# The paper's belt and drive
THICKNESS = 0.01                  # m
DRIVER_OMEGA = 12.0               # rad/s at full speed
OMEGA_TARGET = 0.06               # rad/s: benchmarks/belt_drive.py's accuracy target
CREEP = 0.01                      # a speed ratio may differ from the geometric one by creep
BALANCE = 1e-3                    # relative: torque balance of a solved steady drive

PAPER_FINER = {"contact_size": 0.005, "span_size": 0.025}   # belt_drive.py's reference mesh
FINER_STATIC = ("refined: a mesh twice as fine (half the wrap and span sizes), mean axial "
                "force within 1 %")

STATIONARY = {"analysis": {"kind": "stationary"}}
STATIC = {"analysis": {"kind": "static"}}
NEAR_CRITICAL = "critical speed"  # the warning of diagnostics.near_critical_speed
PENETRATION = "inside a pulley"
OVERSIZED = "time step too long"
LANDING = "lands on pulley"       # the warning of landings.LandingWatch


@dataclass
class Case:
    name: str
    group: str                        # the heading
    scene: Path
    variants: list                    # override dicts; [0] is the case, the rest references
    check: object                     # (outcomes) -> (holds, what was measured)
    known: str                        # how "right" is known
    due: object = ()                  # substrings of warnings that must be given, or a
                                      # function of the outcomes that names them
    stop: str = None                  # the case has no answer: the stop message must say this
    may_stop: str = None              # a stop saying this is as acceptable as the answer
    undue: tuple = ()                 # substrings of warnings that would be false alarms
    ci: bool = False                  # fast enough for tests/test_hard_cases.py

    @property
    def analysis(self):
        table = self.variants[0].get("analysis") or tomllib.loads(
            self.scene.read_text()).get("analysis", {})
        return table.get("kind", "static")


def run_case(case, workdir):
    """The case's variants as one study (``sb.sweep``, in this process): a ``studies.Run``
    each, with its history, profile and modes tables."""
    return [runs[0] for runs in run_variants(case.scene, case.variants, workdir,
                                             tables=("history", "profile", "modes"))]


def clean(run):
    """Finished, or stopped with a one-line message (the solver stopped or the scene was
    refused): not a traceback."""
    return run.row["failure"] != "crashed" and "\n" not in (run.summary or {}).get("error", "")


def label(overrides):
    """The overrides that tell a variant apart (whole tables other than [mesh] are common)."""
    return ", ".join(f"{k} = {v}" for k, v in overrides.items() if "." in k or k == "mesh")


def verdict_of(case, outcomes):
    """(verdict, as the issue requires, what was measured)."""
    main = outcomes[0]
    if not all(clean(o) for o in outcomes):
        bad = next(o for o in outcomes if not clean(o))
        return "wrong", False, f"not a clean stop: {bad.message}"
    if case.stop is not None:
        if main.finished:
            return "wrong", False, "finished although the case has no answer"
        said = case.stop in main.message
        return ("stopped" if said else "wrong"), said, main.message
    if not main.finished:
        accepted = case.may_stop is not None and case.may_stop in main.message
        return "stopped", accepted, main.message
    failed = [(overrides, o.message) for overrides, o in zip(case.variants, outcomes)
              if not o.finished]
    if failed:
        return "stopped", False, "; ".join(f"with {label(overrides)}: {message}"
                                           for overrides, message in failed)
    holds, measured = case.check(outcomes)
    due = case.due(outcomes) if callable(case.due) else case.due
    missing = [w for w in due if not any(w in given for given in main.warnings)]
    if missing:
        measured += "; missing warning: " + ", ".join(f'"{w}"' for w in missing)
    false_alarms = [w for w in case.undue if any(w in given for given in main.warnings)]
    if false_alarms:
        measured += "; false alarm: " + ", ".join(f'"{w}"' for w in false_alarms)
    right = holds and not missing
    return ("right" if right else "wrong"), right and not false_alarms, measured


# ---- checks: each returns (holds, measured) -------------------------------------------------

def straight_span(outcomes):
    sag = np.max(np.abs(outcomes[0].column("profile", "ry")))
    force = np.mean(outcomes[0].column("profile", "axial_force"))
    return (sag < 1e-8 and abs(force - SPAN_TENSION) < 1e-6 * SPAN_TENSION,
            f"max |ry| = {sag:.2g} m, N = {force:.8g} N (exact 0, {SPAN_TENSION:g})")


def string_modes(v0):
    """The pinned moving string's omega_n = n pi |c^2 - v0^2| / (c L), no growth."""
    def check(outcomes):
        omega = np.sort(np.abs(outcomes[0].column("modes", "omega")))
        growth = np.max(np.abs(outcomes[0].column("modes", "growth")))
        exact = (np.arange(1, len(omega) + 1) * np.pi * abs(SPAN_CRITICAL ** 2 - v0 ** 2)
                 / (SPAN_CRITICAL * SPAN_LENGTH))
        error = np.max(np.abs(omega - exact) / exact)
        return (error < 1e-3 and growth < 1e-6 * exact[0],
                f"omega = {', '.join(f'{w:.5g}' for w in omega)} rad/s, max rel. error "
                f"{error:.2g} against {', '.join(f'{w:.5g}' for w in exact)}; max |growth| "
                f"{growth:.2g} 1/s")
    return check


def stays_stationary(outcomes):
    """A dynamic run started in the stationary state stays there (it is an equilibrium)."""
    ry = outcomes[0].column("history", "mid.ry")
    change = np.max(np.abs(ry - ry[0]))
    return (change <= 0.01 * abs(ry[0]),
            f"midspan ry {ry[0]:.4g} m at the start, changes by up to {change:.2g} m "
            f"({change / abs(ry[0]):.1%})")


def near_critical_by_own_tension(v0):
    """The near-critical warning is due where |v0| is at least 0.95 of the span's critical
    speed sqrt(N / ((1 + eps) rhoA)) with N the run's own mean axial force (a sagging span
    carries more than the straight string's EA eps, so its critical speed is higher)."""
    def due(outcomes):
        critical = span_critical_speed(np.mean(outcomes[0].column("profile", "axial_force")))
        return (NEAR_CRITICAL,) if abs(v0) / critical >= NEAR_CRITICAL_FRACTION - 1e-9 else ()
    return due


def steady_drive(ratios, load=0.0):
    """A stationary drive: the free pulleys ({name: ratio}) turn at the geometric ratio up to
    creep, and the belt's torque on the driven pulley carries its load."""
    def check(outcomes):
        main = outcomes[0]
        holds, measured = True, []
        for name, ratio in ratios.items():
            omega, expected = main.pulley(name, "omega"), ratio * DRIVER_OMEGA
            slip = 1 - omega / expected
            holds &= 0 <= slip < CREEP
            measured.append(f"{name} omega {omega:.5g} rad/s ({slip:.2%} below {expected:.5g})")
        torque = main.pulley("driven", "torque")
        holds &= abs(torque - load) / max(load, 1.0) < BALANCE
        measured.append(f"driven torque {torque:.4g} N m against the load {load:g} N m")
        return holds, "; ".join(measured)
    return check


def late_mean(outcome, column, since):
    t = outcome.column("history", "t")
    return float(np.mean(outcome.column("history", column)[t >= since]))


def follows_ratios(ratios):
    """A dynamic drive: late in the run the free pulleys ({name: ratio}) turn at the
    geometric ratio up to creep."""
    def check(outcomes):
        holds, measured = True, []
        for name, ratio in ratios.items():
            omega = late_mean(outcomes[0], f"{name}.omega", 0.8)
            expected = ratio * DRIVER_OMEGA
            slip = 1 - omega / expected
            holds &= abs(slip) < CREEP
            measured.append(f"{name} omega {omega:.5g} rad/s over 0.8-1 s ({slip:.2%} below "
                            f"{expected:.5g})")
        return holds, "; ".join(measured)
    return check


def mean_axial_force(outcome):
    x = outcome.column("profile", "x")
    force = outcome.column("profile", "axial_force")
    return float(np.trapezoid(force, x) / (x[-1] - x[0])), float(force.max())


def same_tension(outcomes):
    """A static belt against its reference on a finer mesh: the mean axial force within 1 %
    (the largest, at a wrap's entry, is a local peak that converges slowly; it is shown)."""
    (mean, peak), (mean_ref, peak_ref) = (mean_axial_force(o) for o in outcomes)
    error = abs(mean - mean_ref) / abs(mean_ref)
    return (error < 0.01 and mean > 0,
            f"axial force mean {mean:.5g} N ({error:.2g} from the finer mesh's {mean_ref:.5g}), "
            f"max {peak:.5g} N (finer {peak_ref:.5g})")


def max_difference(case, reference, column, until=None):
    """max |case - reference| of a history column over the case's times (up to ``until``)."""
    t = case.column("history", "t")
    keep = t <= (until or t[-1])
    value = np.interp(t[keep], reference.column("history", "t"),
                      reference.column("history", column))
    return float(np.max(np.abs(case.column("history", column)[keep] - value)))


def warned(outcome, *phrases):
    """Whether a warning of the run contains one of the phrases."""
    return any(phrase in w for w in outcome.warnings for phrase in phrases)


def same_as_reference(column, tolerance, until=None):
    """The case against its second variant (the reference), max |difference| over time."""
    def check(outcomes):
        error = max_difference(*outcomes, column, until)
        return error <= tolerance, f"max |{column} - reference| = {error:.3g}"
    return check


def steady_matches(quantity, relative):
    """Steady case against its reference variant: a pulley value and the torque balance."""
    def check(outcomes):
        case, reference = outcomes
        a, b = case.pulley("driven", quantity), reference.pulley("driven", quantity)
        return (abs(a - b) <= relative * abs(b),
                f"driven {quantity} {a:.6g} against {b:.6g} ({abs(a - b) / abs(b):.2g})")
    return check


def near_reference_omega(outcomes):
    """Against the converged reference of benchmarks/belt_drive.py (0.0001 s, 158 elements):
    within the target, or a warning that the steps are too long."""
    main = outcomes[0]
    reference = read_columns(REFERENCE)
    t = main.column("history", "t")
    value = np.interp(t, reference["t"], reference["driven.omega"])
    error = float(np.max(np.abs(main.column("history", "driven.omega") - value)))
    said = warned(main, OVERSIZED)
    return (error <= OMEGA_TARGET or said,
            f"max |omega - reference| = {error:.3g} rad/s "
            f"({'warned' if said else 'no warning'}), time_error_max "
            f"{main.summary.get('time_error_max', 'absent')}")


def falls_behind(outcomes):
    omega = outcomes[0].column("history", "driven.omega")
    return (omega[-1] < 0.5 * DRIVER_OMEGA,
            f"driven omega {omega[-1]:.4g} rad/s at the end (driver {DRIVER_OMEGA:g})")


def lifts_off_and_lands(outcomes):
    """Contact points drop below half their start (lift-off) and come back above it (landing),
    and the driven omega is within the target of the converged run (the second variant), or
    a warning says that the steps are too long (for the landing, or in general).  The third
    variant, converged another way, shows that the reference is: the two agree within
    a quarter of the target."""
    case, reference, other = outcomes
    points = case.column("history", "contact_points")
    low = int(np.argmin(points))
    landed = points[low:].max()
    error = max_difference(case, reference, "driven.omega")
    spread = max_difference(other, reference, "driven.omega")
    said = warned(case, LANDING, OVERSIZED)
    return ((error <= OMEGA_TARGET or said) and spread <= OMEGA_TARGET / 4
            and points[low] < 0.5 * points[0] and landed >= 0.5 * points[0],
            f"contact points {points[0]:.0f} -> {points[low]:.0f} -> {landed:.0f}; max "
            f"|driven.omega - converged| = {error:.3g} rad/s "
            f"({'warned' if said else 'no warning'}); the converged runs differ by "
            f"{spread:.2g} rad/s")


def steady_long_run(outcomes):
    """From 10 s on the driven omega stays at the stationary analysis's, the drift small."""
    run, steady = outcomes
    t = run.column("history", "t")
    late = t >= 10.0
    omega = run.column("history", "driven.omega")[late]
    drift = np.max(np.abs(run.column("history", "tangential_displacement")[late]))
    expected = steady.pulley("driven", "omega")
    error = float(np.max(np.abs(omega - expected)))
    return (error <= OMEGA_TARGET and drift < 1e-3,
            f"driven omega {omega.min():.5g}-{omega.max():.5g} rad/s from 10 s, stationary "
            f"{expected:.5g} (max difference {error:.3g}); drift up to {1e3 * drift:.3g} mm")


def same_late_mean(column, relative):
    def check(outcomes):
        case, reference = (late_mean(o, column, 0.8) for o in outcomes)
        error = abs(case - reference) / abs(reference)
        return (error < relative, f"{column} {case:.5g} over 0.8-1 s, refined {reference:.5g} "
                f"({error:.2%})")
    return check


def monotone_sweep(loads):
    """Every load converges, balances, and the driven omega falls with the load."""
    def check(outcomes):
        omega = [o.pulley("driven", "omega") for o in outcomes]
        torque = [o.pulley("driven", "torque") for o in outcomes]
        imbalance = max(abs(t - m) / max(m, 1.0) for t, m in zip(torque, loads))
        falls = all(b < a for a, b in zip(omega, omega[1:]))
        return (falls and imbalance < BALANCE,
                f"driven omega {', '.join(f'{w:.5g}' for w in omega)} rad/s at loads "
                f"{', '.join(f'{m:g}' for m in loads)} N m; worst torque imbalance "
                f"{imbalance:.2g}")
    return check


def catenary(outcomes):
    """Both spans of the long-span drive against the catenary through their lowest point,
    y = y_m + (H / w) (cosh(w (x - x_m) / H) - 1): H the axial force there (the tangent is
    horizontal), w = rhoA g / (1 + H / EA) the weight per stretched length.  The points 0.3 m
    or more from the spans' ends (the bending boundary layer sqrt(EI / N) is 0.03 m)."""
    main = outcomes[0]
    x, rx, ry, force = (main.column("profile", c) for c in ("x", "rx", "ry", "axial_force"))
    belt = _LONG["belt"]
    section = belt["width"] * belt["thickness"]
    rhoA, EA = belt["density"] * section, belt["E"] * section
    span = _LONG["pulley"][1]["center"][0] - _LONG["pulley"][0]["center"][0]
    wrap = np.pi * (_LONG["pulley"][0]["radius"] + belt["thickness"] / 2)
    errors, measured = [], []
    for start in (0.0, span + wrap):
        keep = (x > start + 0.3) & (x < start + span - 0.3)
        order = np.argsort(rx[keep])
        X, Y, N = rx[keep][order], ry[keep][order], force[keep][order]
        k = int(np.clip(np.argmin(Y), 1, len(Y) - 2))
        a, b, c = np.polyfit(X[k - 1:k + 2], Y[k - 1:k + 2], 2)
        x_m = -b / (2 * a)
        y_m = np.polyval((a, b, c), x_m)
        H = float(np.interp(x_m, X, N))
        w = rhoA * -_LONG["gravity"]["g"][1] / (1 + H / EA)
        shape = y_m + H / w * (np.cosh(w * (X - x_m) / H) - 1)
        sag = Y.max() - y_m
        errors.append(float(np.max(np.abs(Y - shape)) / sag))
        measured.append(f"sag {sag:.4g} m at H = {H:.4g} N: max |y - catenary| "
                        f"{errors[-1]:.2%} of it")
    return max(errors) < 0.01, "; ".join(measured)


def soft_belt_tension(outcomes):
    """The soft belt without gravity: its spans' tension is N = EA dL / L (the closed form of
    benchmarks/hard/soft_belt.toml), the mean axial force within 1 %."""
    belt = _SOFT["belt"]
    EA = belt["E"] * belt["width"] * belt["thickness"]
    driver, driven = _SOFT["pulley"]
    length = (2 * np.pi * (driver["radius"] + belt["thickness"] / 2)
              + 2 * (driven["center"][0] - driver["center"][0]))
    expected = EA * 2 * abs(driver["shift"][0]) / length
    mean, peak = mean_axial_force(outcomes[0])
    error = abs(mean - expected) / expected
    return (error < 0.01, f"axial force mean {mean:.5g} N, max {peak:.5g} N against EA dL / L "
            f"= {expected:.5g} N ({error:.2%})")


def at_rest(outcomes):
    """A drive whose driver stands: the free pulley stands and the belt passes no torque."""
    omega, torque = (outcomes[0].pulley("driven", k) for k in ("omega", "torque"))
    return (abs(omega) < 1e-9 and abs(torque) < 1e-6,
            f"driven omega {omega:.2g} rad/s, torque {torque:.2g} N m (exact 0)")


def ratio_at(driver_omega, load=0.0):
    """A stationary drive of equal pulleys at ``driver_omega``: the driven pulley turns at it
    up to creep (either way unloaded: gravity and the penalty's penetration shift it by
    1e-4 or less) and its torque balances the load."""
    def check(outcomes):
        main = outcomes[0]
        omega, torque = main.pulley("driven", "omega"), main.pulley("driven", "torque")
        slip = 1 - omega / driver_omega
        creeps = abs(slip) < CREEP if load == 0.0 else 0 <= slip < CREEP
        return (creeps and abs(torque - load) / max(load, 1.0) < BALANCE,
                f"driven omega {omega:.6g} rad/s ({slip:.2%} below {driver_omega:g}); torque "
                f"{torque:.4g} N m against the load {load:g} N m")
    return check


def same_late_state(outcomes):
    """The run against its reference over 0.8-1 s: the driven omega within 1 % (creep) and the
    friction power within 10 W (the creep's own is a few W)."""
    case, reference = outcomes
    omega, omega_ref = (late_mean(o, "driven.omega", 0.8) for o in outcomes)
    power, power_ref = (late_mean(o, "friction_power", 0.8) for o in outcomes)
    error = abs(omega - omega_ref) / omega_ref
    return (error < CREEP and abs(power - power_ref) < 10.0,
            f"driven omega {omega:.5g} rad/s over 0.8-1 s against {omega_ref:.5g} ({error:.2%}); "
            f"friction power {power:.3g} W against {power_ref:.3g} W")


def finished(outcomes):
    return True, "finished"


# ---- the cases ------------------------------------------------------------------------------

def span_cases():
    span = SCENES / "moving_span.toml"
    out = []
    for fraction in (0.95, 0.99, 1.01):
        v0 = fraction * SPAN_CRITICAL
        label = f"near-critical {fraction:g} c"
        out += [
            Case(f"{label}: stationary", "near-critical speed", span,
                 [{"transport.v0": v0}], straight_span,
                 "closed form: the straight string, N = EA eps = 10 N", (NEAR_CRITICAL,),
                 may_stop="critical transport speed" if fraction > 1 else None, ci=True),
            Case(f"{label}: modes", "near-critical speed", span,
                 [{"transport.v0": v0, "analysis": {"kind": "modes", "modes": 4,
                                                    "v0_values": [v0], "tolerance": 1e-12}}],
                 string_modes(v0), "closed form: omega_n = n pi |c^2 - v0^2| / (c L)",
                 (NEAR_CRITICAL,), ci=True),
            Case(f"{label}: dynamic", "near-critical speed", span,
                 [{"transport.v0": v0, "gravity": {"g": [0.0, -0.01]},
                   "analysis": {"kind": "dynamic", "initial": "stationary", "t_end": 1.0,
                                "dt": 0.005, "tolerance": 1e-12}}],
                 stays_stationary, "the stationary state (g = 0.01 m/s^2) is an equilibrium: "
                 "the run from it stays within 1 % of its sag; the warning is due from 0.95 "
                 "of the sagged span's critical speed (its own N)",
                 near_critical_by_own_tension(v0),
                 undue=(OVERSIZED,), ci=True),
        ]
    return out


def paper_stationary(load, **overrides):
    return {**STATIONARY, "pulley.driven.load_torque": load, **overrides}


# N m: up to the capstan limit, about 8.4 N m with or without gravity (the slip message at
# 100 N m)
SWEEP_LOADS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)


def cases():
    short = {"analysis.t_end": 0.6}
    out = span_cases()
    for c_c in (1e9, 1e10):
        out += [
            Case(f"stiff contact c_c = {c_c:g}: stationary", "stiff contact", PAPER,
                 [paper_stationary(2.0, **{"contact.c_c": c_c}), paper_stationary(2.0)],
                 steady_matches("omega", 2e-3),
                 "refined: c_c = 1e8 (penetration 10x larger) within 0.2 % of the driven omega",
                 ci=True),
            Case(f"stiff contact c_c = {c_c:g}: dynamic", "stiff contact", PAPER,
                 [{"contact.c_c": c_c, **short},
                  {"contact.c_c": c_c, "analysis.dt": 1.25e-3, **short}],
                 same_as_reference("driven.omega", OMEGA_TARGET),
                 "refined: half the step, driven omega within 0.06 rad/s over 0-0.6 s"),
        ]
    out += [
        Case("gross slip mu = 0.3, 10 N m: stationary", "gross slip", PAPER,
             [paper_stationary(10.0, **{"contact.mu": 0.3})], None,
             "capstan limit (about 3.9 N m) below the load: no steady state",
             stop="exceeds what friction transmits", ci=True),
        Case("gross slip mu = 0.3, 10 N m: dynamic", "gross slip", PAPER,
             [{"contact.mu": 0.3, "pulley.driven.load_torque":
               {"times": [0.05, 0.6], "values": [0.0, 10.0]}}], falls_behind,
             "above the capstan limit the driven pulley must fall behind the driver", ci=True),
        # The driven pulley slips as it spins up (0.18-0.3 s), which amplifies the error of
        # the landing at 0.14 s: against 1/32 of the step the driven omega of 1/4, 1/8 and
        # 1/16 of it is 0.12, 0.12 and 0.04 rad/s off, time_tolerance = 1e-4 and 1e-5 0.012
        # and 0.003 (measured 2026-12-15): the two converged runs are the references.
        Case("slack belt lifts off and lands", "slack belt", PAPER,
             [{"pulley.driver.shift": [0.005, 0.0], **short},
              {"pulley.driver.shift": [0.005, 0.0], "analysis.dt": 7.8125e-5,
               "analysis.tolerance": 1e-9, **short},
              {"pulley.driver.shift": [0.005, 0.0], "analysis.time_tolerance": 1e-5, **short}],
             lifts_off_and_lands, "refined: a converged run (1/32 of the step, 0.078 ms, Newton "
             "tolerance 1e-9; converged: time_tolerance = 1e-5 agrees within 0.015 rad/s); "
             "right = driven omega within 0.06 rad/s of it or a warning (landing, time step "
             "too long); contact points drop below half and recover above it"),
    ]
    penetration = SCENES / "initial_penetration.toml"
    out += [
        Case("initial penetration 4 mm: static", "initial penetration", penetration,
             [STATIC], finished, "the warning is due (4 mm of 10 mm thickness)",
             (PENETRATION,), ci=True),
        Case("initial penetration 4 mm: dynamic", "initial penetration", penetration,
             [{}], finished, "the warning is due (4 mm of 10 mm thickness)",
             (PENETRATION,), ci=True),
    ]
    for dt in (0.005, 0.01, 0.02, 0.05, 2.0):
        out.append(Case(f"large step dt = {1e3 * dt:g} ms", "large steps", PAPER,
                        [{"analysis.dt": dt, "analysis.output_every": 1000}],
                        near_reference_omega,
                        "refined: belt_drive.py's converged reference (0.1 ms, 158 elements); "
                        "right = within 0.06 rad/s or warned", may_stop="must be <= t_end",
                        ci=dt != 0.02))
    out.append(Case("large step dt = 50 ms, time_tolerance = 1e-4", "large steps", PAPER,
                    [{"analysis.dt": 0.05, "analysis.time_tolerance": 1e-4,
                      "analysis.output_every": 1000}], near_reference_omega,
                    "refined: belt_drive.py's converged reference; the step control must "
                    "reach 0.06 rad/s"))
    out.append(Case("long run 60 s", "long run", PAPER,
                    [{"analysis.t_end": 60.0, "analysis.output_every": 100000,
                      "analysis.history_every": 20}, paper_stationary(0.0)],
                    steady_long_run, "stationary analysis of the same drive (no load): the "
                    "driven omega from 10 to 60 s within 0.06 rad/s, drift under 1 mm"))
    unequal = (0.05 + THICKNESS / 2) / (0.25 + THICKNESS / 2)
    for scene, ratios, fine, label in (
            (SCENES / "three_pulleys.toml", {"driven": 1.0},
             {"contact_size": 0.005, "span_size": 0.025}, "small idler r = 0.03 m, 3 pulleys"),
            (SCENES / "unequal_pulleys.toml", {"driven": unequal},
             {"contact_size": 0.005, "span_size": 0.025}, "unequal pulleys 1:5"),
            (SCENES / "short_spans.toml", {"driven": 1.0},
             {"contact_size": 0.005, "span_size": 0.01}, "short spans 0.23 m")):
        known = "closed form: speed ratios " + ", ".join(f"{k} {v:.5g}" for k, v in
                                                          ratios.items()) + " up to 1 % creep"
        out += [
            Case(f"{label}: static", "extreme geometry", scene,
                 [STATIC, {**STATIC, "mesh": fine}], same_tension, FINER_STATIC, ci=True),
            Case(f"{label}: stationary", "extreme geometry", scene, [STATIONARY],
                 steady_drive(ratios), known + "; torque balance", ci=True),
            Case(f"{label}: dynamic", "extreme geometry", scene, [{}], follows_ratios(ratios),
                 known + " over 0.8-1 s"),
        ]
    # The belt (bending length sqrt(EI / N) = 12 mm) does not conform to the idler: its
    # curvature there peaks at about 15.6 1/m, not 1 / (r + H/2) = 28.6 1/m, so the idler
    # turns with the inner surface's speed v (1 - kappa H/2) / r, some 7 % faster than the
    # (r + H/2) ratio says: a mesh twice as fine is the reference.
    out.append(Case("small idler r = 0.03 m, 3 pulleys: dynamic, idler speed",
                    "extreme geometry", SCENES / "three_pulleys.toml",
                    [{}, {"mesh": {"contact_size": 0.0025, "span_size": 0.025}}],
                    same_late_mean("idler.omega", CREEP),
                    "refined: wrap elements half as long, idler omega over 0.8-1 s within 1 % "
                    "(the belt does not conform to the idler: no closed form)"))
    huge = {"mesh": {"elements": 10000}}
    out += [
        Case("10^4 elements: static", "10^4 elements", PAPER,
             [{**STATIC, **huge}, {**STATIC, "mesh": PAPER_FINER}], same_tension, FINER_STATIC),
        Case("10^4 elements: stationary", "10^4 elements", PAPER,
             [paper_stationary(2.0, **huge), paper_stationary(2.0)],
             steady_matches("omega", 2e-3), "refined: the paper mesh's driven omega within "
             "0.2 % (torque balance is the load either way)"),
        Case("10^4 elements: dynamic 0.1 s", "10^4 elements", PAPER,
             [{"analysis.t_end": 0.1, **huge}, {"analysis.t_end": 0.1}],
             same_as_reference("driven.omega", OMEGA_TARGET),
             "the paper mesh: driven omega within 0.06 rad/s over 0-0.1 s"),
    ]
    for friction in ("vector", "tangential"):
        for g, gravity in (([0.0, -9.81], "gravity"), ([0.0, 0.0], "no gravity")):
            out.append(Case(
                f"load sweep 0-{SWEEP_LOADS[-1]:g} N m, {friction}, {gravity}",
                "stationary load sweep", PAPER,
                [paper_stationary(m, **{"contact.friction": friction, "gravity": {"g": g}})
                 for m in SWEEP_LOADS], monotone_sweep(SWEEP_LOADS),
                "balance law: torque on the driven pulley = load; omega falls with the load",
                ci=True))
    return out


def driver_speed(omega):
    """The paper drive's driver ramp, to ``omega`` [rad/s] over 0.05-0.6 s."""
    return {"pulley.driver.omega": {"times": [0.05, 0.6], "values": [0.0, omega]}}


# issue 22: mu = 0.05 on the tangential law with a thin belt on 5 mm contact elements; a
# dynamic run settles at 11.9875 rad/s carrying 0.3 N m (issue 22); the capstan limit is
# about 0.45 N m
LOW_FRICTION = {"contact.mu": 0.05, "contact.friction": "tangential", "belt.EI": 1e-4,
                "mesh": {"contact_size": 0.005, "span_size": 0.05}}
LOW_FRICTION_LOADS = (0.0, 0.1, 0.2, 0.3)
THIN = {"belt.EI": 1e-3}                  # N m^2, the fast belts: 1/67 of the paper's
NO_GRAVITY = {"gravity": {"g": [0.0, 0.0]}}


def round_two_cases():
    """Issue 22's classes: low friction, fast belts, long spans, soft belts, abrupt starts."""
    long_spans, soft = SCENES / "long_spans.toml", SCENES / "soft_belt.toml"
    abrupt = SCENES / "abrupt_start.toml"
    return [
        Case("low friction mu = 0.05, 5 mm: stationary load sweep 0-0.3 N m", "low friction",
             PAPER, [paper_stationary(m, **LOW_FRICTION) for m in LOW_FRICTION_LOADS],
             monotone_sweep(LOW_FRICTION_LOADS),
             "balance law: torque on the driven pulley = load, omega falls with the load (a "
             "dynamic run carries 0.3 N m at 11.9875 rad/s)"),
        Case("low friction mu = 0.05, 5 mm, 1 N m: stationary", "low friction", PAPER,
             [paper_stationary(1.0, **LOW_FRICTION)], None,
             "capstan limit 2 (N0 - rhoA v0^2) tanh(mu r / (r + H/2) pi / 2) (r + H/2), about "
             "0.45 N m, below the load: no steady state",
             stop="exceeds what friction transmits", ci=True),
        Case("fast belt 52 rad/s, vector: stationary", "fast belts", PAPER,
             [{**STATIONARY, **THIN, **driver_speed(52.0)}], ratio_at(52.0),
             "closed form: the driven pulley at the driver's speed up to 1 % creep; torque "
             "balance (45 and 56 rad/s converge)"),
        Case("fast belt 30 rad/s, tangential: stationary", "fast belts", PAPER,
             [{**STATIONARY, **THIN, **driver_speed(30.0), "contact.friction": "tangential"}],
             ratio_at(30.0), "closed form: the driven pulley at the driver's speed up to 1 % "
             "creep; torque balance"),
        Case("fast belt 80 rad/s, above the critical speed: stationary", "fast belts", PAPER,
             [{**STATIONARY, **THIN, **driver_speed(80.0)}], None,
             "closed form: v0 = 8.4 m/s above the spans' sqrt(N / ((1 + eps) rhoA)) = 6 m/s: "
             "the centrifugal force lifts the belt off, no steady state",
             stop="above the critical speed", ci=True),
        Case("driver at rest: stationary", "fast belts", PAPER,
             [{**STATIONARY, **THIN, "pulley.driver.omega": 0.0}], at_rest,
             "closed form: nothing turns, no torque", ci=True),
        Case("long spans 3 m: static", "long spans", long_spans, [STATIC], catenary,
             "closed form: both sagging spans on the catenary through their lowest point, "
             "within 1 % of the sag", ci=True),
        Case("long spans 3 m: stationary", "long spans", long_spans, [STATIONARY],
             ratio_at(DRIVER_OMEGA), "closed form: the driven pulley at the driver's speed up "
             "to 1 % creep; torque balance", ci=True),
        Case("soft belt E = 1e5 Pa, no gravity: static", "soft belts", soft,
             [{**STATIC, **NO_GRAVITY}], soft_belt_tension,
             "closed form: N = EA dL / L = 4.97 N", ci=True),
        Case("soft belt E = 1e5 Pa: static", "soft belts", soft,
             [STATIC, {**STATIC, "mesh": {"contact_size": 0.01, "span_size": 0.05}}],
             same_tension, "refined: a finer uniform mesh (10 mm wraps, 50 mm spans), mean "
             "axial force within 1 %", ci=True),
        Case("soft belt E = 1e5 Pa, 0.3 N m: stationary", "soft belts", soft,
             [paper_stationary(0.3)], steady_matches_load(0.3),
             "balance law: the torque on the driven pulley = load (capstan limit about "
             "0.76 N m, critical speed 2.5 m/s against v0 = 1.19 m/s: a steady state exists)"),
        Case("abrupt start 0 -> 12 rad/s in 0.1 ms: transport against standard", "abrupt start",
             abrupt, [{"transport": {"follow": "driver"},
                       "mesh": {"file": "paper_ale_40.vtu"}}, {}], same_late_state,
             "other element: the standard element on the same scene (driven omega within 1 %, "
             "friction power within 10 W over 0.8-1 s)"),
    ]


def steady_matches_load(load):
    def check(outcomes):
        torque = outcomes[0].pulley("driven", "torque")
        return (abs(torque - load) / max(load, 1.0) < BALANCE,
                f"driven torque {torque:.4g} N m against the load {load:g} N m, omega "
                f"{outcomes[0].pulley('driven', 'omega'):.6g} rad/s")
    return check


CASES = cases() + round_two_cases()


# ---- the report -----------------------------------------------------------------------------

def measure(selected, workdir):
    rows = []
    for case in selected:
        log(f"{case.name} ...")
        outcomes = run_case(case, workdir)
        verdict, required, measured = verdict_of(case, outcomes)
        rows.append(dict(case=case.name, group=case.group, analysis=case.analysis,
                         verdict=verdict, required=required, known=case.known,
                         measured=measured, wall_s=sum(o.wall for o in outcomes),
                         warnings=outcomes[0].warnings))
        log(f"  {verdict} ({rows[-1]['wall_s']:.1f} s): {measured}; warnings: "
            f"{rows[-1]['warnings'] or 'none'}")
    return rows


def cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def short(warning, length=90):
    """A warning cut for the table (the paragraphs below it quote them whole)."""
    return warning if len(warning) <= length else warning[:length] + " ..."


def report(rows):
    lines = ["# Hard cases (issue 9)", "",
             "Generated by `python benchmarks/hard.py`; the cases and how each answer is known "
             "are in its docstring and `CASES`.  Verdict: **right** (the known answer, and every "
             "due warning), **stopped** (a one-line message, exit 1 or 2: as required where "
             "the case has no answer or accepts that stop), **wrong** (numbers off, a due "
             "warning missing, or a "
             "traceback).  \"as required\" says whether the outcome is what issue 9 asks for.",
             "", f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on commit "
             f"{commit()}, load average {os.getloadavg()[0]:.1f} at the end.", "",
             table(["case", "analysis", "verdict", "as required", "how known", "measured",
                    "wall [s]", "warnings"],
                   [[cell(r["case"]), r["analysis"], r["verdict"],
                     "yes" if r["required"] else "**no**", cell(r["known"]), cell(r["measured"]),
                     f"{r['wall_s']:.1f}", cell("; ".join(short(w) for w in r["warnings"])) or "-"]
                    for r in rows], align=["---"] * 6 + ["---:", "---"])]
    failing = [r for r in rows if not r["required"]]
    lines += ["", "## Cases not as required", ""]
    lines += [f"**{r['case']}** ({r['analysis']}, {r['verdict']}): {r['measured']}"
              + (f"  Warnings: {'; '.join(r['warnings'])}." if r["warnings"] else
                 "  No warnings.") + "\n" for r in failing] or ["None."]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", nargs="*", default=(),
                        help="run only cases whose name contains one of these")
    parser.add_argument("--out", type=Path, default=HERE / "reports")
    parser.add_argument("--list", action="store_true", help="list the cases and stop")
    args = parser.parse_args()
    selected = [c for c in CASES if not args.only or any(s in c.name for s in args.only)]
    if args.list:
        print("\n".join(f"{c.name} [{c.analysis}]{' (ci)' if c.ci else ''}" for c in selected))
        return
    with tempfile.TemporaryDirectory() as workdir:
        rows = measure(selected, workdir)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "hard.md").write_text(report(rows))
    (args.out / "hard.json").write_text(json.dumps(rows, indent=1))
    log(f"wrote {args.out / 'hard.md'}")


if __name__ == "__main__":
    main()
