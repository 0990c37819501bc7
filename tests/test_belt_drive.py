"""The belt drive of Pechstein & Gerstmayr (section 6): verification at the level of the drive.

Data (examples/paper_belt_drive_*.toml): pulleys R = 0.09995 m at centre distance d = 0.1 pi m,
belt H = 0.01 m, W = 0.08 m, E = 1e7 Pa, rho = 1036 kg/m^3, so EA = 8000 N, EI = 0.0667 N m^2,
rhoA = 0.8288 kg/m and the centreline radius r_b = R + H/2 = 0.10495 m; reference (unstretched)
length L0 = 2 pi r_b + 2 d = 1.28774 m; the driver is shifted by u_x = -2.5 mm (0-0.05 s) and
spun up to 12 rad/s (0.05-0.6 s); the driven pulley is free, I_p = 0.25 kg m^2; contact
c_c = 1e8 N/m^3, c_cT = 1e7 kg/(m^2 s), mu = 1.2; gravity 9.81 m/s^2 (w = rhoA g = 8.131 N/m).

1. pre-tension of the static belt against EA x stretch, corrected for penetration and sag;
2. the driven pulley's equation and the angular-momentum balance of belt + pulleys at every
   step of short dynamic runs;
3. the energy bookkeeping of the standard element;
4. standard vs transport element (slow), 5. convergence (slow);
6. the stationary drive: torque balance, tensions, creep theory and the long dynamic run.

Runs are kept short (0.08-0.1 s, coarse meshes) except those marked slow.  Most runs use
friction along the pulley tangent ([contact] friction = "tangential"); the vector law (the
scenes' default, eq 49 as written) is checked by the angular-momentum balance and by the
stationary drive against a long dynamic run.
"""
import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

import skfem_belt as sb
from skfem_belt.solvers.dynamics import StepControl, integrate
from skfem_belt.solvers.schemes import Scheme
from skfem_belt.terms import Gravity

try:
    import tomllib
except ModuleNotFoundError:                                    # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"

E, DENSITY, WIDTH, THICKNESS = 1.0e7, 1036.0, 0.08, 0.01
RADIUS, DISTANCE, SHIFT = 0.09995, 0.1 * np.pi, 0.0025
EA, EI = E * WIDTH * THICKNESS, E * WIDTH * THICKNESS**3 / 12.0
RHOA = DENSITY * WIDTH * THICKNESS
R_B = RADIUS + THICKNESS / 2
L0 = 2 * np.pi * R_B + 2 * DISTANCE
G = 9.81
C_C, MU = 1.0e8, 1.2
INERTIA = 0.25


def paper(kind, **changes):
    """The paper's scene of examples/paper_belt_drive_<kind>.toml as a dict (absolute mesh
    path); ``changes``: mesh, stress_free, load_torque, gravity (False: none), EI, friction
    (the contact's friction law), analysis
    (a dict merged into the dynamic analysis, or replacing it if it names another kind)."""
    data = tomllib.loads((ROOT / "examples" / f"paper_belt_drive_{kind}.toml").read_text())
    data["mesh"] = changes.get("mesh", {"file": str(ROOT / "meshes" / (
        "paper_ale_40.vtu" if kind == "ale" else "paper_standard_60.vtu"))})
    # the tests use the paper's statement (the wrapped configuration is stress-free) unless
    # they say otherwise; the example scenes release that curvature
    data["path"]["stress_free"] = changes.get("stress_free", "path")
    if "load_torque" in changes:
        data["pulley"][1]["load_torque"] = changes["load_torque"]
    if "gravity" in changes and not changes["gravity"]:
        del data["gravity"]
    if "friction" in changes:
        data["contact"]["friction"] = changes["friction"]
    for key in ("EI",):
        if key in changes:
            data["belt"][key] = changes[key]
    analysis = changes.get("analysis", {})
    if "kind" in analysis:                       # another analysis: its keys only
        data["analysis"] = dict(analysis)
    else:                                        # dynamic, on settings fixed here
        merged = dict(DYNAMIC, t_end=data["analysis"]["t_end"])
        merged.update(analysis)
        data["analysis"] = merged
    return data


# the dynamic runs here: the paper's scheme settings (generalised-alpha with rho_inf = 0),
# the solver's default active-set passes, no .vtu frames
DYNAMIC = {"kind": "dynamic", "dt": 5e-4, "scheme": "generalized_alpha", "rho_inf": 0.0,
           "active_set_passes": 3, "output_every": 10**6}


def read_history(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def cumulative_trapezoid(y, t):
    return np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))))


def window_mean(t, y, a, b, samples=4001):
    """Time average of y over [a, b] (history interpolated: steps need not land on a, b)."""
    s = np.linspace(a, b, samples)
    return np.trapezoid(np.interp(s, t, y), s) / (b - a)


def belt_mean(model, values_at):
    """Mean over the reference arc length of a field given as a function of x (6 Gauss points
    per element: exact for the smooth element-wise fields used here to ~1e-9)."""
    xi, wi = np.polynomial.legendre.leggauss(6)
    mesh = model.mesh
    x = (mesh.element_start[:, None] + 0.5 * mesh.element_length[:, None] * (xi + 1)).ravel()
    w = (0.5 * mesh.element_length[:, None] * wi).ravel()
    return float(np.sum(w * values_at(x)) / np.sum(w))


def simulate(data, t_end, dt, scheme):
    """Integrate a scene from rest as run_dynamic does (same steps, stops and Newton settings)
    and record every step: the history columns of run_dynamic (model.energies,
    angular_momentum, term_history) plus what the angular-momentum balance needs and
    history.csv lacks: the moment of gravity about the origin and the pulley centres."""
    model = sb.build_model(sb.Scene.from_dict(data))
    drive = model.term_of(sb.pulleys.Pulleys)
    mesh = model.mesh
    rows = []

    def record(t, q, v, iterations):
        q_full, v_full = model.expand(q), model.expand_rate(v)
        row = {"t": t, "newton_iterations": iterations}
        row.update({f"{k}_energy": e for k, e in model.energies(q_full, v_full, t).items()})
        row["belt_angular_momentum"] = model.angular_momentum(q_full, v_full, t)
        row.update(model.term_history(q_full, v_full, t))
        # moment of the weight about the origin: the generalised gravity force times the
        # rigid rotation r -> perp(r), r' -> perp(r') (exact for the Hermite interpolation)
        rotation = np.zeros(model.n_full)
        r, a = q_full[mesh.nodal_dofs[:2]], q_full[mesh.nodal_dofs[2:]]
        rotation[mesh.nodal_dofs[0]], rotation[mesh.nodal_dofs[1]] = -r[1], r[0]
        rotation[mesh.nodal_dofs[2]], rotation[mesh.nodal_dofs[3]] = -a[1], a[0]
        row["gravity_moment"] = float(model.term_of(Gravity).vector @ rotation)
        for p in drive.pulleys:
            row[f"{p.name}.center_x"], row[f"{p.name}.center_y"] = p.center_at(t)[0]
        rows.append(row)

    q0, v0 = model.initial(), np.zeros(model.n)
    record(0.0, q0, v0, 0)
    analysis = data["analysis"]
    integrate(model, q0, v0, 0.0, t_end, scheme, StepControl(dt, dt_max=dt),
              sb.NewtonSettings(tol=analysis.get("tolerance", 1e-10)),
              observer=lambda s: record(s.t, s.q, s.v, s.iterations), stops=model.breakpoints())
    return model, {k: np.array([r[k] for r in rows]) for k in rows[0]}


def load_torque(history, torque):
    """The driven pulley's load, torque omega / sqrt(omega^2 + reg^2) (pulleys.Pulley)."""
    omega = history["driven.omega"]
    return torque * omega / np.sqrt(omega**2 + 1e-3**2)


# ---- 1. pre-tension ---------------------------------------------------------------------------

def penetration(N):
    """Mean penetration of the wrap: the pressure c_c (-g) on the belt's width balances the
    normal load N / r_b of the tensioned centreline; per reference length the contact force
    is c_c W (-g) (A_c = W L/2 at two points), per deformed length divide by 1 + eps."""
    return N * (1 + N / EA) / (C_C * WIDTH * R_B)


def sag_extra_length(N, EI, w, l, ends):
    """Extra length int theta^2/2 of a span of length l under the uniform load w with tension
    N and bending stiffness EI: theta(s) = -(w/N) s + A sinh(k s), k = sqrt(N/EI), s from the
    middle; ends "pinned" (no moment: theta'(l/2) = 0), "clamped" (theta(l/2) = 0) or
    "foundation": clamped 1/beta inside the wrap, beta = (c_c W / 4 EI)^(1/4) the decay rate
    of a beam on the elastic foundation the penalty contact makes (1/beta = 13.5 mm)."""
    k = np.sqrt(N / EI)
    if ends == "foundation":
        l = l + 2.0 * (4.0 * EI / (C_C * WIDTH)) ** 0.25
    h = l / 2
    A = (w / N) / (k * np.cosh(k * h)) if ends == "pinned" else (w / N) * h / np.sinh(k * h)
    return quad(lambda s: 0.5 * (-(w / N) * s + A * np.sinh(k * s)) ** 2, -h, h)[0]


def predicted_tension(gravity=True, EI=EI, ends="foundation"):
    """Mean axial force N = EA (length - L0) / L0 of the belt around the shifted pulleys:
    length = L0 + 2 |u_x| (the spans grow, the wraps stay half circles)
             - 2 pi delta(N)   (the centreline runs delta deeper on two wraps of pi)
             + 2 S(N)          (the two horizontal spans sag under their weight),
    solved for N (it appears on both sides)."""
    w, l = RHOA * G, DISTANCE + SHIFT

    def residual(N):
        sag = 2 * sag_extra_length(N, EI, w, l, ends) if gravity else 0.0
        return N - EA / L0 * (2 * SHIFT - 2 * np.pi * penetration(N) + sag)
    return brentq(residual, 1.0, 100.0)


def static_tension(**changes):
    """Static paper drive (statics: the driver's shift scaled by the load factor, no speed):
    the model, the state, and the mean axial force along the belt."""
    data = paper("ale", analysis={"kind": "static"}, **changes)
    model = sb.build_model(sb.Scene.from_dict(data))
    q = model.expand(sb.solve_static(model, 10).final)
    mean = belt_mean(model, lambda x: model.fields(q, x)["axial_force"])
    return model, q, mean


def test_pretension_without_gravity_is_stretch_less_penetration():
    """Without gravity the only corrections to EA x stretch are penetration and bending.

    EA x stretch = 8000 * 2 * 2.5 mm / 1.28774 m = 31.062 N.  The pressure c_c delta =
    N / (W r_b) = 3.5 kPa makes delta = 35.5 um, which shortens the two wraps by
    2 pi delta = 0.22 mm: N = 31.062 / (1 + 2 pi EA / (c_c W r_b L0)) = 29.677 N (-4.5 %).
    Measured 29.690 N (this mesh), 29.6875 N converged (328 elements).  The rest is bending:
    the stress-free curvature 1/r_b of the wraps does not move with the stretched material,
    and the residual grows with EI (measured +0.006 N from EI/2 to 2 EI); tolerance 0.03 N
    (1e-3).  The pressure in the middle halves of the wraps is N (1 + eps) / (W rho) to 2 %
    (the pressure varies along the wrap with the tension; measured 1.4 %).
    """
    model, q, mean = static_tension(gravity=False)
    assert EA * 2 * SHIFT / L0 == pytest.approx(31.062, abs=1e-3)
    prediction = predicted_tension(gravity=False)
    assert prediction == pytest.approx(29.677, abs=1e-3)
    assert mean == pytest.approx(prediction, abs=0.03)
    assert EA * 2 * SHIFT / L0 - mean > 1.0                 # the penetration matters
    for factor in (0.5, 2.0):
        assert static_tension(gravity=False, EI=factor * EI)[2] == pytest.approx(mean, abs=0.01)
    x = model.mesh.sample(8)
    f = model.fields(q, x)
    pressure = model.term_fields(q, x)["contact_pressure"]
    centers = np.array([[-SHIFT, 0.0], [DISTANCE, 0.0]])
    for k, side in ((0, -1.0), (1, 1.0)):
        dx, dy = f["rx"] - centers[k, 0], f["ry"] - centers[k, 1]
        middle = (side * dx > 0) & (np.abs(dy) < 0.5 * R_B)
        rho = np.hypot(dx, dy)[middle]
        expected = f["axial_force"][middle] * (1 + f["strain"][middle]) / (WIDTH * rho)
        assert middle.sum() > 20
        assert np.allclose(pressure[middle], expected, rtol=0.02)


def test_pretension_with_gravity_adds_the_sag_of_the_spans():
    """The paper's static pre-tension: mean axial force vs EA x stretch, corrected.

    Measured (40-element paper mesh): mean N = 30.039 N, range 29.02-30.91 N (30.031 N on 328
    elements).  EA x stretch alone says 31.062 N (3.4 % off).  Corrections:
    - penetration (see the test above): -1.385 N;
    - gravity: the spans (l = d + 2.5 mm = 0.3166 m, w = 8.131 N/m) sag, which lengthens the
      path by S = int theta^2/2 per span.  A string would sag by w^2 l^3 / (24 N^2) = 99 um
      per span (+1.23 N), but the bending length sqrt(EI/N) = 47 mm is 15 % of the span: a
      beam clamped at the tangent points gives 18 um (+0.22 N), pinned ones 66 um (+0.82 N);
      the penalty contact is an elastic foundation on which the clamp sits ~1/beta = 13.5 mm
      inside the wrap, giving 25 um (+0.31 N): predicted 29.989 N;
    - bending (K0 fixed to the material, see above): +0.01 N.
    Tolerance 0.1 N: a third of the sag correction (its model ignores the lift-off of the
    lower span and the pulley's curvature), the bending and discretisation terms (0.01 N
    each) included.  The measured value must also lie between the clamped and pinned
    bounds.  (The range of N comes from gravity - frictionless statics leave N - rhoA g y
    nearly constant, w 2 r_b = 1.7 N - and the bending spikes where the wraps meet the spans.)
    """
    model, q, mean = static_tension()
    prediction = predicted_tension()
    assert prediction == pytest.approx(29.989, abs=2e-3)
    assert mean == pytest.approx(prediction, abs=0.1)
    assert predicted_tension(ends="clamped") < mean < predicted_tension(ends="pinned")
    assert abs(mean - prediction) < 0.1 * abs(EA * 2 * SHIFT / L0 - mean)


# ---- 2. torque balance of the driven pulley, angular momentum --------------------------------

@pytest.fixture(scope="module")
def ale_run(tmp_path_factory):
    """The paper's transport-element drive through history.csv: 0.1 s (shift and the first
    0.05 s of the spin-up), dt = 5e-4, generalised-alpha rho_inf = 0, with a load torque of
    0.5 N m on the driven pulley so that the load enters the balance.  Friction along the
    pulley tangent (the tangential law keeps these runs short)."""
    data = paper("ale", load_torque=0.5, friction="tangential", analysis={"t_end": 0.1})
    result = sb.run(sb.Scene.from_dict(data), out=tmp_path_factory.mktemp("ale_run"))
    return result, read_history(result.extra["history"])


def test_driven_pulley_equation_at_every_step(ale_run):
    """I omega_t = torque (belt on pulley) - load at every recorded step.

    The scheme (summary: alpha_m = -1, alpha_f = 0, beta = 1, gamma = 3/2) enforces the
    equation at t_{n+1} with the acceleration abar = (1 - alpha_m) a_{n+1} + alpha_m a_n, and
    omega_{n+1} - omega_n = h ((1 - gamma) a_n + gamma a_{n+1}); a_0 and the a after the
    kink at t = 0.05 s come from the equation itself.  Rebuilding a from the recorded torque
    and load, omega's differences must match exactly: to the Newton tolerance and the
    hysteresis of the stick/slip switch (a point within 1e-3 of the Coulomb bound keeps its
    branch, so the recorded torque - the law's - may differ from the solved one by
    1e-3 mu sum|F_N| R, with sum|F_N| ~ (pi/2)|force on the pulley| over a half wrap).
    Measured: 1.2e-4 N m at worst, median 2e-8 N m (the Newton tolerance, 1e-10 of the belt
    length in the positions, leaves ~1e-6 N m in the torques: asserted for the median); a
    branch kept in the band shows in the following steps too, halved per step in a.  The
    accumulated impulse I (omega - omega_0) equals the trapezoid integral of torque - load
    up to boundary terms of the step (the scheme's a is a moving
    average of abar; the difference telescopes to h/2 (a_N - a_{N-1} - a_1 + a_0) per
    stretch between kinks): <= 4 h max|torque - load| (measured 3e-5 N m s).
    """
    result, h = ale_run
    summary = result.summary
    am, gamma = summary["alpha_m"], summary["gamma"]
    assert (am, summary["alpha_f"], gamma) == (-1.0, 0.0, 1.5)
    t, omega, torque = h["t"], h["driven.omega"], h["driven.torque"]
    assert np.all(h["dt"][1:] == pytest.approx(5e-4))
    net = torque - load_torque(h, 0.5)
    assert np.abs(net).max() > 1.0 and omega[-1] > 0.3      # a real transient
    stops = [s for s in result.model.breakpoints() if 0 < s < t[-1]]
    assert stops == [0.05]
    a = np.empty_like(t)
    a[0] = net[0] / INERTIA
    mismatch = np.empty(len(t) - 1)
    for n in range(len(t) - 1):
        abar = net[n + 1] / INERTIA
        a[n + 1] = (abar - am * a[n]) / (1 - am)
        rate = (omega[n + 1] - omega[n]) / (t[n + 1] - t[n])
        mismatch[n] = INERTIA * (rate - ((1 - gamma) * a[n] + gamma * a[n + 1]))
        if any(abs(t[n + 1] - s) < 1e-12 for s in stops):
            a[n + 1] = abar                                   # restart after the kink
    force = np.hypot(h["driven.force_x"], h["driven.force_y"])
    band = 1e-3 * MU * 1.1 * (np.pi / 2) * force.max() * RADIUS
    assert np.abs(mismatch).max() <= band
    assert np.median(np.abs(mismatch)) < 1e-6
    impulse = INERTIA * (omega - omega[0]) - cumulative_trapezoid(net, t)
    assert np.abs(impulse).max() <= 4 * 5e-4 * np.abs(net).max()


@pytest.fixture(scope="module")
def standard_runs():
    """The standard element (v0 = 0) on 40 equal elements, 0.08 s (shift and spin-up start),
    trapezoidal rule at dt = 5e-4, 2.5e-4, 1.25e-4, with a load torque of 0.5 N m; friction
    along the pulley tangent."""
    data = paper("standard", mesh={"elements": 40}, load_torque=0.5, friction="tangential")
    return {dt: simulate(data, 0.08, dt, Scheme.trapezoidal())[1]
            for dt in (5e-4, 2.5e-4, 1.25e-4)}


@pytest.mark.parametrize("dt", [
    5e-4, 2.5e-4, 1.25e-4])
def test_driven_pulley_equation_trapezoidal_rule(standard_runs, dt):
    """With the trapezoidal rule a_{n+1} + a_n = 2 (omega_{n+1} - omega_n) / h and the
    equation holds at both ends of a step, so I (omega_{n+1} - omega_n) / h =
    (net_n + net_{n+1}) / 2 exactly (net = torque - load): to round-off except at the steps
    where a point kept its branch within the hysteresis band (see above; measured 3.5e-4 and
    6e-5 N m at 2 of 320 and 8 of 640 steps for dt = 2.5e-4, 1.25e-4).  At dt = 5e-4 two
    steps were accepted on branches that the law changes (mismatch 0.16 and 0.25 N m)."""
    h = standard_runs[dt]
    t, omega = h["t"], h["driven.omega"]
    net = h["driven.torque"] - load_torque(h, 0.5)
    mismatch = INERTIA * np.diff(omega) / np.diff(t) - 0.5 * (net[1:] + net[:-1])
    force = np.hypot(h["driven.force_x"], h["driven.force_y"])
    band = 1e-3 * MU * 1.1 * (np.pi / 2) * force.max() * RADIUS
    assert np.mean(np.abs(mismatch) < 1e-7 * np.abs(net).max()) > 0.97
    assert np.abs(mismatch).max() <= band


def angular_momentum_imbalance(h, torque=0.0):
    """H(t) - H(0) - int_0^t M dt for belt + driven pulley about the origin.

    Belt: dH_b/dt = M_gravity + sum_k sum_points p_c x F (contact forces on the belt), and
    with p_c = m_k + d: sum p_c x F = m_k x sum F + sum d x F = -(m_k x force_k + torque_k),
    force_k / torque_k being the belt's force / torque on pulley k (history columns).
    Driven pulley (centre fixed): I omega_t = torque_driven - load.  The driver turns as
    prescribed: its motor supplies -torque_driver, and its bearing (with the shift drive)
    the force -force_driver; so do the driven pulley's bearing (-force_driven at its centre).
    Total: d(H_b + I omega)/dt = M_gravity - sum_k m_k x force_k - torque_driver - load
                               = M_gravity + sum_k m_k x B_k + tau_motor - load,
    the driven pulley's belt torque cancelling between belt and pulley.
    """
    t = h["t"]
    total = h["belt_angular_momentum"] + INERTIA * h["driven.omega"]
    moment = h["gravity_moment"] - h["driver.torque"] - load_torque(h, torque)
    for name in ("driver", "driven"):
        moment = moment - (h[f"{name}.center_x"] * h[f"{name}.force_y"]
                           - h[f"{name}.center_y"] * h[f"{name}.force_x"])
    return total - total[0] - cumulative_trapezoid(moment, t), np.abs(total - total[0]).max()


@pytest.mark.parametrize("kind", ["standard", "ale"])
def test_angular_momentum_balance_of_belt_and_pulleys(kind):
    """The balance above at every step of 0.1 s of the paper's drive (shift and spin-up
    start; standard element on 40 equal elements, transport element on the paper's mesh, its
    belt angular momentum int rhoA r x (r_t + v0 r') with v0 ramping), generalised-alpha
    rho_inf = 0 at dt = 5e-4 and 2.5e-4, relative to the largest change of H_b + I omega
    (0.15 kg m^2/s).  The scheme preserves angular momentum only to its discretisation error
    (and the moment is integrated by the trapezoid rule).  Measured: standard
    1.3e-3 and 5.5e-4, transport 9.8e-4 and 6.7e-4; asserted 2e-3 and a decrease with the
    step.  (The trapezoidal rule rings on the stiff stick creep, c_cT A_c / (rhoA L / 2) ~
    1e6 1/s, and its error -h^2/4 v x dF per step does not fall off cleanly: 7e-4 and 1.8e-3
    at 2.5e-4 and 1.25e-4.)"""
    data = paper(kind, friction="tangential",
                 **({"mesh": {"elements": 40}} if kind == "standard" else {}))
    relative = []
    for dt in (5e-4, 2.5e-4):
        model, h = simulate(data, 0.1, dt, Scheme.generalized_alpha(0.0))
        error, scale = angular_momentum_imbalance(h)
        assert scale > 0.1
        relative.append(np.abs(error).max() / scale)
    assert relative[0] < 2e-3 and relative[1] < relative[0]


def test_angular_momentum_balance_with_the_vector_friction_law():
    """The balance above for the default (vector) friction law, standard element, dt = 5e-4.
    When steps that ended on unsettled branches were accepted the imbalance was 0.11 of
    max|Delta H| (energy: 0.21); the integrator now retries them with a shorter step, and
    the imbalance is 1.2e-3 (344 steps instead of 200)."""
    data = paper("standard", friction="vector", mesh={"elements": 40})
    model, h = simulate(data, 0.1, 5e-4, Scheme.generalized_alpha(0.0))
    error, scale = angular_momentum_imbalance(h)
    assert np.abs(error).max() / scale < 2e-3


# ---- 3. energy ----------------------------------------------------------------------------------

def energy_imbalance(h):
    """int (drive_power + shift_power) dt - Delta(kinetic + strain + gravity + contact +
    pulley_kinetic) - int friction_power dt + int load_power dt, powers by the trapezoid rule
    (load_power is negative: the load takes energy out); and the input work."""
    t = h["t"]
    energy = sum(h[f"{k}_energy"] for k in ("kinetic", "strain", "gravity", "contact",
                                             "pulley_kinetic"))
    work = cumulative_trapezoid(h["drive_power"] + h["shift_power"], t)
    error = (work - (energy - energy[0]) - cumulative_trapezoid(h["friction_power"], t)
             + cumulative_trapezoid(h["load_power"], t))
    return error, work


def test_energy_bookkeeping_of_the_standard_element(standard_runs):
    """Input work = change of the energies + friction + load work, at every step.

    Standard element, v0 = 0: kinetic energy, strain energy and the contact potential
    c_c A_c g^2 / 2 are those whose forces the equations contain, the friction power is
    F_T . (v_roll - v_c) >= 0 and the shift's work on the normal forces is in shift_power.
    The trapezoidal rule conserves the energy of linear systems exactly; here the contact
    and the large rotation make it second order, and the trapezoid rule for the powers too.

    One step is left out: the second after t = 0.05 s (where the jump shows in the sampled
    energies), when the driver's prescribed shift has stopped at once.  Its centre velocity jumps (shift_power 4 W -> 0), the belt sticking on it is
    stopped by the stick creep c_cT A_c s, a very stiff damper with a ~1e-6 s time constant
    that no step here resolves: an impact, whose loss (1.5e-4, 1.8e-4 J at dt = 2.5e-4,
    1.25e-4) the powers sampled at the steps cannot integrate, at any step size.  Without it,
    measured max|imbalance| / max|work| = 1.2e-2, 1.9e-3, 5.4e-4 at dt = 5e-4, 2.5e-4,
    1.25e-4 (input work 0.13 J, friction 0.026-0.030 J, load 6e-4 J at 0.08 s): order
    1.8-2.6.  (With generalised-alpha rho_inf = 0 the numerical damping takes energy out of
    the high modes: measured 1.0e-2 and 6.8e-3 at 5e-4 and 2.5e-4 over 0.1 s, order ~0.6.)
    Asserted: the finest below 3e-3 and every halving gains more than a factor 2.5
    (order > 1.3).
    """
    relative = {}
    for dt, h in standard_runs.items():
        error, work = energy_imbalance(h)
        assert work[-1] > 0.1
        assert np.all(h["friction_power"] >= 0.0)
        assert -cumulative_trapezoid(h["load_power"], h["t"])[-1] > 1e-4
        increments = np.diff(error, prepend=0.0)
        # error[j] is at t[j + 1]: increment k + 1 is the step t[k + 1] -> t[k + 2]
        increments[np.flatnonzero(np.isclose(h["t"], 0.05))[0] + 1] = 0.0   # the impact
        relative[dt] = np.abs(np.cumsum(increments)).max() / np.abs(work).max()
    assert relative[1.25e-4] < 3e-3
    assert relative[2.5e-4] < relative[5e-4] / 2.5
    assert relative[1.25e-4] < relative[2.5e-4] / 2.5


# ---- 6. the stationary drive -------------------------------------------------------------------

@pytest.fixture(scope="module")
def stationary(tmp_path_factory):
    """tests/data/belt_drive_stationary.toml: the paper's transport-element drive at 12 rad/s
    with a load torque of 2 N m on the driven pulley."""
    scene = sb.load_scene(DATA / "belt_drive_stationary.toml")
    return sb.run(scene, out=tmp_path_factory.mktemp("stationary"))


def span_tensions(result):
    """(T1, T2): mean axial force over the middle halves of the upper (tight: the driver pulls
    the belt in from it) and lower (slack) spans."""
    model, profile = result.model, result.profile
    x = profile["x"]
    spans = [r for r in model.regions if r.kind == "span"]
    tensions = []
    for r in spans:
        middle = (x > r.start + 0.25 * (r.end - r.start)) & (x < r.end - 0.25 * (r.end - r.start))
        tensions.append(profile["axial_force"][middle].mean())
    lower, upper = tensions                        # span 0 leaves the driver at the bottom
    return upper, lower


def test_stationary_drive_torque_balance_and_tensions(stationary):
    """Steady torque balance, T1 - T2 and Euler-Eytelwein.

    - The driven pulley's torque balance is one of the stationary equations: the belt's
      torque equals the load, 2 N m, to the solver tolerance (1e-8 relative).
    - T1 - T2 from a free body of the wrap cut at the tangent points: r_b (T1 - T2) - 2 w r_b^2
      = load, the weight w pi r_b of the half-circle wrap acting 2 r_b / pi beside the
      centre (clockwise).  So T1 - T2 = load / r_b + 2 w r_b = 19.06 + 1.71 = 20.77 N; the
      momentum flux rhoA v0^2 (eps1 - eps2) adds 3e-3 N.  Measured 20.555 N: the bending
      moments at the cuts (the stress-free curvature jumps there) and the span weight that
      bending, not the tension's lever, carries are left out, w d^2 / (4 r_b) = 1.9 N at
      most; tolerance 2 % (measured 1.0 %).
    - Euler-Eytelwein: T1 / T2 = 1.92 <= exp(mu pi) = 43.4.
    """
    summary = stationary.summary
    assert summary["converged"]
    driven = summary["pulleys"]["driven"]
    assert driven["torque"] == pytest.approx(2.0, rel=1e-7)
    assert summary["pulleys"]["driver"]["omega"] == 12.0
    T1, T2 = span_tensions(stationary)
    w = RHOA * G
    assert T1 - T2 == pytest.approx(2.0 / R_B + 2 * w * R_B, rel=0.02)
    assert T1 / T2 <= np.exp(MU * np.pi)
    assert T1 > T2 > 0.0


def control_volume_imbalance(result, shift=0.0, strain=False):
    """Steady angular-momentum balance about the driven pulley's centre m of the belt between
    two cuts, at the middles of the two spans moved by ``shift`` [m of reference length]: the
    moments of the cut forces N t - M_s n and of the moments M, of the weight and of the
    pulley (-load) against the outflow of angular momentum rhoA v0^2 [(r - m) x r'] between
    the cuts.  Returns (left-hand side - outflow) [N m]; M_s = dM/ds from differences of the
    bending moment over +-1e-4 m.  N and M recovered from element equilibrium, or with
    ``strain`` those of the strain at the point (EA eps, EI (K - K0))."""
    axial, bending = (("axial_force_strain", "bending_moment_strain") if strain
                      else ("axial_force", "bending_moment"))
    summary = result.summary
    model, q, v, v0 = result.model, result.q, result.v, summary["v0"]
    m = np.array([DISTANCE, 0.0])
    spans = [r for r in model.regions if r.kind == "span"]
    cuts = [0.5 * (r.start + r.end) + shift for r in spans]

    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]

    def cut(x):
        f = model.fields(q, np.array([x - 1e-4, x, x + 1e-4]), v, None, v0)
        r = np.array([f["rx"][1], f["ry"][1]])
        a = np.array([f["drx"][1], f["dry"][1]])
        t = a / np.linalg.norm(a)
        n = np.array([-t[1], t[0]])
        shear = (f[bending][2] - f[bending][0]) / 2e-4 / np.linalg.norm(a)
        force = f[axial][1] * t - shear * n
        return cross(r - m, force) + f[bending][1], RHOA * v0**2 * cross(r - m, a)

    (moment_a, flux_a), (moment_b, flux_b) = cut(cuts[0]), cut(cuts[1])
    x = np.linspace(cuts[0], cuts[1], 20001)
    f = model.fields(q, x, v, None, v0)
    weight = np.trapezoid(RHOA * (-G) * (f["rx"] - m[0]), x)
    return (moment_b - moment_a + weight - summary["pulleys"]["driven"]["torque"]
            - (flux_b - flux_a))


# the benchmark's mesh family (benchmarks/belt_drive.py): wrap / span element sizes [m]
REFINED = {"fine": {"contact_size": 0.01, "span_size": 0.0525},
           "finer": {"contact_size": 0.005, "span_size": 0.025},
           "finest": {"contact_size": 0.0025, "span_size": 0.0125}}


@pytest.fixture(scope="module")
def stationary_refined(tmp_path_factory):
    """The stationary scene on the three meshes of ``REFINED`` (78, 158, 316 elements)."""
    out = {}
    for name, mesh in REFINED.items():
        data = stationary_scene_data()
        data["mesh"] = dict(mesh)
        out[name] = sb.run(sb.Scene.from_dict(data), out=tmp_path_factory.mktemp(name))
    return out


def test_stationary_drive_control_volume_around_the_driven_pulley(stationary_refined):
    """The control volume around the driven pulley (``control_volume_imbalance``) closes, up
    to a discretisation error of the cut forces that falls at second order.

    Why an error at all: the straight stress-free belt bends onto and off the pulleys
    (M = EI / r_b = 0.64 N m on the wraps), and in the spans the moment decays over
    sqrt(EI / N) = 0.035-0.045 m (N = 31-55 N).  The cut forces are pointwise derivatives of
    the discrete solution (the shear M_s differentiates the bending moment), whose error in
    that boundary layer the weak form does not control; so the imbalance changes with where
    the cut falls relative to the nodes.  Measured, max |imbalance| over cuts moved by
    0, +-0.01, +-0.02, +-0.04 m: 0.14 N m on the paper's 40-element mesh (spans of 0.1 m
    elements; 0.026 N m with the cuts at the span middles), and on the refined meshes
    0.097, 0.028, 0.0073 N m: a factor 3.5 and 3.8 per halving, while omega_driven stays
    within 2.4e-4 rad/s.  (With the wrapped configuration stress-free there is no boundary
    layer: 2.5e-3 N m on the 40-element mesh.)  Asserted: each refinement gains a factor 3
    (order > 1.5) and the finest mesh closes to 0.5 % of the 2 N m load.

    The forces recovered from element equilibrium (what profile.csv holds) close it far
    better, 5.3e-3, 1.5e-3 and 8.1e-4 N m on the three meshes: asserted at most a fifth of
    the strain's imbalance and 0.3 % of the load on each."""
    shifts = (-0.04, -0.02, -0.01, 0.0, 0.01, 0.02, 0.04)
    worst = [max(abs(control_volume_imbalance(stationary_refined[name], s, strain=True))
                 for s in shifts) for name in REFINED]
    assert worst[1] < worst[0] / 3.0
    assert worst[2] < worst[1] / 3.0
    assert worst[2] < 5e-3 * 2.0
    recovered = [max(abs(control_volume_imbalance(stationary_refined[name], s))
                     for s in shifts) for name in REFINED]
    assert np.all(np.array(recovered) < 0.2 * np.array(worst))
    assert max(recovered) < 3e-3 * 2.0
    omegas = [stationary_refined[name].summary["pulleys"]["driven"]["omega"] for name in REFINED]
    assert np.ptp(omegas) < 1e-3


def test_stationary_speed_ratio_follows_creep_theory(stationary):
    """Belt creep: the belt enters each pulley's adhesion arc with the tension of the span it
    comes from and keeps it there (sticking, its strain cannot change); the slip arc, where
    the tension changes, sits at the exit.  So the pulley's surface speed is the speed of the
    entering span: belt material flows at Q (reference length per second) everywhere and
    moves at Q (1 + N/EA).  The belt runs from the driver along the lower span to the driven
    pulley and back along the upper one; the driver pulls it in from the upper (tight, T1)
    span, the driven pulley from the lower (slack, T2) one:
        R_eff omega_driver = Q (1 + T1/EA),   R_eff omega_driven = Q (1 + T2/EA)
    (same effective radius on both: stick at the inner surface, R/r_b of the centreline
    speed), so omega_driven / omega_driver = (1 + T2/EA) / (1 + T1/EA).
    With T1 = 52.36 N, T2 = 31.67 N: slip 1 - ratio = 2.57e-3, omega_driven = 11.9692 rad/s.
    The stationary analysis gives 11.9584 rad/s (slip 3.47e-3, 1.35 times the theory's),
    like the long dynamic run of the straight stress-free belt (slip 3.76e-3, 1.41 times,
    see test_long_dynamic_run_creeps): the theory leaves out the change of the inner
    surface's speed with the curvature where the belt bends onto and off a pulley (H K / 2
    changes by 4.8 %, against 0.26 % of creep strain).  Asserted: within a factor 2, as for
    the dynamic run.  (A continuation in the speed, which keeps the static tension locked in
    the adhesion arcs, gave 11.99912 rad/s: 1/35 of the theory's slip.)
    """
    T1, T2 = span_tensions(stationary)
    slip = 1.0 - (1 + T2 / EA) / (1 + T1 / EA)
    assert slip == pytest.approx(2.57e-3, rel=0.02)
    measured = 1.0 - stationary.summary["pulleys"]["driven"]["omega"] / 12.0
    assert 0.5 < measured / slip < 2.0


@pytest.fixture(scope="module")
def stationary_vector(tmp_path_factory):
    """The stationary scene with eq 49 as written ([contact] friction = "vector")."""
    data = stationary_scene_data()
    data["contact"]["friction"] = "vector"
    return sb.run(sb.Scene.from_dict(data), out=tmp_path_factory.mktemp("stationary_vector"))


def test_stationary_drive_with_the_vector_friction_law(stationary_vector, stationary):
    """The stationary scene with eq 49 as written (friction from the whole relative velocity).

    In a steady state the normal relative velocity is v0 times the slope of the gap along
    the belt: at the tangential law's steady state 1e-4 to 2e-2 m/s, more than the tangential
    slip in the adhesion arcs, and c_cT A_c = 8e3 N s/m makes forces of the size of F_N of
    it.  So the state differs from the tangential law's, and the analysis solves it by
    semi-smooth Newton on the vector law from there.  Measured: omega_driven = 11.96588
    rad/s (tangential law 11.95842), v0 = 1.249919 m/s, in 0.2-0.5 s; on the benchmark's
    78 / 158 / 316-element meshes 11.96569, 11.96587, 11.96587.  The same scene run
    dynamically (the scene's dt = 2e-3 and rho_inf = 0.8 at dt = 5e-4, from rest) averages
    11.9667 rad/s over 4-5 s, still settling (11.9650 over 3-4 s); the slow test below
    compares with such a run.  Asserted: the torque balance to 1e-7, omega within 2e-3 of
    that dynamic mean, and above the tangential law's by more than 5e-3."""
    driven = stationary_vector.summary["pulleys"]["driven"]
    assert driven["torque"] == pytest.approx(2.0, rel=1e-7)
    assert driven["omega"] == pytest.approx(11.9667, abs=2e-3)
    assert driven["omega"] > stationary.summary["pulleys"]["driven"]["omega"] + 5e-3


def test_stationary_drive_is_reached_straight_with_one_active_set_pass(tmp_path):
    """One active-set pass does not settle the stick/slip branches of this drive (three do):
    the semi-smooth finish settles them, and the state is the one three passes reach, with
    no continuation.  (Before the finish's line search measured its progress in the Newton
    correction rather than |R|, one pass needed the penalty's continuation here.)"""
    omegas = {}
    for passes in (1, 3):
        data = stationary_scene_data()
        data["analysis"]["active_set_passes"] = passes
        summary = sb.run(sb.Scene.from_dict(data), out=tmp_path / str(passes)).summary
        omegas[passes] = summary["pulleys"]["driven"]["omega"]
        assert summary["pulleys"]["driven"]["torque"] == pytest.approx(2.0, rel=1e-6)
        assert summary.get("continuation") is None
    assert omegas[1] == pytest.approx(omegas[3], abs=1e-9)


def test_failed_stationary_drive_reports_no_values_of_an_unsolved_state(tmp_path):
    """A load above what friction transmits has no steady state: the run fails saying so, and
    summary.json holds the static state it wrote, no pulley torques of an unsolved one."""
    data = stationary_scene_data()
    data["contact"]["mu"] = 0.3
    data["pulley"][1]["load_torque"] = 10.0
    with pytest.raises(sb.AnalysisFailed) as failure:
        sb.run(sb.Scene.from_dict(data), out=tmp_path)
    assert "exceeds what friction transmits" in str(failure.value)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["written_state"] == "the static state"
    assert "pulleys" not in summary and "gauge_force" not in summary


def test_stationary_vector_drive_with_one_pass_reaches_the_state_of_three(tmp_path):
    """With one active-set pass the tangential start of the vector law is further off; the
    semi-smooth finish gets there straight all the same (with a line search on |R| it stalled
    and the analysis stepped the load torque up at full speed), to the state three passes
    find."""
    omegas = []
    for passes in (1, 3):
        data = stationary_scene_data()
        data["contact"]["friction"] = "vector"
        data["analysis"]["active_set_passes"] = passes
        summary = sb.run(sb.Scene.from_dict(data), out=tmp_path / str(passes)).summary
        omegas.append(summary["pulleys"]["driven"]["omega"])
    assert omegas[0] == pytest.approx(omegas[1], abs=1e-4)


def test_load_steps_end_in_the_state_of_the_straight_solve(stationary_vector, tmp_path,
                                                            monkeypatch):
    """Where the straight solve of the vector-law drive fails, the analysis steps the load
    torque up at full speed (``LOAD_STEPS``); the adhesion arcs renew at any load, so that
    path ends in the state the straight solve finds.  The straight solve is made to fail here
    (today it succeeds on every scene we have): the steps then run 0.25, 0.5, 0.75 and 1 of
    the load, each from the last, and the state is the straight one (measured: the same
    omega_driven to the last digit, 11.965880424820725 rad/s; asserted to 1e-9)."""
    from skfem_belt.analyses import stationary as analysis
    solve, torques = analysis._vector_law_state, []

    def failing_straight(*args, **kwargs):
        torque, previous = args[6], args[7] if len(args) > 7 else kwargs.get("previous")
        torques.append(torque)
        if torque == 1.0 and previous is None:
            raise sb.SolverError("made to fail", last=None)
        return solve(*args, **kwargs)

    monkeypatch.setattr(analysis, "_vector_law_state", failing_straight)
    data = stationary_scene_data()
    data["contact"]["friction"] = "vector"
    summary = sb.run(sb.Scene.from_dict(data), out=tmp_path).summary
    assert torques == [1.0, *analysis.LOAD_STEPS]
    driven = summary["pulleys"]["driven"]
    assert driven["torque"] == pytest.approx(2.0, rel=1e-7)
    assert driven["omega"] == pytest.approx(
        stationary_vector.summary["pulleys"]["driven"]["omega"], abs=1e-9)


def test_a_load_above_the_friction_limit_is_reported_as_slip(tmp_path):
    """mu = 0.3 on a half wrap with the drive's 42 N pretension: the capstan limit with the
    centrifugal force and friction acting at the pulley's radius r (the tension at r + H/2),
    2 (N0 - rhoA v0^2) tanh(mu r / (r + H/2) pi / 2) (r + H/2) = 3.6 N m: 10 N m slips.  The
    message quotes N0 and rhoA v0^2; the limit is checked against the formula with them."""
    data = stationary_scene_data()
    data["contact"]["mu"] = 0.3
    data["pulley"][1]["load_torque"] = 10.0
    with pytest.raises(sb.AnalysisFailed) as failure:
        sb.run(sb.Scene.from_dict(data), out=tmp_path)
    message = str(failure.value)
    assert message.startswith("the load torque 10 N m exceeds what friction transmits")
    assert message.endswith("the belt slips on driven")
    assert "active_set_passes" not in message
    limit, pretension, centrifugal = (float(re.search(pattern, message).group(1)) for pattern in
                                      (r"about ([\d.]+) N m", r"N0 = ([\d.]+) N",
                                       r"rhoA v0\^2 = ([\d.]+) N"))
    belt, pulley = data["belt"], data["pulley"][1]
    rhoA = belt["density"] * belt["width"] * belt["thickness"]
    v0 = json.loads((tmp_path / "summary.json").read_text())["v0_target"]
    assert centrifugal == pytest.approx(rhoA * v0 ** 2, rel=0.01)
    assert pretension == pytest.approx(42.0, rel=0.03)
    r, outer = pulley["radius"], pulley["radius"] + 0.5 * belt["thickness"]
    expected = 2 * (pretension - rhoA * v0 ** 2) * np.tanh(0.3 * r / outer * np.pi / 2) * outer
    assert limit == pytest.approx(expected, rel=0.01)


def stationary_scene_data():
    data = tomllib.loads((DATA / "belt_drive_stationary.toml").read_text())
    data["mesh"]["file"] = str(ROOT / "meshes" / "paper_ale_40.vtu")
    return data


# ---- 4./5. standard vs transport element, convergence (slow) -------------------------------

RAMP = {                                      # name: (element, mesh, dt)
    "standard-60": ("standard", None, 5e-4),
    "standard-60-dt/2": ("standard", None, 2.5e-4),
    "standard-120": ("standard", {"elements": 120}, 5e-4),
    "transport-40": ("ale", None, 5e-4),
    "transport-40-dt/2": ("ale", None, 2.5e-4),
    "transport-40-dt/4": ("ale", None, 1.25e-4),
    "transport-80": ("ale", {"contact_size": 0.01, "span_size": 0.05}, 5e-4),
}


@pytest.fixture(scope="module")
def ramp_runs(tmp_path_factory):
    """The paper's drive through the spin-up (0-0.6 s, generalised-alpha rho_inf = 0) with
    the stress-free curvature released to straight over 0-0.05 s, for both elements on the
    paper's meshes (60 equal / 40 adaptive elements) and refined in the mesh and the step.

    Why "released": with stress_free = "path" (the examples) the two elements are two
    different belts once the belt moves.  The standard element's reference curvature K0 is
    carried by the material, so pre-curved material travels into the spans (bending moment
    EI / r_b = 0.64 N m there: the spans bow out and the mean axial force at 0.6 s is 74 N),
    while the transport element keeps K0 fixed in space on the wraps (31 N).  With K0 = 0 after
    0.05 s both describe the same straight stress-free belt.  Friction along the pulley
    tangent (with the vector law the integrator accepts unsettled steps, see above)."""
    out = {}
    for name, (kind, mesh, dt) in RAMP.items():
        changes = {"stress_free": "released", "friction": "tangential",
                   "analysis": {"t_end": 0.6, "dt": dt}}
        if mesh is not None:
            changes["mesh"] = mesh
        result = sb.run(sb.Scene.from_dict(paper(kind, **changes)),
                        out=tmp_path_factory.mktemp(name.replace("/", "_")))
        out[name] = (result, read_history(result.extra["history"]))
    return out


def omega_on(history, times):
    return np.interp(times, history["t"], history["driven.omega"])


def span_forces(result):
    """Mean axial force on the lower and upper spans (middle 60 % of their horizontal
    extent), located by position: the standard element's material has moved on."""
    f = result.profile
    x, y, N = f["rx"], f["ry"], f["axial_force"]
    span = (x > 0.2 * DISTANCE) & (x < 0.8 * DISTANCE)
    return np.array([N[span & (y < 0)].mean(), N[span & (y > 0)].mean()])


WINDOWS = ((0.1, 0.3), (0.3, 0.45), (0.45, 0.6), (0.1, 0.6))


@pytest.mark.slow
def test_standard_and_transport_elements_agree(ramp_runs):
    """Driven pulley's omega over the spin-up and the span forces at 0.6 s, standard (60
    equal elements) vs transport element (40 adaptive), against the discretisation error of
    each estimated by its refinements (mesh x2 and step /2: error ~ change on refinement).

    Measured: max |omega_std - omega_tr| on [0.1, 0.6] s = 0.028 rad/s (omega up to 12.1);
    refinement changes 0.014 (transport mesh), 0.007 (transport step), 0.011 (standard mesh),
    0.007 (standard step): their sum 0.039 bounds the difference; asserted with a factor 1.5
    (differences underestimate the error of a slowly converging run).  Window means (0.1-0.3,
    0.3-0.45, 0.45-0.6, 0.1-0.6 s) agree to 0.005 rad/s (3.255, 7.09, 10.135, 6.470), again
    within 1.5 x the summed refinement changes or 2e-3, whichever is larger.  Axial force at
    0.6 s on the lower / upper span (~23 / ~95 N: the driven pulley still accelerates):
    measured difference 0.84 / 0.73 N, refinement changes up to 1.3 N: same rule.
    """
    grid = np.linspace(0.1, 0.6, 501)
    omega = {name: omega_on(h, grid) for name, (_, h) in ramp_runs.items()}
    means = {name: np.array([window_mean(h["t"], h["driven.omega"], a, b) for a, b in WINDOWS])
             for name, (_, h) in ramp_runs.items()}
    forces = {name: span_forces(r) for name, (r, _) in ramp_runs.items()}

    def change(table, a, b):
        return np.abs(table[a] - table[b]).max(axis=0)

    refinements = [("transport-40", "transport-80"), ("transport-40", "transport-40-dt/2"),
                   ("standard-60", "standard-120"), ("standard-60", "standard-60-dt/2")]
    for table, floor in ((omega, 0.0), (means, 2e-3), (forces, 0.0)):
        bound = 1.5 * sum(change(table, a, b) for a, b in refinements)
        difference = change(table, "standard-60", "transport-40")
        assert np.all(difference <= np.maximum(bound, floor)), (difference, bound)
    assert np.abs(omega["standard-60"] - omega["transport-40"]).max() < 0.05
    assert omega["transport-40"][-1] > 12.0                  # the end of the ramp is reached
    assert np.all(np.abs(means["standard-60"] - means["transport-40"]) < 5e-3)
    assert np.all(np.abs(forces["standard-60"] - forces["transport-40"]) < 2.0)
    assert forces["transport-40"][1] > 3 * forces["transport-40"][0]


@pytest.mark.slow
def test_driven_omega_converges_under_refinement(ramp_runs):
    """Which digits of the driven pulley's angular velocity are converged (released scene).

    Measured over all refinements (transport: mesh 40 / 80 elements, step 5e-4 / 2.5e-4 /
    1.25e-4; standard: 60 / 120 elements, 5e-4 / 2.5e-4; the same to 4 decimals on a8f809a and
    after the Newton changes of 7bc90ae; with the drift control's 0.1 s default the transport
    element on 40 elements at the largest step moved omega(0.4) from 7.939 to 7.941):
      window means  0.1-0.3 s: 3.2542-3.2555,  0.3-0.45 s: 7.0881-7.0938,
                    0.45-0.6 s: 10.1334-10.1380,  0.1-0.6 s: 6.4695-6.4704;
      instants      omega(0.3) = 4.978-4.989, omega(0.4) = 7.928-7.941,
                    omega(0.6) = 12.100-12.108.
    So the means are converged to 4 digits (3.255, 7.09(1), 10.13(6), 6.470) and the instants
    to ~1e-2 rad/s (4.98, 7.935, 12.10: the middles of their spreads).  The changes do not fall off cleanly with the step:
    stick/slip switching of single points makes the instants noisy at ~5e-3 rad/s (step
    1.25e-4 differs from 2.5e-4 by 0.010 at 0.4 s, 2.5e-4 from 5e-4 by 0.002).  Asserted:
    every run within half a unit of the last claimed digit of the reference values.
    """
    claims = [((0.1, 0.3), 3.255, 1e-3), ((0.3, 0.45), 7.091, 4e-3),
              ((0.45, 0.6), 10.136, 3e-3), ((0.1, 0.6), 6.470, 1e-3)]
    instants = [(0.3, 4.98, 0.01), (0.4, 7.935, 0.01), (0.6, 12.10, 0.01)]
    for name, (_, h) in ramp_runs.items():
        for (a, b), value, half in claims:
            assert window_mean(h["t"], h["driven.omega"], a, b) == pytest.approx(
                value, abs=half), (name, a, b)
        for t, value, half in instants:
            assert omega_on(h, t) == pytest.approx(value, abs=half), (name, t)
    # and the refinements change the means by less than the claimed half digit
    steps = [window_mean(ramp_runs[n][1]["t"], ramp_runs[n][1]["driven.omega"], 0.1, 0.6)
             for n in ("transport-40", "transport-40-dt/2", "transport-40-dt/4")]
    assert np.abs(np.diff(steps)).max() < 1e-3


# ---- 6. the stationary drive against long dynamic runs (slow) -------------------------------

@pytest.fixture(scope="module")
def long_runs(tmp_path_factory):
    """The stationary scene's drive (2 N m load, friction along the tangent) from rest through
    the scene's shift and ramp (a constant speed from t = 0 is not possible), dt = 5e-4,
    generalised-alpha rho_inf = 0, with probes of the axial force in the middle of both
    spans (the mesh is fixed in space: these are spatial points): to 3 s with the stress-free
    curvature of the wraps as in the stationary scene ("path"), and to 5 s with it released
    to straight (its torsional oscillation decays more slowly: amplitude 0.2 rad/s at 3 s,
    0.04 at 5 s), and the released one again with eq 49 as written ("vector")."""
    out = {}
    for name, stress_free, friction, t_end in (("path", "path", "tangential", 3.0),
                                               ("released", "released", "tangential", 5.0),
                                               ("vector", "released", "vector", 5.0)):
        data = paper("ale", load_torque=2.0, friction=friction, stress_free=stress_free,
                     analysis={"t_end": t_end})
        model = sb.build_model(sb.Scene.from_dict(data))
        spans = [r for r in model.regions if r.kind == "span"]
        data["probe"] = [{"name": name, "at": 0.5 * (r.start + r.end),
                          "quantities": ["axial_force"]}
                         for name, r in zip(("lower", "upper"), spans)]
        result = sb.run(sb.Scene.from_dict(data), out=tmp_path_factory.mktemp(name))
        out[name] = (result, read_history(result.extra["history"]))
    return out


@pytest.mark.slow
def test_long_dynamic_run_creeps(long_runs, stationary):
    """Creep theory against the dynamic drive of a straight stress-free belt (released),
    averaged over 4-5 s, after the spin-up and most of the torsional oscillation (period
    ~0.13 s: I = 0.25 kg m^2 on two spans of stiffness EA r_b^2 / l).

    Measured: belt torque 2.000 N m (= load), T1 = 55.3 N, T2 = 33.8 N (probes), omega_driven
    = 11.9549 rad/s: slip 3.76e-3 against creep theory's (T1 - T2) / (EA + T1) = 2.67e-3, a
    ratio of 1.41 (1.23-1.42 over 0.5 s windows from 3.5 to 8 s, while T1 still rises by
    0.9 N/s and the power balance of the run drifts to -5 %).  The theory leaves out the
    change of the inner surface's speed with the curvature where the belt bends onto and off
    a pulley (H K / 2 changes by 4.8 %, against 0.26 % of creep strain), which makes slip
    zones at the wrap ends.  Asserted: the torque balance to 1 %, and the slip within a
    factor 2 of creep theory - the drive creeps as a belt drive does.
    """
    result, h = long_runs["released"]
    t = h["t"]
    omega = window_mean(t, h["driven.omega"], 4.0, 5.0)
    T1 = window_mean(t, h["upper.axial_force"], 4.0, 5.0)
    T2 = window_mean(t, h["lower.axial_force"], 4.0, 5.0)
    assert window_mean(t, h["driven.torque"], 4.0, 5.0) == pytest.approx(2.0, rel=0.01)
    assert T1 > T2 > 0.0 and T1 / T2 <= np.exp(MU * np.pi)
    theory = 1.0 - (1 + T2 / EA) / (1 + T1 / EA)
    slip = 1.0 - omega / 12.0
    assert 0.5 < slip / theory < 2.0


@pytest.mark.slow
def test_stationary_drive_matches_the_long_dynamic_run(long_runs, stationary):
    """omega_driven of the stationary analysis against the same scene (straight stress-free
    belt) run from rest and averaged over 4-5 s.  Tolerance 5e-3 rad/s: the dynamic run is
    still settling (its slip over 0.5 s windows from 3.5 s to 8 s is 1.23-1.42 times creep
    theory's, i.e. omega_driven 11.955-11.962 rad/s).  Measured: 11.9584 vs 11.9549."""
    result, h = long_runs["released"]
    omega = window_mean(h["t"], h["driven.omega"], 4.0, 5.0)
    assert stationary.summary["pulleys"]["driven"]["omega"] == pytest.approx(omega, abs=5e-3)


@pytest.mark.slow
def test_stationary_drive_with_the_vector_law_matches_the_long_dynamic_run(long_runs,
                                                                         stationary_vector):
    """The vector friction law: the stationary analysis against the same scene run from rest
    to 5 s.  omega_driven against the dynamic run's mean over 4-5 s, to 2e-3 rad/s (the
    torsional oscillation still decays); the transport speed against the dynamic run's v0 at
    5 s plus the drift rate of its configuration through the mesh over 4-5 s
    (tangential_displacement): the speed at which nothing drifts.  The run's v0 follows the
    driver with drift control (measured with [transport] drift_time = 1 s, then the default;
    the default 0.1 s tracks the drift-free speed closer), which has taken out all but
    4.5e-6 m/s of the drift (without it 4.5e-3 m/s, the speed following the driver alone being
    1.254529 m/s), so the tolerance is absolute: 2e-4 m/s, 1.6e-4 relative, a few times the
    relative difference of the omegas, 5e-5, as the run still settles.  Measured: omega
    11.96588 against 11.96650 (11.96494 over 3-4 s); v0 1.249919 against 1.250047 m/s (before
    drift control: 1.250013)."""
    result, h = long_runs["vector"]
    t = h["t"]
    omega = window_mean(t, h["driven.omega"], 4.0, 5.0)
    late = (t >= 4.0) & (t <= 5.0)
    drift = np.polyfit(t[late], h["tangential_displacement"][late], 1)[0]
    v0_dynamic = result.model.speed(5.0)[0]
    summary = stationary_vector.summary
    assert summary["pulleys"]["driven"]["omega"] == pytest.approx(omega, abs=2e-3)
    assert abs(drift) < 1e-4                       # the drift control's work
    assert summary["v0"] == pytest.approx(v0_dynamic + drift, abs=2e-4)


def test_a_free_pulley_the_belt_does_not_touch_keeps_the_steady_equations_regular(tmp_path):
    """Its angular velocity does not enter the steady equations of the others: without the
    steady bearing damping (1e-9 N m s) the tangent is singular; with it the idler rests."""
    data = stationary_scene_data()
    data["pulley"].append({"name": "idler", "center": [0.15, 0.4], "radius": 0.03,
                           "inertia": 0.01})
    data["path"]["pulleys"] = ["driver", "driven"]
    data["analysis"] = {"kind": "static"}
    result = sb.run(sb.Scene.from_dict(data), out=tmp_path)
    drive = result.model.term_of(sb.pulleys.Pulleys)
    state = drive.state(result.q, np.zeros_like(result.q), None)
    assert result.summary["converged"]
    assert state.omega[drive.index("idler")] == 0.0


@pytest.mark.parametrize("elements", [12, 16, 1000, pytest.param(10_000, marks=pytest.mark.slow)])
def test_static_drive_on_uniform_meshes_converges(elements, tmp_path):
    """The released wrapped curvature is released with the load factor in static load
    stepping (the wrapped reference is in equilibrium at load 0): coarse, fine and 10^4
    element meshes reach the pre-tensioned state, whose mean span tension is the same (a
    released belt at load 0 springs off its pulleys, and Newton diverged from there).
    Measured (forces of element equilibrium): 42.63 N on 1000 elements; 40.2 and 40.9 N on
    12 and 16, the coarse meshes' own equilibrium (the strain's force oscillates between 4
    and 100 N along the spans of 12 elements)."""
    data = sb.load_scene(ROOT / "examples" / "paper_belt_drive_ale.toml").data
    keep = ("tolerance", "max_iterations", "active_set_passes", "load_steps", "assembly")
    data["analysis"] = {"kind": "static", **{k: data["analysis"][k] for k in keep}}
    data["mesh"] = {"elements": elements}
    result = sb.run(sb.Scene.from_dict(data), out=tmp_path)
    model = result.model
    spans = [r for r in model.regions if r.kind == "span"]
    x = np.concatenate([np.linspace(r.start, r.end, 9)[1:-1] for r in spans])
    tension = np.mean(model.fields(result.q, x)["axial_force"])
    assert result.summary["converged"]
    assert tension == pytest.approx(42.6, rel=0.07 if elements < 100 else 0.005)


@pytest.mark.parametrize("gravity", [True, False])
def test_stationary_vector_drive_at_every_load_up_to_the_limit(gravity, tmp_path):
    """eq 49 as written, 0-7 N m (the limit is about 14 N m at mu = 1.2): every load has its
    steady state (2 N m without gravity, 5 and 7 N m with it need the load stepped up), and
    the driven pulley slows monotonically with the load."""
    omegas = []
    for torque in (0.0, 1.0, 2.0, 3.0, 5.0, 7.0):
        data = stationary_scene_data()
        data["contact"]["friction"] = "vector"
        data["pulley"][1]["load_torque"] = torque
        if not gravity:
            del data["gravity"]
        summary = sb.run(sb.Scene.from_dict(data), out=tmp_path / str(torque)).summary
        omegas.append(summary["pulleys"]["driven"]["omega"])
        assert summary["pulleys"]["driven"]["torque"] == pytest.approx(torque, abs=1e-6)
    assert np.all(np.diff(omegas) < 0.0), omegas
    assert 11.99 < omegas[0] <= 12.0 and omegas[-1] == pytest.approx(11.89, abs=0.005)


@pytest.mark.slow
def test_stationary_vector_drive_at_5_N_m_is_where_a_dynamic_run_settles(tmp_path):
    """The load stepped up at full speed (the straight solve fails here) ends where a
    dynamic run with the load ramped in settles: 11.918 against 11.919 rad/s (3-4 s mean)."""
    data = stationary_scene_data()
    data["contact"]["friction"] = "vector"
    data["pulley"][1]["load_torque"] = 5.0
    steady = sb.run(sb.Scene.from_dict(data), out=tmp_path / "steady")
    scene = sb.load_scene(ROOT / "examples" / "paper_belt_drive_ale.toml", overrides=[
        ("analysis.t_end", 4.0), ("analysis.output_every", 1000),
        ("pulley.driven.load_torque", {"times": [0.6, 1.0], "values": [0.0, 5.0]})])
    sb.run(scene, out=tmp_path / "dynamic")
    t, omega = np.loadtxt(tmp_path / "dynamic" / "history.csv", delimiter=",", skiprows=1,
                          usecols=_columns(tmp_path / "dynamic" / "history.csv",
                                           ("t", "driven.omega")), unpack=True)
    settled = omega[t >= 3.0].mean()
    assert steady.summary["pulleys"]["driven"]["omega"] == pytest.approx(settled, abs=3e-3)


def _columns(path, names):
    header = path.read_text().splitlines()[0].split(",")
    return [header.index(name) for name in names]
