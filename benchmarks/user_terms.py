"""A nonlinear user term at compiled speed: a dynamic run with a cubic foundation written as
scikit-fem forms, against the same run without it and against the same forms assembled by
scikit-fem's own loop over basis functions.

The scene: examples/user_term_foundation (a 1 m string, 40 elements, pre-stretched to 1000 N,
under its weight, on a foundation) started in its static state while the transport speed ramps
from 0 to 20 m/s (the effective tension drops by 40 %, the string sinks into the foundation).
The foundation is cubic, k d + k3 d^3 with d the deflection normal to the reference line and
k3 d^2 ~ k at the deflections reached: a genuinely nonlinear term with its own tangent.

    python benchmarks/user_terms.py        writes benchmarks/reports/user_terms.md
"""
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import dot

import skfem_belt as sb
from skfem_belt.terms.form_term import FormTerm

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "user_term_foundation" / "foundation.toml"
REPORT = Path(__file__).resolve().parent / "reports" / "user_terms.md"
sys.path.insert(0, str(SCENE.parent))
from winkler import normal  # noqa: E402  (the example's unit normal of the reference line)

REPEATS = 3                 # wall times are the best of these (2 shared cores)
K, K3 = 2.5e4, 2.0e11       # N/m^2, N/m^4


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


class LoopedFormTerm(FormTerm):
    """The same term with its forms assembled by scikit-fem's loop over basis functions."""

    def setup(self, model):
        super().setup(model)
        for element in self.element.values():
            element.batched = False


CASES = {"without": None, "batched": FormTerm, "scikit-fem": LoopedFormTerm}


def scene():
    data = tomllib.loads(SCENE.read_text())
    data.pop("term")
    data["transport"] = {"v0": {"times": [0.0, 0.05], "values": [0.0, 20.0]}}
    data["analysis"] = {"kind": "dynamic", "t_end": 0.1, "dt": 1e-3, "initial": "static",
                        "tolerance": 1e-10, "output_every": 1000}
    return sb.Scene.from_dict(data, SCENE)


def run(case):
    """(wall time [s], mid-span deflection at the end [m], Newton iterations) of one case."""
    best, result = np.inf, None
    for _ in range(REPEATS):
        kind = CASES[case]
        terms = [] if kind is None else [kind(cubic_force, cubic_tangent, name="foundation",
                                              k=K, k3=K3)]
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            result = sb.run(scene(), out=out, terms=terms, force=True)
            best = min(best, time.perf_counter() - start)
    x = np.asarray(result.nodes["x"])
    mid = int(np.argmin(np.abs(x - 0.5)))
    return best, float(result.nodes["ry"][mid]), result.summary.get("newton_iterations")


def evaluation_time(case, loops=300):
    """Best time [ms] of one model evaluation with its Newton matrix at the initial state."""
    kind = CASES[case]
    terms = [] if kind is None else [kind(cubic_force, cubic_tangent, name="foundation", k=K,
                                          k3=K3)]
    model = sb.build_model(scene(), terms=terms)
    q, zero = model.initial(), np.zeros(model.n)
    best = np.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        for _ in range(loops):
            model.evaluate(q, zero, zero, 0.01, coefficients=(1.0, 2e3, 4e6))
        best = min(best, (time.perf_counter() - start) / loops)
    return 1e3 * best


def main():
    cases = {case: run(case) + (evaluation_time(case),) for case in CASES}
    base = cases["without"][0]
    reference = cases["scikit-fem"][1]
    lines = ["# A nonlinear user term in a dynamic run", "",
             "`python benchmarks/user_terms.py`: " + __doc__.split("\n\n")[1].replace("\n", " "),
             "", f"Best of {REPEATS} runs each, whole `sb.run` (build, static start, 100 steps, "
             "output).", "",
             "| run | wall time [s] | ratio to no term | one evaluation [ms] | Newton iterations "
             "| mid-span ry at t_end [m] | difference to scikit-fem's assembly [m] |",
             "|---|---|---|---|---|---|---|"]
    for case, (wall, ry, iterations, evaluation) in cases.items():
        diff = "" if case == "without" else f"{abs(ry - reference):.1e}"
        lines.append(f"| {case} | {wall:.3f} | {wall / base:.2f} | {evaluation:.3f} "
                     f"| {iterations} | {ry:.9e} | {diff} |")
    ratio = cases["batched"][0] / base
    lines += ["", "One evaluation: `model.evaluate` with the Newton matrix at the initial state "
              "(best of 300). The run without the term has no foundation, so its deflection "
              "differs; batched and scikit-fem's assembly sum the same products in the same "
              "order, so their results agree to the last bit.", "",
              f"Batched user term: {ratio:.2f}x the run without it (target <= 1.5x); "
              f"scikit-fem's assembly of the same forms: {cases['scikit-fem'][0] / base:.2f}x.",
              ""]
    REPORT.parent.mkdir(exist_ok=True)
    REPORT.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0 if ratio <= 1.5 else 1


if __name__ == "__main__":
    sys.exit(main())
