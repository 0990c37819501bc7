"""The step after a kink of a prescribed function (``integrate(..., stops=...)``).

A mass on a stiff damper that follows a prescribed velocity, x'' + (x' - u'(t)) / tau = 0,
tau = 1e-6 s, u' = 1 m/s up to t = 0.5 s and 0 after: the closed form after the kink is
x' = e^{-(t - 0.5) / tau} (the mass stops within microseconds) and x = x(0.5) + tau (1 - ...).
The acceleration just after the kink, -1e6 m/s^2, lasts microseconds; a scheme restarted from
it takes it for a whole step of 10 ms: the trapezoidal rule then gives x' = -1 m/s (the
damper's mode mapped to -1, undamped), and its error estimate is 8.3 times the unknown's
scale.  The loop takes that step again by backward Euler, L-stable and blind to the impulsive
acceleration: x' = 1e-4 m/s after it, x within 1e-10 m of the closed form.  Steps that resolve
the damper keep the scheme's own step.  On the paper's drive (1,000 elements) the same happens
where the driver's shift stops against the sticking belt.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from skfem_belt.solvers.dynamics import TIME_ERROR, StepControl, integrate
from skfem_belt.solvers.schemes import BackwardEuler, Scheme

TAU, KINK = 1e-6, 0.5


class Damper:
    """x'' + (x' - u'(t)) / TAU = 0 with u' = 1 up to KINK, 0 after (one unknown)."""

    dof_scale, force_scale = 1.0, 1.0

    @staticmethod
    def rate(t):
        return 1.0 if t <= KINK else 0.0      # a step that ends on the kink: the rate before

    def evaluate(self, q, v, a, t, coefficients=(1.0, 0.0, 0.0), jacobian=True, active=None):
        R = a + (v - self.rate(t)) / TAU
        if not jacobian:
            return R, None
        _, cC, cM = coefficients
        return R, sp.csr_matrix(np.array([[cC / TAU + cM]]))


def run(scheme, h, t0=0.0, t_end=0.53):
    """From x = t0, x' = 1 (the motion before the kink) at t0."""
    steps = []
    solution = integrate(Damper(), np.full(1, t0), np.ones(1), t0, t_end, scheme,
                         StepControl(h), observer=steps.append, stops=[KINK])
    return solution, steps


@pytest.mark.parametrize("scheme", [Scheme.trapezoidal(), Scheme.generalized_alpha(0.8)],
                         ids=["trapezoidal", "generalized_alpha"])
def test_an_impulsive_restart_is_taken_again_by_backward_euler(scheme):
    """The step after the kink is the backward Euler step: x' = 1 / (1 + h / tau), x to 1e-10.
    After it the schemes carry BE's remainder, x' ~ 1e-4 m/s (a = -100 m/s^2, consistent with
    the equation): the trapezoidal rule flips its sign every step (its damper mode maps to
    -1), generalised-alpha moves x by up to 3e-5 m while it damps it by rho_inf per step;
    asserted: |x'| < 2e-4 m/s and x within 1 % of the 10 mm the damper would have carried the
    mass in one step had it not stopped it."""
    h = 0.01
    solution, steps = run(scheme, h, t_end=0.6)
    assert solution.stats.rejections == {TIME_ERROR: 1}
    before = [s for s in steps if s.t <= KINK]
    assert before[-1].t == KINK and before[-1].q[0] == pytest.approx(KINK, abs=1e-12)
    after = [s for s in steps if s.t > KINK]
    assert after[0].v[0] == pytest.approx(1.0 / (1.0 + h / TAU), rel=1e-9)
    assert after[0].q[0] == pytest.approx(KINK + TAU, abs=1e-10)
    for s in after:             # closed form: x' = exp(-(t - KINK) / TAU) ~ 0, x = KINK + TAU
        assert abs(s.v[0]) < 2e-4
        assert s.q[0] == pytest.approx(KINK + TAU, abs=0.01 * h * 1.0)


def test_a_resolved_restart_stands():
    """Steps of 0.1 us resolve the damper: the scheme's own step after the kink stands, and
    the motion is the closed form to the trapezoidal rule's error, (h / tau)^3 / 12 per step
    (measured: x' within 3.1e-4 m/s, x within 3.1e-10 m over 30 steps; asserted 1e-3, 1e-9)."""
    h = 1e-7
    solution, steps = run(Scheme.trapezoidal(), h, t0=KINK - 1e-6, t_end=KINK + 3e-6)
    assert solution.stats.rejections == {}
    for s in steps:
        if s.t > KINK:
            exact = np.exp(-(s.t - KINK) / TAU)
            assert abs(s.v[0] - exact) < 1e-3
            assert s.q[0] == pytest.approx(KINK + TAU * (1.0 - exact), abs=1e-9)


def test_backward_euler_is_first_order_and_blind_to_the_incoming_acceleration():
    """On x'' = -x from (1, 0): the error after 1 s halves with the step (first order), and
    the step does not depend on the a it is given."""
    scheme = BackwardEuler()
    errors = []
    for h in (0.01, 0.005):
        q, v, a = np.ones(1), np.zeros(1), -np.ones(1)
        for _ in range(round(1.0 / h)):
            q_new = (q + h * v) / (1.0 + h * h)        # the step's equation, solved exactly
            v, a = scheme.rates(q_new, q, v, a + 1e6, h)
            q = q_new
        errors.append(abs(q[0] - np.cos(1.0)))
    assert 1.8 < errors[0] / errors[1] < 2.2


def test_the_paper_drive_on_1000_elements_steps_through_the_shift_stop(tmp_path):
    """The paper's drive on 1,000 elements, 0.06 s, run as a user runs it: the step after the
    driver's shift stops (t = 0.05 s) is retried by backward Euler once (stats: one time-error
    rejection), and no step's error estimate comes near the unknowns' scale (measured max
    0.0057; before the retry the step was accepted with 277, and the steps after it fell to
    1e-5 s: 88 steps against 51).  The driven omega agrees with the paper's 40-element mesh
    within 0.0062 rad/s over the run (asserted 0.02)."""
    scene = Path(__file__).resolve().parents[1] / "examples" / "paper_belt_drive_ale.toml"
    short = ["--set", "analysis.t_end=0.06", "--set", "analysis.output_every=1000"]
    histories = {}
    for label, extra in (("fine", ["--set", "mesh={elements=1000}"]), ("paper", [])):
        out = tmp_path / label
        done = subprocess.run([sys.executable, "-m", "skfem_belt.cli", "run", str(scene),
                               "--out", str(out)] + short + extra, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        histories[label] = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
        if label == "fine":
            summary = json.loads((out / "summary.json").read_text())
    assert summary["stats"]["rejections"].get(TIME_ERROR) == 1
    assert summary["time_error_max"] < 0.1
    assert summary["steps"] < 70
    fine, paper = histories["fine"], histories["paper"]
    assert fine["t"][-1] == pytest.approx(0.06)
    difference = fine["drivenomega"] - np.interp(fine["t"], paper["t"], paper["drivenomega"])
    assert np.abs(difference).max() < 0.02
