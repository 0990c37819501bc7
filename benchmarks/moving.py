"""Benchmark of the axially moving string and beam: error against cost; writes a report.

What it measures
----------------
All cases are a straight span, pinned-pinned (rx, ry fixed at both ends, slopes free), L = 1 m,
rhoA = 1 kg/m, EA = 1e4 N, stretched by moving the end support by d = 1e-3 m: strain
eps = d / L, axial force N = EA eps = 10 N.  In reference coordinates (the model's x) a
transverse deflection w obeys

    rhoA (w_tt + 2 v0 w_xt + v0^2 w_xx) - N / (1 + eps) w_xx + EI / (1 + eps)^2 w_xxxx = 0

(the tension per reference length is N / |r'|, the material curvature is w'' / |r'|), so the
string wave speed is c^2 = N / ((1 + eps) rhoA) and b = EI / ((1 + eps)^2 rhoA).

1. Eigenfrequencies: ``solve_static(v0=...)`` for the stationary state, then
   ``quadratic_eigenvalues`` of (K, C, M) from ``model.evaluate(q, conditions=
   model.conditions(v0=v0), separate=True)``, for 5 ... 160 elements; relative error of
   modes 1, 3, 6 and the wall time of the two solves (median of repeats; building the model
   is not timed).

   * string, EI = 1e-7, v0 = 0.5 c.  Exact string: omega_n = n pi (c^2 - v0^2) / (c L), with
     modes exp(i beta x) sin(k x), k = n pi / L, beta = omega v0 / (c^2 - v0^2).  EI = 1e-7 is
     not negligible at this level when v0 != 0 (the modes are complex and twisted, their
     curvature is (beta^2 + k^2) rather than k^2): first-order perturbation of the
     gyroscopic eigenproblem in its weak form (pinned = natural moment condition) gives
          d omega_n = b ((beta^2 + k^2)^2 + 4 beta^2 k^2) / (2 (omega_n + v0 beta)),
     which the reference includes (it reduces to b k^4 / (2 omega) at v0 = 0).  Its remainder
     is O(EI^2); the report shows the error without the correction as well.
   * beam, EI = 1e-2 (b k^2 / c^2 = 0.36 for mode 6), same tension: at v0 = 0 the closed
     form omega_n^2 = k^2 (c^2 + b k^2); at v0 = 0.5 c (no closed form) a fine-mesh reference,
     the Richardson extrapolation of 160 and 320 elements, checked at v0 = 0 against the
     closed form (reported).  The cubic Hermite element is H^2-conforming: for the string
     (a second-order operator) the energy error is O(h^3) and frequencies converge as h^6, for
     the beam (fourth order) O(h^2) and h^4, so the extrapolation assumes h^4.

2. Dynamics: 40 elements, released at t = 0 from the stationary state plus a transverse deflection
   of amplitude A = 1e-6 m (small enough that the tension change (pi A)^2 / (4 eps) is
   negligible); ``integrate`` with fixed steps (trapezoidal, generalised-alpha rho_inf = 0.8,
   HHT rho_inf = 0.8) over two periods of mode 1, 10 ... 1280 steps per period.  Error at t_end:
   max over the nodes of sqrt(dw^2 + (dw_t / omega_1)^2) / A (displacement and velocity, so a
   phase error counts wherever t_end falls in the cycle).  Three cases:

   * v0 = 0, A sin(pi x / L) at rest: exact standing wave A cos(omega_1 t) sin(pi x / L),
     omega_1 of the beam formula with EI = 1e-7;
   * v0 = 0.5 c, released in mode 1 of the moving string: the exact solution is the real part
     of exp(i omega_1 t) exp(i beta x) sin(k x), w = A sin(k x) cos(omega_1 t + beta x) (initial
     shape, slope and mesh-frame velocity from it; omega_1 with the EI correction);
   * v0 = 0.5 c, A sin(pi x / L) at rest: not a mode; its exact solution is a series of complex
     modes, so the reference is a fine-step one instead: the trapezoidal rule at 10240 steps per
     period (8x finer than the finest run), cross-checked against the matrix exponential of the
     linearised semi-discrete system.  (A Richardson extrapolation of two fine runs was tried
     and is worse here: the error is not yet in its asymptotic range, see the report.)  The
     modal content of this initial state is reported: it explains the irregular convergence.

   The semi-discrete floor of the exact cases (matrix exponential of the linearised model
   against the exact solution) is reported.  Wall time is that of the ``integrate`` call
   (median of repeats).

3. Where the time goes: a cProfile of one longer run (trapezoidal, v0 = 0.5 c, mode-1 release,
   1000 steps, amplitude 1e-3 m so that Newton iterates as in a real run rather than once as at
   A = 1e-6), the size of the Newton updates per iteration in that run, and the cost of the
   pieces of one Newton iteration (``evaluate`` with and without the Jacobian, ``splu``, the
   triangular solves, and a LAPACK banded LU of the same matrix for comparison) against the
   number of elements.

Run:  python benchmarks/moving.py [--out DIR] [--repeats N] [--quick]
Writes DIR/moving.md and DIR/moving.png (DIR defaults to benchmarks/reports).
"""
import os

# One BLAS thread unless the caller says otherwise: on the 2-core machine this is measured on,
# threaded OpenBLAS competing with any other process makes a dense eigen solve 10x slower and
# its timing erratic (the sparse, small-matrix work of the time loop does not use BLAS threads).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import cProfile  # noqa: E402
import dataclasses  # noqa: E402
import io  # noqa: E402

import json  # noqa: E402
import pstats  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from skfem_belt.mesh import BeltMesh  # noqa: E402
from skfem_belt.model import BeltModel, Support  # noqa: E402
from skfem_belt.path import line  # noqa: E402
from skfem_belt.section import Section  # noqa: E402
from skfem_belt.solvers.dynamics import StepControl, integrate  # noqa: E402
from skfem_belt.solvers.eigen import quadratic_eigenvalues  # noqa: E402
from skfem_belt.solvers.newton import NewtonSettings, factorize  # noqa: E402
from skfem_belt.solvers.schemes import Scheme  # noqa: E402
from skfem_belt.solvers.statics import solve_static  # noqa: E402
from skfem_belt.terms.elastic import Elastica  # noqa: E402
from skfem_belt.transport import Transport  # noqa: E402
from studies import elapsed, log, machine, measure, observed_orders, timed  # noqa: E402

HERE = Path(__file__).resolve().parent
L, RHOA, EA, D = 1.0, 1.0, 1e4, 1e-3
EPS = D / L
AXIAL_FORCE = EA * EPS
C = np.sqrt(AXIAL_FORCE / ((1.0 + EPS) * RHOA))        # string wave speed, reference coordinates
EI_STRING, EI_BEAM = 1e-7, 1e-2
SPEED = 0.5                                            # v0 / c
MODES = (1, 3, 6)
ELEMENTS = (5, 10, 20, 40, 80, 160)
BEAM_REFERENCE = (160, 320)
DYN_ELEMENTS = 40
AMPLITUDE = 1e-6
PERIODS = 2
STEPS_PER_PERIOD = (10, 20, 40, 80, 160, 320, 640, 1280)
REFERENCE_STEPS_PER_PERIOD = 10240
SCHEMES = {"trapezoidal": Scheme.trapezoidal(),
           "generalised-alpha 0.8": Scheme.generalized_alpha(0.8),
           "HHT 0.8": Scheme.hht(0.8)}
PROFILE = dict(steps_per_period=100, periods=10, amplitude=1e-3)
COST_ELEMENTS = (20, 40, 80, 320, 1280)

def per_call(fn, repeats=9, min_batch=0.02):
    """Time of one call [s]: the fastest of ``repeats`` batches of calls lasting ``min_batch``.

    The minimum, not the median: for these sub-millisecond pieces it is the cost of the code
    itself, while load from elsewhere on the machine only ever adds to it.
    """
    return measure(fn, repeats, min_batch=min_batch)["min"]


# ---- the span ------------------------------------------------------------------------------------

def span(elements, EI, v0=None, moving=None):
    """The pinned-pinned span, stretched by D; ``v0`` gives it a constant transport speed,
    ``moving=True`` the transport terms for a speed given per solve (``v0=`` of the solvers)."""
    mesh = BeltMesh.uniform(L, elements)
    return BeltModel(mesh, Section(EA=EA, EI=EI, rhoA=RHOA), mesh.nodal_values(line([0, 0], [L, 0])),
                     supports=[Support(0, ("rx", "ry")), Support(elements, ("rx", "ry"), (D, 0.0))],
                     transport=None if v0 is None else Transport.constant(v0), moving=moving)


def bending(EI):
    """b = EI / ((1 + eps)^2 rhoA) [m^4/s^2]."""
    return EI / ((1.0 + EPS) ** 2 * RHOA)


def string_frequencies(n, v0, EI=0.0):
    """Moving string omega_n and the first-order bending correction d omega_n [rad/s]."""
    k = n * np.pi / L
    omega = n * np.pi * (C**2 - v0**2) / (C * L)
    beta = omega * v0 / (C**2 - v0**2)
    correction = bending(EI) * ((beta**2 + k**2) ** 2 + 4 * beta**2 * k**2) / (2 * (omega + v0 * beta))
    return omega, correction


def beam_frequencies(n, EI):
    """Pinned-pinned tensioned beam at v0 = 0: omega_n^2 = k^2 (c^2 + b k^2)."""
    k = n * np.pi / L
    return np.sqrt(k**2 * (C**2 + bending(EI) * k**2))


# ---- 1. eigenfrequencies ---------------------------------------------------------------------

def eigen_case(elements, EI, v0, repeats, count=max(MODES) + 2):
    """Frequencies |Im lambda| of the lowest modes and the timed solves."""
    model = span(elements, EI, moving=True)
    t_static, path = timed(lambda: solve_static(model, 1, v0=v0), repeats)
    q = path.final

    def eigen():
        _, mats = model.evaluate(q, conditions=model.conditions(v0=v0), separate=True)
        return quadratic_eigenvalues(mats["K"], mats["C"], mats["M"], count)

    t_eigen, lam = timed(eigen, repeats)
    return dict(elements=elements, dofs=model.n, frequencies=np.abs(lam.imag),
                max_real=float(np.abs(lam.real).max()), t_static=t_static, t_eigen=t_eigen,
                t_total=t_static + t_eigen)


def eigen_study(elements, repeats):
    modes = np.asarray(MODES)
    index = modes - 1
    out = {}
    v0 = SPEED * C

    log("eigen: moving string")
    omega, correction = string_frequencies(modes, v0, EI_STRING)
    rows = [eigen_case(n, EI_STRING, v0, repeats) for n in elements]
    for r in rows:
        r["errors"] = np.abs(r["frequencies"][index] / (omega + correction) - 1.0)
        r["errors_uncorrected"] = np.abs(r["frequencies"][index] / omega - 1.0)
    out["string"] = dict(rows=rows, reference=omega + correction, correction=correction / omega,
                         title=f"string, EI = {EI_STRING:g}, v0 = {SPEED:g} c, "
                               "exact string + first-order EI correction")

    log("eigen: beam at v0 = 0")
    exact = beam_frequencies(modes, EI_BEAM)
    rows = [eigen_case(n, EI_BEAM, 0.0, repeats) for n in elements]
    for r in rows:
        r["errors"] = np.abs(r["frequencies"][index] / exact - 1.0)
    out["beam0"] = dict(rows=rows, reference=exact,
                        title=f"beam, EI = {EI_BEAM:g}, v0 = 0, closed form")

    log("eigen: beam at v0 = 0.5 c, fine-mesh reference")

    def richardson(v):
        coarse, fine = (eigen_case(n, EI_BEAM, v, 1)["frequencies"][index] for n in BEAM_REFERENCE)
        return fine + (fine - coarse) / 15.0          # h^4 for the beam (see the docstring)

    check = np.abs(richardson(0.0) / exact - 1.0)
    reference = richardson(v0)
    rows = [eigen_case(n, EI_BEAM, v0, repeats) for n in elements]
    for r in rows:
        r["errors"] = np.abs(r["frequencies"][index] / reference - 1.0)
    out["beam"] = dict(rows=rows, reference=reference, check=check,
                       title=f"beam, EI = {EI_BEAM:g}, v0 = {SPEED:g} c, fine-mesh reference")
    for case in out.values():
        for j in range(len(MODES)):
            case.setdefault("orders", []).append(
                observed_orders(elements, [r["errors"][j] for r in case["rows"]]))
    return out


PROBE_ELEMENTS = 40                    # the largest mesh of the dense eigen path


def blas_probe(repeats=7):
    """Times of the eigen solve at PROBE_ELEMENTS (dense QZ path); run in a subprocess."""
    model = span(PROBE_ELEMENTS, EI_STRING, moving=True)
    q = solve_static(model, 1, v0=SPEED * C).final
    _, mats = model.evaluate(q, conditions=model.conditions(v0=SPEED * C), separate=True)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        quadratic_eigenvalues(mats["K"], mats["C"], mats["M"], max(MODES) + 2)
        times.append(time.perf_counter() - t)
    return dict(median=statistics.median(times), min=min(times), max=max(times))


def blas_threads():
    """The dense eigen solve with one BLAS thread and with one per core, in subprocesses."""
    out = {}
    for threads in sorted({1, os.cpu_count() or 1}):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads),
                   MKL_NUM_THREADS=str(threads))
        done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--blas-probe"],
                              env=env, capture_output=True, text=True)
        if done.returncode == 0:
            out[threads] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


# ---- 2. dynamics -----------------------------------------------------------------------------

class Release:
    """The span released at t = 0 from its stationary state plus a transverse deflection.

    ``shape="mode"``: mode 1 of the moving string, w = A sin(k x) cos(omega_1 t + beta x) (the real
    part of exp(i omega_1 t) exp(i beta x) sin(k x)), with its velocity, an exact solution (at
    v0 = 0 the standing wave A cos(omega_1 t) sin(k x) released at rest);
    ``shape="sine"``: A sin(k x) with zero mesh-frame velocity, for v0 != 0 not a mode.
    """

    def __init__(self, elements, v0, shape="mode", amplitude=AMPLITUDE, EI=EI_STRING):
        self.model = span(elements, EI, v0=v0 if v0 else None)
        self.v0, self.shape, self.amplitude = v0, shape, amplitude
        self.q_static = solve_static(self.model, 1, v0=v0).final
        if v0:
            omega, correction = string_frequencies(1, v0, EI)
            self.omega = omega + correction
        else:
            self.omega = beam_frequencies(1, EI)
        self.k = np.pi / L
        self.beta = self.omega * v0 / (C**2 - v0**2) if shape == "mode" else 0.0
        self.t_end = PERIODS * 2.0 * np.pi / self.omega
        mesh = self.model.mesh
        self.x = mesh.x
        self.ry = mesh.nodal_dofs[1]
        w, wx, wt, wxt = self.wave(0.0)
        full, rate = self.model.expand(self.q_static), np.zeros(self.model.n_full)
        full[mesh.nodal_dofs[1]] += w
        full[mesh.nodal_dofs[3]] += wx
        if shape == "mode":
            rate[mesh.nodal_dofs[1]], rate[mesh.nodal_dofs[3]] = wt, wxt
        self.q0, self.qdot0 = full[self.model.free], rate[self.model.free]

    def wave(self, t):
        """w, w_x, w_t, w_xt of the initial deflection's exact motion at the nodes (shape="mode")."""
        A, k, b, om, x = self.amplitude, self.k, self.beta, self.omega, self.x
        phase = om * t + b * x
        w = A * np.sin(k * x) * np.cos(phase)
        wx = A * (k * np.cos(k * x) * np.cos(phase) - b * np.sin(k * x) * np.sin(phase))
        wt = -A * om * np.sin(k * x) * np.sin(phase)
        wxt = -A * om * (k * np.cos(k * x) * np.sin(phase) + b * np.sin(k * x) * np.cos(phase))
        return w, wx, wt, wxt

    def exact(self):
        """(w, w_t) at the nodes at t_end: exact for shape="mode" (and for any shape at v0 = 0)."""
        if self.shape != "mode" and self.v0:
            raise ValueError("no closed form for a non-modal release of a moving span")
        w, _, wt, _ = self.wave(self.t_end)
        return w, wt

    def run(self, scheme, steps, t_end=None, settings=NewtonSettings(), observer=None):
        t_end = self.t_end if t_end is None else t_end
        iterations = []

        def record(step):
            iterations.append(step.iterations)
            if observer is not None:
                observer(step)

        last = integrate(self.model, self.q0, self.qdot0, 0.0, t_end, scheme,
                         StepControl(t_end / steps), settings, observer=record)
        return last, int(np.sum(iterations))

    def nodal(self, last):
        """(w, w_t) at the nodes."""
        return (self.model.expand(last.q)[self.ry] - self.model.expand(self.q_static)[self.ry],
                self.model.expand_rate(last.v)[self.ry])

    def error(self, state, reference):
        (w, wt), (we, wte) = state, reference
        return float(np.sqrt(np.max((w - we) ** 2 + ((wt - wte) / self.omega) ** 2)) / self.amplitude)

    def linear_system(self):
        """First-order matrix of the model linearised at the stationary state (dense)."""
        _, m = self.model.evaluate(self.q_static, conditions=self.model.conditions(v0=self.v0),
                                     separate=True)
        K, Cg, M = (m[k].toarray() for k in "KCM")
        n = K.shape[0]
        Minv = np.linalg.inv(M)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ Cg]])

    def linearised(self):
        """Exact-in-time solution of the linearised semi-discrete model at t_end (expm)."""
        n = self.model.n
        z = sla.expm(self.linear_system() * self.t_end) @ np.concatenate(
            (self.q0 - self.q_static, self.qdot0))
        last = type("State", (), {})()
        last.q, last.v = self.q_static + z[:n], z[n:]
        return self.nodal(last)

    def modal_content(self):
        """(angular frequency, nodal amplitude / A) of each mode pair in the initial state."""
        lam, V = sla.eig(self.linear_system())
        c = np.linalg.solve(V, np.concatenate((self.q0 - self.q_static, self.qdot0)))
        ry = np.searchsorted(self.model.free, self.ry[1:-1])
        amplitude = 2.0 * np.abs(c) * np.abs(V[ry]).max(axis=0) / self.amplitude
        keep = lam.imag > 0
        order = np.argsort(lam.imag[keep])
        return lam.imag[keep][order], amplitude[keep][order]


def dynamic_case(release, reference, steps_per_period, repeats):
    rows = {}
    for name, scheme in SCHEMES.items():
        rows[name] = []
        for spp in steps_per_period:
            steps = spp * PERIODS
            reps = repeats if steps <= 1000 else max(1, repeats // 2 + 1) if steps <= 3000 else 1
            wall, (last, iterations) = timed(lambda: release.run(scheme, steps), reps)
            err = release.error(release.nodal(last), reference)
            rows[name].append(dict(steps_per_period=spp, steps=steps, dt=release.t_end / steps,
                                   error=err, wall=wall, iterations=iterations))
            log(f"  {name:22s} {steps:5d} steps: error {err:.3e}, {wall:.3f} s, "
                f"{iterations / steps:.2f} Newton it/step")
        orders = observed_orders(steps_per_period, [r["error"] for r in rows[name]])
        for r, p in zip(rows[name], orders):
            r["order"] = p
    return rows


def dynamic_study(steps_per_period, reference_steps, repeats):
    def against_exact(release):
        exact = release.exact()
        return dict(release=release, dofs=release.model.n,
                    floor=release.error(release.linearised(), exact),
                    rows=dynamic_case(release, exact, steps_per_period, repeats))

    log("dynamics: v0 = 0, exact standing wave")
    out = {"still": against_exact(Release(DYN_ELEMENTS, 0.0))}
    log(f"dynamics: v0 = {SPEED:g} c, mode-1 release, exact travelling mode")
    out["mode"] = against_exact(Release(DYN_ELEMENTS, SPEED * C, shape="mode"))

    log(f"dynamics: v0 = {SPEED:g} c, sine released at rest, fine-step reference")
    release = Release(DYN_ELEMENTS, SPEED * C, shape="sine")
    wall, (last, _) = timed(lambda: release.run(Scheme.trapezoidal(), reference_steps * PERIODS), 1)
    log(f"  reference: trapezoidal, {reference_steps * PERIODS} steps, {wall:.1f} s")
    reference = release.nodal(last)
    omega, content = release.modal_content()
    out["sine"] = dict(release=release, dofs=release.model.n, reference_steps=reference_steps,
                       rows=dynamic_case(release, reference, steps_per_period, repeats),
                       versus_linearised=release.error(release.linearised(), reference),
                       content=(omega, content))
    return out


# ---- 3. where the time goes ----------------------------------------------------------------

PIECES = [  # (label, file suffix, function names)
    ("integrate (whole loop)", "dynamics.py", ("integrate",)),
    ("newton", "newton.py", ("newton",)),
    ("model.evaluate (residual + Newton matrix)", "model.py", ("evaluate",)),
    ("  elastic kernel force + tangent", "kernels.py", ("force_and_tangent",)),
    ("  Jacobian data (_combined_data)", "model.py", ("_combined_data",)),
    ("  CSR wrap (pattern.matrix)", "pattern.py", ("matrix",)),
    ("factorize (J.tocsc + splu)", "newton.py", ("factorize",)),
    ("  SuperLU factorisation (gstrf)", "~",
     ("<built-in method scipy.sparse.linalg._dsolve._superlu.gstrf>",)),
    ("LU solve (SuperLU.solve)", "~", ("<method 'solve' of 'SuperLU' objects>",)),
    ("scheme rates + stage + predict", "schemes.py", ("rates", "stage", "predict")),
]


def profile_run():
    """cProfile of a realistic-amplitude run; top functions and a per-step breakdown."""
    p = PROFILE
    release = Release(DYN_ELEMENTS, SPEED * C, amplitude=p["amplitude"])
    steps = p["steps_per_period"] * p["periods"]
    t_end = p["periods"] * 2.0 * np.pi / release.omega
    scheme = Scheme.trapezoidal()
    wall, (_, iterations) = timed(lambda: release.run(scheme, steps, t_end), 3)
    profiler = cProfile.Profile()
    profiler.enable()
    release.run(scheme, steps, t_end)
    profiler.disable()
    stats = pstats.Stats(profiler)
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(18)
    top = _top_lines(text.getvalue())
    entries = stats.stats
    total = max(ct for (file, _, name), (_, _, _, ct, _) in entries.items()
                if name == "integrate" and file.endswith("dynamics.py"))
    pieces = []
    for label, suffix, name in PIECES:
        calls, cum = 0, 0.0
        for (file, _, fname), (_, nc, _, ct, _) in entries.items():
            if file.endswith(suffix) and fname in name:
                calls, cum = calls + nc, cum + ct
        pieces.append(dict(label=label, calls=calls, cumulative=cum, share=cum / total))
    return dict(steps=steps, iterations=iterations, wall=wall, profiled=total, top=top,
                pieces=pieces, dofs=release.model.n, amplitude=p["amplitude"])


def newton_record(settings=NewtonSettings()):
    """The profiled run's Newton iterations: update sizes by iteration (``Step.updates``, the
    measure of Newton's convergence test), factorisations (the run's ``stats``), time
    (``newton_variants`` times the same runs again).
    """
    p = PROFILE
    release = Release(DYN_ELEMENTS, SPEED * C, amplitude=p["amplitude"])
    steps = p["steps_per_period"] * p["periods"]
    t_end = p["periods"] * 2.0 * np.pi / release.omega
    scheme = Scheme.trapezoidal()
    per_step = []
    last, iterations = release.run(scheme, steps, t_end, settings,
                                   observer=lambda step: per_step.append(step.updates))
    factorizations = last.stats.work.factorizations
    depth = max(len(x) for x in per_step)
    by_iteration = [[x[i] for x in per_step if len(x) > i] for i in range(depth)]
    return dict(steps=steps, iterations=iterations / steps, factorizations=factorizations / steps,
                state=release.nodal(last), release=release, settings=settings, t_end=t_end,
                median=[float(np.median(v)) for v in by_iteration],
                largest=[float(np.max(v)) for v in by_iteration],
                count=[len(v) for v in by_iteration])


def newton_variants():
    """Default Newton, and the factorisation reuse of ``NewtonSettings(reuse=True)`` if the
    package has it; the state difference between the two at the end of the run."""
    out = {"default": newton_record()}
    if "reuse" in {f.name for f in dataclasses.fields(NewtonSettings)}:
        reuse = newton_record(NewtonSettings(reuse=True))
        release = out["default"]["release"]
        reuse["difference"] = release.error(reuse["state"], out["default"]["state"])
        out["reuse"] = reuse
    times = {key: [] for key in out}
    for _ in range(3):                   # alternate, so that load from elsewhere hits both alike
        for key, r in out.items():
            t = timed(lambda: r["release"].run(Scheme.trapezoidal(), r["steps"], r["t_end"],
                                               r["settings"]), 1)[0]
            times[key].append(t)
    for key, r in out.items():
        r["wall"] = statistics.median(times[key])
    return out


def _top_lines(report):
    lines = report.splitlines()
    start = next(i for i, s in enumerate(lines) if s.strip().startswith("ncalls"))
    keep = [s for s in lines[start:] if s.strip()]
    return "\n".join(keep)


def banded(J, half):
    """LAPACK banded storage of a square sparse matrix with half-bandwidth ``half``."""
    coo = J.tocoo()
    ab = np.zeros((3 * half + 1, J.shape[0]))
    ab[2 * half + coo.row - coo.col, coo.col] = coo.data
    return ab


def step_costs(elements, steps=100, rounds=5):
    """Pieces of one Newton iteration [s] and the uninstrumented loop per step, by size.

    The loop and the pieces take turns for ``rounds`` rounds and each keeps its fastest
    time, so that load from elsewhere on the machine does not skew one against the other.
    """
    gbtrf, gbtrs = sla.get_lapack_funcs(("gbtrf", "gbtrs"), (np.zeros(1),))
    rows = []
    for n in elements:
        release = Release(n, SPEED * C, amplitude=PROFILE["amplitude"])
        model, scheme = release.model, Scheme.trapezoidal()
        t_end = steps * release.t_end / (PERIODS * PROFILE["steps_per_period"])
        last, iterations = release.run(scheme, steps, t_end)
        q, v, a, t = last.q, last.v, last.a, last.t
        belt = model.expand(q)[:model.n_belt]
        elastic = model.term_of(Elastica).kernel
        coefficients = scheme.coefficients(t_end / steps)
        R, J = model.evaluate(q, v, a, t, coefficients=coefficients)
        lu = factorize(J)
        coo = J.tocoo()
        half = int(np.abs(coo.row - coo.col).max())
        lub, piv, _ = gbtrf(banded(J, half), half, half)
        direct, check = lu.solve(-R), gbtrs(lub, half, half, -R, piv)[0]
        pieces = dict(
            loop=lambda: release.run(scheme, steps, t_end),
            evaluate=lambda: model.evaluate(q, v, a, t, coefficients=coefficients),
            residual=lambda: model.evaluate(q, v, a, t, jacobian=False),
            kernel=lambda: elastic.force_and_tangent(belt),
            factorize=lambda: factorize(J),
            solve=lambda: lu.solve(-R),
            banded_factor=lambda: gbtrf(banded(J, half), half, half),
            banded_solve=lambda: gbtrs(lub, half, half, -R, piv))
        best = {name: np.inf for name in pieces}
        for _ in range(rounds if n <= 320 else 2):
            for name, fn in pieces.items():
                took = timed(fn, 1)[0] if name == "loop" else per_call(fn, repeats=3)
                best[name] = min(best[name], took)
        loop = best.pop("loop")
        rows.append(dict(elements=n, dofs=model.n, half_bandwidth=half, steps=steps,
                         banded_difference=float(np.abs(check - direct).max() / np.abs(direct).max()),
                         iterations_per_step=iterations / steps, per_step=loop / steps, **best))
        r = rows[-1]
        log(f"  cost at {n} elements: {1e3 * r['per_step']:.3f} ms/step, evaluate "
            f"{1e3 * r['evaluate']:.3f} ms, splu {1e3 * r['factorize']:.3f} ms")
    return rows


# ---- report ------------------------------------------------------------------------------------

def fmt_order(p):
    return "" if p is None else f"{p:.1f}"


def eigen_table(case):
    head = ("| elements | DOFs | " + " | ".join(f"mode {m} error | order" for m in MODES)
            + " | static [ms] | eigen [ms] | total [ms] |")
    lines = [head, "|" + "---:|" * (2 + 2 * len(MODES) + 3)]
    for i, r in enumerate(case["rows"]):
        cells = [str(r["elements"]), str(r["dofs"])]
        for j in range(len(MODES)):
            cells += [f"{r['errors'][j]:.2e}", fmt_order(case["orders"][j][i])]
        cells += [f"{1e3 * r['t_static']:.1f}", f"{1e3 * r['t_eigen']:.1f}", f"{1e3 * r['t_total']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def dynamic_table(rows, dofs):
    lines = ["| scheme | steps/period | steps | dt [s] | DOFs | error | order | Newton it/step "
             "| wall [s] | ms/step |", "|---|" + "---:|" * 9]
    for name, runs in rows.items():
        for r in runs:
            lines.append(f"| {name} | {r['steps_per_period']} | {r['steps']} | {r['dt']:.3g} | {dofs} "
                         f"| {r['error']:.2e} | {fmt_order(r['order'])} | "
                         f"{r['iterations'] / r['steps']:.2f} | {r['wall']:.3f} | "
                         f"{1e3 * r['wall'] / r['steps']:.3f} |")
    return "\n".join(lines)


DYNAMIC_STYLE = (("still", "-"), ("mode", "--"), ("sine", ":"))
DYNAMIC_LABEL = dict(still="v0=0 (exact)", mode=f"v0={SPEED:g}c mode 1 (exact)",
                     sine=f"v0={SPEED:g}c sine at rest (fine-step ref.)")


def write_plot(eigen, dynamic, path):
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    markers = dict(zip(MODES, "osd"))
    colours = dict(string="C0", beam0="C1", beam="C2")
    labels = dict(string=f"string v0={SPEED:g}c", beam0="beam v0=0", beam=f"beam v0={SPEED:g}c")
    for key in colours:
        case = eigen[key]
        for j, m in enumerate(MODES):
            err = np.array([max(r["errors"][j], 1e-16) for r in case["rows"]])
            kw = dict(color=colours[key], marker=markers[m], label=f"{labels[key]}, mode {m}")
            axes[0, 0].loglog([r["elements"] for r in case["rows"]], err, **kw)
            axes[0, 1].loglog([r["t_total"] for r in case["rows"]], err, **kw)
    axes[0, 0].set(xlabel="elements", ylabel="relative frequency error",
                   title="eigenfrequencies: error against elements")
    axes[0, 1].set(xlabel="wall time, stationary + eigen solve [s]",
                   ylabel="relative frequency error", title="eigenfrequencies: error against cost")
    axes[0, 0].legend(fontsize=7, ncol=1)
    for key, ls in DYNAMIC_STYLE:
        for i, (name, runs) in enumerate(dynamic[key]["rows"].items()):
            kw = dict(color=f"C{i}", marker="o", ms=3, label=f"{name}, {DYNAMIC_LABEL[key]}")
            axes[1, 0].loglog([r["dt"] for r in runs], [r["error"] for r in runs], ls, **kw)
            axes[1, 1].loglog([r["wall"] for r in runs], [r["error"] for r in runs], ls, **kw)
    axes[1, 0].set(xlabel="time step dt [s]", ylabel="relative state error at t_end",
                   title=f"dynamics ({DYN_ELEMENTS} elements, {PERIODS} periods): error against dt")
    axes[1, 1].set(xlabel="wall time of integrate [s]", ylabel="relative state error at t_end",
                   title="dynamics: error against cost")
    axes[1, 0].legend(fontsize=7)
    for ax in axes.ravel():
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _cheapest(runs, target):
    """First (coarsest) run with error <= target, or None."""
    return next((r for r in runs if r["error"] <= target), None)


def _at(runs, spp):
    return next(r for r in runs if r["steps_per_period"] == spp)


def write_report(path, png, eigen, dynamic, prof, costs, info, args, elapsed):
    s, b0, b = eigen["string"], eigen["beam0"], eigen["beam"]
    still, mode, sine = dynamic["still"], dynamic["mode"], dynamic["sine"]
    loop = prof["pieces"][0]["cumulative"]
    piece_rows = "\n".join(
        f"| {p['label']} | {p['calls']} | {p['calls'] / prof['steps']:.2f} | "
        f"{1e6 * p['cumulative'] / prof['steps']:.0f} | {100 * p['cumulative'] / loop:.0f} % |"
        for p in prof["pieces"])
    cost_rows = "\n".join(
        f"| {r['elements']} | {r['dofs']} | {r['iterations_per_step']:.2f} | "
        f"{1e3 * r['per_step']:.3f} | {1e3 * r['evaluate']:.3f} | {1e3 * r['residual']:.3f} | "
        f"{1e3 * r['kernel']:.3f} | {1e3 * r['factorize']:.3f} | {1e3 * r['solve']:.3f} | "
        f"{1e3 * r['banded_factor']:.3f} | {1e3 * r['banded_solve']:.3f} | {r['banded_difference']:.0e} |"
        for r in costs)
    updates = newton_table(prof["newton"])
    omega, content = sine["content"]
    content_rows = " ".join(f"{w:.0f}: {a:.1e};" for w, a in zip(omega[:8], content[:8]))
    above = float(np.max(content[omega > 20 * omega[0]], initial=0.0))

    text = f"""# Axially moving string and beam: error against cost

Written by `benchmarks/moving.py`{' --quick (a smoke test, not a measurement)' if args.quick else ''}
in {elapsed:.0f} s.  Plots: [`{png.name}`]({png.name}).

![error against elements, steps and wall time]({png.name})

All cases: a straight pinned-pinned span (rx, ry fixed at both ends, slopes free), L = {L:g} m,
rhoA = {RHOA:g} kg/m, EA = {EA:g} N, end support moved by d = {D:g} m: strain eps = {EPS:g},
N = EA eps = {AXIAL_FORCE:g} N.  In the model's reference coordinate x the transverse deflection obeys
rhoA (w_tt + 2 v0 w_xt + v0^2 w_xx) - N/(1+eps) w_xx + EI/(1+eps)^2 w_xxxx = 0 (tension per
reference length N/|r'|, material curvature w''/|r'|), so c^2 = N / ((1+eps) rhoA) = {C**2:.6f} m^2/s^2
(c = {C:.6f} m/s) and b = EI / ((1+eps)^2 rhoA).  k = n pi / L throughout.

## 1. Eigenfrequencies against elements and wall time

`solve_static(model, 1, v0=v0)` (the stationary state), then
`model.evaluate(q, conditions=model.conditions(v0=v0), separate=True)` and
`quadratic_eigenvalues(K, C, M, {max(MODES) + 2})`; relative error of |Im lambda| of modes
{', '.join(map(str, MODES))}.  Wall times: medians of {args.repeats} repeats of each solve (building the model
is not timed); "total" is their sum.

### {s['title']}

Reference: omega_n = n pi (c^2 - v0^2)/(c L) plus the first-order bending correction
d omega_n = b ((beta^2 + k^2)^2 + 4 beta^2 k^2) / (2 (omega_n + v0 beta)), beta = omega_n v0 / (c^2 - v0^2)
(perturbation of the gyroscopic eigenproblem in weak form; the pinned end is the natural moment
condition, so the string mode exp(i beta x) sin(k x) is an admissible beam function).  The
correction is {', '.join(f'{c:.2e}' for c in s['correction'])} of omega for modes {', '.join(map(str, MODES))}, much more than
b k^2 / (2 c^2) at v0 = 0 because the moving modes are twisted (wavenumbers k +- beta): without it the
error at {s['rows'][-1]['elements']} elements stalls at {', '.join(f'{e:.2e}' for e in s['rows'][-1]['errors_uncorrected'])}, i.e. EI = {EI_STRING:g} is *not*
negligible below ~1e-6 at v0 = {SPEED:g} c.  The remainder is O(EI^2) (checked separately at 160
elements: 4e-10 and 3e-8 for mode 1 at EI = 1e-6 and 1e-5).

{eigen_table(s)}

Largest |Re lambda| over the runs: {max(r['max_real'] for r in s['rows']):.1e} 1/s (0 for this conservative gyroscopic system).

{threads_text(eigen['threads'])}

### {b0['title']}

Reference: omega_n^2 = k^2 (c^2 + b k^2), exact for the linearised model at v0 = 0
(b k^2 / c^2 = {bending(EI_BEAM) * (np.pi * max(MODES) / L)**2 / C**2:.2f} for mode {max(MODES)}: a beam, not a string).

{eigen_table(b0)}

### {b['title']}

No closed form; reference = h^4 Richardson extrapolation (the beam's order, see the v0 = 0 table) of
{BEAM_REFERENCE[0]} and {BEAM_REFERENCE[1]} elements, omega_ref = omega_{BEAM_REFERENCE[1]} + (omega_{BEAM_REFERENCE[1]} - omega_{BEAM_REFERENCE[0]})/15.  The same
extrapolation at v0 = 0 misses the closed form by {', '.join(f'{e:.1e}' for e in b['check'])} (modes
{', '.join(map(str, MODES))}), which bounds the reference error.

{eigen_table(b)}

## 2. Dynamic error against step size and wall time

{DYN_ELEMENTS} elements ({still['dofs']} free DOFs), released at t = 0 from the stationary state plus a transverse
deflection of amplitude A = {AMPLITUDE:g} m (the tension change (pi A)^2/(4 eps) = {(np.pi * AMPLITUDE)**2 / (4 * EPS):.0e}
relative is negligible, the model is linear to that level), integrated by `integrate` with fixed steps
(`StepControl(dt)`, default `NewtonSettings`) over {PERIODS} periods of mode 1.  Error = max over the nodes of
sqrt(dw^2 + (dw_t / omega_1)^2) / A at t_end (displacement and velocity, so a phase error counts
wherever t_end falls in the cycle).  Wall time = the `integrate` call, median of {args.repeats} repeats
(3 for runs of 1000-3000 steps, 1 above).  Order = log2 of the error ratio per halving of dt.

Newton iterations: the convergence test is absolute (max |dx| <= 1e-10 L), so with this tiny amplitude
the fine-step runs stop after 1 iteration; at a realistic amplitude the same steps take 2-3 (section 3),
so multiply the fine-step ms/step by 2-3 for a real run.

### v0 = 0: exact standing wave A cos(omega_1 t) sin(pi x/L)

omega_1 = {still['release'].omega:.9f} rad/s (beam formula with EI = {EI_STRING:g}), t_end = {still['release'].t_end:.6f} s.
Floor of the {DYN_ELEMENTS}-element semi-discrete model (matrix exponential of the linearised model against
the exact wave): {still['floor']:.1e}.

{dynamic_table(still['rows'], still['dofs'])}

### v0 = {SPEED:g} c: release in mode 1, exact solution A sin(k x) cos(omega_1 t + beta x)

The real part of the moving string's mode 1, exp(i omega_1 t) exp(i beta x) sin(k x): initial shape
A sin(k x) cos(beta x) and mesh-frame velocity -A omega_1 sin(k x) sin(beta x) (with the matching
slopes), beta = {mode['release'].beta:.6f} 1/m.  omega_1 = {mode['release'].omega:.9f} rad/s (string + EI correction),
t_end = {mode['release'].t_end:.6f} s.  Semi-discrete floor (as above): {mode['floor']:.1e}.

{dynamic_table(mode['rows'], mode['dofs'])}

### v0 = {SPEED:g} c: the sine released at rest, against a fine-step reference

A sin(pi x/L) with zero mesh-frame velocity is not a mode of the moving string; its exact solution
is a series of complex modes, so the reference is a fine-step run: the trapezoidal rule at
{sine['reference_steps']} steps per period ({sine['reference_steps'] * PERIODS} steps).  The matrix exponential of the linearised
semi-discrete model (exact in time) agrees with it to {sine['versus_linearised']:.1e}, which bounds the reference error.
(Richardson extrapolation of two fine runs does worse here, as the error is not yet in its asymptotic
range: checked while writing this benchmark, extrapolating 5120 and 10240 steps per period landed
3e-5 from the matrix exponential, the plain 10240-step run 1.2e-5.)  omega_1 and t_end as in the mode-1 case.  The initial state excites the higher modes: nodal amplitude / A by mode frequency
[rad/s] {content_rows} ... (up to {above:.0e} above 20 omega_1).

{dynamic_table(sine['rows'], sine['dofs'])}

## 3. Where the time goes

### Profile of one run

cProfile of `integrate`: trapezoidal, v0 = {SPEED:g} c, mode-1 release, {DYN_ELEMENTS} elements
({prof['dofs']} DOFs), {prof['steps']} steps ({PROFILE['steps_per_period']} per period), amplitude
{prof['amplitude']:g} m: {prof['iterations'] / prof['steps']:.2f} Newton iterations per step.  Without the
profiler the run takes {prof['wall']:.3f} s = {1e3 * prof['wall'] / prof['steps']:.2f} ms per step (median of 3);
with it {prof['profiled']:.3f} s (the profiler inflates the many small calls; read the shares).

| piece | calls | calls/step | us/step (profiled) | share of the loop |
|---|---:|---:|---:|---:|
{piece_rows}

{updates}

Top functions by cumulative time:

```
{prof['top']}
```

### One Newton iteration against the number of elements

The pieces timed in isolation at the end state of a {costs[0]['steps']}-step run, in ms.  The loop ("per step", the
unprofiled `integrate` of those {costs[0]['steps']} steps) and the pieces take turns for 5 rounds (2 above 320
elements) and each keeps its fastest time: load from elsewhere only ever adds to such timings.  `evaluate` = residual + Newton matrix; `residual` = `evaluate(...,
jacobian=False)`; `kernel` = the elastic force + tangent alone; `splu` = `factorize` (J.tocsc + SuperLU);
`banded LU` / `banded solve` = LAPACK dgbtrf (including building its band storage from the CSR matrix) /
dgbtrs on the same matrix (half-bandwidth {costs[0]['half_bandwidth']} with the node-wise DOF numbering), shown for
comparison (the package does not use it); "rel. diff" = max |x_banded - x_splu| / max |x_splu|.

| elements | DOFs | Newton it/step | per step | evaluate | residual | kernel | splu | LU solve | banded LU | banded solve | rel. diff |
|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|
{cost_rows}

## Reading the results

{reading_text(eigen, dynamic, prof, costs, args)}

## How measured

{info['cpu']}, {info['cores']} cores, {info['platform']}; Python {info['python']}, numpy {info['numpy']},
scipy {info['scipy']}, scikit-fem {info['skfem']}, matplotlib {info['matplotlib']}; skfem-belt commit
{info['commit']}.  Wall times with `time.perf_counter`, garbage collector off while timing, medians of
repeats as stated per table.  Load average (1, 5, 15 min) {', '.join(f'{x:.2f}' for x in info['load_start'])}
at the start and {', '.join(f'{x:.2f}' for x in info['load_end'])} at the end: on this shared 2-core machine single
timings vary by tens of percent, up to 2x under load, so read ratios between neighbouring rows rather
than absolute values.
"""
    path.write_text(text)


def newton_table(variants):
    """Markdown: Newton iterations of the profiled run, default and (if available) reuse."""
    lines = ["| Newton settings | iterations/step | factorisations/step | ms/step | "
             "max abs(dx_i) / scale_i by iteration: median / largest (steps that reached it) |",
             "|---|---:|---:|---:|---|"]
    names = dict(default="default `NewtonSettings()`", reuse="`NewtonSettings(reuse=True)`")
    for key, r in variants.items():
        sizes = "; ".join(f"{i + 1}: {m:.1e} / {g:.1e} ({n})" for i, (m, g, n) in
                          enumerate(zip(r["median"], r["largest"], r["count"])))
        lines.append(f"| {names[key]} | {r['iterations']:.2f} | {r['factorizations']:.2f} | "
                     f"{1e3 * r['wall'] / r['steps']:.3f} | {sizes} |")
    text = "\n".join(lines)
    if "reuse" in variants:
        text += (f"\n\nThe two runs end {variants['reuse']['difference']:.1e} A apart (the state error measure "
                 "of section 2), i.e. both converge to the same discrete solution.")
    return text


def threads_text(threads):
    if not threads:
        return "(The BLAS-thread probe did not run.)"
    parts = [f"{n} BLAS thread{'s' if n > 1 else ''}: median {1e3 * t['median']:.0f} ms "
             f"(fastest {1e3 * t['min']:.0f}, slowest {1e3 * t['max']:.0f})" for n, t in threads.items()]
    return (f"BLAS threads and the dense eigen path: `quadratic_eigenvalues` at {PROBE_ELEMENTS} elements "
            f"(first-order size {8 * PROBE_ELEMENTS}, dense QZ), 7 calls each in a fresh process with "
            f"OPENBLAS_NUM_THREADS set: " + "; ".join(parts) + ".  The tables above use one thread "
            "(this script sets OPENBLAS_NUM_THREADS=1 unless it is already set).")


def reading_text(eigen, dynamic, prof, costs, args):
    if args.quick:
        return "(a `--quick` smoke test: too few cases to read; run without `--quick`.)"
    s, b0 = eigen["string"], eigen["beam0"]
    still, mode = dynamic["still"], dynamic["mode"]
    rows = {r["elements"]: r for r in s["rows"]}
    beam_rows = {r["elements"]: r for r in b0["rows"]}
    trap = {k: dynamic[k]["rows"]["trapezoidal"] for k in ("still", "mode", "sine")}
    need = {k: _cheapest(trap[k], 1e-3) for k in trap}
    by_size = {r["elements"]: r for r in costs}
    c0, big = by_size[DYN_ELEMENTS], costs[-1]
    small = costs[0]
    rest = c0["per_step"] - c0["iterations_per_step"] * (c0["evaluate"] + c0["factorize"] + c0["solve"])
    ratio = {name: _at(still["rows"][name], 160)["error"] / _at(trap["still"], 160)["error"]
             for name in SCHEMES}
    sine_orders = [r["order"] for r in trap["sine"][1:]]
    newton = prof["newton"]
    default = newton["default"]
    reuse = newton.get("reuse")
    string_orders = [p for case in (s,) for j in range(len(MODES)) for p in case["orders"][j][1:5]]
    beam_orders = [p for j in range(len(MODES)) for p in b0["orders"][j][2:5]]

    def need_text(key):
        r = need[key]
        return ("not reached" if r is None else
                f"{r['steps_per_period']} steps per period ({r['wall']:.2f} s for {r['steps']} steps)")

    def span(values):
        return f"{min(values):.1f}-{max(values):.1f}"

    if reuse is not None:
        reuse_text = (f"  The package's new `NewtonSettings(reuse=True)` (added while this benchmark was "
                      f"written) does this: in the profiled run it takes {reuse['iterations']:.2f} iterations and "
                      f"{reuse['factorizations']:.2f} factorisations per step instead of {default['iterations']:.2f} and "
                      f"{default['factorizations']:.2f}, {1e3 * reuse['wall'] / reuse['steps']:.2f} instead of "
                      f"{1e3 * default['wall'] / default['steps']:.2f} ms per step, and ends at the same state "
                      f"({reuse['difference']:.0e} A apart).")
    else:
        reuse_text = ""

    return f"""* **Eigenfrequencies converge fast and cost little.**  Cubic Hermite elements are
  H^2-conforming: for the string (second-order operator) the energy error is O(h^3) and the
  frequencies converge as h^6 (observed {span(string_orders)}), for the beam (fourth order) as h^4 (observed
  {span(beam_orders)}).  For the moving string mode 1 is at {rows[20]['errors'][0]:.0e} with 20 elements and mode 6
  at {rows[40]['errors'][2]:.0e} with 40; the beam at rest needs 40 elements for {beam_rows[40]['errors'][2]:.0e} on mode 6.
  For the same mesh the moving string is less accurate than the string at rest would be (its
  modes carry the wavenumbers k +- beta), and the EI correction above is needed to see convergence
  below 1e-6 at all.  A whole stationary + eigen solve takes {1e3 * min(r['t_total'] for r in s['rows']):.0f}-{1e3 * max(r['t_total'] for r in s['rows']):.0f} ms,
  and the time is not monotonic in the mesh: up to a first-order size 2n = 600
  (`eigen.DENSE_LIMIT`, here up to 40 elements) the eigen solve is a dense QZ, O(n^3), which takes
  {1e3 * rows[40]['t_eigen']:.0f} ms at 40 elements against {1e3 * rows[80]['t_eigen']:.0f} and {1e3 * rows[160]['t_eigen']:.0f} ms for the sparse shift-invert path at 80 and
  160: a limit nearer 100-200 would be faster.  {_threads_reading(eigen['threads'])}
* **Dynamics: with a modal start the step size alone sets the accuracy.**  Releasing the span in
  mode 1 (v0 = 0, and the exact travelling mode at v0 = {SPEED:g} c), all three schemes are second order
  from 20 steps per period on; the spatial floor of {DYN_ELEMENTS} elements ({still['floor']:.0e} at rest, {mode['floor']:.0e}
  moving: the interpolated initial state puts that much into higher discrete modes, and at finer
  meshes the O(EI) change of the mode shape takes over) is below the errors shown.  The error is the
  phase error of mode 1, ~ (omega dt)^2 / 12 per radian; at equal dt generalised-alpha 0.8 has
  {ratio['generalised-alpha 0.8']:.2f}x and HHT 0.8 {ratio['HHT 0.8']:.2f}x the trapezoidal error.  A relative error of 1e-3 after two periods
  needs {need_text('still')} at v0 = 0 and {need_text('mode')} for the moving mode; each further factor 10
  costs sqrt(10) ~ 3.2x the steps and the time.
* **A non-modal start of a moving span converges irregularly.**  The sine released at rest is
  incompatible with the pinned ends when v0 != 0: w_ttt(0, 0) = 2 v0 (c^2 - v0^2) pi^3 A / L^3 != 0
  while w(0, t) = 0, so the exact solution has a weak discontinuity running along the
  characteristics, and its modal amplitudes decay only algebraically (see the list above).  Each
  mode contributes a phase error growing like omega_n^3 dt^2, the high ones are not yet in the
  asymptotic range, and the observed order wanders ({', '.join(fmt_order(p) for p in sine_orders)}).  1e-3 needs
  {need_text('sine')}; the mesh represents these modes worst too, so for such starts mesh
  and step must be refined together (or the start made compatible, e.g. ramping v0 or the deflection).
* **Cost of a step.**  At {DYN_ELEMENTS} elements a step with {c0['iterations_per_step']:.1f} Newton iterations costs
  {1e3 * c0['per_step']:.2f} ms: per iteration `evaluate` {1e3 * c0['evaluate']:.2f} ms (the elastic kernel {1e3 * c0['kernel']:.2f} ms of it) + `splu`
  {1e3 * c0['factorize']:.2f} ms + solve {1e3 * c0['solve']:.2f} ms timed in isolation; the remaining
  ~{1e3 * max(rest, 0.0) / max(c0['iterations_per_step'], 1):.2f} ms per iteration is what the same calls cost extra inside the loop (fresh data, colder
  caches) plus Newton's and the scheme's vector arithmetic (the profile puts the scheme at
  {_share(prof, 'scheme')}).  So 1e4 steps take
  ~{1e4 * c0['per_step']:.0f} s and 1e5 steps ~{1e5 * c0['per_step'] / 60:.0f} min.  This is call overhead, not arithmetic: from {small['elements']} to {by_size[80]['elements']}
  elements (4x the DOFs) a step gets only {by_size[80]['per_step'] / small['per_step']:.1f}x dearer; the cost grows in proportion to the
  size only beyond a few hundred elements.  In the profile `evaluate` takes {_share(prof, 'model.evaluate')} of the loop (the
  elastic kernel alone {_share(prof, 'elastic kernel')}), `factorize` {_share(prof, 'factorize')} (SuperLU's own work only
  {_share(prof, 'SuperLU')}: the rest is `tocsc` and argument checking), the CSR wrap {_share(prof, 'CSR wrap')}.
* **What would make the time loop faster** (suggestions, nothing changed here):
  1. *Stop Newton one iteration earlier.*  In the profiled run the last iteration of a step only
     confirms convergence (its update is ~{default['median'][-1]:.0e} against a 1e-10 tolerance, see the
     Newton table).  Accepting when the predicted remaining error dx_k^2 / dx_(k-1) (or
     theta / (1 - theta) dx_k with the contraction rate theta) is below the tolerance saves one
     `evaluate` + `splu` per step: 1/{default['iterations']:.0f} of the loop.  Related: the absolute 1e-10 m test makes the
     iteration count depend on the amplitude (1 iteration at A = 1e-6, {default['iterations']:.0f} at 1e-3).
  2. *Keep the factorisation (modified Newton).*  At fixed dt the Newton matrix is dominated by
     M / (beta dt^2) and changes little from step to step; reusing its LU drops `splu`
     ({1e3 * c0['factorize']:.2f} ms) from most iterations, and those iterations can call `evaluate(...,
     jacobian=False)` ({1e3 * c0['residual']:.2f} ms instead of {1e3 * c0['evaluate']:.2f} ms).{reuse_text}
  3. *Banded LU for open spans.*  LAPACK dgbtrf/dgbtrs on the same matrix take {1e3 * c0['banded_factor']:.3f} / {1e3 * c0['banded_solve']:.3f} ms
     against {1e3 * c0['factorize']:.3f} / {1e3 * c0['solve']:.3f} ms for `splu` + solve ({c0['factorize'] / c0['banded_factor']:.1f}x on the factorisation at {DYN_ELEMENTS}
     elements, {big['factorize'] / big['banded_factor']:.1f}x at {big['elements']}), and need no CSR/CSC matrix at all if the pattern writes the
     band storage directly.  Closed loops and pulley couplings break the band: keep `splu` there (or
     a bordered banded solve).
  4. *Cut the per-call overhead of `evaluate`.*  With v0 constant, the mass, gyroscopic and
     transport parts of the Newton matrix are constant for a given dt: scatter cM M + cC 2 v0 G +
     cK v0^2 T into pattern data once per dt and add only the elastic tangent per iteration; fold
     the four sparse mat-vecs of the residual into one precombined matrix; hand SuperLU a CSC matrix
     built directly (the pattern is structurally symmetric) instead of CSR + `tocsc`.
  5. *Fuse the elastic kernel.*  `elastica_density` is dozens of numpy calls on arrays of
     {DYN_ELEMENTS} x 4 quadrature points, i.e. overhead; one compiled loop (numba) computing force and
     tangent together would make it negligible at these sizes.
  Together 1-4 should roughly halve today's {1e3 * c0['per_step']:.2f} ms per step at {DYN_ELEMENTS} elements; what remains is
  then mostly the elastic kernel and Python per-call overhead, which is where 5 comes in."""


def _threads_reading(threads):
    if len(threads) < 2:
        return ""
    one, many = threads[min(threads)], threads[max(threads)]
    numbers = (f"with {max(threads)} BLAS threads (OpenBLAS's default, one per core) the {PROBE_ELEMENTS}-element "
               f"eigen solve took {1e3 * many['median']:.0f} ms (median; {1e3 * many['min']:.0f}-{1e3 * many['max']:.0f}) "
               f"against {1e3 * one['median']:.0f} ms ({1e3 * one['min']:.0f}-{1e3 * one['max']:.0f}) with one")
    if many["median"] > 1.2 * one["median"]:
        return (f"Threads make it worse on this shared machine: {numbers}; set OPENBLAS_NUM_THREADS=1 "
                "for runs on small or busy machines.")
    return f"Threads do not change this picture much: {numbers}."


def _share(prof, label):
    p = next(p for p in prof["pieces"] if label in p["label"])
    return f"{100 * p['cumulative'] / prof['pieces'][0]['cumulative']:.0f} %"


# ---- main --------------------------------------------------------------------------------------

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "reports",
                        help="directory for moving.md and moving.png (default benchmarks/reports)")
    parser.add_argument("--repeats", type=int, default=5, help="timing repeats (default 5)")
    parser.add_argument("--quick", action="store_true",
                        help="fewer cases and repeats (a smoke test, not a measurement)")
    parser.add_argument("--blas-probe", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.blas_probe:                        # a subprocess of blas_threads()
        print(json.dumps(blas_probe()))
        return
    if args.quick:
        args.repeats = 1
    args.out.mkdir(parents=True, exist_ok=True)
    info = machine()

    elements = ELEMENTS[:4] if args.quick else ELEMENTS
    steps = STEPS_PER_PERIOD[:4] if args.quick else STEPS_PER_PERIOD
    reference_steps = 1280 if args.quick else REFERENCE_STEPS_PER_PERIOD
    eigen = eigen_study(elements, args.repeats)
    log("eigen: BLAS threads")
    eigen["threads"] = blas_threads()
    dynamic = dynamic_study(steps, reference_steps, args.repeats)
    log("profile of one run")
    prof = profile_run()
    prof["newton"] = newton_variants()
    log("cost of a Newton iteration against the number of elements")
    costs = step_costs(COST_ELEMENTS[:2] if args.quick else COST_ELEMENTS)
    if not any(r["elements"] == DYN_ELEMENTS for r in costs):
        costs = sorted(costs + step_costs((DYN_ELEMENTS,)), key=lambda r: r["elements"])

    png = args.out / "moving.png"
    write_plot(eigen, dynamic, png)
    md = args.out / "moving.md"
    info["load_end"] = os.getloadavg()
    write_report(md, png, eigen, dynamic, prof, costs, info, args, elapsed())
    log(f"wrote {md} and {png}")


if __name__ == "__main__":
    main()
