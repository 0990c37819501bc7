"""Cost of one Newton iteration of the paper's drive against the banded-LU floor.

What it measures
----------------
The transport scene ``examples/paper_belt_drive_ale.toml`` on its 40-element mesh and on
uniform meshes of 1,000 and 10,000 elements (``[mesh] elements``), started at rest and
integrated for a few steps of its own dt (the pretension phase: contact on both wraps).  Per
Newton iteration, from the integrator's statistics (``Solution.stats``): the time in the
callbacks (assembly: residuals, Jacobians and contact branches), of which the contact term's
own share (its ``add`` and ``branches`` timed around the calls), in factorisations and in
solves, and what is left of the loop's wall time (Python overhead of the solver and the loop).
The floor: LAPACK's banded LU, ``scipy.linalg.lapack.dgbtrf`` + ``dgbtrs``, on a diagonally
dominant random matrix of the same size and bandwidth (that of the Jacobian's band after the
solver's ordering), timed in the same run.  Every time is the median of ``--repeats`` runs;
the error column is the driven pulley's omega at the end against the first run of the same
size (the repeats must agree: the cost is of the same answer).

Run:  python benchmarks/scaling.py [--out DIR] [--repeats N] [--sizes 40,1000,10000]
Writes DIR/scaling.md (default benchmarks/reports) and prints the table.
"""
import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.linalg.lapack import dgbtrf, dgbtrs

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import skfem_belt as sb  # noqa: E402
from machine import describe  # noqa: E402
from skfem_belt.analyses.common import newton_settings  # noqa: E402
from skfem_belt.analyses.dynamic import make_scheme, step_control  # noqa: E402
from skfem_belt.build import build_model  # noqa: E402
from skfem_belt.contact import RollContact  # noqa: E402
from skfem_belt.solvers.dynamics import integrate  # noqa: E402
from skfem_belt.solvers.linear import solver_for  # noqa: E402
from skfem_belt.solvers.newton import SolverError  # noqa: E402

SCENE = HERE.parent / "examples" / "paper_belt_drive_ale.toml"
STEPS = {40: 40, 1000: 8, 10000: 3}       # steps per run: a few seconds each


def model_of(elements):
    overrides = [] if elements == 40 else [f"mesh={{elements = {elements}}}"]
    scene = sb.load_scene(SCENE, overrides)
    return scene, build_model(scene)


class ContactClock:
    """Time spent in the contact term (``add`` and ``branches``), around the calls."""

    def __init__(self, term):
        self.seconds = 0.0
        for name in ("add", "branches"):
            method = getattr(term, name)
            setattr(term, name, self.timed(method))

    def timed(self, method):
        def call(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start
        return call


def one_run(elements):
    scene, model = model_of(elements)
    analysis = scene["analysis"]
    clock = ContactClock(model.term_of(RollContact))
    dt = analysis["dt"]
    start = time.perf_counter()
    try:
        solution, failure = integrate(
            model, model.initial(), np.zeros(model.n), 0.0, STEPS[elements] * dt,
            make_scheme(analysis), step_control(analysis), newton_settings(analysis),
            stops=model.breakpoints()), ""
    except SolverError as err:            # the iterations it did still cost what they cost
        solution, failure = err.last, str(err)
    loop = time.perf_counter() - start
    w = solution.stats.work
    per = 1e3 / w.iterations                          # ms per iteration
    omega = solution.v[-1]                            # the driven pulley's angle rate
    return dict(model=model, iterations=w.iterations, steps=solution.stats.steps,
                rejected=solution.stats.rejected_steps, run=loop,
                evaluations=w.evaluations / w.iterations, solves=w.solves / w.iterations,
                loop=loop * per, assembly=(w.assembly_time - clock.seconds) * per,
                contact=clock.seconds * per, factorization=w.factorization_time * per,
                solve=w.solve_time * per,
                overhead=(loop - w.assembly_time - w.factorization_time - w.solve_time) * per,
                omega=omega, failure=failure)


def band_floor(model, repeats=7):
    """ms of one dgbtrf + dgbtrs on a random band matrix of the Jacobian's size and band."""
    solver = solver_for(model.pattern.indptr, model.pattern.indices, model.n)
    n, kl, ku = model.n, solver.kl, solver.ku
    rng = np.random.default_rng(0)
    ab = rng.standard_normal((2 * kl + ku + 1, n))
    ab[kl + ku] += 4.0 * (kl + ku + 1)               # diagonally dominant: no pivoting trouble
    b = rng.standard_normal(n)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        lu, piv, _ = dgbtrf(ab, kl, ku)
        dgbtrs(lu, kl, ku, b, piv)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times), kl, ku


def measure(sizes, repeats):
    rows = []
    for elements in sizes:
        runs = [one_run(elements) for _ in range(repeats)]
        floor, kl, ku = band_floor(runs[0]["model"])
        med = {k: statistics.median(r[k] for r in runs)
               for k in ("run", "loop", "assembly", "contact", "factorization", "solve",
                         "overhead", "evaluations", "solves")}
        spread = max(abs(r["omega"] - runs[0]["omega"]) for r in runs)
        rows.append(dict(elements=elements, n=runs[0]["model"].n, kl=kl, ku=ku,
                         steps=runs[0]["steps"], rejected=runs[0]["rejected"],
                         iterations=runs[0]["iterations"],
                         floor=floor, ratio=med["loop"] / floor, spread=spread,
                         omega=runs[0]["omega"], failure=runs[0]["failure"], **med))
        r = rows[-1]
        print(f"{elements:6d} elements, {r['n']} unknowns (band {kl}+{ku}): "
              f"{r['loop']:.3f} ms per iteration = {r['ratio']:.1f} x the floor "
              f"{floor:.3f} ms", file=sys.stderr, flush=True)
    return rows


def write_report(path, rows, repeats, label):
    lines = [f"# One Newton iteration against the banded-LU floor ({label})", "",
             "Written by `python benchmarks/scaling.py`: the paper's transport drive started at "
             "rest, a few steps of its dt; the floor is one `dgbtrf` + `dgbtrs` of the same "
             f"size and bandwidth in the same run. Medians of {repeats} runs; ms per Newton "
             "iteration. `omega` is the driven pulley's angular velocity at the end of the "
             "run, `spread` its largest difference between the repeats (the error column: the "
             "cost is of the same answer). `run` is the whole integration of the same "
             "simulated time (what a user waits for); an iteration is one factorisation, with "
             "the residual evaluations of its line search and the solves of its simplified "
             "Newton corrections (per iteration in the last columns).", "",
             "Machine: " + ", ".join(f"{k} {v}" for k, v in describe().items())
             + f"; load average at the end {os.getloadavg()[0]:.1f}", "",
             "| elements | unknowns | band kl+ku | steps (rejected) | run [s] | iterations "
             "| per iteration | floor | ratio | assembly | contact | factorisation | solve "
             "| Python overhead | evaluations, solves per iteration | omega [rad/s] | spread |",
             "|" + "---|" * 17]
    for r in rows:
        lines.append(
            f"| {r['elements']} | {r['n']} | {r['kl']}+{r['ku']} | {r['steps']} "
            f"({r['rejected']}) | {r['run']:.3f} | {r['iterations']} | {r['loop']:.3f} | "
            f"{r['floor']:.3f} | {r['ratio']:.1f} | {r['assembly']:.3f} | {r['contact']:.3f} | "
            f"{r['factorization']:.3f} | {r['solve']:.3f} | {r['overhead']:.3f} | "
            f"{r['evaluations']:.2f}, {r['solves']:.2f} | {r['omega']:.6f} | "
            f"{r['spread']:.1e} |")
    failed = [r for r in rows if r["failure"]]
    if failed:
        lines.append("")
    for r in failed:
        lines.append(f"- {r['elements']} elements: the run stopped ({r['failure']}); its "
                     "iterations are timed all the same (issue 9: the drive with 10^4 "
                     "elements does not start).")
    Path(path).write_text("\n".join(lines) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "reports")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sizes", default="40,1000,10000")
    parser.add_argument("--label", default=time.strftime("%Y-%m-%d"))
    args = parser.parse_args()
    rows = measure([int(s) for s in args.sizes.split(",")], args.repeats)
    args.out.mkdir(parents=True, exist_ok=True)
    write_report(args.out / "scaling.md", rows, args.repeats, args.label)


if __name__ == "__main__":
    main()
