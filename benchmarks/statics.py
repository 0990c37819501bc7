"""Benchmark of the static solver and of one Newton iteration's linear algebra; writes a report.

What it measures
----------------
1. Accuracy against cost of ``solve_static`` on two cantilevers (EI = 1, L = 1, EA = 1e7,
   clamped at x = 0), for 4 ... 128 cubic-Hermite elements:

   * a tip moment M = pi EI / L, whose exact shape is a circle of radius R = EI / M (the axial
     force is zero, so this holds for the extensible model too); error = max position error
     over the belt, sampled at 8 points per element;
   * a dead transverse tip load (0, -P) with P L^2 / EI = 5; error = distance of the computed
     tip from the tip of the exact *extensible* elastica, computed independently by shooting
     on the ODEs of the same energy (DOP853, tolerance 1e-13).  The exact *inextensible*
     elastica (elliptic integrals) is reported alongside: it differs from the extensible one
     by about P L^2 / (EA L^2) = 5e-7 relative, which floors the error measured against it.

   Wall time is that of the whole ``solve_static`` call (fixed 8 initial load steps; the
   solver halves a step only if Newton fails), median of repeats; Newton iterations summed
   over the load steps.

2. Cost of one assembly of the elastic force and tangent on a closed loop (a circle of radius
   1 stretched by 1 %) at 40, 200, 1000 and 10000 elements: scikit-fem forms (including
   ``basis.interpolate``) against the fast path (the vectorised kernel alone, and
   ``BeltModel.evaluate``, i.e. kernel + gather + scatter into the CSR Jacobian), and the
   sparse LU factorisation + solve of the tangent as Newton does it (``splu(J.tocsc())``).
   The loop has rigid-body modes, so the factorised matrix is K + c M (c = 1 s^-2, the model's
   own mass matrix through ``evaluate(coefficients=(1, 0, c))``).  The target checked is one
   fast-path force + tangent + factorisation at 40 elements in under 1 ms (goal 0.5 ms), with
   cost linear in the number of elements.

3. The machine and how the numbers were taken (medians of repeated batches, gc off).

Run:  python benchmarks/statics.py [--out DIR] [--quick]
Writes DIR/statics.md and DIR/statics.png (DIR defaults to benchmarks/reports).
"""
import argparse
import os
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from skfem_belt import forms  # noqa: E402
from skfem_belt.elastica import elastica_density  # noqa: E402
from skfem_belt.kernels import ElasticKernel, ElementTables  # noqa: E402
from skfem_belt.terms import NodalLoad  # noqa: E402
from skfem_belt.mesh import BeltMesh  # noqa: E402
from skfem_belt.model import BeltModel, Support  # noqa: E402
from skfem_belt.path import circle, line  # noqa: E402
from skfem_belt.section import Section  # noqa: E402
from skfem_belt.solvers.statics import solve_static  # noqa: E402
from studies import (elapsed, log, machine, measure, measure_group,  # noqa: E402
                     observed_orders, table)

HERE = Path(__file__).resolve().parent
EI, L, EA, RHOA = 1.0, 1.0, 1e7, 1.0
SECTION = Section(EA=EA, EI=EI, rhoA=RHOA)
LOAD_STEPS = 8
TIP_MOMENT_PHI = np.pi            # M L / EI
TIP_LOAD = 5.0                    # P L^2 / EI
LOOP_STRETCH = 1.01
MASS_SHIFT = 1.0                  # c in K + c M for the loop's factorisation [1/s^2]
TARGET_MS, GOAL_MS = 1.0, 0.5
SLENDER_RATIOS = (1e3, 1e5, 1e7)  # EA L^2 / EI for the locking check of the tip-load case
SLENDER_ELEMENTS = (8, 16, 32, 64)

# ---- exact solutions -----------------------------------------------------------------------------

def circle_shape(x, R):
    """Tip-moment cantilever: the centreline is a circle of radius R through the origin."""
    return np.array([R * np.sin(x / R), R * (1.0 - np.cos(x / R))])


def elastica_tip_extensible(P, EI, EA, L):
    """Tip (x, y) of the extensible elastica under a dead tip load (0, -P), by shooting.

    Unknowns theta (tangent angle) and kappa = theta' along the reference arc length, with
    r' = (1 + eps)(cos theta, sin theta), axial strain eps = F.t / EA and
    EI theta'' = (1 + eps) P cos theta: the Euler-Lagrange equations of the energy the model
    discretises.  theta(0) = 0 (clamped) and kappa(L) = 0 (moment-free tip) fix kappa(0).
    """
    def rhs(_, y):
        _, _, theta, _ = y
        stretch = 1.0 - P * np.sin(theta) / EA
        return [stretch * np.cos(theta), stretch * np.sin(theta), y[3],
                stretch * P * np.cos(theta) / EI]

    def end(kappa0):
        sol = solve_ivp(rhs, (0.0, L), [0.0, 0.0, 0.0, kappa0], method="DOP853",
                        rtol=1e-13, atol=1e-15)
        return sol.y[:, -1]

    kappa0 = brentq(lambda k: end(k)[3], -1.01 * P * L / EI, 0.0, xtol=1e-15, rtol=1e-15)
    x, y, _, _ = end(kappa0)
    return np.array([x, y])


def elastica_tip_inextensible(P, EI, L):
    """Tip (x, y) of the inextensible elastica under a dead tip load (0, -P): elliptic integrals.

    With alpha^2 = P L^2 / EI, tip rotation psi, m = k^2 = (1 + sin psi) / 2 and
    sin phi1 = 1 / (k sqrt 2):  alpha = K(m) - F(phi1, m),  x_tip = L sqrt(2 sin psi) / alpha,
    deflection = L (1 - 2 (E(m) - E(phi1, m)) / alpha)  (Bisshopp & Drucker 1945).
    """
    alpha = np.sqrt(P * L**2 / EI)

    def parts(psi):
        m = 0.5 * (1.0 + np.sin(psi))
        return m, np.arcsin(1.0 / np.sqrt(2.0 * m))

    def mismatch(psi):
        m, phi1 = parts(psi)
        return ellipk(m) - ellipkinc(phi1, m) - alpha

    psi = brentq(mismatch, 1e-12, 0.5 * np.pi - 1e-14, xtol=1e-16)
    m, phi1 = parts(psi)
    x = L * np.sqrt(2.0 * np.sin(psi)) / alpha
    deflection = L * (1.0 - 2.0 * (ellipe(m) - ellipeinc(phi1, m)) / alpha)
    return np.array([x, -deflection])


# ---- 1. convergence of the static solve ---------------------------------------------------------

def cantilever(n, load):
    mesh = BeltMesh.uniform(L, n)
    model = BeltModel(mesh, SECTION, mesh.nodal_values(line([0.0, 0.0], [L, 0.0])),
                      supports=[Support(0, ("rx", "ry", "drx", "dry"))], loads=[load(n)])
    return mesh, model


def convergence(case, elements):
    """Rows (dict) for one cantilever case: error and iterations of solve_static.

    Each row keeps its ``model`` so that ``time_solves`` can time the solves afterwards.
    """
    if case == "moment":
        M = TIP_MOMENT_PHI * EI / L
        load = lambda n: NodalLoad(n, moment=M)               # noqa: E731
        R = EI / M
    else:
        P = TIP_LOAD * EI / L**2
        load = lambda n: NodalLoad(n, force=(0.0, -P))       # noqa: E731
        tip_ext = elastica_tip_extensible(P, EI, EA, L)
        tip_inext = elastica_tip_inextensible(P, EI, L)
    rows = []
    for n in elements:
        mesh, model = cantilever(n, load)
        path = solve_static(model, load_steps=LOAD_STEPS)
        q = model.expand(path.final)
        row = dict(elements=n, dofs=model.n, iterations=path.newton_iterations,
                   steps=len(path.load) - 1)
        if case == "moment":
            x = mesh.sample(8)
            f = model.fields(q, x)
            exact = circle_shape(x, R)
            row["error"] = float(np.hypot(f["rx"] - exact[0], f["ry"] - exact[1]).max())
        else:
            tip = np.array([q[mesh.dof("rx", n)], q[mesh.dof("ry", n)]])
            row["error"] = float(np.hypot(*(tip - tip_ext)))
            row["error_inextensible"] = float(np.hypot(*(tip - tip_inext)))
        row["model"] = model
        rows.append(row)
        log(f"  {case}: {n:4d} elements  error {row['error']:.3e}  "
            f"{row['iterations']} Newton iterations")
    for row, p in zip(rows, observed_orders([r["elements"] for r in rows],
                                            [r["error"] for r in rows])):
        row["order"] = p
    extra = {}
    if case == "load":
        extra = dict(tip_extensible=tip_ext, tip_inextensible=tip_inext,
                     reference_gap=float(np.hypot(*(tip_ext - tip_inext))))
    return rows, extra


def time_solves(rows, repeats):
    """Wall time of solve_static for every row (both cases take turns, see measure_group)."""
    fns = {i: (lambda m=r["model"]: solve_static(m, load_steps=LOAD_STEPS))
           for i, r in enumerate(rows)}
    timings = measure_group(fns, repeats, min_batch=0.1)
    for i, r in enumerate(rows):
        r["time"] = timings[i]["median"]
        r["time_spread"] = (timings[i]["min"], timings[i]["max"])
        del r["model"]


def slenderness(elements, ratios):
    """Tip-load error (vs the extensible elastica of each EA) for several EA L^2 / EI."""
    P = TIP_LOAD * EI / L**2
    out = {}
    for ratio in ratios:
        ea = ratio * EI / L**2
        section = Section(EA=ea, EI=EI, rhoA=RHOA)
        tip_ref = elastica_tip_extensible(P, EI, ea, L)
        errors = []
        for n in elements:
            mesh = BeltMesh.uniform(L, n)
            model = BeltModel(mesh, section, mesh.nodal_values(line([0.0, 0.0], [L, 0.0])),
                              supports=[Support(0, ("rx", "ry", "drx", "dry"))],
                              loads=[NodalLoad(n, force=(0.0, -P))])
            q = model.expand(solve_static(model, load_steps=LOAD_STEPS).final)
            tip = np.array([q[mesh.dof("rx", n)], q[mesh.dof("ry", n)]])
            errors.append(float(np.hypot(*(tip - tip_ref))))
        out[ratio] = errors
        log(f"  EA L^2/EI = {ratio:.0e}: " + ", ".join(f"{e:.2e}" for e in errors))
    return out


# ---- 2. cost of one assembly ---------------------------------------------------------------------

def loop(n):
    """Closed loop: mesh, model, kernel and the stretched state q (all DOFs free)."""
    mesh = BeltMesh.uniform(2.0 * np.pi, n, closed=True)
    reference = mesh.nodal_values(circle([0.0, 0.0], 1.0))
    model = BeltModel(mesh, SECTION, reference)
    kernel = ElasticKernel(ElementTables(mesh), SECTION, 0.0)
    return mesh, model, kernel, LOOP_STRETCH * reference


def skfem_assembly(mesh, q):
    r = mesh.basis.interpolate(q)
    f = forms.elastic_force.assemble(mesh.basis, r=r, EA=EA, EI=EI, K0=0.0)
    K = forms.elastic_tangent.assemble(mesh.basis, r=r, EA=EA, EI=EI, K0=0.0)
    return f, K


def fast_iteration(model, q):
    """One Newton iteration's worth of the fast path: evaluate, factorise, solve."""
    R, J = model.evaluate(q, coefficients=(1.0, 0.0, MASS_SHIFT))
    return spla.splu(J.tocsc()).solve(-R)


def assembly(n, repeats, skfem_repeats):
    """Timings [s] of the pieces at n elements, with a check that both paths agree."""
    mesh, model, kernel, q = loop(n)
    out = dict(elements=n, dofs=model.n)
    f_sk, K_sk = skfem_assembly(mesh, q)
    R, J = model.evaluate(q)
    scale = np.abs(K_sk).max()
    out["agreement"] = max(float(np.abs(f_sk - R).max() / np.abs(f_sk).max()),
                           float(abs(K_sk - J).max() / scale))
    basis = mesh.basis
    w = dict(EA=EA, EI=EI, K0=0.0)
    r = basis.interpolate(q)
    t = measure_group({
        "skfem_interpolate": lambda: basis.interpolate(q),
        "skfem_force": lambda: forms.elastic_force.assemble(basis, r=r, **w),
        "skfem_tangent": lambda: forms.elastic_tangent.assemble(basis, r=r, **w),
        "skfem_total": lambda: skfem_assembly(mesh, q),
    }, skfem_repeats)
    t["model_setup"] = measure(lambda: BeltModel(mesh, SECTION, model.reference), 3, min_batch=0.0)

    Rs, Js = model.evaluate(q, coefficients=(1.0, 0.0, MASS_SHIFT))
    # the pieces of kernel + evaluate + LU one by one, to see where the time goes
    tables = kernel.tables
    g = tables.strain(q)
    _, dw, ddw = elastica_density(g, EA, EI, 0.0)
    fe, Ke = kernel.force_and_tangent(q)
    positions = model.pattern.block_scatter(mesh.element_dofs)
    data = model.pattern.scatter(positions, Ke)
    csc = Js.tocsc()
    lu = spla.splu(csc)
    t.update(measure_group({
        "kernel": lambda: kernel.force_and_tangent(q),
        "evaluate": lambda: model.evaluate(q),
        "lu": lambda: spla.splu(Js.tocsc()).solve(-Rs),
        "iteration": lambda: fast_iteration(model, q),
        "b_strain": lambda: tables.strain(q),
        "b_density": lambda: elastica_density(g, EA, EI, 0.0),
        "b_force": lambda: tables.integrate_vector(dw),
        "b_tangent": lambda: tables.integrate_matrix(ddw),
        "b_gather": lambda: tables.gather(fe, model.n_belt),
        "b_scatter": lambda: model.pattern.scatter(positions, Ke),
        "b_csr": lambda: model.pattern.matrix(data),
        "b_tocsc": lambda: Js.tocsc(),
        "b_splu": lambda: spla.splu(csc),
        "b_solve": lambda: lu.solve(-Rs),
        "b_splu_natural": lambda: spla.splu(csc, permc_spec="NATURAL"),
    }, repeats))
    out["t"] = t
    out["nnz"] = Js.nnz
    out["lu_fill"] = (lu.L.nnz + lu.U.nnz) / Js.nnz
    return out


def affine_fit(n, t):
    """t ~ a + b n, least squares in relative error: (a [s], b [s per element])."""
    n, t = np.asarray(n, float), np.asarray(t, float)
    A = np.stack([1.0 / t, n / t], axis=1)
    (a, b), *_ = np.linalg.lstsq(A, np.ones_like(t), rcond=None)
    return float(a), float(b)


def slope(n, t):
    return float(np.log(t[-1] / t[-2]) / np.log(n[-1] / n[-2]))


# ---- 3. the report ---------------------------------------------------------------------------------

def machine_rows(info):
    """The "How measured" table's rows of ``studies.machine()``."""
    return [["date", info["date"]], ["usable cpus", info["usable_cpus"]],
            ["os.cpu_count()", info["cores"]], ["cpu", info["cpu"]],
            ["platform", info["platform"]], ["python", info["python"]],
            ["numpy", info["numpy"]], ["scipy", info["scipy"]], ["scikit-fem", info["skfem"]],
            ["matplotlib", info["matplotlib"]],
            ["load average at start (1, 5, 15 min)", loads(info["load_start"])],
            ["thread env", info["threads"]], ["commit", info["commit"]]]


def loads(values):
    return ", ".join(f"{v:.2f}" for v in values)


def ms(seconds):
    v = seconds * 1e3
    return f"{v:.3f}" if v < 10 else f"{v:.1f}"


def us(seconds):
    return f"{seconds * 1e6:.2f}"


def order(p):
    return "" if p is None else f"{p:.2f}"


def convergence_section(title, rows, error_name, extra_header=None, extra_key=None):
    headers = ["elements", "DOFs", error_name, "observed order", "wall time [s]",
               "Newton iterations", "load steps"]
    if extra_key:
        headers.insert(3, extra_header)
    body = []
    for r in rows:
        row = [r["elements"], r["dofs"], f"{r['error']:.3e}", order(r["order"]),
               f"{r['time']:.4f}", r["iterations"], r["steps"]]
        if extra_key:
            row.insert(3, f"{r[extra_key]:.3e}")
        body.append(row)
    return f"### {title}\n\n" + table(headers, body)


def plot(path, moment, load, sizes, per_element):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for rows, label, marker in ((moment, "tip moment (circle), max position error", "o"),
                                (load, "tip load, tip error vs extensible elastica", "s")):
        n = [r["elements"] for r in rows]
        e = [r["error"] for r in rows]
        t = [r["time"] for r in rows]
        axes[0].loglog(n, e, marker=marker, label=label)
        axes[1].loglog(t, e, marker=marker, label=label)
    for rows, p, style in ((moment, 4, "k:"), (load, 6, "k--")):
        n = np.array([r["elements"] for r in rows[-3:]], float)
        axes[0].loglog(n, rows[-1]["error"] * (n / n[-1]) ** -p, style, lw=1, label=f"slope -{p}")
    axes[0].set_xlabel("elements")
    axes[0].set_ylabel("error [m]  (L = 1 m)")
    axes[0].set_title("error against elements")
    axes[1].set_xlabel("wall time of solve_static [s]")
    axes[1].set_ylabel("error [m]")
    axes[1].set_title("error against wall time")
    for name, values in per_element.items():
        axes[2].loglog(sizes, np.asarray(values) * 1e6, marker="o", label=name)
    axes[2].set_xlabel("elements (closed loop)")
    axes[2].set_ylabel("time per element [us]")
    axes[2].set_title("cost of one assembly, per element")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(out, info, moment, load, load_extra, slender, asm, repeats):
    sizes = [a["elements"] for a in asm]
    T = lambda key: [a["t"][key]["median"] for a in asm]            # noqa: E731
    sk, ev, lu, it = T("skfem_total"), T("evaluate"), T("lu"), T("iteration")
    a40 = asm[sizes.index(40)] if 40 in sizes else asm[0]
    total40 = a40["t"]["iteration"]["median"]
    sum40 = a40["t"]["evaluate"]["median"] + a40["t"]["lu"]["median"]
    verdict = ("**met, and the 0.5 ms goal too**" if total40 < GOAL_MS * 1e-3 else
               "**met** (the 0.5 ms goal is not)" if total40 < TARGET_MS * 1e-3 else "**not met**")
    a_it, b_it = affine_fit(sizes, it)
    a_ev, b_ev = affine_fit(sizes, ev)
    a_lu, b_lu = affine_fit(sizes, lu)

    L_ = []
    L_.append("# Statics benchmark\n")
    L_.append(f"Generated by `benchmarks/statics.py` on {info['date']} ({info['cpu']}, "
              f"{info['usable_cpus']} usable cores). Numbers are this machine's; rerun to refresh.\n")

    L_.append("## Summary\n")
    L_.append(f"* Target *one fast-path force + tangent + sparse factorisation at {a40['elements']} "
              f"elements in under {TARGET_MS:g} ms (goal {GOAL_MS:g} ms)*: {verdict} — "
              f"measured **{total40 * 1e3:.3f} ms** (median; fastest batch "
              f"{a40['t']['iteration']['min'] * 1e3:.3f} ms) for `evaluate` + `splu(J.tocsc())` + solve "
              f"in one call (the sum of the separately timed parts is {sum40 * 1e3:.3f} ms: "
              f"evaluate {ms(a40['t']['evaluate']['median'])} ms, factorise + solve "
              f"{ms(a40['t']['lu']['median'])} ms).")
    L_.append("* Linearity: cost per element of the fast iteration "
              + ", ".join(f"{us(t_ / n_)} us ({n_} el.)" for n_, t_ in zip(sizes, it))
              + f"; from {sizes[-2]} to {sizes[-1]} elements it grows as n^{slope(sizes, it):.2f} "
              f"(evaluate n^{slope(sizes, ev):.2f}, LU n^{slope(sizes, lu):.2f}). "
              f"An affine fit t = a + b n gives a = {a_it * 1e6:.0f} us of fixed cost per iteration "
              f"and b = {b_it * 1e6:.2f} us per element (evaluate: {a_ev * 1e6:.0f} us + "
              f"{b_ev * 1e6:.2f} us/element; LU: {a_lu * 1e6:.0f} us + {b_lu * 1e6:.2f} us/element): "
              f"at {sizes[0]} elements the fixed per-call cost dominates, so the cost is linear "
              f"only beyond a few hundred elements.")
    ratios = ", ".join(f"{n}: {s / e:.1f}x" for n, s, e in zip(sizes, sk, ev))
    L_.append(f"* scikit-fem forms / fast `evaluate` (both produce the force vector and the global "
              f"sparse tangent): {ratios}.")
    L_.append(f"* Convergence (observed orders between successive meshes): tip moment "
              f"{', '.join(order(r['order']) for r in moment[1:])}; tip load "
              f"{', '.join(order(r['order']) for r in load[1:])}. "
              + convergence_note(moment, load, slender) + "\n")

    L_.append("## 1. Error against elements and wall time\n")
    L_.append(f"Cantilever, EI = {EI:g} N m^2, L = {L:g} m, EA = {EA:g} N, clamped at x = 0, "
              f"`solve_static(model, load_steps={LOAD_STEPS})` with default Newton settings "
              f"(update tolerance 1e-10 L, residual reduced by 1e-8). Wall time: the whole "
              f"`solve_static` call (model set-up excluded), median of {repeats['solve']} batches "
              f"of at least 0.1 s, all twelve solves taking turns. "
              f"Observed order: log(e_(i-1)/e_i) / log(n_i/n_(i-1)).\n")
    L_.append(convergence_section(
        f"Tip moment M = pi EI/L (exact: circle of radius R = EI/M = {L / np.pi:.4f} m)", moment,
        "max position error [m]"))
    L_.append("\nThe error is the largest distance between the computed centreline and the exact "
              "circle, sampled at 8 equal steps per element (`model.fields(q, mesh.sample(8))`). "
              "Pure bending leaves the axial force zero, so the circle is exact for the "
              "extensible model as well. A maximum over the whole belt (between the nodes) "
              "converges like cubic interpolation, h^4; the tip-load error below is a nodal value "
              "and converges faster once past the locking range.\n")
    tip_e, tip_i = load_extra["tip_extensible"], load_extra["tip_inextensible"]
    L_.append(convergence_section(
        f"Dead tip load (0, -P), P L^2/EI = {TIP_LOAD:g}", load,
        "tip error vs extensible elastica [m]", "tip error vs inextensible elastica [m]",
        "error_inextensible"))
    L_.append(f"\nReference: the exact **extensible** elastica of the model's own energy, by "
              f"shooting on its ODEs (scipy DOP853, rtol 1e-13; independent of the finite elements): "
              f"tip at ({tip_e[0]:.12f}, {tip_e[1]:.12f}) m. The exact inextensible elastica "
              f"(elliptic integrals, Bisshopp & Drucker) puts the tip at ({tip_i[0]:.12f}, "
              f"{tip_i[1]:.12f}) m, {load_extra['reference_gap']:.2e} m away: the extensible model "
              f"differs from the inextensible one by about P L^2/(EA L^2) = "
              f"{TIP_LOAD * EI / EA:.0e} relative, so errors measured against the inextensible "
              f"solution stop falling at that level (second error column).\n")
    L_.append("### Tip load at other slenderness ratios\n")
    L_.append("Same tip load and meshes, EA varied; error against the extensible elastica of each "
              "EA (so extensibility is in the reference, not in the error).\n")
    n_sl = SLENDER_ELEMENTS[:len(next(iter(slender.values())))]
    L_.append(table(["EA L^2 / EI"] + [f"{n} elements" for n in n_sl],
                    [[f"{ratio:.0e}"] + [f"{e:.2e}" for e in errs] for ratio, errs in slender.items()]))
    L_.append("")
    L_.append("Per Newton iteration the solves cost "
              + ", ".join(f"{r['time'] / max(r['iterations'], 1) * 1e3:.2f} ms ({r['elements']} el.)"
                          for r in moment)
              + " (tip moment: wall time / iterations, including the load-step logic).\n")
    L_.append("![error against elements and wall time, and assembly cost per element](statics.png)\n")

    L_.append("## 2. Cost of one assembly\n")
    L_.append(f"Closed loop `BeltMesh.uniform(2 pi, n, closed=True)` on `circle([0, 0], 1)`, every "
              f"DOF multiplied by {LOOP_STRETCH} (a uniform axial strain of 1 %), EA = {EA:g} N, "
              f"EI = {EI:g} N m^2, K0 = 0. Median time of one call; each median is over "
              f"{repeats['fast']} batches for the fast path and {repeats['skfem']} for scikit-fem "
              f"at the small sizes, fewer at the large ones (see section 3).\n")
    L_.append("* **scikit-fem**: `basis.interpolate(q)` + `forms.elastic_force.assemble(basis, r=...)` "
              "+ `forms.elastic_tangent.assemble(...)` (interpolation included; returns the global "
              "vector and CSR matrix).")
    L_.append("* **kernel**: `ElasticKernel(ElementTables(mesh), section, 0).force_and_tangent(q)`, "
              "element vectors and matrices only (tables built once per mesh, not timed).")
    L_.append("* **model evaluate (force+tangent+scatter)**: `BeltModel(...).evaluate(q)`: kernel, "
              "gather of the residual, scatter of the element matrices into the CSR Jacobian on the "
              "model's fixed pattern.")
    L_.append(f"* **LU**: `scipy.sparse.linalg.splu(J.tocsc()).solve(-R)` (as in `newton.factorize`), "
              f"J = K + c M with c = {MASS_SHIFT:g} s^-2 (the loop has rigid-body modes), from "
              f"`evaluate(q, coefficients=(1, 0, c))`.")
    L_.append("* **fast iteration**: `evaluate` (with the mass shift) + LU in one call: the target "
              "number.\n")
    rows = []
    for a in asm:
        t = a["t"]
        rows.append([a["elements"], a["dofs"], ms(t["skfem_total"]["median"]),
                     ms(t["kernel"]["median"]), ms(t["evaluate"]["median"]), ms(t["lu"]["median"]),
                     ms(t["iteration"]["median"]), ms(t["iteration"]["min"]),
                     f"{t['skfem_total']['median'] / t['kernel']['median']:.1f}",
                     f"{t['skfem_total']['median'] / t['evaluate']['median']:.1f}"])
    L_.append(table(["elements", "DOFs", "scikit-fem [ms]", "kernel [ms]",
                     "model evaluate (force+tangent+scatter) [ms]", "LU factorise+solve [ms]",
                     "fast iteration (evaluate+LU) [ms]", "fast iteration, fastest batch [ms]",
                     "scikit-fem / kernel",
                     "scikit-fem / evaluate"], rows))
    L_.append("\n### Cost per element [us]\n")
    rows = []
    for a in asm:
        t, n = a["t"], a["elements"]
        rows.append([n] + [us(t[k]["median"] / n) for k in
                           ("skfem_total", "kernel", "evaluate", "lu", "iteration")])
    L_.append(table(["elements", "scikit-fem", "kernel", "model evaluate", "LU", "fast iteration"],
                    rows))
    L_.append("\n### Where the time goes [ms]\n")
    L_.append("Pieces timed one at a time (so they need not add up exactly to the totals above). "
              "Kernel: strain `B q` (einsum), pointwise `elastica_density`, force `B^T dw` "
              "(einsum), tangent `B^T D B` (batched matmul). Model: residual gather (bincount), "
              "Jacobian scatter (bincount onto the pattern), CSR wrap. LU: CSR to CSC, `splu` "
              "(COLAMD ordering), triangular solves. scikit-fem: interpolate, force form, tangent "
              "form.\n")
    keys = [("b_strain", "strain"), ("b_density", "density"), ("b_force", "force"),
            ("b_tangent", "tangent"), ("b_gather", "gather"), ("b_scatter", "scatter"),
            ("b_csr", "CSR"), ("b_tocsc", "tocsc"), ("b_splu", "splu"), ("b_solve", "solve"),
            ("b_splu_natural", "splu, NATURAL order"),
            ("skfem_interpolate", "skfem interpolate"), ("skfem_force", "skfem force"),
            ("skfem_tangent", "skfem tangent")]
    rows = [[a["elements"]] + [ms(a["t"][k]["median"]) for k, _ in keys] for a in asm]
    L_.append(table(["elements"] + [name for _, name in keys], rows))
    L_.append("\n" + table(["elements", "Jacobian nnz", "LU fill (nnz(L+U)/nnz(J))",
                            "model set-up [ms] (once per mesh)", "max rel. difference skfem vs fast"],
                           [[a["elements"], a["nnz"], f"{a['lu_fill']:.2f}",
                             ms(a["t"]["model_setup"]["median"]), f"{a['agreement']:.1e}"]
                            for a in asm]))
    L_.append("")
    L_.append(commentary(asm))

    L_.append("## 3. How measured\n")
    L_.append(table(["item", "value"], machine_rows(info) + [
        ["load average at end (1, 5, 15 min)", loads(os.getloadavg())]]))
    L_.append("\n* Every time is the **median** over repeated batches; a batch runs the call enough "
              "times to last at least 20 ms (once for slow calls) and gives the mean per call; "
              "one warm-up call precedes the batches; Python's garbage collector is off while "
              "timing (as in `timeit`). The assembly measurements of one size take turns "
              "(one batch of each per round), so background load hits them alike.")
    L_.append(f"* Repeats: static solves {repeats['solve']}; assembly {repeats['fast']} batches "
              f"(fast path) and {repeats['skfem']} (scikit-fem) up to 1000 elements, "
              f"{repeats['fast_big']} and {repeats['skfem_big']} at 10000 elements.")
    L_.append("* The machine is shared and small (2 cores); repeated runs of this script differ by "
              "10-30 % in the sub-millisecond numbers, and by up to 2x while something else runs "
              "(a load average near or above 1 in the table above means a competing process). "
              "Compare ratios and trends, not digits.")
    L_.append(f"* Total run time of the script: {elapsed():.0f} s.\n")
    (out / "statics.md").write_text("\n".join(L_) + "\n")


def convergence_note(moment, load, slender):
    """A sentence on what the convergence tables show, from the numbers."""
    ratios = sorted(slender)
    n16 = SLENDER_ELEMENTS.index(16) if 16 in SLENDER_ELEMENTS else 0
    low, high = slender[ratios[0]][n16], slender[ratios[-1]][n16]
    steps = max(r["steps"] for r in moment + load)
    iters = [r["iterations"] / max(r["steps"], 1) for r in moment + load]
    note = (f"The tip-moment error (a maximum over the belt) settles at order "
            f"~{moment[-1]['order']:.0f}. The tip-load case at EA L^2/EI = {EA * L**2 / EI:.0e} is "
            f"pre-asymptotic on coarse meshes and reaches order ~{load[-1]['order']:.0f} (a nodal "
            f"value) only on the finest: at "
            f"{SLENDER_ELEMENTS[n16]} elements its error is {high:.1e} against {low:.1e} at "
            f"EA L^2/EI = {ratios[0]:.0e} (the signature of membrane locking of the cubic cable element). ")
    note += (f"Newton needs {min(iters):.1f}-{max(iters):.1f} iterations per load step "
             f"(at most {steps} steps were taken for the {LOAD_STEPS} requested).")
    return note


def commentary(asm):
    """A few sentences on which part dominates, from the measured numbers."""
    lines = ["### Observations\n"]
    for a in (asm[0], asm[-1]):
        t, n = a["t"], a["elements"]
        parts = {"strain": t["b_strain"]["median"], "density": t["b_density"]["median"],
                 "force": t["b_force"]["median"], "tangent": t["b_tangent"]["median"],
                 "gather + scatter + CSR": t["b_gather"]["median"] + t["b_scatter"]["median"]
                 + t["b_csr"]["median"],
                 "LU (tocsc + splu + solve)": t["b_tocsc"]["median"] + t["b_splu"]["median"]
                 + t["b_solve"]["median"]}
        total = sum(parts.values())
        share = sorted(((v / total, k) for k, v in parts.items()), reverse=True)
        lines.append(f"* At {n} elements the isolated pieces sum to {total * 1e3:.3f} ms: "
                     + ", ".join(f"{k} {s_ * 100:.0f} %" for s_, k in share) + ".")
    first, last = asm[0], asm[-1]
    t0 = first["t"]
    gap = t0["iteration"]["median"] - t0["evaluate"]["median"] - t0["lu"]["median"]
    lines.append(f"* Run back to back in one call, evaluate + LU at {first['elements']} elements take "
                 f"{gap * 1e6:.0f} us {'more' if gap >= 0 else 'less'} than the two timed separately (allocation and cache "
                 f"effects between the many small numpy temporaries and SuperLU); the one-call "
                 f"number is what a Newton iteration sees, so it is the one held against the target.")
    lines.append(f"* The pointwise `elastica_density` is many small numpy operations on "
                 f"(4, 4, nel, nq) arrays: {t0['b_density']['median'] * 1e6:.0f} us at "
                 f"{first['elements']} elements, mostly per-call overhead. `splu` has a similar fixed "
                 f"cost ({t0['b_splu']['median'] * 1e6:.0f} us for {first['dofs']} unknowns; "
                 f"{t0['b_splu_natural']['median'] * 1e6:.0f} us without the COLAMD ordering).")
    tl = last["t"]
    if len(asm) > 1:
        mid = asm[-2]
        tm = mid["t"]
        grow = lambda k: (tl[k]["median"] / tm[k]["median"]) / (last["elements"] / mid["elements"])  # noqa: E731
        why = (" (their (nel, nq, ...) temporaries no longer fit in cache)"
               if max(grow("b_density"), grow("b_tangent")) > 1.2 else "")
        lines.append(f"* From {mid['elements']} to {last['elements']} elements the kernel's cost per "
                     f"element changes by x{grow('b_density'):.1f} for the density and "
                     f"x{grow('b_tangent'):.1f} for the tangent{why}, while the LU stays at "
                     f"~{tl['lu']['median'] / last['elements'] * 1e6:.1f}"
                     f" us per element (fill nnz(L+U)/nnz(J) ~ {last['lu_fill']:.1f}: the matrix is "
                     f"banded apart from the loop's closing element).")
    lines.append("* scikit-fem's forms loop in Python over the 8 (force) and 8 x 8 (tangent) basis "
                 "functions and re-evaluate `elastica_density` in every one of those calls, so the "
                 "tangent form costs about 64 density evaluations; its cost per element settles at "
                 f"~{tl['skfem_total']['median'] / last['elements'] * 1e6:.0f} us. The scikit-fem / "
                 "fast ratio narrows at the largest size because the fast path's cost per element "
                 "rises there, not because scikit-fem gets cheaper.")
    lines.append(f"* Building the model (tables, pattern, constant matrices) costs "
                 f"{tl['model_setup']['median'] * 1e3:.0f} ms at {last['elements']} elements, about "
                 f"{tl['model_setup']['median'] / tl['iteration']['median']:.0f} Newton iterations' worth.\n")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "reports",
                        help="directory for statics.md and statics.png (default: benchmarks/reports)")
    parser.add_argument("--quick", action="store_true",
                        help="fewer sizes and repeats (a smoke test, not for numbers)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    if args.quick:
        elements, sizes = [4, 8, 16], [40, 200]
        repeats = dict(solve=1, fast=3, skfem=2, fast_big=1, skfem_big=1)
    else:
        elements, sizes = [4, 8, 16, 32, 64, 128], [40, 200, 1000, 10000]
        repeats = dict(solve=7, fast=21, skfem=9, fast_big=11, skfem_big=3)

    info = machine()
    log(f"statics benchmark -> {args.out} ({info['cpu']}, {info['usable_cpus']} cores)")
    log("1. convergence: tip moment")
    moment, _ = convergence("moment", elements)
    log("1. convergence: tip load (reference by shooting and elliptic integrals)")
    load, load_extra = convergence("load", elements)
    log(f"1. timing the solves ({repeats['solve']} rounds)")
    time_solves(moment + load, repeats["solve"])
    for r in moment + load:
        log(f"  {r['elements']:4d} elements: {r['time'] * 1e3:.1f} ms")
    log("1. tip load at other slenderness ratios EA L^2/EI")
    slender = slenderness(SLENDER_ELEMENTS[:3] if args.quick else SLENDER_ELEMENTS, SLENDER_RATIOS)
    log("2. assembly cost on a closed loop")
    asm = []
    for n in sizes:
        big = n >= 10000
        asm.append(assembly(n, repeats["fast_big"] if big else repeats["fast"],
                            repeats["skfem_big"] if big else repeats["skfem"]))
        t = asm[-1]["t"]
        log(f"  {n:5d} elements: scikit-fem {ms(t['skfem_total']['median'])} ms, kernel "
            f"{ms(t['kernel']['median'])} ms, evaluate {ms(t['evaluate']['median'])} ms, LU "
            f"{ms(t['lu']['median'])} ms, iteration {ms(t['iteration']['median'])} ms")
    per_element = {name: [a["t"][key]["median"] / a["elements"] for a in asm] for key, name in
                   (("skfem_total", "scikit-fem forms"), ("kernel", "kernel only"),
                    ("evaluate", "model evaluate"), ("lu", "LU factorise+solve"),
                    ("iteration", "fast iteration (evaluate+LU)"))}
    plot(args.out / "statics.png", moment, load, sizes, per_element)
    write_report(args.out, info, moment, load, load_extra, slender, asm, repeats)
    log(f"wrote {args.out / 'statics.md'} and {args.out / 'statics.png'}")


if __name__ == "__main__":
    main()
