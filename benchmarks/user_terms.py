"""User terms at compiled speed: what a term written as scikit-fem forms costs in a dynamic run,
with hand-written derivatives and with automatic ones (complex steps of the force), against
the same run without it and against scikit-fem's own loop over basis functions.

The span: examples/user_term_foundation (a 1 m string, 40 elements, pre-stretched to 1000 N,
under its weight, on a foundation) started in its static state while the transport speed ramps
from 0 to 20 m/s (the effective tension drops by 40 %, the string sinks into the foundation).
The foundation is cubic, k d + k3 d^3 with d the deflection normal to the reference line and
k3 d^2 ~ k at the deflections reached: a genuinely nonlinear term.  A small mesh without
contact, where the fixed cost of calling the forms weighs most.

The drive: the paper's belt drive (examples/paper_belt_drive_ale.toml, 0.3 s) with air drag
c sqrt(|v|^2 + eps^2) v on the material velocity v = r_t + v0 r' (it depends on q through
v0 r' and on q_t): the hand-written tangent and damping against automatic ones.

    python benchmarks/user_terms.py [--out DIR]      writes DIR/user_terms.md (default reports/)
"""
import argparse
import csv
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import dot

import skfem_belt as sb
from skfem_belt.terms.form_term import FormTerm
from studies import machine

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SPAN = ROOT / "examples" / "user_term_foundation" / "foundation.toml"
DRIVE = ROOT / "examples" / "paper_belt_drive_ale.toml"
sys.path.insert(0, str(SPAN.parent))
from winkler import normal  # noqa: E402  (the example's unit normal of the reference line)

REPEATS = 3                 # wall times are the best of these, the cases alternated
K, K3 = 2.5e4, 2.0e11       # N/m^2, N/m^4
C_DRAG, EPS = 0.5, 1e-3     # N s^2/m^3, m/s (the drag's regularisation at rest)


@LinearForm
def cubic_force(v, w):
    n0 = normal(w)
    d = dot(w.r - w.r0, n0)
    return (w["k"] + w["k3"] * d**2) * d * dot(n0, v)


@BilinearForm
def cubic_tangent(u, v, w):
    n0 = normal(w)
    d = dot(w.r - w.r0, n0)
    return (w["k"] + 3.0 * w["k3"] * d**2) * dot(u, n0) * dot(n0, v)


def _speed(w):
    return np.sqrt(dot(w.velocity, w.velocity) + w["eps"] ** 2)


@LinearForm
def drag(v, w):
    return w["c"] * _speed(w) * dot(w.velocity, v)


def _drag_derivative(du, v, w):
    """d(drag . v) in the direction du of the material velocity."""
    s = _speed(w)
    return w["c"] * (s * dot(du, v) + dot(w.velocity, du) * dot(w.velocity, v) / s)


@BilinearForm
def drag_tangent(u, v, w):
    return _drag_derivative(w.v0 * u.grad[:, 0], v, w)         # velocity holds v0 r'


@BilinearForm
def drag_damping(u, v, w):
    return _drag_derivative(u, v, w)


class LoopedFormTerm(FormTerm):
    """The same term with its forms assembled by scikit-fem's loop over basis functions."""

    def setup(self, model):
        super().setup(model)
        for element in self.element.values():
            element.batched = False


def span_terms(case):
    return {"without": [],
            "hand-written tangent": [FormTerm(cubic_force, cubic_tangent, name="foundation",
                                              k=K, k3=K3)],
            "automatic tangent": [FormTerm(cubic_force, name="foundation", k=K, k3=K3)],
            "scikit-fem loop": [LoopedFormTerm(cubic_force, cubic_tangent, name="foundation",
                                               k=K, k3=K3)]}[case]


def drive_terms(case):
    parameters = dict(name="drag", c=C_DRAG, eps=EPS)
    return {"without": [],
            "hand-written tangent and damping": [FormTerm(drag, drag_tangent, drag_damping,
                                                          **parameters)],
            "automatic tangent and damping": [FormTerm(drag, **parameters)]}[case]


def span_scene():
    data = tomllib.loads(SPAN.read_text())
    data.pop("term")
    data["transport"] = {"v0": {"times": [0.0, 0.05], "values": [0.0, 20.0]}}
    data["analysis"] = {"kind": "dynamic", "t_end": 0.1, "dt": 1e-3, "initial": "static",
                        "tolerance": 1e-10, "output_every": 1000}
    return sb.Scene.from_dict(data, SPAN)


def drive_scene():
    data = tomllib.loads(DRIVE.read_text())
    data["analysis"].update(t_end=0.3, output_every=1000)
    return sb.Scene.from_dict(data, DRIVE)


def span_result(result):
    x = np.asarray(result.nodes["x"])
    return float(result.nodes["ry"][int(np.argmin(np.abs(x - 0.5)))])


def drive_result(result):
    """The driven pulley's angular velocity at the end [rad/s] (history.csv's last row)."""
    with open(result.extra["history"], newline="") as f:
        return float(list(csv.DictReader(f))[-1]["driven.omega"])


def measure(scene, terms, cases, result):
    """{case: (whole run [s], time loop per Newton iteration [ms], Newton iterations, result)},
    best of REPEATS with the cases alternated (load from elsewhere hits them alike)."""
    best = {case: (np.inf, np.inf, None, None) for case in cases}
    for _ in range(REPEATS):
        for case in cases:
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                run = sb.run(scene(), out=out, terms=terms(case), force=True)
                wall = time.perf_counter() - start
                stats = run.summary["stats"]
                loop = stats["wall_time_s"] - stats["observer_time_s"]
                per_iteration = 1e3 * loop / stats["newton_iterations"]
                old = best[case]
                best[case] = (min(old[0], wall), min(old[1], per_iteration),
                              stats["newton_iterations"], result(run))
    return best


def evaluation_time(scene, terms, loops=300):
    """Best CPU time [ms] of one model evaluation with its Newton matrix at the initial state."""
    model = sb.build_model(scene(), terms=terms)
    q, zero = model.initial(), np.zeros(model.n)
    best = np.inf
    for _ in range(REPEATS):
        start = time.process_time()
        for _ in range(loops):
            model.evaluate(q, zero, zero, 0.01, coefficients=(1.0, 2e3, 4e6))
        best = min(best, (time.process_time() - start) / loops)
    return 1e3 * best


def report(title, cases, reference, what, evaluations=None):
    base = cases["without"]
    lines = [f"## {title}", "",
             "| run | whole run [s] | ratio | time loop per Newton iteration [ms] | ratio "
             + ("| one evaluation, CPU [ms] | ratio " if evaluations else "")
             + f"| Newton iterations | {what} | difference to {reference} |",
             "|---|---|---|---|---|" + ("---|---|" if evaluations else "") + "---|---|---|"]
    for case, (wall, per_iteration, iterations, value) in cases.items():
        diff = "" if case == "without" else f"{abs(value - cases[reference][3]):.1e}"
        evaluation = (f"| {evaluations[case]:.3f} "
                      f"| {evaluations[case] / evaluations['without']:.2f} "
                      if evaluations else "")
        lines.append(f"| {case} | {wall:.3f} | {wall / base[0]:.2f} | {per_iteration:.3f} "
                     f"| {per_iteration / base[1]:.2f} {evaluation}| {iterations} "
                     f"| {value:.9e} | {diff} |")
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent / "reports"))
    args = parser.parse_args(argv)
    header = "; ".join(f"{key}: {value}" for key, value in machine().items())
    span_cases = ("without", "hand-written tangent", "automatic tangent", "scikit-fem loop")
    span = measure(span_scene, span_terms, span_cases, span_result)
    evaluations = {case: evaluation_time(span_scene, span_terms(case)) for case in span_cases}
    drive_cases = ("without", "hand-written tangent and damping", "automatic tangent and damping")
    drive = measure(drive_scene, drive_terms, drive_cases, drive_result)
    lines = ["# User terms in dynamic runs", "", header, "",
             "`python benchmarks/user_terms.py`: " + " ".join(__doc__.split("\n\n")[0].split()),
             "", " ".join(__doc__.split("\n\n")[1].split()), "",
             " ".join(__doc__.split("\n\n")[2].split()), "",
             f"Best of {REPEATS} runs each, the cases alternated; whole `sb.run` (build, static "
             "start, time loop, output) and the time loop per Newton iteration (its wall time "
             "less the output's, over its Newton iterations).  Without the term the physics "
             "differs (no foundation, no drag), so its result is not compared.", ""]
    lines += report("The 40-element span with a cubic foundation", span, "hand-written tangent",
                    "mid-span ry at t_end [m]", evaluations)
    lines += ["", "One evaluation: `model.evaluate` with the Newton matrix at the initial state "
              "(best of 300, process CPU time: less sensitive to other load than wall time).", ""]
    lines += report("The paper's drive with air drag (0.3 s)", drive,
                    "hand-written tangent and damping", "driven omega at t_end [rad/s]")
    ratios = {
        "span, automatic tangent, per Newton iteration": span["automatic tangent"][1]
        / span["without"][1],
        "span, hand-written tangent, per Newton iteration": span["hand-written tangent"][1]
        / span["without"][1],
        "drive, automatic derivatives, whole run": drive["automatic tangent and damping"][0]
        / drive["without"][0],
        "drive, hand-written derivatives, whole run": drive["hand-written tangent and damping"][0]
        / drive["without"][0]}
    lines += ["", "Ratios to the run without the term (targets: at most 1.5):", ""]
    lines += [f"- {name}: {ratio:.2f}" for name, ratio in ratios.items()]
    lines += ["", f"Load average at the end: {os.getloadavg()}", ""]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "user_terms.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
