"""Statics of skfem-belt against closed-form solutions, through the Python API.

EI = 1 N m^2, L = 1 m, EA = 1e7 N (EA L^2 / EI = 1e7: effectively inextensible):

1. cantilever under a tip moment M = phi EI / L: a circle of radius EI / M (phi = pi/2, pi, 2 pi;
   at 2 pi the belt closes into a ring), max position error over the belt;
2. cantilever under a dead transverse tip load P, k = P L^2 / EI = 1, 2, 5, 10: tip
   displacements against the inextensible elastica (elliptic integrals);
3. Euler loads of the pinned-pinned (pi^2 EI / L^2) and clamped-free (pi^2 EI / (4 L^2))
   column, from the lowest eigenvalue of the tangent along the load path (a scene dict);
4. the post-buckled clamped-free column at P = 1.5 P_cr: tip deflection against the elastica.

Prints a table of errors and exits with status 1 if one exceeds its tolerance.  Takes a few
seconds.  Run:  python examples/verify_statics.py
"""
import math
import sys
import tempfile

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

from skfem_belt import (BeltMesh, BeltModel, NodalLoad, Scene, Section, Support, line, run,
                        solve_static)

EI, L, EA = 1.0, 1.0, 1.0e7
SECTION = Section(EA=EA, EI=EI, rhoA=1.0)
CLAMP = ("rx", "ry", "drx", "dry")


def cantilever(n, loads):
    """Belt along x clamped at x = 0 with ``loads``; returns (mesh, model)."""
    mesh = BeltMesh.uniform(L, n)
    model = BeltModel(mesh, SECTION, mesh.nodal_values(line([0.0, 0.0], [L, 0.0])),
                      supports=[Support(0, CLAMP)], loads=loads)
    return mesh, model


def tip_load_exact(k):
    """(u/L, v/L) of the inextensible elastica: sqrt(k) = K(p) - F(phi0, p), see the tests."""
    def length(p):
        return ellipk(p * p) - ellipkinc(np.arcsin(1.0 / (np.sqrt(2.0) * p)), p * p)

    p = brentq(lambda p: length(p) - np.sqrt(k), (1.0 + 1e-15) / np.sqrt(2.0), 1.0 - 1e-16,
               xtol=1e-16, rtol=1e-15)
    m, phi0 = p * p, np.arcsin(1.0 / (np.sqrt(2.0) * p))
    sin_alpha = 2.0 * m - 1.0
    v = 1.0 - 2.0 * (ellipe(m) - ellipeinc(phi0, m)) / np.sqrt(k)
    return 1.0 - np.sqrt(2.0 * sin_alpha / k), v


def tip_moment(phi, n=32):
    M = phi * EI / L
    mesh, model = cantilever(n, [NodalLoad(n, moment=M)])
    q = model.expand(solve_static(model, load_steps=math.ceil(4 * phi)).final)
    f = model.fields(q, mesh.sample(8))
    R = EI / M
    error = np.hypot(f["rx"] - R * np.sin(f["x"] / R), f["ry"] - R * (1.0 - np.cos(f["x"] / R)))
    moment = np.max(np.abs(f["bending_moment"] - M)) / M
    return float(error.max()), moment


def tip_load(k, n=32):
    mesh, model = cantilever(n, [NodalLoad(n, force=(0.0, -k * EI / L**2))])
    q = model.expand(solve_static(model, load_steps=10).final)
    return (L - q[mesh.dof("rx", n)]) / L, -q[mesh.dof("ry", n)] / L


def column_scene(kind, n, P, fix=CLAMP):
    """An Euler column ("pinned" or "clamped_free", the clamp fixing ``fix``) of n elements
    under an end load P [N], loaded in 12 steps with ``[analysis] stability = true``."""
    supports = ([{"at": "start", "fix": ["rx", "ry"]}, {"at": "end", "fix": ["ry"]}]
                if kind == "pinned" else [{"at": "start", "fix": list(fix)}])
    return Scene.from_dict({
        "belt": {"EA": EA, "EI": EI, "rhoA": 1.0},
        "path": {"kind": "line", "start": [0.0, 0.0], "end": [L, 0.0]},
        "mesh": {"elements": n},
        "support": supports,
        "load": [{"at": "end", "force": [-P, 0.0]}],
        "analysis": {"kind": "static", "load_steps": 12, "stability": True},
    })


def critical_load(kind, n=16):
    """P_cr [N] from the stability analysis of a column loaded to P = 1.2 P_E."""
    P = 1.2 * euler_load(kind)
    with tempfile.TemporaryDirectory() as out:
        result = run(column_scene(kind, n, P), out=out)
    return result.summary["stability"]["critical_load_factor"] * P


def euler_load(kind):
    return math.pi**2 * EI / L**2 * (1.0 if kind == "pinned" else 0.25)


def post_buckled_tip(ratio, n=32):
    """Tip deflection / L of the clamped-free column at P = ratio P_cr, buckled towards +y.

    A transverse force of 1% P_cr steers the load steps onto the buckled branch (with a tiny
    one Newton stays on the straight, unstable branch); Newton then removes it at full load.
    """
    P = ratio * euler_load("free")
    mesh, imperfect = cantilever(n, [NodalLoad(n, force=(-P, 0.01 * euler_load("free")))])
    guess = solve_static(imperfect, load_steps=40).final
    _, perfect = cantilever(n, [NodalLoad(n, force=(-P, 0.0))])
    q = perfect.expand(solve_static(perfect, load_steps=1, q0=guess).final)
    return q[mesh.dof("ry", n)] / L


def post_buckled_exact(ratio):
    """Tip deflection / L of the clamped-free elastica: 2 k / K(k), P / P_cr = (2 K / pi)^2."""
    m = brentq(lambda m: 2.0 * ellipk(m) / np.pi - np.sqrt(ratio), 0.0, 1.0 - 1e-15, xtol=1e-16)
    return 2.0 * np.sqrt(m) / ellipk(m)


def main():
    rows = []                       # case, quantity, computed, exact, tolerance

    for name, phi in (("pi/2", math.pi / 2), ("pi", math.pi), ("2 pi", 2 * math.pi)):
        position, moment = tip_moment(phi)
        rows.append((f"tip moment phi={name}", "max |r - r_exact|", position, 0.0, 1e-5))
        rows.append((f"tip moment phi={name}", "max |M/M_exact - 1|", moment, 0.0, 5e-3))
    for k in (1, 2, 5, 10):
        u, v = tip_load(k)
        u_exact, v_exact = tip_load_exact(k)
        rows.append((f"tip load k={k}", "u/L", u, u_exact, 1e-4))
        rows.append((f"tip load k={k}", "v/L", v, v_exact, 1e-4))
    for kind, label in (("pinned", "pinned-pinned"), ("free", "clamped-free")):
        rows.append((f"Euler load {label}", "P_cr/P_exact", critical_load(kind) / euler_load(kind),
                     1.0, 1e-5))
    rows.append(("post-buckled P=1.5 P_cr", "tip deflection/L", post_buckled_tip(1.5),
                 post_buckled_exact(1.5), 1e-4))

    print(f"{'case':<28}{'quantity':<22}{'computed':>16}{'exact':>16}{'error':>11}"
          f"{'tolerance':>11}  status")
    failed = 0
    for case, quantity, computed, exact, tol in rows:
        error = abs(computed - exact)
        ok = error <= tol
        failed += not ok
        print(f"{case:<28}{quantity:<22}{computed:>16.10g}{exact:>16.10g}{error:>11.2e}"
              f"{tol:>11.1e}  {'ok' if ok else 'FAIL'}")
    print(f"{len(rows) - failed} of {len(rows)} within tolerance")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
