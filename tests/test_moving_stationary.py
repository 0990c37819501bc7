"""Stationary states of axially moving belts (eq 31) against closed forms.

Conventions used throughout (derived here, checked by the tests):

* The mesh coordinate x is the reference (unstretched) arc length and v0 is in reference length
  per second.  A straight span pinned at x = 0 and x = L whose end support is moved by d has the
  uniform strain eps = d/L and the axial force N = EA eps.
* Per reference length the transverse stiffness of the stretched span is the tension divided by
  the stretch, T = N/(1 + eps) (t_y = y'/(1 + eps)), and the bending stiffness is
  EI/(1 + eps)^2 (the material curvature K = r' x r''/|r'|^2 = y''/(1 + eps) to first order).
* The stationary equation of a moving belt, rhoA v0^2 r'' = (N t)' + f with r' = (1 + eps) t,
  is ((N - rhoA v0^2 (1 + eps)) t)' + f = 0: a belt at rest with the effective tension
  P = N - rhoA v0^2 (1 + eps) (per reference length, plus bending).

Critical speeds: the straight state is stationary at every v0 (r'' = 0), and the stationary
tangent is singular where T - rhoA v0^2 balances the bending stiffness of the first buckling
mode, rhoA v_c^2 = N/(1 + eps) + k EI/((1 + eps)^2 L^2) with k = pi^2 (pinned-pinned) or
4 pi^2 (clamped-clamped).  To first order in eps (the task statement's form) this is
(T + k EI/L^2)/rhoA; the difference is O(eps) times the bending share and is resolved here.
"""
import json
import re

import numpy as np
import pytest
from scipy.optimize import brentq

import skfem_belt as sb
from skfem_belt.cli import main
from skfem_belt.solvers.stationary import CriticalSpeed, continue_in_speed

TIGHT = sb.NewtonSettings(tol=1e-12)
L = 1.0
RHOA = 1.0
EA = 1.0e4


def span_model(elements, EI, d, fix=("rx", "ry"), gravity=None, EA=EA, rhoA=RHOA):
    """Straight span on [0, L] along x with supports ``fix`` at both ends, end moved by d."""
    mesh = sb.BeltMesh.uniform(L, elements)
    return sb.BeltModel(mesh, sb.Section(EA=EA, EI=EI, rhoA=rhoA),
                        mesh.nodal_values(sb.line([0.0, 0.0], [L, 0.0])),
                        supports=[sb.Support(0, fix), sb.Support(elements, fix, (d, 0.0))],
                        gravity=gravity, moving=True)


def critical_speed(EI, d, k, exact=True):
    eps = d / L
    N = EA * eps
    if exact:
        return np.sqrt((N / (1 + eps) + k * EI / ((1 + eps) ** 2 * L**2)) / RHOA)
    return np.sqrt((N / (1 + eps) + k * EI / L**2) / RHOA)      # first order in eps


# ---- straight spans and critical speeds ---------------------------------------------------------

def test_pre_stretched_span_has_uniform_force_EA_d_over_L():
    d = 1e-3
    model = span_model(20, 1e-7, d)
    q = model.expand(sb.solve_static(model, 1, settings=TIGHT).final)
    f = model.fields(q, model.mesh.sample(4))
    # a straight span in uniform tension is exact in the cubic element: round-off only
    assert np.allclose(f["axial_force"], EA * d / L, rtol=1e-10)
    assert np.allclose(f["rx"], f["x"] * (1 + d / L), atol=1e-13)
    assert np.abs(f["ry"]).max() < 1e-14


@pytest.mark.parametrize("fix, k", [(("rx", "ry"), np.pi**2),            # pinned-pinned
                                    (("rx", "ry", "dry"), 4 * np.pi**2)],   # clamped-clamped
                         ids=["pinned", "clamped"])
def test_critical_speed_of_a_pre_stretched_beam(fix, k):
    """Continuation in v0 stops at the critical speed with CriticalSpeed(.speed).

    EI = 0.1 N m^2 against T L^2 = 10 N m^2 gives the bending term 10-40 % of rhoA v_c^2.  The
    discrete critical speed converges like h^4 (measured: 2e-7 relative error at 20 elements
    pinned, 2e-6 clamped); the O(eps) stretch corrections are 0.9e-4 (pinned) and 2.8e-4
    (clamped), so the 1e-5 tolerance resolves them and the first-order form agrees to 1e-3.
    (The clamp fixes the direction only, dry = 0: fixing drx too would also pin the stretch.)
    """
    d, EI = 1e-3, 0.1
    model = span_model(20, EI, d, fix)
    q = sb.solve_static(model, 1, settings=TIGHT).final
    vc = critical_speed(EI, d, k)
    with pytest.raises(CriticalSpeed) as info:
        continue_in_speed(model, q, 0.0, 1.2 * vc, 12, settings=TIGHT)
    found = info.value.speed
    assert found == pytest.approx(vc, rel=1e-5)
    assert found == pytest.approx(critical_speed(EI, d, k, exact=False), rel=1e-3)
    assert abs(critical_speed(EI, d, k, exact=False) / vc - 1) > 5e-5   # the 1e-5 test sees eps
    # the path up to there: straight (no transverse displacement), stable, below v_c
    path = info.value.last
    assert max(path.speeds) < found
    assert min(path.eigenvalues) > 0.0
    for state in path.states:
        assert np.abs(model.expand(state)[model.mesh.nodal_dofs[1]]).max() < 1e-12


def test_stationary_scene_beyond_critical_exits_1_naming_the_speed(tmp_path, capsys):
    """The scene run with a target v0 beyond critical stops with exit code 1 and says where."""
    d, EI = 1e-3, 0.1
    vc = critical_speed(EI, d, np.pi**2)                   # 3.312853... m/s
    scene = f"""
[belt]
EA = {EA}
EI = {EI}
rhoA = {RHOA}
[path]
kind = "line"
start = [0.0, 0.0]
end = [{L}, 0.0]
[mesh]
elements = 20
[[support]]
at = "start"
fix = ["rx", "ry"]
[[support]]
at = "end"
fix = ["rx", "ry"]
displacement = [{d}, 0.0]
[transport]
v0 = {1.2 * vc}
[analysis]
kind = "stationary"
speed_steps = 12
tolerance = 1e-12
"""
    path = tmp_path / "beyond.toml"
    path.write_text(scene)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    match = re.search(r"critical transport speed reached at v0 = ([0-9.eE+-]+) m/s", err)
    assert match, err
    # the message prints 6 significant digits: 3.31285 (rounding <= 2e-6)
    assert float(match.group(1)) == pytest.approx(vc, rel=5e-6)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False
    assert summary["critical_speed"] == pytest.approx(vc, rel=1e-5)
    assert summary["v0"] < summary["critical_speed"]          # the last stable state written
    assert (out / "profile.csv").exists()


# ---- catenary of a moving string under gravity ---------------------------------------------------

def moving_catenary(x, v0, span, g, EA=EA, rhoA=RHOA, length=L):
    """Exact stationary shape of a moving extensible string between (0, 0) and (span, 0).

    With P = N - rhoA v0^2 (1 + eps) and N = EA eps, 1 + eps = a (1 + P/EA), a = EA/(EA - rhoA
    v0^2).  In the coordinate p = a x the stationary equation is the static elastic catenary
    (Irvine) of a cable of unstretched length L0 = a L, stiffness EA and weight w = rhoA g / a
    per unit p:  P t_x = H, P t_y = w (p - L0/2) (symmetric span), dr/dp = (1 + P/EA) t, so
        x(p) = (H/w) [asinh(V/H) - asinh(V0/H)] + H p / EA,
        y(p) = (sqrt(H^2 + V^2) - sqrt(H^2 + V0^2)) / w + (w/EA) ((p - L0/2)^2/2 - L0^2/8),
    V = w (p - L0/2), V0 = -w L0/2, and H from x(L0) = span.
    """
    a = EA / (EA - rhoA * v0**2)
    L0, w = a * length, rhoA * g / a
    H = brentq(lambda H: 2 * H / w * np.arcsinh(w * L0 / (2 * H)) + H * L0 / EA - span,
               1e-6 * w * L0, 1e3 * EA, xtol=1e-15, rtol=1e-15)
    p = a * np.asarray(x, dtype=float)
    V, V0 = w * (p - L0 / 2), -w * L0 / 2
    X = H / w * (np.arcsinh(V / H) - np.arcsinh(V0 / H)) + H * p / EA
    Y = (np.hypot(H, V) - np.hypot(H, V0)) / w + w / EA * ((p - L0 / 2) ** 2 / 2 - L0**2 / 8)
    P = np.hypot(H, V)
    N = EA * (a * (1 + P / EA) - 1)
    return {"rx": X, "ry": Y, "H": H, "P": P, "N": N}


@pytest.fixture(scope="module")
def sagging_string():
    """Span 1.001 m (d = 1 mm), EI = 1e-7, g = 9.81: sag ~ 3-6 % of the span (a real catenary,
    not a parabola: the arc length exceeds the span by 3e-3, three times the support shift)."""
    d, g = 1e-3, 9.81
    model = span_model(40, 1e-7, d, gravity=(0.0, -g))
    static = sb.solve_static(model, 10, settings=TIGHT).final
    return model, static, d, g


@pytest.mark.parametrize("v0", [0.0, 10.0])
def test_moving_string_sags_as_catenary_of_effective_tension(sagging_string, v0):
    """v0 = 10 m/s halves the effective tension (H = 37.82 -> 18.90 N; the sag doubles).

    Tolerances: the smooth catenary is resolved by 40 cubic elements to ~1e-9 m in position
    (measured 1.6e-9) and 3e-6 relative in axial force (measured 2.8e-6, force converges like
    h^3).  Bending adds a boundary layer of width sqrt(EI/P) ~ 1e-4 m whose effect on the sag
    is ~ 8 EI/(P L^2) ~ 1e-7 relative at most.  Writing the effective tension without the
    (1 + eps) factor, N - rhoA v0^2, would move the sag by 5e-3 (checked below), far outside.
    """
    model, static, d, g = sagging_string
    mesh = model.mesh
    if v0 == 0.0:
        q = static
    else:
        q = continue_in_speed(model, static, 0.0, v0, 10, settings=TIGHT).final
    q_full = model.expand(q)
    exact = moving_catenary(mesh.x, v0, L + d, g)
    rx, ry = q_full[mesh.nodal_dofs[0]], q_full[mesh.nodal_dofs[1]]
    assert np.abs(rx - exact["rx"]).max() < 1e-8
    assert np.abs(ry - exact["ry"]).max() < 1e-8
    mid = mesh.n_nodes // 2
    assert ry[mid] == pytest.approx(exact["ry"][mid], rel=1e-6)

    x = mesh.sample(4)
    f = model.fields(q_full, x, v0=v0)
    ex = moving_catenary(x, v0, L + d, g)
    assert np.abs(f["axial_force"] / ex["N"] - 1).max() < 1e-5
    # effective tension from the computed axial force: its horizontal component is H
    eps = f["strain"]
    P = f["axial_force"] - RHOA * v0**2 * (1 + eps)
    tx = f["drx"] / np.hypot(f["drx"], f["dry"])
    # P = N - rhoA v0^2 (1 + eps) is a difference: N = 120 N, P = 19.5 N at v0 = 10, so the
    # 3e-6 error of N becomes 2e-5 in P (measured 1.7e-5)
    assert np.abs(P * tx / ex["H"] - 1).max() < 5e-6 * np.max(f["axial_force"] / P)
    # material speed of the stationary state: |v0 r'| = v0 (1 + eps)
    assert np.allclose(f["speed"], v0 * (1 + ex["N"] / EA), rtol=1e-6, atol=0.0)

    if v0 > 0.0:
        rest = moving_catenary(mesh.x, 0.0, L + d, g)
        assert exact["H"] / rest["H"] == pytest.approx(0.5, abs=2e-3)
        # the same string with P = N - rhoA v0^2 (no stretch factor): a different catenary,
        # 1 + eps = b (1 + P/(b EA)), b = 1 + rhoA v0^2/EA
        b = 1 + RHOA * v0**2 / EA
        wrong = moving_catenary(mesh.x * b, 0.0, L + d, g / b, EA=b * EA)
        assert abs(wrong["ry"][mid] / exact["ry"][mid] - 1) > 1e-3


# ---- spinning ring -------------------------------------------------------------------------------

@pytest.mark.parametrize("v0", [10.0, 30.0])
def test_spinning_ring_stretches_uniformly(v0):
    """Closed loop of radius R moving at v0: the hoop force balances the transport term,
    N = rhoA v0^2 (1 + eps) with N = EA eps, so eps = rhoA v0^2/(EA - rhoA v0^2) exactly (K0 =
    1/R: the material curvature (1 + eps)/(R (1 + eps)) stays 1/R, no bending moment).

    v0 = 30 m/s gives eps = 0.22: a large stretch, so the (1 + eps) is tested, not only its
    linearisation.  Supports: rx at the bottom and top nodes and ry at the right-hand node
    hold the rigid-body motions and leave the expansion free.  The discrete circle (cubic
    Hermite through exact nodes) has a radius ripple of 4e-7 R and an axial-force ripple of
    2.3e-2 N (strain 2.3e-6, mean 7.5e-4 N) at 40 elements, already at v0 = 0; the tolerances
    are set from that (both converge like h^4).
    """
    R, rhoA, EA_ring, EI, n = 0.5, 2.0, 1.0e4, 0.5, 40
    mesh = sb.BeltMesh.uniform(2 * np.pi * R, n, closed=True)
    model = sb.BeltModel(mesh, sb.Section(EA=EA_ring, EI=EI, rhoA=rhoA),
                         mesh.nodal_values(sb.circle([0.0, 0.0], R)), K0=1.0 / R,
                         supports=[sb.Support(0, ("rx",)), sb.Support(n // 2, ("rx",)),
                                   sb.Support(n // 4, ("ry",))], moving=True)
    static = sb.solve_static(model, 1, settings=TIGHT).final
    path = continue_in_speed(model, static, 0.0, v0, 5, settings=TIGHT)
    x = mesh.sample(8)
    f0 = model.fields(model.expand(static), x)
    f = model.fields(model.expand(path.final), x, v0=v0)

    eps = rhoA * v0**2 / (EA_ring - rhoA * v0**2)
    N = rhoA * v0**2 * (1 + eps)
    ripple = np.abs(f0["axial_force_strain"]).max()
    assert ripple < 0.03
    assert np.abs(f["axial_force_strain"] - N).max() < 1.2 * ripple
    # the mean of the ripple is not zero (7.5e-4 N at v0 = 0): allow twice that
    assert abs(np.mean(f["axial_force_strain"]) - N) < (2 * abs(np.mean(f0["axial_force_strain"]))
                                                        + 1e-6 * N)
    # the force of element equilibrium has no ripple: round-off at rest (measured 7e-12 N),
    # 1.0e-5 N at speed (the density of the transport term rhoA v0^2 r'' jumps at the nodes,
    # and is taken continuous at the supports' nodes)
    assert np.abs(f0["axial_force"]).max() < 1e-9 * EA_ring
    assert np.abs(f["axial_force"] - N).max() < 2e-5 * N
    radius = np.hypot(f["rx"], f["ry"])
    assert np.abs(radius / (R * (1 + eps)) - 1).max() < 2e-6
    assert np.abs(f["bending_moment_strain"]).max() < (
        1.01 * np.abs(f0["bending_moment_strain"]).max() + 1e-9)
    assert np.allclose(f["speed"], v0 * (1 + eps), rtol=1e-5)
    assert min(path.eigenvalues) > 0.0                     # subcritical all the way
