"""Time integration of belts: order, energy, numerical dissipation, transport kinematics.

* (a) the trapezoidal rule (and the other members of the family) is second-order on a belt
  problem: a complex (travelling) mode of a moving string, against its exact solution;
* (b) free undamped vibration conserves kinetic + strain + gravity energy without drift;
* (c) generalised-alpha and HHT damp a stiff mode (omega h >> 1) by rho_inf per step;
* a free ring whose transport speed is ramped from 0 keeps its material at rest (the
  dv0/dt G_1 q term of transport.py): the mesh configuration turns backwards by s(t)/R;
* (e) the sign of the gyroscopic term: a pulse on a moving string splits into pulses at
  v0 + c and v0 - c (d'Alembert).

The dynamic run that starts in a stationary state and stays there (d) is in
tests/test_moving_examples.py (examples/moving_string_steady_run.toml).
"""
import numpy as np
import pytest
import scipy.linalg as sla

import skfem_belt as sb
from skfem_belt.solvers.dynamics import StepControl, integrate
from skfem_belt.solvers.schemes import BackwardEuler, Scheme

TIGHT = sb.NewtonSettings(tol=1e-13)
L, RHOA, EA, D = 1.0, 1.0, 1.0e4, 1.0e-3
EPS = D / L
N = EA * EPS
C_WAVE = np.sqrt(N / ((1 + EPS) * RHOA))      # transverse wave speed (reference coordinates)


def span_model(elements, EI, v0=None, gravity=None, loads=()):
    """Straight span pinned at both ends, the end moved by D (eps = D/L, N = EA eps)."""
    mesh = sb.BeltMesh.uniform(L, elements)
    return sb.BeltModel(mesh, sb.Section(EA=EA, EI=EI, rhoA=RHOA),
                        mesh.nodal_values(sb.line([0.0, 0.0], [L, 0.0])),
                        supports=[sb.Support(0, ("rx", "ry")),
                                  sb.Support(elements, ("rx", "ry"), (D, 0.0))],
                        gravity=gravity, loads=loads,
                        transport=None if v0 is None else sb.Transport.constant(v0))


# ---- (a) order of accuracy ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def moving_string_mode():
    """The first (complex, travelling) eigenmode of a string moving at v0 = c/2.

    q(t) = q_s + Re(z exp(lambda t)) solves the linearised equations exactly.  With the
    amplitude A = 1e-6 L the geometric nonlinearity adds an axial response of second order,
    O(A k) ~ 5e-7 of A, and changes the transverse motion at third order, O((A k)^2 EA/T).
    """
    v0 = 0.5 * C_WAVE
    model = span_model(20, 1e-7, v0=v0)
    qs = sb.solve_static(model, 1, settings=TIGHT, v0=v0).final
    _, mats = model.evaluate(qs, conditions=sb.Conditions(v0=v0), separate=True)
    K, C, M = (mats[k].toarray() for k in "KCM")
    n = K.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    lam, Z = sla.eig(A, B)
    k = np.argmin(np.where(lam.imag > 1e-6, np.abs(lam), np.inf))
    z = Z[:n, k] / np.abs(Z[:n, k]).max() * 1e-6 * L
    assert lam[k].imag == pytest.approx(np.pi * (C_WAVE**2 - v0**2) / (C_WAVE * L), rel=1e-6)
    return model, qs, lam[k], z


def run_mode(moving_string_mode, scheme, steps_per_period, periods=1.0):
    model, qs, lam, z = moving_string_mode
    period = 2 * np.pi / lam.imag
    h = period / steps_per_period
    states = []
    integrate(model, qs + (z).real, (lam * z).real, 0.0, periods * period, scheme,
              StepControl(h), TIGHT, observer=lambda s: states.append((s.index, s.t, s.q.copy())))
    return h, states


@pytest.mark.parametrize("scheme", [Scheme.trapezoidal(), Scheme.newmark(0.3, 0.6),
                                    Scheme.hht(0.7), Scheme.generalized_alpha(0.8),
                                    BackwardEuler()], ids=lambda s: s.name)
def test_stage_is_affine_in_the_unknown_with_the_jacobians_coefficients(scheme):
    """The integrator evaluates the stage as its value at q_{n+1} = q_n plus (cK, cC, cM)
    times q_{n+1} - q_n: for every scheme the stage's (q, v, a) must be affine in q_{n+1}
    with exactly the slopes ``coefficients`` gives the Jacobian."""
    rng = np.random.default_rng(3)
    q, v, a = rng.normal(size=(3, 5))
    h, t = 2.5e-3, 0.4

    def stage(q_new):
        return scheme.stage(q_new, *scheme.rates(q_new, q, v, a, h), q, v, a, t, h)

    at_q = stage(q)
    for change in rng.normal(size=(3, 5)) * 1e-4:
        moved = stage(q + change)
        for value, start, slope in zip(moved[:3], at_q[:3], scheme.coefficients(h)):
            assert value == pytest.approx(start + slope * change, rel=1e-9, abs=1e-9)
        assert moved[3] == at_q[3]


@pytest.mark.parametrize("scheme", [Scheme.trapezoidal(), Scheme.generalized_alpha(0.8),
                                    Scheme.hht(0.8)], ids=["trapezoidal", "genalpha0.8", "hht0.8"])
def test_second_order_convergence_on_a_moving_string_mode(moving_string_mode, scheme):
    """Max error over one period at 10, 20, 40, 80 steps per period: ratio -> 4.

    Measured (trapezoidal): errors 0.176, 0.046, 0.0117, 0.0029 of the amplitude, observed
    orders 1.93, 1.99, 2.00.  The asymptotic order must be in [1.9, 2.1].
    """
    model, qs, lam, z = moving_string_mode
    amplitude = np.abs(z).max()
    errors = []
    for steps in (10, 20, 40, 80):
        _, states = run_mode(moving_string_mode, scheme, steps)
        err = max(np.abs(q - qs - (z * np.exp(lam * t)).real).max() for _, t, q in states)
        errors.append(err / amplitude)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert 1.9 < orders[-1] < 2.1 and 1.8 < orders[-2] < 2.2
    assert errors[-1] < 0.01


def test_trapezoidal_rule_is_the_cayley_map_of_the_mode(moving_string_mode):
    """For a linear system the trapezoidal rule (beta = 1/4, gamma = 1/2) is the trapezoidal
    rule of the first-order form, so a mode advances by mu = (1 + lambda h/2)/(1 - lambda h/2)
    per step: q_n = q_s + Re(z mu^n) exactly but for the nonlinearity.  |mu| = 1: the numerical
    solution neither grows nor decays.  Measured over 40 steps: transverse DOFs (ry, dry)
    1.7e-9 of the amplitude (a third-order effect: 1.7e-7 at 10x the amplitude, 2.6e-11 at
    1/10, round-off); axial DOFs (rx, drx, zero in the mode) 4.8e-7, the second-order axial
    response of the string, proportional to the amplitude.
    """
    model, qs, lam, z = moving_string_mode
    h, states = run_mode(moving_string_mode, Scheme.trapezoidal(), 20, periods=2.0)
    mu = (1 + lam * h / 2) / (1 - lam * h / 2)
    assert abs(abs(mu) - 1) < 1e-12
    amplitude = np.abs(z).max()
    nodal = model.mesh.nodal_dofs
    transverse = np.isin(model.free, np.concatenate([nodal[1], nodal[3]]))
    assert np.abs(z[~transverse]).max() == 0.0
    errors = np.array([np.abs(q - qs - (z * mu**n).real) for n, _, q in states]) / amplitude
    assert errors[:, transverse].max() < 1e-8
    assert errors[:, ~transverse].max() < 2e-6


# ---- (b) energy --------------------------------------------------------------------------------

def test_energy_of_free_vibration_has_no_drift_over_10000_steps():
    """A tensioned beam-string (EI = 0.01, 4 elements, gravity) released at rest from its static
    state under a midspan load: total energy over 10^4 trapezoidal steps (40 per period of the
    first mode, ~250 periods).

    The vibration (midspan amplitude 4e-4 L about the 9.9e-3 L gravity sag) is weakly
    nonlinear, so the trapezoidal rule conserves energy only to its time-discretisation error
    (it is exact for quadratic energies; here the error scales with the amplitude): measured
    max |E - E0| = 6.5e-4 of the vibration energy at 40 steps per period and 1.8e-4 at 80
    (h^2); the linear trend over the 10^4 steps is 7.5e-7 of it: no drift.
    """
    ne, F = 4, 0.03
    gravity = (0.0, -1.0)
    loaded = span_model(ne, 0.01, gravity=gravity, loads=[sb.NodalLoad(ne // 2, (0.0, -F))])
    free = span_model(ne, 0.01, gravity=gravity)
    q0 = sb.solve_static(loaded, 4, settings=TIGHT).final
    qs = sb.solve_static(free, 4, settings=TIGHT).final
    zero = np.zeros(free.n)

    def energy(q, v):
        return free.energies(free.expand(q), free.expand_rate(v))

    E0, Es = sum(energy(q0, zero).values()), sum(energy(qs, zero).values())
    vibration = E0 - Es
    T = EA * D / (L + D)
    omega1 = np.pi / L * np.sqrt((T + 0.01 * np.pi**2 / L**2) / RHOA)
    h = 2 * np.pi / omega1 / 40
    times, values, kinetic = [], [], []

    def observer(step):
        parts = energy(step.q, step.v)
        times.append(step.t)
        values.append(sum(parts.values()))
        kinetic.append(parts["kinetic"])

    last = integrate(free, q0, zero, 0.0, 10000 * h, Scheme.trapezoidal(), StepControl(h), TIGHT,
                     observer=observer)
    assert last.index == 10000                       # no step was rejected
    deviation = (np.array(values) - E0) / vibration
    times = np.array(times)
    assert np.abs(deviation).max() < 1e-3
    slope = np.polyfit(times, deviation, 1)[0]
    assert abs(slope * times[-1]) < 2e-5
    tenth = len(deviation) // 10
    first, final = np.abs(deviation[:tenth]).max(), np.abs(deviation[-tenth:]).max()
    assert 0.9 < final / first < 1.1                 # a bounded oscillation, not growth
    # the motion really is a vibration of that energy: it passes through kinetic energy
    # (at most the vibration energy, nearly all of it when passing the static state, and
    # near zero at the turning points: a step lands within pi/40 of one, sin^2(pi/40) = 6e-3)
    assert 0.9 * vibration < max(kinetic) < 1.001 * vibration
    assert min(kinetic) < 1e-2 * vibration


# ---- (c) numerical dissipation of a stiff mode ----------------------------------------------

def amplification(rho_inf, family, Omega):
    """Spectral radius of one step for q'' + omega^2 q = 0 at Omega = omega h, from the
    published parameters (Chung & Hulbert 1993; Hilber, Hughes & Taylor 1977), written out
    here independently of ``Scheme``:  (1 - am) a1 + am a0 + Omega^2 ((1 - af) q1 + af q0) = 0,
    q1 = q0 + v0 + (1/2 - beta) a0 + beta a1,  v1 = v0 + (1 - gamma) a0 + gamma a1  (h = 1)."""
    if family == "trapezoidal":
        am, af = 0.0, 0.0
    elif family == "hht":
        am, af = 0.0, (1 - rho_inf) / (1 + rho_inf)
    else:
        am, af = (2 * rho_inf - 1) / (rho_inf + 1), rho_inf / (rho_inf + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (1 - am + af) ** 2
    A1 = np.array([[Omega**2 * (1 - af), 0, 1 - am], [1, 0, -beta], [0, 1, -gamma]])
    A0 = np.array([[-Omega**2 * af, 0, -am], [1, 1, 0.5 - beta], [0, 1, 1 - gamma]])
    return np.abs(np.linalg.eigvals(np.linalg.solve(A1, A0))).max()


@pytest.fixture(scope="module")
def stiff_mode():
    """The highest mode of a pre-stretched string (10 elements, EA = 1e4): the axial mode at
    omega = 6481 rad/s.  About the straight state a purely axial motion is exactly linear
    (eps = r'_x - 1, K = 0 while r'_y = 0), so the modal amplitude follows the scheme's linear
    recurrence exactly."""
    model = span_model(10, 1e-7)
    qs = sb.solve_static(model, 1, settings=TIGHT).final
    _, mats = model.evaluate(qs, separate=True)
    K, M = mats["K"].toarray(), mats["M"].toarray()
    w2, modes = sla.eigh(K, M)
    return model, qs, M, modes[:, -1], np.sqrt(w2[-1])


def modal_history(stiff_mode, scheme, h, amplitude, steps):
    model, qs, M, phi, omega = stiff_mode
    eta = [1.0]
    mass = phi @ M @ phi
    integrate(model, qs + amplitude * phi, np.zeros(model.n), 0.0, steps * h, scheme,
              StepControl(h), TIGHT,
              observer=lambda s: eta.append(phi @ M @ (s.q - qs) / (mass * amplitude)))
    return np.array(eta)


def spectral_radius(eta, floor=1e-5):
    """Largest root of the 3-term recurrence eta_{n+3} = c1 eta_{n+2} + c2 eta_{n+1} + c3 eta_n
    that any 3-state one-step scheme obeys (Cayley-Hamilton), fitted while |eta| > floor."""
    n = min(len(eta), int(np.argmax(np.abs(eta) < floor)) or len(eta))
    X = np.column_stack([eta[2:n - 1], eta[1:n - 2], eta[0:n - 3]])
    coef = np.linalg.lstsq(X, eta[3:n], rcond=None)[0]
    return np.abs(np.roots([1.0, -coef[0], -coef[1], -coef[2]])).max(), n


@pytest.mark.parametrize("family, rho_inf", [("generalized_alpha", 0.5), ("generalized_alpha", 0.8),
                                             ("hht", 0.5), ("hht", 0.8), ("trapezoidal", 1.0)])
def test_stiff_mode_is_damped_by_rho_inf_per_step(stiff_mode, family, rho_inf):
    """omega h = 3240: per step the stiff mode is multiplied by the spectral radius.

    The measured radius (fit of the modal amplitude history; measured 0.503561, 0.803539,
    0.800000, 0.999998 for generalised-alpha 0.5 (= HHT 0.5: alpha_m = 0 there), 0.8, HHT 0.8,
    trapezoidal) must equal the theoretical one at this omega h (0.503572, 0.803543, 0.800000,
    1) to 1e-4, and that is rho_inf up to the finite-omega h correction: for
    generalised-alpha it decays like (omega h)^(-2/3) (the three roots at infinity coincide),
    0.0036 at omega h = 3240 (0.017 at 324); HHT's is 2e-7.  Amplitude 1e-9 m: the first
    predictor q + h v + h^2 a/2 moves the nodes by (omega h)^2/2 * 1e-9 ~ 1e-2 of an element,
    safely away from folding (see the xfail test below).  A plain geometric mean of the
    per-step ratios would not do: the near-coincident roots make it 0.58 and 0.99 over steps
    10-20 for rho_inf = 0.5 and 0.8.
    """
    model, qs, M, phi, omega = stiff_mode
    h = 0.5
    scheme = Scheme.trapezoidal() if family == "trapezoidal" else getattr(Scheme, family)(rho_inf)
    eta = modal_history(stiff_mode, scheme, h, 1e-9, 30)
    measured, used = spectral_radius(eta)
    theory = amplification(rho_inf, family, omega * h)
    assert used >= 12
    assert measured == pytest.approx(theory, abs=1e-4)
    assert measured == pytest.approx(rho_inf, abs=5e-3)
    if family != "trapezoidal":
        # the amplitude really decays: after 12 steps at most (rho + 0.01)^12 times 12^2
        # (transient of the coincident roots)
        assert abs(eta[12]) < 144 * (rho_inf + 0.01) ** 12


def test_generalized_alpha_rho_0_annihilates_the_stiff_mode(stiff_mode):
    """rho_inf = 0: the amplification of a stiff mode is nilpotent at omega h -> oo (A^3 = 0,
    a 3x3 Jordan block: eta = 1, 0, 1/2, 0, 0, ...); at omega h = 3240 (theory: spectral
    radius 0.0046) the modal amplitude from the third step on is at round-off, measured
    1.4e-7, 1.9e-7, 4.9e-8 of the 1e-9 m start (1e-16 m)."""
    model, qs, M, phi, omega = stiff_mode
    eta = modal_history(stiff_mode, Scheme.generalized_alpha(0.0), 0.5, 1e-9, 8)
    assert amplification(0.0, "generalized_alpha", omega * 0.5) < 0.005
    assert np.abs(eta[3:]).max() < 1e-5
    assert abs(eta[2]) == pytest.approx(0.5, abs=1e-3)      # the Jordan transient A^2 != 0


def test_trapezoidal_step_does_not_fold_a_stiff_mode(stiff_mode):
    """Same stiff axial mode, omega h = 324, amplitude 1e-6 m (strain 1e-5): the trapezoidal
    rule is non-dissipative, |eta_n| <= 1.  Measured: eta_2 = 1.47e4 (the first predictor has
    r'_x in [-2.8, 8.6]; the second step converges, residual 7e-12 N, to r'_x in [-1.13,
    2.07]).  A predictor q_n + h v_n gives eta_n = (-0.99992)^n as it should."""
    eta = modal_history(stiff_mode, Scheme.trapezoidal(), 0.05, 1e-6, 6)
    assert np.abs(eta).max() < 1.0 + 1e-6


# ---- transport speed ramp: dv0/dt term ---------------------------------------------------------

def ring_model(transport, elements=40, R=1.0):
    mesh = sb.BeltMesh.uniform(2 * np.pi * R, elements, closed=True)
    return sb.BeltModel(mesh, sb.Section(EA=1e5, EI=1.0, rhoA=1.0),
                        mesh.nodal_values(sb.circle([0.0, 0.0], R)), K0=1.0 / R,
                        transport=sb.Transport(transport))


def ring_errors(model, function, dt, t_end, R=1.0):
    """Max over the run of the rotation error (mesh configuration vs the reference turned by
    -s(t)/R) and of the material speed |r_t + v0 r'|."""
    x = model.mesh.sample(4)
    f0 = model.fields(model.reference, x)
    angle0 = np.arctan2(f0["ry"], f0["rx"])
    worst = {"rotation": 0.0, "speed": 0.0, "speed_before": 0.0}

    def observer(step):
        f = model.fields(model.expand(step.q), x, model.expand_rate(step.v), step.t)
        turn = np.angle(np.exp(1j * (np.arctan2(f["ry"], f["rx"]) - angle0)))
        worst["rotation"] = max(worst["rotation"],
                                np.abs(turn + function.integral(step.t) / R).max())
        worst["speed"] = max(worst["speed"], f["speed"].max())
        if step.t < function.times[-1] - 1e-12:
            worst["speed_before"] = worst["speed"]

    integrate(model, model.initial(), np.zeros(model.n), 0.0, t_end, Scheme.trapezoidal(),
              StepControl(dt), sb.NewtonSettings(tol=1e-12), observer=observer,
              stops=model.breakpoints())
    return worst


def test_free_ring_with_speed_ramp_keeps_its_material_at_rest():
    """No supports, no gravity, v0 = 4 t (1/s^2) from rest: no force acts on the material, so
    it stays at rest and the mesh configuration turns by -s(t)/R, s = 2 t^2 (Transport.distance).

    Without the (dv0/dt) G_1 q term the material would be dragged to the speed v0 = 2 m/s.
    Rotation: error 2.7e-6 rad at dt = 4e-3 and 6.7e-7 at 2e-3 (second order, the same on 20 to
    80 elements).  Material speed: 3.4e-4 m/s at t = 0.5 (v0 = 2 m/s), the spatial error of the
    40-element circle (4.8e-3, 3.3e-4, 2.6e-5 on 20, 40, 80 elements), independent of dt.
    The ramp runs past t_end, so no kink of v0(t) is stepped over (see the xfail test below).
    """
    ramp = sb.PiecewiseLinear((0.0, 1.0), (0.0, 4.0))
    assert sb.Transport(ramp).distance(0.5) == pytest.approx(0.5)
    coarse = ring_errors(ring_model(ramp), ramp, 4e-3, 0.5)
    fine = ring_errors(ring_model(ramp), ramp, 2e-3, 0.5)
    assert coarse["rotation"] < 4e-6
    assert 3.5 < coarse["rotation"] / fine["rotation"] < 4.5
    assert coarse["speed"] < 5e-4 and fine["speed"] < 5e-4


def test_speed_ramp_with_a_kink_keeps_the_material_at_rest():
    """v0 from 0 to 2 m/s over 0.5 s, then constant: after the kink the material speed should
    stay at the spatial-error level of the ramp (measured 1.3e-4 m/s before t = 0.5).  Measured
    after the kink: 2.04e-3 m/s at dt = 1e-3 and 4.05e-3 at dt = 2e-3, = dt/2 * 4 m/s^2, and
    the rotation is off by 1e-3 rad (first order).  Integrating to the kink with the ramp's own
    rate and restarting there (a0 from the equations with the new rate) gives 2e-4 m/s and a
    second-order rotation error (6.9e-6, 1.7e-6, 4.4e-7 rad at dt = 4, 2, 1e-3)."""
    ramp = sb.PiecewiseLinear((0.0, 0.5), (0.0, 2.0))
    worst = ring_errors(ring_model(ramp), ramp, 2e-3, 0.6)
    assert worst["speed_before"] < 5e-4
    assert worst["speed"] < 5e-4


# ---- (e) d'Alembert on a moving string ----------------------------------------------------------

def test_pulse_on_a_moving_string_splits_at_v0_plus_and_minus_c():
    """y(x, 0) = f(x), material transverse velocity 0 (r_t,y = -v0 f'): the solution of
    y_tt + 2 v0 y_xt + (v0^2 - c^2) y_xx = 0 is f(x - (v0 + c) t)/2 + f(x - (v0 - c) t)/2.

    Gaussian f, width sigma = 0.02 L, amplitude 1e-3 sigma, at x0 = 0.4 L; v0 = 0.3 c; 100
    elements (5 per sigma); about 10 steps per passage of the fast pulse (h = sigma/(1.3 c)/10)
    up to t = 0.3 L/c, when the pulses are at 0.79 L and 0.19 L.  The peak speeds, fitted over
    the second half of the run, agree with v0 + c and v0 - c to 0.25 % and 0.07 % (the
    trapezoidal rule's phase lag, which falls 4x when h is halved); tolerance 1 %.  A reversed
    gyroscopic term would give c - v0 and -(c + v0): 0.46 c off.  The amplitudes are 1/2 to 0.1 %.
    """
    ne, sigma, x0 = 100, 0.02, 0.4
    v0 = 0.3 * C_WAVE
    model = span_model(ne, 1e-9, v0=v0)
    qs = sb.solve_static(model, 1, settings=TIGHT, v0=v0).final
    A = 1e-3 * sigma

    def f(x, derivative=0):
        u = (x - x0) / sigma
        g = A * np.exp(-0.5 * u**2)
        return (g, -u / sigma * g, (u**2 - 1) / sigma**2 * g)[derivative]

    mesh = model.mesh
    q, w = model.expand(qs), np.zeros(model.n_full)
    q[mesh.nodal_dofs[1]] += f(mesh.x)
    q[mesh.nodal_dofs[3]] += f(mesh.x, 1)
    w[mesh.nodal_dofs[1]] = -v0 * f(mesh.x, 1)
    w[mesh.nodal_dofs[3]] = -v0 * f(mesh.x, 2)
    t_end = 0.3 * L / C_WAVE
    h = sigma / (1.3 * C_WAVE) / 10
    xs = np.linspace(0.0, L, 4001)
    frames = []

    def observer(step):
        if step.t > 0.5 * t_end:
            frames.append((step.t, model.fields(model.expand(step.q), xs)["ry"]))

    integrate(model, q[model.free], w[model.free], 0.0, t_end, Scheme.trapezoidal(),
              StepControl(h), TIGHT, observer=observer)

    def peak(y, where):
        i = np.flatnonzero(where)[np.argmax(y[where])]
        a, b, c = y[i - 1:i + 2]
        return xs[i] + 0.5 * (a - c) / (a - 2 * b + c) * (xs[1] - xs[0]), b

    times = np.array([t for t, _ in frames])
    fast = np.array([peak(y, xs > x0 + v0 * t) for t, y in frames])
    slow = np.array([peak(y, xs < x0 + v0 * t) for t, y in frames])
    v_fast = np.polyfit(times, fast[:, 0], 1)[0]
    v_slow = np.polyfit(times, slow[:, 0], 1)[0]
    assert v_fast == pytest.approx(v0 + C_WAVE, rel=1e-2)
    assert v_slow == pytest.approx(v0 - C_WAVE, rel=1e-2)
    assert fast[-1, 1] == pytest.approx(0.5 * A, rel=1e-2)
    assert slow[-1, 1] == pytest.approx(0.5 * A, rel=1e-2)
    assert fast[-1, 0] == pytest.approx(x0 + (v0 + C_WAVE) * t_end, abs=0.2 * sigma)
    assert slow[-1, 0] == pytest.approx(x0 + (v0 - C_WAVE) * t_end, abs=0.2 * sigma)
