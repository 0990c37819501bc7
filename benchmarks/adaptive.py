"""Adaptive meshes (``[mesh] adapt``) against uniform and graded ones: error against elements and
wall time.

What it measures
----------------
1. The stationary paper drive (``examples/paper_belt_drive_ale.toml`` as a stationary run:
   driver 12 rad/s, driven pulley loaded by 3 N m, gravity), against a 630-element mesh
   (0.00125 m on the wraps, 0.00625 m in the spans): max |N_h - N_ref| along the belt relative
   to max |N_ref|, max |p_h - p_ref| [Pa] of the contact pressure, |omega_h - omega_ref| of the
   driven pulley, all at 20000 reference arc lengths; the wall time of ``sb.run``.  Meshes:
   uniform (``elements``), piecewise uniform (``contact_size``, ``span_size`` = 2.5, 5 or 10 x
   contact_size, the paper's kind), graded (the same with ``grading`` 1.2, 1.5, 2) and adaptive
   (``adapt`` tolerances from 0.05 down, from the paper's 40-element mesh).  Also the estimate
   of each run (``skfem_belt.estimate``) and its effectivity (estimate / true error).
2. The goal: the fewest elements of an adaptive mesh whose true error is at most 1 % of the
   largest axial force, against the fewest of a uniform, piecewise-uniform or graded mesh that
   does; met if at most half.  Beside it, what no estimator can beat: the loop's own sizing
   driven by the true element errors (``oracle_study``), and the same drive loaded by 1 N m
   (``second_load_study``: effectivity and adaptive meshes on a second case).
3. The dynamic paper drive (1 s at dt = DYNAMIC_DT = 1 ms: at the scene's 2.5 ms the step's
   error, 0.03 rad/s, hides the mesh's): max |omega_driven - omega_ref| over
   time and the mean over 0.8-1 s, against the cached reference of ``belt_drive.py``
   (158 elements, dt = 1e-4, ``reports/belt_drive_reference_transport_finer_dt0.0001.csv``),
   for piecewise-uniform, graded and adaptive meshes (adapted on the stationary state at full
   speed before the run starts).
4. A statics case with an exact solution: the cantilever under a dead tip load (k = 2, clamped
   in direction only, EA L^2 / EI = 1e7): max |N_h - N| / max |N| on uniform meshes, meshes
   graded towards the clamp, and adaptive ones.

5. The contact quadrature (``[contact] points_per_element``, 2 as in the paper, and 4): the
   driven omega of the dynamic drive at dt = 2e-4 and of the stationary drive on meshes that
   halve in size, the observed order from successive differences, and the cost.  Then whether
   the quadrature sets the fewest elements at 1 % (``quadrature_floor_study``): with 2, 3, 4
   and 6 points, the reference, the oracle meshes and the adaptive loop, each with as many
   points.

Run:  python benchmarks/adaptive.py [--out DIR] [--quick] [--skip-quadrature | --only-quadrature]
Writes DIR/adaptive.md, DIR/adaptive.png and DIR/adaptive.json (DIR defaults to
benchmarks/reports; ``--quick``: fewer meshes, 0.2 s simulated, to a temporary folder).
"""
import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

import skfem_belt as sb  # noqa: E402
from machine import describe  # noqa: E402
from skfem_belt.estimate import estimate  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCENE = ROOT / "examples" / "paper_belt_drive_ale.toml"
SCENE_TEXT = SCENE.read_text()
REFERENCE = {"contact_size": 0.00125, "span_size": 0.00625}
DYNAMIC_REFERENCE = HERE / "reports" / "belt_drive_reference_transport_finer_dt0.0001.csv"
LOAD_TORQUE = 3.0
DYNAMIC_DT = 1e-3
GOAL = 0.01
_T0 = time.perf_counter()


def log(message):
    print(f"[{time.perf_counter() - _T0:7.1f} s] {message}", file=sys.stderr, flush=True)


def drive(mesh=None, kind="stationary", t_end=None, contact=None, dt=None, torque=LOAD_TORQUE):
    data = tomllib.loads(SCENE_TEXT)
    if kind == "stationary":
        for key in ("t_end", "dt", "scheme", "rho_inf", "output_every", "initial"):
            data["analysis"].pop(key, None)
        data["pulley"][1]["load_torque"] = torque
    data["analysis"]["kind"] = kind
    if t_end is not None:
        data["analysis"]["t_end"] = t_end
    if dt is not None:
        data["analysis"]["dt"] = dt
    if mesh is not None:
        data["mesh"] = dict(mesh)
    data["contact"].update(contact or {})
    return sb.Scene.from_dict(data, source=SCENE)


def timed_run(scene, workdir):
    out = Path(tempfile.mkdtemp(dir=workdir))
    try:
        t0 = time.perf_counter()
        try:
            result, failure = sb.run(scene, out=out), None
        except sb.AnalysisFailed as err:
            result, failure = err.result, str(err)
        wall = time.perf_counter() - t0
        history = None
        if (out / "history.csv").exists():
            data = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
            history = (data["t"], data["drivenomega"])
        return result, failure, wall, history
    finally:
        shutil.rmtree(out, ignore_errors=True)


def label(mesh):
    if mesh is None:
        return "paper 40"
    if "adapt" in mesh:
        return f"adapt tol {mesh['adapt']['tolerance']:g}"
    if "elements" in mesh:
        return f"uniform {mesh['elements']}"
    grading = f", grading {mesh['grading']:g}" if "grading" in mesh else ""
    return f"{mesh['contact_size']:g} / {mesh['span_size']:g}{grading}"


def family(mesh):
    if mesh is None:
        return "piecewise"
    if "adapt" in mesh:
        return "adaptive"
    if "elements" in mesh:
        return "uniform"
    return "graded" if "grading" in mesh else "piecewise"


# ---- 1. stationary drive ---------------------------------------------------------------------

def stationary_meshes(quick):
    contacts = (0.02, 0.01, 0.005) if quick else (0.02, 0.014, 0.01, 0.0085, 0.007, 0.006,
                                                     0.005, 0.0035, 0.0025)
    meshes = [None] + [{"elements": n} for n in ((80, 160) if quick else (40, 80, 160, 320))]
    for c in contacts:
        for ratio in ((5,) if quick else (2.5, 5, 10)):
            meshes.append({"contact_size": c, "span_size": ratio * c})
            for grading in ((1.5,) if quick else (1.2, 1.5, 2.0)):
                meshes.append({"contact_size": c, "span_size": max(ratio * c, 0.05),
                               "grading": grading})
    tolerances = (0.05, 0.01) if quick else (0.05, 0.03, 0.02, 0.015, 0.012, 0.01, 0.007,
                                             0.005, 0.003)
    adaptive = []
    for tol in tolerances:
        adaptive.append({"file": "paper_ale_40.vtu",
                         "adapt": {"tolerance": tol, "max_elements": 400}})
    unique = []
    for m in meshes + adaptive:
        if m not in unique:
            unique.append(m)
    return unique


def reference_forces(workdir, torque=LOAD_TORQUE, contact=None):
    """The reference run, the 20000 arc lengths the errors are taken at, N_ref there and the
    largest |N_ref| (the scale of every relative error)."""
    ref, failure, wall, _ = timed_run(drive(REFERENCE, contact=contact, torque=torque), workdir)
    assert failure is None, failure
    x = np.linspace(0.0, ref.model.mesh.length, 20001)[:-1]
    N_ref = ref.model.fields(ref.q, x)["axial_force"]
    return ref, wall, x, N_ref, float(np.max(np.abs(N_ref)))


def stationary_study(workdir, quick):
    ref, _, x, N_ref, scale = reference_forces(workdir)
    p_ref = ref.model.term_fields(ref.q, x)["contact_pressure"]
    omega_ref = ref.summary["pulleys"]["driven"]["omega"]
    rows = []
    for mesh in stationary_meshes(quick):
        result, failure, wall, _ = timed_run(drive(mesh), workdir)
        row = dict(label=label(mesh), family=family(mesh), mesh=mesh, failure=failure,
                   elements=result.model.mesh.n_elements, wall=wall)
        if failure is None:
            row.update(
                force_accuracy(result, x, N_ref, scale),
                p_error=float(np.max(np.abs(result.model.term_fields(result.q, x)
                                            ["contact_pressure"] - p_ref))),
                omega_error=abs(result.summary["pulleys"]["driven"]["omega"] - omega_ref),
                levels=[(lv["elements"], lv["estimate"])
                        for lv in result.summary.get("adapt", {}).get("levels", [])],
                warning=result.summary.get("adapt", {}).get("warning"))
        rows.append(row)
        log(f"  stationary {row['label']}: {row['elements']} elements, {wall:.2f} s, "
            + (f"N error {row['N_error']:.4f}, estimate {row['estimate']:.4f}"
               if failure is None else f"FAILED: {failure[:80]}"))
    return dict(reference_elements=ref.model.mesh.n_elements, N_max=scale,
                p_max=float(p_ref.max()), omega_ref=omega_ref, rows=rows,
                oracle=oracle_study(workdir, x, N_ref, scale))


def goal(rows):
    """The fewest elements reaching GOAL per family (true error)."""
    best = {}
    for r in rows:
        if r["failure"] is None and r["N_error"] <= GOAL:
            if r["family"] not in best or r["elements"] < best[r["family"]]["elements"]:
                best[r["family"]] = r
    fixed = [best[f] for f in ("uniform", "piecewise", "graded") if f in best]
    best_fixed = min(fixed, key=lambda r: r["elements"]) if fixed else None
    adaptive = best.get("adaptive")
    met = bool(adaptive and best_fixed and adaptive["elements"] <= 0.5 * best_fixed["elements"])
    return dict(best=best, best_fixed=best_fixed, adaptive=adaptive, met=met)


ORACLE_START = {"contact_size": 0.0085, "span_size": 0.05, "grading": 2.0}
ORACLE_LEVELS = 6


def force_accuracy(result, x, N_ref, scale):
    """The axial force's true error max |N_h - N_ref| and the estimate of it, both over
    ``scale`` (the largest force), and their ratio, the effectivity."""
    N_error = float(np.max(np.abs(result.model.fields(result.q, x)["axial_force"] - N_ref))
                    / scale)
    estimated = estimate(result.model, result.q).largest / scale
    return dict(N_error=N_error, estimate=estimated, effectivity=estimated / N_error)


def element_errors(result, x, N_ref):
    """max |N_h - N_ref| per element [N], at the reference's arc lengths."""
    mesh = result.model.mesh
    e, _ = mesh.locate(x)
    error = np.abs(result.model.fields(result.q, x)["axial_force"] - N_ref)
    out = np.zeros(mesh.n_elements)
    np.maximum.at(out, e, error)
    return out


def wrap_elements(result):
    """The number of elements in contact with a pulley at their midpoint."""
    mesh = result.model.mesh
    middle = mesh.element_start + 0.5 * mesh.element_length
    return int(np.sum(result.model.term_fields(result.q, middle)["contact_pressure"] > 0))


def oracle_study(workdir, x, N_ref, scale, points_per_element=2, aim=None):
    """What an estimator cannot beat: meshes sized from the true element errors (against the
    reference) by the adapt loop's own equidistribution, eta ~ h^ORDER aimed at ``aim`` x 1 %
    (default the loop's SAFETY), coarsening freely, ORACLE_LEVELS levels from the best graded
    mesh; ``points_per_element`` contact points on every mesh (N_ref should have as many, or a
    converged number)."""
    from skfem_belt.adapt import MAX_COARSEN, MAX_REFINE, ORDER, SAFETY, equidistributed
    aim = SAFETY if aim is None else aim
    contact = {"points_per_element": points_per_element}
    rows = []
    result, failure, wall, _ = timed_run(drive(ORACLE_START, contact=contact), workdir)
    for level in range(ORACLE_LEVELS):
        if failure:
            break
        mesh = result.model.mesh
        errors = element_errors(result, x, N_ref)
        factor = np.clip((aim * GOAL * scale / errors) ** (1 / ORDER), 1 / MAX_REFINE,
                         MAX_COARSEN)
        nodes = equidistributed(mesh, mesh.element_length * factor)
        result, failure, wall, _ = timed_run(drive({"nodes": [float(v) for v in nodes]},
                                                   contact=contact), workdir)
        row = dict(label=f"oracle level {level + 1}", family="oracle", failure=failure,
                   elements=result.model.mesh.n_elements, wall=wall)
        if failure is None:
            row.update(force_accuracy(result, x, N_ref, scale))
            row["wrap_elements"] = wrap_elements(result)
        rows.append(row)
        log(f"  oracle level {level + 1}: {row['elements']} elements"
            + (f" ({row['wrap_elements']} on the wraps), N error {row['N_error']:.4f}"
               if failure is None else " FAILED"))
    return rows


SECOND_TORQUE = 1.0
SECOND_MESHES = (None, {"contact_size": 0.014, "span_size": 0.05, "grading": 1.5},
                 {"contact_size": 0.0085, "span_size": 0.05, "grading": 2.0},
                 {"contact_size": 0.005, "span_size": 0.025}, {"elements": 320},
                 {"contact_size": 0.0025, "span_size": 0.00625})


def second_load_study(workdir, quick):
    """Effectivity and the adaptive meshes on the drive loaded by SECOND_TORQUE instead of
    LOAD_TORQUE (the check that nothing is fitted to one case)."""
    ref, _, x, N_ref, scale = reference_forces(workdir, torque=SECOND_TORQUE)
    meshes = list(SECOND_MESHES[:3] if quick else SECOND_MESHES) + [
        {"file": "paper_ale_40.vtu", "adapt": {"tolerance": tol, "max_elements": 400}}
        for tol in ((0.02,) if quick else (0.02, 0.01, 0.005))]
    rows = []
    for mesh in meshes:
        result, failure, wall, _ = timed_run(drive(mesh, torque=SECOND_TORQUE), workdir)
        row = dict(label=label(mesh), family=family(mesh), failure=failure,
                   elements=result.model.mesh.n_elements, wall=wall)
        if failure is None:
            row.update(force_accuracy(result, x, N_ref, scale))
            row["levels"] = [(lv["elements"], lv["estimate"])
                             for lv in result.summary.get("adapt", {}).get("levels", [])]
        rows.append(row)
        log(f"  {SECOND_TORQUE:g} N m {row['label']}: {row['elements']} elements"
            + (f", N error {row['N_error']:.4f}, effectivity {row['effectivity']:.2f}"
               if failure is None else " FAILED"))
    return dict(torque=SECOND_TORQUE, reference_elements=ref.model.mesh.n_elements,
                N_max=scale, rows=rows)


# ---- 3. dynamic drive --------------------------------------------------------------------------

def dynamic_reference():
    with open(DYNAMIC_REFERENCE) as f:
        f.readline()
        data = np.genfromtxt(f, delimiter=",", names=True)
    return data["t"], data["drivenomega"]


def dynamic_study(workdir, quick):
    t_ref, w_ref = dynamic_reference()
    t_end = 0.2 if quick else 1.0
    meshes = [None, {"contact_size": 0.01, "span_size": 0.0525},
              {"contact_size": 0.01, "span_size": 0.05, "grading": 1.5}]
    if not quick:
        meshes += [{"contact_size": 0.005, "span_size": 0.025},
                   {"contact_size": 0.005, "span_size": 0.05, "grading": 1.5}]
    meshes += [{"file": "paper_ale_40.vtu", "adapt": {"tolerance": tol, "max_elements": 400}}
               for tol in ((0.02,) if quick else (0.05, 0.02, 0.01, 0.005))]
    rows = []
    for mesh in meshes:
        result, failure, wall, history = timed_run(drive(mesh, "dynamic", t_end, dt=DYNAMIC_DT),
                                                   workdir)
        row = dict(label=label(mesh), family=family(mesh), mesh=mesh, failure=failure,
                   elements=result.model.mesh.n_elements, wall=wall,
                   steps=result.summary.get("steps"))
        if history is not None and failure is None:
            t, w = history
            e = w - np.interp(t, t_ref, w_ref)
            late = (t >= 0.8 * t_end)
            row.update(omega_max=float(np.max(np.abs(e))), omega_late=float(np.mean(e[late])))
        rows.append(row)
        log(f"  dynamic {row['label']}: {row['elements']} elements, {wall:.1f} s, "
            + (f"omega error {row.get('omega_max', float('nan')):.4f} rad/s" if failure is None
               else f"FAILED: {failure[:80]}"))
    return dict(t_end=t_end, rows=rows)


# ---- 4. statics: the cantilever under a tip load ------------------------------------------------

K_TIP = 2.0


def tip_load_N(s):
    def rhs(t, y):
        return [y[1], -K_TIP * np.cos(y[0])]

    c = brentq(lambda c: solve_ivp(rhs, (0, 1), [0, c], rtol=1e-12, atol=1e-13).y[1, -1],
               1e-6, K_TIP, xtol=1e-14)
    return K_TIP * np.sin(solve_ivp(rhs, (0, 1), [0, c], rtol=1e-12, atol=1e-13,
                                    dense_output=True).sol(s)[0])


def cantilever_scene(mesh):
    return sb.Scene.from_dict({
        "belt": {"EA": 1e7, "EI": 1.0, "rhoA": 1.0},
        "path": {"kind": "line", "start": [0.0, 0.0], "end": [1.0, 0.0]},
        "mesh": mesh, "support": [{"at": "start", "fix": ["rx", "ry", "dry"]}],
        "load": [{"at": "end", "force": [0.0, -K_TIP]}],
        "analysis": {"kind": "static", "load_steps": 10}})


def statics_study(workdir, quick):
    sizes = (8, 32, 128) if quick else (8, 16, 32, 64, 128, 256)
    meshes = [{"elements": n} for n in sizes]
    for n in ((16, 64) if quick else (16, 32, 64, 128)):
        # geometric grading towards the clamp, where the error sits: sizes grow by 1.1
        h = 1.1 ** np.arange(n)
        meshes.append({"nodes": list(np.concatenate(([0.0], np.cumsum(h) / h.sum())))})
    meshes += [{"elements": 8, "adapt": {"tolerance": tol, "max_elements": 400}}
               for tol in ((0.1,) if quick else (0.3, 0.1, 0.03, 0.01))]
    rows = []
    for mesh in meshes:
        result, failure, wall, _ = timed_run(cantilever_scene(mesh), workdir)
        x = result.model.mesh.sample(32)
        exact = tip_load_N(x)
        error = np.max(np.abs(result.model.fields(result.q, x)["axial_force"] - exact))
        est = estimate(result.model, result.q)
        name = ("geometric 1.1" if "nodes" in mesh else label(mesh))
        rows.append(dict(label=name, family="graded" if "nodes" in mesh else family(mesh),
                         elements=result.model.mesh.n_elements, wall=wall, failure=failure,
                         N_error=float(error / np.max(np.abs(exact))),
                         effectivity=float(est.largest / error),
                         warning=result.summary.get("adapt", {}).get("warning")))
        log(f"  statics {name}: {rows[-1]['elements']} elements, N error {rows[-1]['N_error']:.3g}")
    return dict(rows=rows)


# ---- report -----------------------------------------------------------------------------------

COLOURS = {"uniform": "C7", "piecewise": "C0", "graded": "C2", "adaptive": "C3"}


def _scatter(ax, rows, x, y, families=COLOURS, line=False):
    for fam, colour in families.items():
        rs = sorted((r for r in rows if r["family"] == fam and r.get(y) is not None),
                    key=lambda r: r[x])
        if rs:
            ax.loglog([r[x] for r in rs], [max(r[y], 1e-12) for r in rs], "o-" if line else "o",
                      color=colour, label=fam, mfc=colour if fam == "adaptive" else "none")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


def write_plot(path, stationary, dynamic, statics, quadrature):
    fig, axes = plt.subplots(3, 3, figsize=(16, 13))
    ok = [r for r in stationary["rows"] if r["failure"] is None]
    for ax, key, what in ((axes[0, 0], "N_error", "max |N - N_ref| / max |N_ref|"),
                          (axes[0, 1], "p_error", "max |p - p_ref| [Pa]"),
                          (axes[0, 2], "omega_error", "|omega_driven - omega_ref| [rad/s]")):
        _scatter(ax, ok, "elements", key)
        ax.set(xlabel="elements", ylabel=what, title=f"stationary drive: {what}")
    axes[0, 0].axhline(GOAL, color="k", ls=":", lw=1)
    _scatter(axes[1, 0], ok, "wall", "N_error")
    axes[1, 0].axhline(GOAL, color="k", ls=":", lw=1)
    axes[1, 0].set(xlabel="wall time of sb.run [s] (adaptive: all levels)",
                   ylabel="max |N - N_ref| / max |N_ref|",
                   title="stationary drive: against wall time")
    runs = [r for r in dynamic["rows"] if "omega_max" in r]
    for ax, x, what in ((axes[1, 1], "elements", "elements"),
                        (axes[1, 2], "wall", "wall time of sb.run [s]")):
        _scatter(ax, runs, x, "omega_max")
        ax.set(xlabel=what, ylabel="max |omega_driven - omega_ref| [rad/s]",
               title=f"dynamic drive, {dynamic['t_end']:g} s at dt = {DYNAMIC_DT:g} s")
    for ax, x, what in ((axes[2, 0], "elements", "elements"),
                        (axes[2, 1], "wall", "wall time of sb.run [s]")):
        _scatter(ax, statics["rows"], x, "N_error", line=True)
        ax.set(xlabel=what, ylabel="max |N - N_exact| / max |N_exact|",
               title="cantilever, dead tip load k = 2 (statics)")
    ax = axes[2, 2]
    if quadrature:
        for points, rs in sorted(quadrature["runs"].items()):
            rs = [r for r in rs if "omega_max" in r]
            ax.loglog([r["elements"] for r in rs], [r["omega_max"] for r in rs], "o-",
                      label=f"{points} points per element")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.set(xlabel="elements", ylabel="max |omega_driven - omega_ref| [rad/s]",
               title="contact quadrature: dynamic drive")
    else:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def fmt(v, spec=".3g"):
    return "-" if v is None else format(v, spec)


def write_report(path, png, info, stationary, verdict, dynamic, statics, quadrature, elapsed,
                 second=None):
    out = ["# Adaptive meshes: error against elements and wall time", "",
           f"Generated by `benchmarks/adaptive.py` in {elapsed:.0f} s on "
           + ", ".join(f"{k} {v}" for k, v in info.items()) + ".", "",
           f"![plots]({png.name})", ""]
    fixed, adaptive = verdict["best_fixed"], verdict["adaptive"]
    out += ["## Goal", ""]
    if fixed and adaptive:
        out.append(f"**{'MET' if verdict['met'] else 'NOT MET'}.** Fewest elements with the axial "
                   f"force within 1 % of the largest (true error against "
                   f"{stationary['reference_elements']} elements): adaptive "
                   f"{adaptive['elements']} ({adaptive['label']}, "
                   f"{100 * adaptive['N_error']:.2f} %), "
                   f"best fixed mesh {fixed['elements']} ({fixed['family']} {fixed['label']}, "
                   f"{100 * fixed['N_error']:.2f} %); the goal is at most half, "
                   f"{0.5 * fixed['elements']:.0f}.")
    else:
        out.append("No comparison: a family never reached 1 %.")
    out += ["", "Per family, the fewest elements within 1 %: " + ", ".join(
        f"{f} {r['elements']} ({r['label']})" for f, r in verdict["best"].items()) + ".", ""]
    oracle = [r for r in stationary.get("oracle", []) if r["failure"] is None]
    if oracle:
        within = [r for r in oracle if r["N_error"] <= GOAL]
        out += ["What no estimator can beat: meshes sized from the *true* element errors by the "
                "loop's own equidistribution (`oracle_study`, from the best graded mesh): "
                + ", ".join(f"{r['elements']} elements {100 * r['N_error']:.2f} %"
                            for r in oracle) + "; "
                + (f"the fewest within 1 %: {min(r['elements'] for r in within)}"
                   if within else "none within 1 %") + ".", ""]
    floor = (quadrature or {}).get("floor")
    if floor:
        out += ["With more contact points per element (section 4b) the fewest within 1 %, oracle / "
                "adaptive: " + ", ".join(
                    f"{p} points {fmt(floor['floors'][p])} / {fmt(floor['adaptive'][p])}"
                    for p in floor["floors"]) + ".", ""]
    out += ["## 1. Stationary paper drive (12 rad/s, 3 N m, gravity)", "",
            f"Reference: {stationary['reference_elements']} elements, max N "
            f"{stationary['N_max']:.2f} N, max p {stationary['p_max']:.0f} Pa, omega_driven "
            f"{stationary['omega_ref']:.6f} rad/s.  Effectivity = estimate / true error of N.", "",
            "| mesh | family | elements | wall [s] | N error | estimate | effectivity "
            "| p error [Pa] "
            "| omega error [rad/s] | adapt levels (elements, estimate) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(stationary["rows"], key=lambda r: (r["family"], r["elements"])):
        if r["failure"]:
            out.append(f"| {r['label']} | {r['family']} | {r['elements']} | {r['wall']:.2f} | "
                       f"failed: {r['failure'][:90]} | | | | | |")
            continue
        levels = " -> ".join(f"{n} ({e:.3g})" for n, e in r["levels"])
        if r.get("warning"):
            levels += f"; warning: {r['warning']}"
        out.append(f"| {r['label']} | {r['family']} | {r['elements']} | {r['wall']:.2f} | "
                   f"{r['N_error']:.4f} | {r['estimate']:.4f} | {r['effectivity']:.2f} | "
                   f"{r['p_error']:.0f} | {r['omega_error']:.2e} | {levels} |")
    solved = [r for r in stationary["rows"] if r["failure"] is None]
    eff = np.array([r["effectivity"] for r in solved])
    outside = [f"{r['label']} ({r['elements']} el.) {r['effectivity']:.2f}" for r in solved
               if not 1 / 3 <= r["effectivity"] <= 3]
    failed = [r for r in stationary["rows"] if r["failure"]]
    out += ["", f"Effectivity over all {eff.size} solved meshes: {eff.min():.2f} - "
            f"{eff.max():.2f} (median {np.median(eff):.2f}); outside [1/3, 3]: "
            + (", ".join(outside) or "none") + "."
            + ("  Above 3: the element holding a kink of N (where the friction reverses "
               "before the belt leaves the driver) inside it, which no interpolant of nodal "
               "values follows exactly." if np.any(eff > 3) else "")
            + ("  Below 1/3: the stick/slip transition on the driver a few millimetres off "
               "(the discrete contact decides stick or slip at two points per element), N_h "
               "off along the slip zone by that shift times N' but in equilibrium with its "
               "own contact forces, which no local indicator sees (skfem_belt/estimate.py)."
               if np.any(eff < 1 / 3) else "")
            + (f"  {len(failed)} fixed meshes found no drift-free steady state (their Newton "
               "solve from the static state failed: " + ", ".join(r["label"] for r in failed)
               + ")." if failed else ""), ""]
    if second:
        out += [f"### 1b. The same drive loaded by {second['torque']:g} N m", "",
                f"Reference {second['reference_elements']} elements, max N "
                f"{second['N_max']:.2f} N.", "",
                "| mesh | family | elements | N error | estimate | effectivity | adapt levels |",
                "| --- | --- | --- | --- | --- | --- | --- |"]
        for r in second["rows"]:
            if r["failure"]:
                out.append(f"| {r['label']} | {r['family']} | {r['elements']} | failed: "
                           f"{r['failure'][:80]} | | | |")
                continue
            out.append(f"| {r['label']} | {r['family']} | {r['elements']} | "
                       f"{r['N_error']:.4f} | {r['estimate']:.4f} | {r['effectivity']:.2f} | "
                       + " -> ".join(f"{n} ({e:.3g})" for n, e in r["levels"]) + " |")
        out.append("")
    out += [f"## 2. Dynamic paper drive, {dynamic['t_end']:g} s at dt = {DYNAMIC_DT:g} s", "",
            "Against the cached 158-element, dt = 1e-4 reference of `belt_drive.py` (itself "
            "uncertain by about 0.004 rad/s); the step's own error is part of every number.", "",
            "| mesh | family | elements | wall [s] | steps | max omega error [rad/s] | "
            "late mean error [rad/s] |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in dynamic["rows"]:
        out.append(f"| {r['label']} | {r['family']} | {r['elements']} | {r['wall']:.1f} | "
                   f"{r['steps']} | {fmt(r.get('omega_max'), '.4f')} | "
                   f"{fmt(r.get('omega_late'), '+.4f')} |"
                   + (f" failed: {r['failure'][:80]}" if r["failure"] else ""))
    errors = [r["omega_max"] for r in dynamic["rows"] if "omega_max" in r and r["elements"] > 60]
    if errors:
        out += ["", f"Beyond 60 elements every mesh is within {min(errors):.4f} - "
                f"{max(errors):.4f} rad/s of the reference: what is left is the step's error "
                f"at dt = {DYNAMIC_DT:g} s and the reference's own uncertainty, not the mesh's; "
                "the driven omega does not tell these meshes apart (section 4 resolves the "
                "mesh error at a smaller step)."]
    out += ["", "## 3. Statics: cantilever under a dead tip load (k = 2, exact elastica)", "",
            "| mesh | family | elements | wall [s] | N error / max N | effectivity | warning |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(statics["rows"], key=lambda r: (r["family"], r["elements"])):
        out.append(f"| {r['label']} | {r['family']} | {r['elements']} | {r['wall']:.2f} | "
                   f"{r['N_error']:.3g} | {r['effectivity']:.2f} | {r.get('warning') or ''} |")
    adaptive_rows = [r for r in statics["rows"] if r["family"] == "adaptive"]
    uniform_rows = [r for r in statics["rows"] if r["family"] == "uniform"]
    if adaptive_rows and uniform_rows:
        best = min(adaptive_rows, key=lambda r: r["N_error"])
        same = min(uniform_rows, key=lambda r: abs(r["N_error"] - best["N_error"]))
        out += ["", f"The adapted meshes reach {best['N_error']:.3g} with {best['elements']} "
                f"elements; the uniform mesh nearest in error, {same['N_error']:.3g}, has "
                f"{same['elements']}.  With EA L^2 / EI = 1e7 the element locks: N_h is off "
                "smoothly along the whole cantilever (not only at the clamp, which is why the "
                "meshes graded towards it do not help), so refinement is needed everywhere and "
                "adaptivity gains little; the estimate follows the error closely (effectivity "
                f"{min(r['effectivity'] for r in statics['rows']):.2f} - "
                f"{max(r['effectivity'] for r in statics['rows']):.2f})."]
    if quadrature:
        out += ["", "## 4. Contact quadrature: points per element", ""] + quadrature["lines"]
        if "floor" in quadrature:
            out += ["", "### 4b. Does the quadrature set the element count at 1 %?", ""]
            out += quadrature["floor"]["lines"]
    path.write_text("\n".join(out) + "\n")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--skip-quadrature", action="store_true",
                        help="leave out section 4 (its dynamic runs take most of the time)")
    parser.add_argument("--only-quadrature", action="store_true",
                        help="run section 4 alone, sections 1-3 read from DIR/adaptive.json")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = (Path(tempfile.gettempdir()) / "adaptive_quick" if args.quick
                    else HERE / "reports")
    args.out.mkdir(parents=True, exist_ok=True)
    info = describe(("skfem_belt",))
    workdir = Path(tempfile.mkdtemp(prefix="adaptive_"))
    numbers = args.out / "adaptive.json"
    earlier = json.loads(numbers.read_text()) if args.only_quadrature else {}
    try:
        timed_run(drive(), workdir)                      # numba compilation before timing
        if args.only_quadrature:
            stationary, verdict, dynamic, statics = (earlier[k] for k in ("stationary", "goal",
                                                                          "dynamic", "statics"))
            second = earlier.get("second")
        else:
            log("stationary drive")
            stationary = stationary_study(workdir, args.quick)
            verdict = goal(stationary["rows"])
            log(f"stationary drive, {SECOND_TORQUE:g} N m")
            second = second_load_study(workdir, args.quick)
            log("dynamic drive")
            dynamic = dynamic_study(workdir, args.quick)
            log("statics")
            statics = statics_study(workdir, args.quick)
        quadrature = None
        if not args.skip_quadrature:
            log("contact quadrature")
            quadrature = contact_quadrature_study(workdir, args.quick)
            log("contact quadrature: elements at 1 %")
            quadrature["floor"] = quadrature_floor_study(workdir, args.quick)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    elapsed = time.perf_counter() - _T0 + earlier.get("elapsed", 0.0)
    png = args.out / "adaptive.png"
    write_plot(png, stationary, dynamic, statics, quadrature)
    write_report(args.out / "adaptive.md", png, info, stationary, verdict, dynamic, statics,
                 quadrature, elapsed, second)
    numbers.write_text(json.dumps(
        dict(stationary=stationary, goal=verdict, dynamic=dynamic, statics=statics,
             quadrature=quadrature, elapsed=elapsed, second=second),
        indent=1, default=lambda o: o.item() if hasattr(o, "item") else str(o)))
    log(f"wrote {args.out / 'adaptive.md'}")


QUADRATURE_POINTS = (2, 4)
QUADRATURE_MESHES = ({"contact_size": 0.02, "span_size": 0.1},
                     {"contact_size": 0.01, "span_size": 0.05},
                     {"contact_size": 0.005, "span_size": 0.025})
QUADRATURE_DT = 2e-4


def contact_quadrature_study(workdir, quick):
    """``[contact] points_per_element``: the driven omega of the dynamic drive (dt =
    QUADRATURE_DT, small enough that the step's error is below the meshes') and of the
    stationary drive on a family of meshes halving in size, per number of points; observed
    orders from the differences of successive meshes (no reference needed)."""
    meshes = QUADRATURE_MESHES[:2] if quick else QUADRATURE_MESHES
    t_end = 0.2 if quick else 1.0
    runs, steady = {}, {}
    for points in QUADRATURE_POINTS:
        runs[points], steady[points] = [], []
        for mesh in meshes:
            contact = {"points_per_element": points}
            result, failure, wall, history = timed_run(
                drive(mesh, "dynamic", t_end, contact=contact, dt=QUADRATURE_DT), workdir)
            row = dict(label=label(mesh), elements=result.model.mesh.n_elements, wall=wall,
                       failure=failure, iterations=result.summary.get("newton_iterations"),
                       history=history)
            runs[points].append(row)
            s_result, s_failure, s_wall, _ = timed_run(drive(mesh, contact=contact), workdir)
            steady[points].append(dict(elements=s_result.model.mesh.n_elements, wall=s_wall,
                                       failure=s_failure, omega=s_result.summary.get(
                                           "pulleys", {}).get("driven", {}).get("omega")))
            log(f"  quadrature {points} points, {row['elements']} elements: dynamic {wall:.1f} s"
                + (f" FAILED: {failure[:80]}" if failure else ""))
    t_ref, w_ref = dynamic_reference()
    lines = [f"The dynamic drive ({t_end:g} s at dt = {QUADRATURE_DT:g} s) and the stationary "
             "drive "
             "(3 N m) on meshes halving in size (0.02 / 0.1, 0.01 / 0.05, 0.005 / 0.025 m), "
             "with 2 (the paper's, at s = 1/4, 3/4) and 4 contact points per element (midpoints "
             "of equal parts, A_c = W L / points).  Differences are max over time of "
             "|omega_h - omega_h/2| (dynamic) and |omega_h - omega_h/2| (stationary); the order "
             "is log2 of the ratio of successive differences.", "",
             "| points | elements | dynamic wall [s] | Newton iterations | max error vs cached "
             "reference [rad/s] | dynamic difference to next mesh [rad/s] | stationary omega "
             "[rad/s] | stationary difference [rad/s] | stationary wall [s] |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    orders = []
    for points in QUADRATURE_POINTS:
        rs, ss = runs[points], steady[points]
        diffs, sdiffs = [], []
        for a, b in zip(rs, rs[1:]):
            if a["history"] is None or b["history"] is None or a["failure"] or b["failure"]:
                diffs.append(None)
                continue
            t = a["history"][0]
            diffs.append(float(np.max(np.abs(a["history"][1] - np.interp(t, *b["history"])))))
        for a, b in zip(ss, ss[1:]):
            sdiffs.append(abs(a["omega"] - b["omega"]) if a["omega"] and b["omega"] else None)
        for k, (r, st) in enumerate(zip(rs, ss)):
            if r["history"] is not None and not r["failure"]:
                t, w = r["history"]
                r["omega_max"] = float(np.max(np.abs(w - np.interp(t, t_ref, w_ref))))
            lines.append(f"| {points} | {r['elements']} | {r['wall']:.1f} | {r['iterations']} | "
                         f"{fmt(r.get('omega_max'), '.4f')} | "
                         f"{fmt(diffs[k] if k < len(diffs) else None, '.2e')} | "
                         f"{fmt(st['omega'], '.7f')} | "
                         f"{fmt(sdiffs[k] if k < len(sdiffs) else None, '.2e')} | "
                         f"{st['wall']:.2f} |")
        for name, d in (("dynamic", diffs), ("stationary", sdiffs)):
            if len(d) >= 2 and all(v for v in d):
                orders.append(f"{points} points, {name}: {np.log2(d[0] / d[1]):.2f}")
        for r in rs:
            r.pop("history")
    lines += ["", "Observed orders of the driven omega in the element size: "
              + ("; ".join(orders) if orders else "none (runs failed)") + "."]
    return dict(runs=runs, steady=steady, lines=lines)


FLOOR_POINTS = (2, 3, 4, 6)
FLOOR_AIMS = (None, 0.8)                # the oracle aimed at the loop's SAFETY x 1 %, and closer
FLOOR_TOLERANCES = (0.03, 0.02, 0.015, 0.012, 0.01)
FLOOR_REPEATS = 3                       # solves of one mesh per setting; the fastest is reported


def fewest_within_goal(rows):
    within = [r for r in rows if r["failure"] is None and r["N_error"] <= GOAL]
    return min(within, key=lambda r: r["elements"]) if within else None


def quadrature_floor_study(workdir, quick):
    """Whether the contact quadrature sets the fewest elements that reach 1 % on the stationary
    drive: per ``points_per_element``, the reference (630 elements) with as many points and its
    distance to the others, the oracle meshes (``oracle_study``, aimed at each of FLOOR_AIMS),
    the adaptive loop at FLOOR_TOLERANCES (true errors against that reference), and the cost of a
    solve of the oracle's starting mesh (fastest of FLOOR_REPEATS) and of the reference."""
    from skfem_belt.adapt import SAFETY
    points_list = (2, 4) if quick else FLOOR_POINTS
    tolerances = (0.02, 0.01) if quick else FLOOR_TOLERANCES
    settings = {}
    for points in points_list:
        contact = {"points_per_element": points}
        ref, ref_wall, x, N_ref, scale = reference_forces(workdir, contact=contact)
        oracle = {aim: oracle_study(workdir, x, N_ref, scale, points, aim) for aim in FLOOR_AIMS}
        adaptive = []
        for tol in tolerances:
            result, failure, wall, _ = timed_run(drive(
                {"file": "paper_ale_40.vtu", "adapt": {"tolerance": tol, "max_elements": 400}},
                contact=contact), workdir)
            row = dict(tolerance=tol, elements=result.model.mesh.n_elements, wall=wall,
                       failure=failure)
            if failure is None:
                row["N_error"] = force_accuracy(result, x, N_ref, scale)["N_error"]
                row["wrap_elements"] = wrap_elements(result)
            adaptive.append(row)
        solves = [timed_run(drive(ORACLE_START, contact=contact), workdir)
                  for _ in range(FLOOR_REPEATS)]
        settings[points] = dict(
            N_ref=N_ref, scale=scale, reference_wall=ref_wall,
            reference_iterations=ref.summary.get("newton_iterations"),
            omega_ref=ref.summary["pulleys"]["driven"]["omega"], oracle=oracle,
            adaptive=adaptive, solve_wall=min(wall for _, _, wall, _ in solves),
            solve_iterations=solves[0][0].summary.get("newton_iterations"))
        best = {aim: fewest_within_goal(rows) for aim, rows in oracle.items()}
        log(f"  {points} points: oracle " + ", ".join(
            f"aim {aim}: {fmt(b and b['elements'])}" for aim, b in best.items())
            + f"; adaptive {fmt((fewest_within_goal(adaptive) or {}).get('elements'))}")
    most = max(points_list)
    for points, st in settings.items():
        st["reference_difference"] = {
            other: float(np.max(np.abs(st["N_ref"] - settings[other]["N_ref"])) / st["scale"])
            for other in (min(points_list), most) if other != points}
    lines = [f"Per number of contact points: the 630-element reference with as many points; "
             f"the oracle (`oracle_study`: the loop's sizing from the true element errors, "
             f"{ORACLE_LEVELS} levels from the {ORACLE_START['contact_size']:g} / "
             f"{ORACLE_START['span_size']:g} m, grading {ORACLE_START['grading']:g} mesh) aimed "
             f"at {' and '.join(f'{aim or SAFETY:g}' for aim in FLOOR_AIMS)} x 1 % (the "
             f"loop's SAFETY is {SAFETY:g}); the adaptive loop "
             f"(`adapt` tolerances {', '.join(f'{t:g}' for t in tolerances)} from the "
             "paper's 40 elements).  Errors are max |N_h - N_ref| / max |N_ref| against the "
             "reference with the same points; wrap elements: in contact at their midpoint.  "
             f"Solve: the fastest of {FLOOR_REPEATS} stationary solves of the oracle's "
             "starting mesh (94 elements).", "",
             "| points | reference: max dN to 2 / to most points | reference wall [s] | oracle "
             "levels, elements (wrap) error % | oracle fewest at 1 % (wrap) | adaptive fewest "
             "at 1 % (tolerance, wrap) | solve of 94 elements [s] | Newton iterations |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for points, st in settings.items():
        difference = " / ".join(fmt(st["reference_difference"].get(other), ".1e")
                                for other in (min(points_list), most))
        cells, fewest = [], []
        for aim, rows in st["oracle"].items():
            name = f"aim {aim or SAFETY:g}"
            cells.append(f"{name}: " + ", ".join(
                f"{r['elements']} ({r['wrap_elements']}) {100 * r['N_error']:.2f}"
                if r["failure"] is None else f"{r['elements']} failed" for r in rows))
            b = fewest_within_goal(rows)
            fewest.append(f"{name}: " + (f"{b['elements']} ({b['wrap_elements']})" if b
                                         else "none"))
        a = fewest_within_goal(st["adaptive"])
        lines.append(f"| {points} | {difference} | {st['reference_wall']:.2f} | "
                     + "; ".join(cells) + " | " + "; ".join(fewest) + " | "
                     + (f"{a['elements']} ({a['tolerance']:g}, {a['wrap_elements']})" if a
                        else "none") + f" | {st['solve_wall']:.3f} | "
                     f"{st['solve_iterations']} |")
        st.pop("N_ref")
    floors = {p: min((b["elements"] for b in (fewest_within_goal(r) for r in st["oracle"].values())
                      if b), default=None) for p, st in settings.items()}
    adaptive = {p: (fewest_within_goal(st["adaptive"]) or {}).get("elements")
                for p, st in settings.items()}
    lines += ["", "Fewest elements within 1 % per number of points, oracle (either aim): "
              + ", ".join(f"{p}: {fmt(n)}" for p, n in floors.items()) + "; adaptive: "
              + ", ".join(f"{p}: {fmt(n)}" for p, n in adaptive.items()) + "."]
    return dict(settings=settings, floors=floors, adaptive=adaptive, lines=lines)


if __name__ == "__main__":
    main()
