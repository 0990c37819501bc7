"""Benchmark of the paper's belt drive (Pechstein & Gerstmayr, section 6): error against cost.

What it measures
----------------
The scenes are ``examples/paper_belt_drive_ale.toml`` (transport element on the paper's
adaptive 40-element mesh ``meshes/paper_ale_40.vtu``) and ``examples/paper_belt_drive_standard.toml``
(60 equal standard elements): mu = 1.2, the driver shifted over 0-0.05 s and spun up to 12 rad/s
over 0.05-0.6 s, the driven pulley free, 1 s simulated.  Their other settings (step, friction
law, stress-free configuration, scheme, active-set passes) are read from the files, once at the
start (all runs of one invocation see the same scenes), and printed in the report.  Every run
is a case of a study through the public API (``sb.sweep``, in this process: see
``benchmarks/studies.py``), with only the step (``analysis.dt``) and the mesh (``mesh``)
changed, and in section 4 of the report ``path.stress_free`` or ``contact.friction``; the
scenes' output settings are kept (a history.csv row every step, a .vtu frame every
``output_every`` steps), so the scenes as committed are timed as a user runs them.

The quantity is the driven pulley's angular velocity, the ``driven.omega`` column of history.csv.
The error of a run is max |omega - omega_ref| over all its output times (every step), the
reference interpolated linearly at those times (it is written every step too, at 1e-4 s), and
the error at 0.3, 0.6 and 1.0 s.

1. References, one per element, on a mesh four times finer than the paper's and with a small
   step: transport element on an adaptive mesh with 0.005 m on the wraps and 0.025 m in the spans
   (158 elements), standard element with 240 equal elements, both at dt = 1e-4.  How converged
   they are is measured: each is compared with the same mesh at twice the step, with a mesh
   twice as coarse at the same step (0.01 / 0.0525 m: 78 elements; 120 elements) and with a
   mesh twice as fine at twice the step (0.0025 / 0.0125 m; 480 elements).  Each reference-level
   run's history (t, dt, newton_iterations, driven.omega, tangential_displacement) and final
   profile (x, rx, ry, axial_force) are cached in ``belt_drive_reference_<name>.csv`` and
   ``belt_drive_reference_<name>_profile.csv`` (first line: a JSON comment with the scene tables
   that define the run, the hashes of the package's sources, wall time and iterations);
   ``--reuse-references`` reads them instead of recomputing when the scene tables match (package
   sources that differ are named in the report, not refused).
2. Sweeps: transport element, 40 elements, dt = 4e-3, 2e-3, 1e-3, 5e-4, 78 elements at 2e-3 and
   1e-3, 158 at 2e-3; standard element, 60 elements, dt = 2e-3, 1e-3, 5e-4, 2.5e-4, 120 at 1e-3
   and 5e-4 (the scenes' own steps are always among them).  Per run: wall time of the case
   (the scene's check and ``sb.run``: model build, time loop, output files and pictures; median
   of ``--repeats`` runs taken in rounds, 3 for the transport scene as committed, one when a
   run takes over a minute), the process's CPU time over the same call (less sensitive to
   other load on the shared machine), the time loop alone
   (summary.json ``wall_time_s``), steps, Newton iterations, steps shorter than dt away from the
   scene's kinks (the integrator halved them), attempts the integrator rejected and of them
   those whose contact branches had not settled, the integrator's statistics (summary.json
   ``stats``: factorisations, solves, time in assembly, factorisation and solves), and the
   errors above.  A run that stops is recorded with its message.
3. The stationary belt drive: ``[analysis] kind = "stationary"`` of the transport scene with the
   driven pulley loaded by ``load_torque = 2.0`` N m; its wall time (median of 3) and
   ``summary["pulleys"]["driven"]``.  The scene's own settings first, then variants (the other
   friction law, three active-set passes, ``stress_free = "path"``), each reported with its torque
   balance (in a stationary state the belt's torque on the driven pulley equals the load).
4. Standard against transport element: omega_driven over time (max difference over the ramp
   0.05-0.6 s, the means over 0.8-1 s), the axial force along the belt at 1 s (plotted against
   the arc length of the deformed belt from below the driver, a spatial coordinate: the
   standard element's material has moved on) and the mean axial forces in the spans; the same
   for the paper-mesh pair with the other stress-free configuration and with the other friction
   law.  The transport element's configuration drift: ``tangential_displacement`` at 1 s.

The report's target section ends with the profile of the transport scene as committed (its first
timed run): time per Newton iteration in assembly, factorisation, solves, output and the rest,
and Newton iterations per step over the pretension, spin-up and full-speed windows;
``--profile RUN_DIR`` prints that section for any finished run (summary.json, history.csv).

Run:  python benchmarks/belt_drive.py [--out DIR] [--repeats N] [--reuse-references] [--quick]
Writes DIR/belt_drive.md, DIR/belt_drive.png, DIR/belt_drive.json and the reference data files
(DIR defaults to benchmarks/reports; ``--quick``: 0.15 s simulated, coarse references, fewer
runs, written to a temporary folder unless ``--out`` is given; a smoke test, not a measurement).
A full run takes about 17 minutes on two cores (10 of them for the references, which
``--reuse-references`` skips).
"""
import os

# One BLAS thread (as the other benchmarks): the time loop's small sparse work does not use BLAS
# threads, and threaded BLAS competing with other processes makes timings erratic.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import skfem_belt as sb  # noqa: E402
from skfem_belt.overrides import apply_overrides  # noqa: E402
from studies import (changed_files, elapsed, log, machine, package_files,  # noqa: E402
                     package_hash, plain, read_columns, read_meta, run_variant, run_variants,
                     table, write_columns)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
ELEMENTS = ("transport", "standard")
SCENES = {"transport": ROOT / "examples" / "paper_belt_drive_ale.toml",
          "standard": ROOT / "examples" / "paper_belt_drive_standard.toml"}
SCENE_TEXT = {e: p.read_text() for e, p in SCENES.items()}     # read once: see the docstring
SCENE_DATA = {e: tomllib.loads(text) for e, text in SCENE_TEXT.items()}
# [mesh] tables by label; None keeps the scene's mesh file
MESHES = {"transport": {"paper": None,
                        "fine": {"contact_size": 0.01, "span_size": 0.0525},
                        "finer": {"contact_size": 0.005, "span_size": 0.025},
                        "finest": {"contact_size": 0.0025, "span_size": 0.0125}},
          "standard": {"paper": None, "fine": {"elements": 120}, "finer": {"elements": 240},
                       "finest": {"elements": 480}}}

TARGET_ERROR = 0.06               # rad/s (0.5 % of the full 12 rad/s)
TARGET_WALL = 5.0                 # s for 1 s simulated
PAPER_WALL = {"standard": 595.0, "transport": 350.0}
LOAD_TORQUE = 2.0                 # N m on the driven pulley of the stationary variant
DISTANCE = 0.1 * np.pi            # centre distance [m]
SINGLE_RUN_ABOVE = 60.0           # s: runs slower than this are not repeated


def reference_plan(dt):
    """Per element: the reference (mesh label, dt) and its checks (mesh label, dt, what
    changes)."""
    return {element: dict(reference=("finer", dt),
                          checks=[("finer", 2 * dt, "step x 2"),
                                  ("fine", dt, "mesh x 2 coarser"),
                                  ("finest", 2 * dt, "mesh x 2 finer, step x 2")])
            for element in ELEMENTS}


FULL = dict(
    t_end=1.0, times=(0.3, 0.6, 1.0), ramp=(0.05, 0.6), late=(0.8, 1.0),
    references=reference_plan(1e-4),
    sweeps=[("transport", "paper", dt) for dt in (4e-3, 2e-3, 1e-3, 5e-4)]
    + [("transport", "fine", dt) for dt in (2e-3, 1e-3)] + [("transport", "finer", 2e-3)]
    + [("standard", "paper", dt) for dt in (2e-3, 1e-3, 5e-4, 2.5e-4)]
    + [("standard", "fine", dt) for dt in (1e-3, 5e-4)])
QUICK = dict(
    t_end=0.15, times=(0.05, 0.1, 0.15), ramp=(0.05, 0.15), late=(0.1, 0.15),
    references=reference_plan(5e-4),
    sweeps=[("transport", "paper", 4e-3), ("standard", "paper", 1e-3)])

PACKAGE_FILES = package_files()
PACKAGE_HASH = package_hash(PACKAGE_FILES)


# ---- scenes and runs ---------------------------------------------------------------------------

def variant(element, mesh="paper", dt=None, t_end=None, stress_free=None, friction=None):
    """The changes to the element's scene (None: the scene's own value), as ``skfem-belt
    run --set`` sets them."""
    changes = {"mesh": MESHES[element][mesh], "analysis.dt": dt, "analysis.t_end": t_end,
               "path.stress_free": stress_free, "contact.friction": friction}
    return {key: value for key, value in changes.items() if value is not None}


def scene_setting(element, table, key, default=None):
    return SCENE_DATA[element].get(table, {}).get(key, default)


def committed(element):
    """(mesh label, dt) of the scene as committed."""
    return "paper", scene_setting(element, "analysis", "dt")


def config(element, changes):
    """What defines a run (compared when cached references are reused)."""
    data = apply_overrides(copy.deepcopy(SCENE_DATA[element]), changes.items())
    keep = ("belt", "pulley", "path", "mesh", "contact", "gravity", "transport", "analysis")
    return json.loads(json.dumps({"element": element, **{k: data.get(k) for k in keep}}))


@functools.cache
def kinks(element):
    """Times where the scene's prescribed functions have kinks (the steps land on them)."""
    return tuple(sb.build_model(sb.Scene.from_dict(SCENE_DATA[element], SCENES[element]))
                 .breakpoints())


def run_name(element, mesh, dt, suffix=""):
    return f"{element}_{mesh}_dt{dt:g}{suffix}"


def case(element, mesh, dt, t_end, repeats=1, suffix="", stress_free=None, friction=None):
    """A dynamic run of the element's scene with the given changes, timed ``repeats`` times."""
    return dict(name=run_name(element, mesh, dt, suffix), element=element, mesh=mesh, dt=dt,
                t_end=t_end, repeats=repeats, stress_free=stress_free, friction=friction)


def run_cases(cases, workdir):
    """The records of ``cases`` (see ``case``), each element's cases in one study (a run
    taking over a minute is not repeated)."""
    records = {}
    for element in ELEMENTS:
        mine = [c for c in cases if c["element"] == element]
        changes = [variant(element, c["mesh"], c["dt"], c["t_end"], c["stress_free"],
                           c["friction"]) for c in mine]
        runs = run_variants(SCENE_DATA[element], changes, workdir,
                            repeats=[c["repeats"] for c in mine], repeat_below=SINGLE_RUN_ABOVE,
                            tables=("history", "profile", "nodes"))
        for c, change, tries in zip(mine, changes, runs):
            records[c["name"]] = record(c, change, tries)
    return [records[c["name"]] for c in cases]


def record(c, changes, runs):
    """The numbers of one case from its timed runs (the first one's outputs)."""
    name, element, dt, t_end = c["name"], c["element"], c["dt"], c["t_end"]
    first = runs[0]
    if first.summary is None:                # a scene this benchmark got wrong
        raise SystemExit(f"{name}: {first.message}")
    summary, h = first.summary, history_of(first)
    stats = summary["stats"]
    steps = int(summary.get("steps", 0))
    stops = np.array(sorted(set(kinks(element)) | {t_end}))
    at_stop = np.any(np.abs(h["t"][:, None] - stops[None, :]) < 1e-9, axis=1)
    short = (h["dt"] < 0.99 * dt) & (h["dt"] > 0) & ~at_stop
    same = [history_of(r) for r in runs[1:]]
    same = [other for other in same if len(other.get("t", [])) == len(h["t"])]
    solves = [r.summary.get("wall_time_s", np.nan) for r in runs]
    rec = dict(
        name=name, element=element, mesh=c["mesh"], dt=dt, t_end=t_end,
        stress_free=c["stress_free"], friction=c["friction"], config=config(element, changes),
        package=PACKAGE_HASH, package_files=PACKAGE_FILES,
        # the belt is a closed loop: as many elements as nodes
        elements=len(first.column("nodes", "x")),
        walls=[r.wall for r in runs], cpus=[r.cpu for r in runs], solves=solves,
        loads=[r.load for r in runs],
        wall=statistics.median(r.wall for r in runs),
        cpu=statistics.median(r.cpu for r in runs), solve=statistics.median(solves),
        converged=first.finished, failure=first.message,
        t_reached=float(summary.get("t", h["t"][-1] if len(h.get("t", [])) else 0.0)),
        steps=steps, iterations=int(summary.get("newton_iterations", 0)),
        cut_steps=int(np.count_nonzero(short)), rejected=stats["rejected_steps"],
        newton_failures=stats["rejections"].get("newton", 0),
        unsettled_rejected=stats["rejections"].get("unsettled", 0), stats=stats,
        repeat_difference=max((float(np.max(np.abs(other["driven.omega"] - h["driven.omega"])))
                               for other in same), default=None),
        history=h, profile={k: first.column("profile", k) for k in PROFILE_COLUMNS})
    log(f"  {name}: {rec['elements']} elements, dt = {dt:g}: sb.run {rec['wall']:.2f} s "
        f"({', '.join(f'{w:.2f}' for w in rec['walls'])}), {steps} steps, "
        f"{rec['iterations']} iterations, {rec['rejected']} rejected "
        f"({rec['unsettled_rejected']} unsettled)"
        + ("" if rec["converged"] else f", STOPPED at t = {rec['t_reached']:.4g}: {rec['failure']}"))
    return rec


def history_of(run):
    return {k: run.column("history", k) for k in HISTORY_COLUMNS if k in run.tables["history"]}


# ---- reference cache ---------------------------------------------------------------------------

META_KEYS = ("name", "element", "mesh", "dt", "t_end", "config", "package", "package_files",
             "elements", "walls",
             "cpus", "solves", "loads", "wall", "cpu", "solve", "converged", "failure",
             "t_reached", "steps", "iterations", "cut_steps", "rejected", "newton_failures",
             "unsettled_rejected", "stats")
HISTORY_COLUMNS = ("t", "dt", "newton_iterations", "driven.omega", "tangential_displacement")
PROFILE_COLUMNS = ("x", "rx", "ry", "axial_force")


def reference_files(out, name):
    return (out / f"belt_drive_reference_{name}.csv",
            out / f"belt_drive_reference_{name}_profile.csv")


def save_reference(out, rec):
    history, profile = reference_files(out, rec["name"])
    write_columns(history, {k: rec[k] for k in META_KEYS}, rec["history"],
                  [c for c in HISTORY_COLUMNS if c in rec["history"]])
    write_columns(profile, {"name": rec["name"], "t": rec["t_reached"]}, rec["profile"],
                  PROFILE_COLUMNS)


def load_reference(out, name, wanted):
    history, profile = reference_files(out, name)
    if not (history.exists() and profile.exists()):
        return None
    meta = read_meta(history)
    if wanted != meta.get("config"):
        log(f"  {name}: the cached reference was made from other scene tables: recomputing")
        return None
    rec = dict(meta, name=name, history=read_columns(history), profile=read_columns(profile),
               cached=True, repeat_difference=None, stress_free=None, friction=None,
               package_diff=changed_files(meta.get("package_files"), PACKAGE_FILES))
    log(f"  {name}: reused {history.name} (computed in {rec['wall']:.1f} s"
        + (f"; package sources differ from this one in {', '.join(rec['package_diff'])})"
           if rec["package_diff"] else ", same package sources)"))
    return rec


# ---- comparisons -------------------------------------------------------------------------------

def omega_at(rec, t):
    h = rec["history"]
    return np.interp(t, h["t"], h["driven.omega"])


def window_mean(rec, a, b, samples=4001):
    s = np.linspace(a, b, samples)
    return float(np.trapezoid(omega_at(rec, s), s) / (b - a))


def compare(run, ref, plan):
    """Error of ``run`` against ``ref``: max over the run's output times (with the time of
    the max), at the report times, of the late mean; None where either run had stopped."""
    h = run["history"]
    end = min(run["t_reached"], ref["t_reached"])
    keep = h["t"] <= end + 1e-12
    t = h["t"][keep]
    e = h["driven.omega"][keep] - omega_at(ref, t)
    k = int(np.argmax(np.abs(e)))
    at = {T: (float(omega_at(run, T) - omega_at(ref, T)) if T <= end + 1e-12 else None)
          for T in plan["times"]}
    a, b = plan["late"]
    late = (window_mean(run, a, b) - window_mean(ref, a, b)) if b <= end + 1e-12 else None
    return dict(max=float(abs(e[k])), t_max=float(t[k]), at=at, late=late, upto=end,
                series=(t, e))


def max_difference(a, b, window):
    """max |omega_a - omega_b| over [t0, t1] on the union of both runs' output times."""
    t0, t1 = window
    t = np.union1d(a["history"]["t"], b["history"]["t"])
    t = t[(t >= t0 - 1e-12) & (t <= min(t1, a["t_reached"], b["t_reached"]) + 1e-12)]
    d = omega_at(a, t) - omega_at(b, t)
    k = int(np.argmax(np.abs(d)))
    return float(abs(d[k])), float(t[k])


def decimals(spread):
    """Decimal places of omega that a spread of ``spread`` rad/s leaves converged."""
    return 12 if spread <= 0 else max(0, int(np.floor(-np.log10(2.0 * spread))))


def loop_coordinate(profile):
    """(s, N): arc length of the deformed belt from where it crosses x = 0 below the driver,
    in the belt's direction, and the axial force there (a spatial coordinate for both
    elements)."""
    rx, ry, N = profile["rx"], profile["ry"], profile["axial_force"]
    if np.hypot(rx[-1] - rx[0], ry[-1] - ry[0]) < 1e-9:       # closed loop sampled twice at 0
        rx, ry, N = rx[:-1], ry[:-1], N[:-1]
    nxt = np.roll(np.arange(len(rx)), -1)
    crossing = np.flatnonzero((ry < 0) & (rx <= 0) & (rx[nxt] > 0))
    i = int(crossing[0]) if len(crossing) else 0
    order = np.roll(np.arange(len(rx)), -(i + 1))
    x, y, n = rx[order], ry[order], N[order]
    w = -rx[i] / (rx[nxt[i]] - rx[i]) if rx[nxt[i]] != rx[i] else 0.0
    x0, y0 = rx[i] + w * (rx[nxt[i]] - rx[i]), ry[i] + w * (ry[nxt[i]] - ry[i])
    steps = np.hypot(np.diff(np.concatenate(([x0], x))), np.diff(np.concatenate(([y0], y))))
    return np.cumsum(steps), n


def span_forces(profile):
    """Mean axial force over the middle 60 % of the lower and upper spans (by position)."""
    x, y, N = profile["rx"], profile["ry"], profile["axial_force"]
    span = (x > 0.2 * DISTANCE) & (x < 0.8 * DISTANCE)
    return float(N[span & (y < 0)].mean()), float(N[span & (y > 0)].mean())


def force_difference(a, b, samples=2000):
    """max |N_a - N_b| along the belt, both on the deformed arc length from below the driver."""
    sa, na = loop_coordinate(a)
    sb_, nb = loop_coordinate(b)
    s = np.linspace(0.0, min(sa[-1], sb_[-1]), samples)
    return float(np.max(np.abs(np.interp(s, sa, na) - np.interp(s, sb_, nb))))


def reference_uncertainty(ref_checks, element):
    """How far the reference may be from the converged omega_driven [rad/s]: the larger of the
    step change and the finer-mesh change times 2^p / (2^p - 1), p the observed mesh order
    (at least 1, at most 4), as a Richardson estimate of the reference's mesh error."""
    by = {c["role"]: c for c in ref_checks if c["reference"] == element}
    step, coarse, fine = (by.get(k) for k in ("step x 2", "mesh x 2 coarser",
                                               "mesh x 2 finer, step x 2"))
    if not (step and fine):
        return float("nan")
    ratio = coarse["max"] / fine["max"] if coarse and fine["max"] > 0 else 2.0
    p = min(max(np.log2(ratio), 1.0), 4.0) if ratio > 1 else 1.0
    return max(step["max"], fine["max"] * 2 ** p / (2 ** p - 1))


def drift(rec):
    td = rec["history"].get("tangential_displacement")
    if td is None or not len(td):
        return None, None
    return float(td[-1]), float(np.max(np.abs(td)))


def other_friction(element):
    return "tangential" if scene_setting(element, "contact", "friction", "vector") == "vector" \
        else "vector"


def other_stress_free(element):
    return "path" if scene_setting(element, "path", "stress_free", "straight") == "released" \
        else "released"


# ---- the stationary drive ----------------------------------------------------------------------

def stationary_attempts():
    """(friction, active-set passes, stress_free): the scene's own settings first, then
    variants; None keeps the scene's."""
    law, free = other_friction("transport"), other_stress_free("transport")
    attempts = [(None, None, None), (law, None, None), (None, 3, None), (law, 3, None),
                (None, 3, free), (law, 3, free)]
    seen, out = set(), []
    for f, p, s in attempts:
        key = (f or scene_setting("transport", "contact", "friction", "vector"),
               p or scene_setting("transport", "analysis", "active_set_passes", 3),
               s or scene_setting("transport", "path", "stress_free", "straight"))
        if key not in seen:
            seen.add(key)
            out.append(key)
    return out


def stationary_study(workdir, repeats):
    attempts = stationary_attempts()
    runs = run_variants(SCENE_DATA["transport"], [stationary_variant(*a) for a in attempts],
                        workdir, repeats=repeats)
    rows = []
    for (friction, passes, stress_free), tries in zip(attempts, runs):
        last = tries[-1]
        s = last.summary or {}
        driven = s.get("pulleys", {}).get("driven", {})
        torque = driven.get("torque")
        row = dict(friction=friction, passes=passes, stress_free=stress_free,
                   converged=last.finished, failure=last.message,
                   wall=statistics.median(r.wall for r in tries), walls=[r.wall for r in tries],
                   solve=statistics.median((r.summary or {}).get("wall_time_s", np.nan)
                                           for r in tries),
                   iterations=s.get("newton_iterations"), omega=driven.get("omega"),
                   torque=torque, v0=s.get("v0"),
                   balanced=bool(torque is not None
                                 and abs(torque - LOAD_TORQUE) < 1e-3 * LOAD_TORQUE))
        rows.append(row)
        log(f"  stationary, friction {friction}, {passes} passes, stress_free {stress_free}: "
            f"{'converged' if row['converged'] else 'FAILED'} in {row['wall']:.2f} s, "
            f"omega_driven = {row['omega']}, torque = {row['torque']}")
    return rows


def stationary_variant(friction, passes, stress_free):
    """The transport scene as a stationary analysis with the driven pulley loaded: its
    [analysis] table without the time integration keys."""
    analysis = {k: v for k, v in SCENE_DATA["transport"]["analysis"].items() if k not in (
        "t_end", "dt", "dt_min", "dt_max", "scheme", "rho_inf", "beta", "gamma",
        "output_every", "history_every", "initial", "initial_state")}
    return {"analysis": dict(analysis, kind="stationary", active_set_passes=passes),
            "pulley.driven.load_torque": LOAD_TORQUE, **variant(
                "transport", stress_free=stress_free, friction=friction)}


def warm_up(workdir):
    """Compile the numba kernels and import the plotting stack before anything is timed."""
    for element in ELEMENTS:
        dt = committed(element)[1]
        run_variant(SCENE_DATA[element], variant(element, dt=dt, t_end=10 * dt), workdir)


# ---- plot --------------------------------------------------------------------------------------

STYLE = {("transport", "paper"): dict(color="C0", marker="o"),
         ("transport", "fine"): dict(color="C0", marker="s", mfc="none"),
         ("transport", "finer"): dict(color="C0", marker="^", mfc="none"),
         ("standard", "paper"): dict(color="C3", marker="o"),
         ("standard", "fine"): dict(color="C3", marker="s", mfc="none"),
         ("standard", "finer"): dict(color="C3", marker="^", mfc="none")}
REF_COLOUR = {"transport": "C0", "standard": "C3"}
RUN_COLOUR = {"transport": "C9", "standard": "C1"}


def write_plot(path, sweeps, reference, errors, scenes, plan):
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    ax = axes[0, 0]
    groups = {}
    for rec in sweeps:
        groups.setdefault((rec["element"], rec["mesh"]), []).append(rec)
    for key, recs in groups.items():
        ok = [r for r in recs if r["converged"]]
        if not ok:
            continue
        err = [max(errors[r["name"]]["max"], 1e-6) for r in ok]
        ax.loglog([r["wall"] for r in ok], err, "-", label=f"{key[0]}, {ok[0]['elements']} elements",
                  **STYLE.get(key, {}))
        for r, e in zip(ok, err):
            ax.annotate(f"{r['dt']:g}", (r["wall"], e), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
    ax.axhline(TARGET_ERROR, color="k", ls=":", lw=1)
    ax.axvline(TARGET_WALL * plan["t_end"], color="k", ls=":", lw=1)
    ax.text(TARGET_WALL * plan["t_end"], TARGET_ERROR, " target", fontsize=8, va="bottom")
    ax.set(xlabel=f"wall time of sb.run [s] for {plan['t_end']:g} s simulated",
           ylabel="max |omega_driven - omega_ref| [rad/s]",
           title="error against cost (each element against its reference; labels: dt [s])")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[0, 1]
    for element, rec in reference.items():
        h = rec["history"]
        ax.plot(h["t"], h["driven.omega"], lw=1.5, color=REF_COLOUR[element],
                label=f"{element} reference ({rec['elements']} el., dt {rec['dt']:g})")
    for element, rec in scenes.items():
        h = rec["history"]
        ax.plot(h["t"], h["driven.omega"], "--", lw=1, color=RUN_COLOUR[element],
                label=f"{element} as committed ({rec['elements']} el., dt {rec['dt']:g})")
    ax.set(xlabel="t [s]", ylabel="omega_driven [rad/s]", title="driven pulley")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)

    ax = axes[1, 0]
    for rec in sweeps:
        if rec["mesh"] != "paper" or not rec["converged"]:
            continue
        t, e = errors[rec["name"]]["series"]
        ax.semilogy(t, np.maximum(np.abs(e), 1e-7), lw=0.8,
                    color=STYLE[(rec["element"], "paper")]["color"],
                    alpha=1.0 if rec["dt"] == committed(rec["element"])[1] else 0.35,
                    label=f"{rec['element']} {rec['elements']} el., dt {rec['dt']:g}")
    ax.axhline(TARGET_ERROR, color="k", ls=":", lw=1)
    ax.set(xlabel="t [s]", ylabel="|omega_driven - omega_ref| [rad/s]",
           title="error over time, paper meshes (scene's step drawn dark)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1, 1]
    for element, rec in reference.items():
        s, n = loop_coordinate(rec["profile"])
        ax.plot(s, n, lw=1.5, color=REF_COLOUR[element], label=f"{element} reference")
    for element, rec in scenes.items():
        s, n = loop_coordinate(rec["profile"])
        ax.plot(s, n, "--", lw=1, color=RUN_COLOUR[element], label=f"{element} as committed")
    ax.set(xlabel="arc length of the deformed belt from below the driver [m]",
           ylabel="axial force [N]", title=f"axial force along the belt at t = {plan['t_end']:g} s")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---- report ------------------------------------------------------------------------------------

def f_or(x, fmt, missing="-"):
    return missing if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


def sweep_table(recs, errors, cross, finest, plan):
    times = plan["times"]
    headers = (["elements", "dt [s]", "sb.run wall [s]", "runs", "CPU [s]", "time loop [s]",
                "steps", "Newton it.", "it./step", "cut", "rejected", "of them unsettled",
                "max err [rad/s]", "at t [s]"] + [f"err({T:g})" for T in times]
               + ["late-mean err", "max err vs finest mesh", "max err vs other element's ref"])
    rows = []
    for r in recs:
        e = errors[r["name"]]
        status = "" if r["converged"] else f" (stopped at {r['t_reached']:.3g} s)"
        rows.append([r["elements"], f"{r['dt']:g}", f"{r['wall']:.2f}{status}", len(r["walls"]),
                     f"{r['cpu']:.2f}", f"{r['solve']:.2f}", r["steps"], r["iterations"],
                     f"{r['iterations'] / max(r['steps'], 1):.1f}", r["cut_steps"],
                     r["rejected"], r["unsettled_rejected"], f"{e['max']:.2e}",
                     f"{e['t_max']:.3f}"] + [f_or(e["at"][T], "+.1e") for T in times]
                    + [f_or(e["late"], "+.1e"), f"{finest[r['name']]['max']:.2e}",
                       f"{cross[r['name']]['max']:.3f}"])
    return table(headers, rows, align="---")


def cheapest(recs, errors, tol):
    ok = [r for r in recs if r["converged"] and errors[r["name"]]["max"] <= tol]
    return min(ok, key=lambda r: r["wall"]) if ok else None


def scene_line(element):
    d = tomllib.loads(SCENE_TEXT[element])
    a, p, c = d["analysis"], d["path"], d["contact"]
    free = p.get("stress_free", "straight")
    if free == "released":
        free += f" over {p.get('release_times', [0.0, 0.05])} s"
    return (f"`{SCENES[element].relative_to(ROOT)}`: mesh {d['mesh']}, dt = {a['dt']:g} s, "
            f"{a.get('scheme', 'trapezoidal')} rho_inf = {a.get('rho_inf', 0.8):g}, "
            f"active_set_passes = {a.get('active_set_passes', 3)}, friction \"{c.get('friction', 'vector')}\", "
            f"stress_free = {free}, output every {a.get('history_every', 1)} step(s) to history.csv "
            f"and every {a.get('output_every', 10)} to .vtu")


ITERATION_WINDOWS = ((0.0, 0.05), (0.05, 0.6), (0.6, 1.0))   # pretension, spin-up, full speed


def profile_section(stats, history, what):
    """Markdown lines: where the time loop of one run goes per Newton iteration (summary.json
    "stats"), and its Newton iterations per step over time (history.csv)."""
    n, steps = max(stats["newton_iterations"], 1), max(stats["steps"], 1)
    parts = {"assembly (residuals, Jacobians, contact branches)": stats["assembly_time_s"],
             "factorisation": stats["factorization_time_s"], "solves": stats["solve_time_s"],
             "output (observer)": stats["observer_time_s"]}
    parts["Python overhead of the loop and the solver"] = stats["wall_time_s"] - sum(parts.values())
    lines = [f"### Profile of {what}\n",
             f"Time loop {stats['wall_time_s']:.2f} s: {stats['steps']} steps "
             f"({stats['rejected_steps']} attempts rejected: {stats['rejections']}), "
             f"{stats['newton_iterations']} Newton iterations ({n / steps:.2f} per step), "
             f"{stats['evaluations']} evaluations ({stats['evaluations'] / steps:.2f} per step), "
             f"{stats['jacobians']} Jacobians of which {stats['factorizations']} factorised.\n",
             table(["part", "s", "ms per iteration", "share"],
                   [[k, f"{v:.3f}", f"{1e3 * v / n:.3f}", f"{v / stats['wall_time_s']:.0%}"]
                    for k, v in parts.items()], align="---")]
    t, it = history["t"], history["newton_iterations"]
    windows = [(a, b, (t > a) & (t <= b + 1e-12)) for a, b in ITERATION_WINDOWS]
    lines += ["", "Newton iterations per step over time:", "",
              table(["window [s]", "steps", "iterations per step"],
                    [[f"{a:g}-{b:g}", int(keep.sum()), f"{it[keep].mean():.2f}"]
                     for a, b, keep in windows if np.any(keep)], align="---"), ""]
    return lines


def print_profile(run_dir):
    """``--profile RUN_DIR``: the profile section of a finished run of the transport scene."""
    summary = json.loads((run_dir / "summary.json").read_text())
    history = read_columns(run_dir / "history.csv", HISTORY_COLUMNS)
    print("\n".join(profile_section(summary["stats"], history, f"the run in {run_dir}")))


def write_report(path, png, plan, info, refs, reference, ref_checks, sweeps, errors, cross,
                 finest, stationary, agreement, variants, args, elapsed):
    t_end = plan["t_end"]
    budget = TARGET_WALL * t_end
    scene = {e: next(r for r in sweeps if r["element"] == e
                     and (r["mesh"], r["dt"]) == committed(e)) for e in ELEMENTS}
    target, standard = scene["transport"], scene["standard"]
    te, se = errors[target["name"]], errors[standard["name"]]
    wall_ok = target["converged"] and target["wall"] < budget
    error_ok = target["converged"] and te["max"] <= TARGET_ERROR
    why = ([] if wall_ok else [f"wall {target['wall']:.2f} s >= {budget:g} s"]) + \
          ([] if error_ok else [f"error {te['max']:.3f} rad/s > {TARGET_ERROR:g} rad/s"])
    u = {e: reference_uncertainty(ref_checks, e) for e in ELEMENTS}
    loads = [x for r in sweeps for x in r["loads"]]
    lines = []
    w = lines.append
    w("# The paper's belt drive: error against cost\n")
    w(f"Written by `benchmarks/belt_drive.py`{' --quick (a smoke test, not a measurement)' if args.quick else ''}"
      f" in {elapsed / 60:.1f} min.  Plot: [`{png.name}`]({png.name}); numbers: "
      f"[`belt_drive.json`](belt_drive.json); reference data: `belt_drive_reference_<name>.csv` "
      f"(history) and `belt_drive_reference_<name>_profile.csv` (final profile).\n")
    w(f"Machine: {info['cpu']}, {info['cores']} cores, {info['platform']}; Python {info['python']}, "
      f"numpy {info['numpy']}, scipy {info['scipy']}, scikit-fem {info['skfem']}, numba "
      f"{info['numba']}, pyvista {info['pyvista']}, matplotlib {info['matplotlib']}; "
      f"skfem-belt commit {info['commit']} at the start, package source hash {info['package_start']}"
      + ("" if info["package_start"] == info["package_end"] else
         f" (**the sources changed during the run**: {info['package_end']} at the end; modules "
         f"are imported once, so the runs used the first)")
      + f".  Load average (1, 5, 15 min) at the start "
      f"{', '.join(f'{x:.2f}' for x in info['load_start'])}, at the end "
      f"{', '.join(f'{x:.2f}' for x in info['load_end'])}; 1-min load when the sweep runs started: "
      f"{min(loads):.2f}-{max(loads):.2f}.  The machine is shared: wall times under load can be "
      f"well above the CPU times beside them.\n")
    w("Scenes (read once at the start):\n")
    for e in ELEMENTS:
        w(f"- {e}: {scene_line(e)}")
    w("")
    w(f"![error against wall time, omega_driven, error over time, axial force]({png.name})\n")

    w("## Target\n")
    w("> The paper took 595 s (standard, 60 elements) and 350 s (transport, 40 elements) for 1 s "
      "of simulated time. [...] Target for the transport run with mu = 1.2: 1 s simulated in "
      "under 5 s wall on this machine, with the driven pulley's angular velocity within 0.06 rad/s "
      "(0.5 % of full speed) of a converged reference (finer mesh and step) at every output time; "
      "report the same for the standard run.\n")
    w(f"**Verdict (transport element, the scene as committed: {target['elements']} elements, "
      f"dt = {target['dt']:g} s): {'MET' if wall_ok and error_ok else 'NOT MET'}**"
      + (f" ({'; '.join(why)})" if why else "")
      + (f" with a small margin in time ({100 * (1 - target['wall'] / budget):.0f} %: more load "
         f"on the machine can push it over)" if wall_ok and target["wall"] > 0.9 * budget else "")
      + f".  Wall time of `sb.run` {target['wall']:.2f} s for {target['t_reached']:g} s simulated "
      f"(median of {len(target['walls'])}: {', '.join(f'{x:.2f}' for x in target['walls'])} s; CPU "
      f"{target['cpu']:.2f} s; the time loop alone {target['solve']:.2f} s); max |omega_driven - "
      f"omega_ref| = {te['max']:.4f} rad/s over its {len(target['history']['t'])} output times "
      f"(at t = {te['t_max']:.3f} s); at "
      + ", ".join(f"{T:g} s: {f_or(te['at'][T], '+.4f')}" for T in plan["times"])
      + f" rad/s.  On CPU time instead of wall time the time part is "
      f"{'met' if target['converged'] and target['cpu'] < budget else 'not met'} "
      f"({target['cpu']:.2f} s; load average {statistics.median(target['loads']):.2f} at its "
      f"runs).  The reference ({reference['transport']['elements']} elements, dt "
      f"{reference['transport']['dt']:g} s) is itself uncertain by about {u['transport']:.3f} rad/s "
      f"(section 1).  Paper: {PAPER_WALL['transport']:g} s.\n")
    w(f"**Standard element (the scene as committed: {standard['elements']} elements, dt = "
      f"{standard['dt']:g} s)**: wall {standard['wall']:.2f} s (median of {len(standard['walls'])}; "
      f"CPU {standard['cpu']:.2f} s, time loop {standard['solve']:.2f} s)"
      + ("" if standard["converged"] else f", STOPPED at {standard['t_reached']:.3g} s")
      + f"; max error against the standard reference {se['max']:.4f} rad/s (at t = "
      f"{se['t_max']:.3f} s), at "
      + ", ".join(f"{T:g} s: {f_or(se['at'][T], '+.4f')}" for T in plan["times"])
      + f" rad/s (reference uncertain by about {u['standard']:.3f} rad/s): the accuracy part "
      f"{'met' if standard['converged'] and se['max'] <= TARGET_ERROR else 'not met'}, the wall "
      f"part {'met' if standard['converged'] and standard['wall'] < budget else 'not met'}.  Paper: "
      f"{PAPER_WALL['standard']:g} s.\n")
    lines += profile_section(target["stats"], target["history"],
                             f"the transport scene as committed (its first timed run; "
                             f"max error {te['max']:.4f} rad/s)")
    for e in ELEMENTS:
        best = cheapest([r for r in sweeps if r["element"] == e], errors, TARGET_ERROR)
        w(f"- Cheapest {e} run of the sweep within {TARGET_ERROR:g} rad/s of its reference: "
          + (f"{best['elements']} elements, dt = {best['dt']:g} s, {best['wall']:.2f} s wall, "
             f"{best['cpu']:.2f} s CPU (error {errors[best['name']]['max']:.4f} rad/s)."
             if best else "none."))
    w("")

    w("## 1. References and how converged they are\n")
    rows = []
    for name, r in refs.items():
        role = ("reference" if reference[r["element"]] is r else
                next(c["role"] for c in ref_checks if c["name"] == name))
        cached = ("no" if not r.get("cached") else "yes" if not r.get("package_diff") else
                  f"yes, by an earlier version ({len(r['package_diff'])} package files differ)")
        rows.append([name, role, r["elements"], f"{r['dt']:g}", f"{r['wall']:.1f}", r["steps"],
                     r["iterations"], r["rejected"], r["unsettled_rejected"]]
                    + [f"{omega_at(r, T):.4f}" if T <= r["t_reached"] + 1e-12 else "-"
                       for T in plan["times"]]
                    + [f"{window_mean(r, *plan['late']):.4f}", cached])
    w(table(["run", "role", "elements", "dt [s]", "wall [s]", "steps", "Newton it.", "rejected",
             "of them unsettled"] + [f"omega({T:g})" for T in plan["times"]]
            + [f"mean {plan['late'][0]:g}-{plan['late'][1]:g} s", "cached"], rows, align="---"))
    w("")
    w("Differences of omega_driven [rad/s], check minus reference: max over the whole run on the "
      "union of output times, at the report times, and of the late mean.\n")
    w(table(["reference", "check", "change", "max diff", "at t [s]"]
            + [f"diff({T:g})" for T in plan["times"]] + ["late-mean diff"],
            [[reference[c["reference"]]["name"], c["name"], c["role"], f"{c['max']:.2e}",
              f"{c['t_max']:.3f}"] + [f_or(c["at"][T], "+.1e") for T in plan["times"]]
             + [f_or(c["late"], "+.1e")] for c in ref_checks], align="---"))
    w("")
    for e in ELEMENTS:
        by = {c["role"]: c for c in ref_checks if c["reference"] == e}
        step, coarse, fine = (by.get(k) for k in ("step x 2", "mesh x 2 coarser",
                                                   "mesh x 2 finer, step x 2"))
        if not (step and coarse and fine):
            continue
        ratio = coarse["max"] / fine["max"] if fine["max"] > 0 else np.inf
        p = min(max(np.log2(ratio), 1.0), 4.0) if ratio > 1 else 1.0
        w(f"- {e} reference: twice the step changes omega_driven by at most {step['max']:.1e} "
          f"rad/s; the meshes twice as coarse / twice as fine by {coarse['max']:.1e} / "
          f"{fine['max']:.1e} rad/s (ratio {ratio:.1f}"
          + (f", an observed order {np.log2(ratio):.1f} in the element size" if ratio > 1 else
             ": no clean convergence in the mesh")
          + f").  The reference's mesh error is then about the finer-mesh change times "
          f"2^p / (2^p - 1) = {2 ** p / (2 ** p - 1):.2f} (p = {p:.1f}, at least 1), and with the "
          f"step change the reference is within about {u[e]:.1e} rad/s of the converged "
          f"omega_driven at every output time: "
          f"{decimals(u[e])} decimal place(s) of omega_driven (up to 12 rad/s), "
          f"{100 * u[e] / TARGET_ERROR:.0f} % of the target's {TARGET_ERROR:g} rad/s; errors in "
          f"section 2 below ~{u[e]:.0e} rad/s are not resolved by it.  Late mean: "
          + ", ".join(f"{c['role']} {f_or(c['late'], '+.1e')}" for c in (step, coarse, fine)) + ".")
    tr, st = reference["transport"], reference["standard"]
    both, at = max_difference(tr, st, (0.0, t_end))
    w(f"- The two references are independent discretisations (different elements, meshes and "
      f"kinematics) of the same belt: they differ by at most {both:.1e} rad/s (at t = {at:.3f} s), "
      f"{'within' if both <= u['transport'] + u['standard'] else 'more than'} the sum of their "
      f"uncertainties ({u['transport'] + u['standard']:.1e} rad/s).")
    w("")

    w("## 2. Error against cost\n")
    w("Errors [rad/s] against the element's own reference: `max err` over all output times (every "
      "step); `err(t)` = omega - omega_ref (signed); `late-mean err` of the mean over "
      f"{plan['late'][0]:g}-{plan['late'][1]:g} s; `max err vs finest mesh` against the "
      "finest-mesh check run of section 1 (twice the reference's step); the last column against "
      "the other element's reference.  `cut`: steps shorter than dt away from the kinks of the "
      "scene's functions (the integrator halved the step); `rejected`: attempts the integrator "
      "refused (Newton failed, or its contact branches did not settle); `of them unsettled`: "
      "those refused for unsettled branches (summary.json `stats`); `runs`: timed repeats "
      "(median shown); `time loop`: summary.json `wall_time_s` (without building the model and "
      "the final files and pictures).\n")
    for e in ELEMENTS:
        w(f"### {e} element\n")
        w(sweep_table([r for r in sweeps if r["element"] == e], errors, cross, finest, plan) + "\n")
    rd = [r["repeat_difference"] for r in sweeps if r["repeat_difference"] is not None]
    if rd:
        w(f"Repeated runs give {'identical' if max(rd) == 0 else f'omega_driven equal to {max(rd):.1e} rad/s in'} "
          "histories: the repeats time the same computation.\n")

    w("## 3. The stationary belt drive\n")
    w(f"`[analysis] kind = \"stationary\"` of the transport scene ({target['elements']} elements) "
      f"with `load_torque = {LOAD_TORQUE:g}` N m on the driven pulley (`dt` and the time "
      f"integration keys removed), the driver at 12 rad/s.  Wall time of `sb.run`, median of "
      f"{args.stationary_repeats} where it converges.  In a stationary state the belt's torque "
      f"on the driven pulley equals the load (one of the stationary equations): the `torque = "
      f"load` column checks it.\n")
    w(table(["friction", "active-set passes", "stress_free", "result", "wall [s]", "solve [s]",
             "Newton it.", "omega_driven [rad/s]", "belt torque on driven [N m]",
             "torque = load", "v0 [m/s]"],
            [[s["friction"], s["passes"], s["stress_free"],
              "converged" if s["converged"] else f"failed: {s['failure'][:220]}",
              f"{s['wall']:.2f}", f_or(s["solve"], ".2f"), s["iterations"],
              f_or(s["omega"], ".5f"), f_or(s["torque"], ".4f"),
              ("yes" if s["balanced"] else "NO") if s["converged"] else "-", f_or(s["v0"], ".5f")]
             for s in stationary], align="---"))
    w("")
    own = stationary[0]
    good = next((s for s in stationary if s["converged"] and s["balanced"]), None)
    if own["converged"] and own["balanced"]:
        w(f"The scene's own settings give omega_driven = {own['omega']:.5f} rad/s in "
          f"{own['wall']:.2f} s.\n")
    else:
        w(f"With the scene's own settings (friction \"{own['friction']}\", {own['passes']} "
          f"active-set pass(es), stress_free = {own['stress_free']}) the stationary analysis "
          + ("fails" if not own["converged"] else "ends on a state that violates the torque balance")
          + "." + (f"  The first variant that gives a balanced state: friction "
                   f"\"{good['friction']}\", {good['passes']} passes, stress_free = "
                   f"{good['stress_free']}: omega_driven = {good['omega']:.5f} rad/s in "
                   f"{good['wall']:.2f} s (the transport scene's dynamic run: {target['wall']:.1f} s "
                   f"for {target['t_reached']:g} s)." if good else
                   "  None of the variants tried gives a balanced state.") + "\n")
    bad = [s for s in stationary if s["converged"] and not s["balanced"]]
    if bad:
        w("**Odd:** " + "; ".join(
            f"friction \"{s['friction']}\", {s['passes']} pass(es), stress_free = "
            f"{s['stress_free']} reports convergence with the belt torque on the driven pulley "
            f"{s['torque']:.3f} N m against the load {LOAD_TORQUE:g} N m (omega_driven "
            f"{s['omega']:.5f})" for s in bad)
          + ": a stationary state must balance the torque, so these results are wrong although "
          "`converged` is true.\n")

    w("## 4. Standard against transport element\n")
    w(f"omega_driven [rad/s]: max |difference| over the ramp {plan['ramp'][0]:g}-{plan['ramp'][1]:g} s"
      f" and over the whole run, the means over {plan['late'][0]:g}-{plan['late'][1]:g} s; span "
      f"forces [N]: mean axial force in the middle 60 % of the lower / upper span at t = "
      f"{t_end:g} s (located by position).  The variants change only the named setting of both "
      f"scenes (paper meshes, the scenes' steps, one run each).\n")
    w(table(["pair", "max diff on ramp", "at t [s]", "max diff 0-t_end", "late mean standard",
             "late mean transport", "late-mean diff", "spans standard (lower / upper)",
             "spans transport", "max axial force diff along the belt [N]"],
            [[a["label"], f"{a['ramp']:.3f}", f"{a['ramp_t']:.3f}", f"{a['all']:.3f}",
              f"{a['late_standard']:.4f}", f"{a['late_transport']:.4f}",
              f"{a['late_diff']:+.4f}",
              f"{a['spans_standard'][0]:.1f} / {a['spans_standard'][1]:.1f}",
              f"{a['spans_transport'][0]:.1f} / {a['spans_transport'][1]:.1f}",
              f"{a['force']:.1f}"] for a in agreement], align="---"))
    w("")
    scene_force = {e: force_difference(scene[e]["profile"], reference[e]["profile"])
                   for e in ELEMENTS}
    w(f"Axial force at t = {t_end:g} s of the scenes as committed against their own references "
      f"(max over the belt, on the deformed arc length): transport {scene_force['transport']:.1f} N, "
      f"standard {scene_force['standard']:.1f} N (forces along the belt "
      f"{min(reference['transport']['profile']['axial_force']):.0f}-"
      f"{max(reference['transport']['profile']['axial_force']):.0f} N; see the plot).\n")
    stopped = [r for r in variants if not r["converged"]]
    for r in stopped:
        w(f"- {r['name']} stopped at t = {r['t_reached']:.4g} s: {r['failure']}")
    if stopped:
        w("")
    w("Configuration drift of the transport element (`tangential_displacement` of history.csv: "
      "the mean displacement of the nodes along their reference tangents, i.e. how far the "
      "configuration has moved through the mesh):\n")
    drifts = [(r, *drift(r)) for r in list(refs.values()) + sweeps + variants
              if r["element"] == "transport"]
    w(table(["run", "elements", "dt [s]", "at t_end [mm]", "max over the run [mm]"],
            [[r["name"], r["elements"], f"{r['dt']:g}", f"{1e3 * end:+.3f}", f"{1e3 * most:.3f}"]
             for r, end, most in drifts if end is not None], align="---"))
    w("")
    w("## Reading\n")
    for text in reading(sweeps, errors, target, standard):
        w(f"- {text}")
    w("")
    w("## Method\n")
    w("See the docstring of `benchmarks/belt_drive.py`.  This run: t_end = "
      f"{t_end:g} s, repeats = {args.repeats} (3 for the transport scene as committed, 1 for runs "
      f"over {SINGLE_RUN_ABOVE:g} s); meshes "
      + "; ".join(f"{e}: " + ", ".join(f"{k} = {v or 'scene file'}" for k, v in MESHES[e].items())
                  for e in ELEMENTS)
      + ".  Run outputs go to a temporary folder and are deleted; only this report, the plot, "
      "belt_drive.json and the reference data files are written.\n")
    path.write_text("\n".join(lines))


def reading(sweeps, errors, target, standard):
    out = []
    for e in ELEMENTS:
        recs = sorted([r for r in sweeps if r["element"] == e and r["mesh"] == "paper"
                       and r["converged"]], key=lambda r: -r["dt"])
        if len(recs) >= 2:
            out.append(f"{e}, paper mesh ({recs[0]['elements']} elements), max error by dt [s]: "
                       + ", ".join(f"{r['dt']:g}: {errors[r['name']]['max']:.3f}" for r in recs)
                       + " rad/s.")
            own = next((r for r in recs if r["dt"] == committed(e)[1]), None)
            small = recs[-1]
            if own is not None and own is not small and \
                    errors[own["name"]]["max"] < 0.8 * errors[small["name"]]["max"]:
                out.append(
                    f"{e}: the scene's step dt = {own['dt']:g} s is more accurate "
                    f"({errors[own['name']]['max']:.3f} rad/s) than the smallest step on the same "
                    f"mesh ({small['dt']:g} s: {errors[small['name']]['max']:.3f} rad/s, at t = "
                    f"{errors[small['name']]['t_max']:.2f} s), which leaves mostly the mesh's error: "
                    f"step and mesh errors partly cancel at the scene's step, so its accuracy "
                    f"margin is smaller than its error suggests.")
        by_dt = {}
        for r in sweeps:
            if r["element"] == e and r["converged"]:
                by_dt.setdefault(r["dt"], []).append(r)
        same = {dt: sorted(rs, key=lambda r: r["elements"]) for dt, rs in by_dt.items() if len(rs) > 1}
        if same:
            out.append(f"{e}, meshes at the same step: " + "; ".join(
                f"dt {dt:g}: " + " / ".join(f"{errors[r['name']]['max']:.3f} ({r['elements']} el.)"
                                            for r in rs) for dt, rs in sorted(same.items()))
                + " rad/s.")
        for r in sweeps:
            if r["element"] == e and not r["converged"]:
                out.append(f"{e}, {r['elements']} elements, dt = {r['dt']:g}: stopped at "
                           f"t = {r['t_reached']:.4g} s ({r['failure']}).")
    busy = [r for r in sweeps if r["rejected"]]
    if busy:
        out.append("Rejected attempts / of them on unsettled branches: " + ", ".join(
            f"{r['name']} {r['rejected']} / {r['unsettled_rejected']} (of {r['steps']} steps)"
            for r in busy) + ".")
    out.append(f"Simulated seconds per wall second: the transport scene "
               f"{target['t_reached'] / target['wall']:.3f}, the standard scene "
               f"{standard['t_reached'] / standard['wall']:.3f}; the paper's runs "
               f"{1 / PAPER_WALL['transport']:.4f} and {1 / PAPER_WALL['standard']:.4f}.")
    return out


# ---- main --------------------------------------------------------------------------------------

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for the report, plot and data (default benchmarks/reports; "
                             "with --quick a temporary folder)")
    parser.add_argument("--repeats", type=int, default=2,
                        help="timed runs per sweep case (default 2)")
    parser.add_argument("--reuse-references", action="store_true",
                        help="read the reference-level runs from their cached data files when "
                             "these exist and were made from the same scene tables")
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK['t_end']:g} s simulated, coarse references, fewer runs "
                             "(a smoke test, not a measurement)")
    parser.add_argument("--profile", type=Path, default=None, metavar="RUN_DIR",
                        help="print the profile section of a finished run (its summary.json "
                             "and history.csv) and stop")
    args = parser.parse_args(argv)
    if args.profile is not None:
        return print_profile(args.profile)
    plan = QUICK if args.quick else FULL
    if args.quick:
        args.repeats = 1
    if args.out is None:
        args.out = (Path(tempfile.gettempdir()) / "belt_drive_quick") if args.quick else HERE / "reports"
    args.stationary_repeats = 1 if args.quick else 3
    args.out.mkdir(parents=True, exist_ok=True)
    t_end = plan["t_end"]
    sweep_plan = list(plan["sweeps"])
    for e in ELEMENTS:                                   # the scenes' own steps are always run
        if (e, *committed(e)) not in sweep_plan:
            sweep_plan.append((e, *committed(e)))
    info = machine(("skfem_belt", "examples"))      # the commit the runs start from
    workdir = Path(tempfile.mkdtemp(prefix="belt_drive_"))
    try:
        log(f"warm-up (numba compilation, imports); package {PACKAGE_HASH}")
        warm_up(workdir)

        log("references")
        refs, reference, ref_checks, todo = {}, {}, [], []
        for e in ELEMENTS:
            spec = plan["references"][e]
            for mesh, dt, _ in [(*spec["reference"], "reference")] + spec["checks"]:
                name = run_name(e, mesh, dt)
                refs[name] = (load_reference(args.out, name,
                                             config(e, variant(e, mesh, dt, t_end)))
                              if args.reuse_references else None)
                if refs[name] is None:
                    todo.append(case(e, mesh, dt, t_end))
        for rec in run_cases(todo, workdir):
            save_reference(args.out, rec)
            refs[rec["name"]] = rec
        for e in ELEMENTS:
            spec = plan["references"][e]
            reference[e] = refs[run_name(e, *spec["reference"])]
            for mesh, dt, role in spec["checks"]:
                name = run_name(e, mesh, dt)
                ref_checks.append(dict(reference=e, name=name, role=role,
                                       **compare(refs[name], reference[e], plan)))

        log("sweeps")
        sweeps = run_cases([case(e, mesh, dt, t_end, repeats=(
            max(3, args.repeats) if e == "transport" and (mesh, dt) == committed(e)
            and not args.quick else args.repeats)) for e, mesh, dt in sweep_plan], workdir)
        finest_check = {e: refs[run_name(e, *plan["references"][e]["checks"][-1][:2])]
                        for e in ELEMENTS}
        other = {"transport": "standard", "standard": "transport"}
        errors = {r["name"]: compare(r, reference[r["element"]], plan) for r in sweeps}
        cross = {r["name"]: compare(r, reference[other[r["element"]]], plan) for r in sweeps}
        finest = {r["name"]: compare(r, finest_check[r["element"]], plan) for r in sweeps}

        log("stationary drive")
        stationary = stationary_study(workdir, args.stationary_repeats)

        log("standard against transport: the other stress-free configuration and friction law")
        settings = (("stress_free", {e: other_stress_free(e) for e in ELEMENTS}),
                    ("friction", {e: other_friction(e) for e in ELEMENTS}))
        variants = run_cases([case(e, *committed(e), t_end, suffix=f"_{setting}_{values[e]}",
                                   **{setting: values[e]})
                              for setting, values in settings for e in ELEMENTS], workdir)
        named = {r["name"]: r for r in variants}
        pairs = [(f"{setting} = {values['transport']} (paper meshes)",
                  {e: named[run_name(e, *committed(e), f"_{setting}_{values[e]}")]
                   for e in ELEMENTS}) for setting, values in settings]
    finally:
        shutil.rmtree(workdir, ignore_errors=True)

    scenes = {e: next(r for r in sweeps if r["element"] == e and (r["mesh"], r["dt"]) == committed(e))
              for e in ELEMENTS}

    def pair(label, standard, transport):
        ramp, ramp_t = max_difference(standard, transport, plan["ramp"])
        every, _ = max_difference(standard, transport, (0.0, t_end))
        ls, lt = window_mean(standard, *plan["late"]), window_mean(transport, *plan["late"])
        return dict(label=label, ramp=ramp, ramp_t=ramp_t, all=every, late_standard=ls,
                    late_transport=lt, late_diff=ls - lt,
                    spans_standard=span_forces(standard["profile"]),
                    spans_transport=span_forces(transport["profile"]))

    agreement = [pair(f"references ({reference['standard']['elements']} / "
                      f"{reference['transport']['elements']} el.)",
                      reference["standard"], reference["transport"]),
                 pair(f"scenes as committed ({scenes['standard']['elements']} / "
                      f"{scenes['transport']['elements']} el.)",
                      scenes["standard"], scenes["transport"])]
    agreement += [pair(label, runs["standard"], runs["transport"]) for label, runs in pairs]
    for a, (s_rec, t_rec) in zip(agreement, [(reference["standard"], reference["transport"]),
                                             (scenes["standard"], scenes["transport"])]
                                 + [(runs["standard"], runs["transport"]) for _, runs in pairs]):
        a["force"] = force_difference(s_rec["profile"], t_rec["profile"])

    png = args.out / "belt_drive.png"
    write_plot(png, sweeps, reference, errors, scenes, plan)
    info.update(load_end=os.getloadavg(), package_start=PACKAGE_HASH,
                package_end=package_hash())
    seconds = elapsed()
    md = args.out / "belt_drive.md"
    write_report(md, png, plan, info, refs, reference, ref_checks, sweeps, errors, cross, finest,
                 stationary, agreement, variants, args, seconds)

    def slim(rec):
        return {k: rec[k] for k in META_KEYS if k in rec}

    def without_series(c):
        return {k: v for k, v in c.items() if k != "series"}

    numbers = dict(
        machine=info, plan=plan, scenes={e: SCENE_TEXT[e] for e in ELEMENTS},
        references={k: slim(v) for k, v in refs.items()},
        reference={e: r["name"] for e, r in reference.items()},
        reference_checks=[without_series(c) for c in ref_checks],
        sweeps=[dict(slim(r), error=without_series(errors[r["name"]]),
                     error_finest_mesh=finest[r["name"]]["max"],
                     error_other_reference=cross[r["name"]]["max"],
                     drift=drift(r)[0] if r["element"] == "transport" else None) for r in sweeps],
        stationary=stationary, agreement=agreement, variants=[slim(r) for r in variants],
        elapsed=seconds, quick=args.quick)
    (args.out / "belt_drive.json").write_text(json.dumps(numbers, indent=1, default=plain))
    log(f"wrote {md}, {png} and {args.out / 'belt_drive.json'}")


if __name__ == "__main__":
    main()
