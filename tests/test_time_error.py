"""The time loop's estimate of its local error, the step control on it, and the warning of
oversized steps.

* On a linear oscillator (closed form: every step can be started from the exact motion) the
  estimate ``Step.error`` = (beta - 1/6) h^2 (a_{n+1} - a_n) is within a factor 3 of the true
  local error, for the trapezoidal rule and generalised-alpha, and backward Euler's (the step
  after an impulsive kink) h^2 a_{n+1} / 2 too;
* ``TimeErrorControl`` keeps every step's estimate under its tolerance and the true local
  errors near it, with steps that grow where the motion allows;
* the paper's belt drive (0.2 s) warns of steps of 5, 10, 20 and 50 ms (driven-omega errors of
  0.06-0.53 rad/s over 1 s, issue 9), not of the scene's 2.5 ms; every summary has "warnings".
"""
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.analyses.common import newton_settings
from skfem_belt.analyses.dynamic import make_scheme, step_control, watched_groups
from skfem_belt.build import build_model
from skfem_belt.solvers.dynamics import TIME_ERROR, StepControl, TimeErrorControl, integrate
from skfem_belt.solvers.newton import SolverError
from skfem_belt.solvers.oversized_steps import OversizedSteps
from skfem_belt.solvers.schemes import BackwardEuler, Scheme

from helpers import Oscillators

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
OMEGA = 2.0


def exact(t):
    """x = cos(OMEGA t): (x, x', x'')."""
    return (np.array([np.cos(OMEGA * t)]), np.array([-OMEGA * np.sin(OMEGA * t)]),
            np.array([-OMEGA**2 * np.cos(OMEGA * t)]))


def one_step(scheme, t, h):
    """The step from the exact state at t: (its error estimate, its true local error)."""
    q, v, a = exact(t)
    solution = integrate(Oscillators(OMEGA), q, v, t, t + h, scheme, StepControl(h), a0=a)
    return solution.error[0], solution.q[0] - exact(t + h)[0][0]


@pytest.mark.parametrize("scheme", [Scheme.trapezoidal(), Scheme.generalized_alpha(0.8),
                                    BackwardEuler()],
                         ids=["trapezoidal", "generalized_alpha", "backward_euler"])
def test_estimate_tracks_the_true_local_error_of_an_oscillator(scheme):
    """Within a factor 3 (backward Euler's h^2 a_{n+1} / 2: measured 0.6-1.13 at every start
    phase; the second-order schemes' away from the zeros of their leading term)."""
    h = 0.02
    # start phases away from the zeros of x''' = OMEGA^3 sin(OMEGA t), where the leading
    # term of the error vanishes and the next one takes over
    starts = np.linspace(0.0, 2 * np.pi / OMEGA, 24, endpoint=False)
    starts = starts[np.abs(np.sin(OMEGA * starts)) > 0.5]
    for t in starts:
        estimate, true = one_step(scheme, t, h)
        assert 1 / 3 <= abs(estimate / true) <= 3, (t, estimate, true)


def test_time_error_control_meets_its_tolerance():
    tolerance = 1e-6
    control = TimeErrorControl(0.5, tolerance=tolerance)
    q0, v0, a0 = exact(0.0)
    steps = []
    integrate(Oscillators(OMEGA), q0, v0, 0.0, 3.0, Scheme.trapezoidal(), control,
              observer=steps.append, a0=a0)
    starts = [(0.0, q0, v0)] + [(s.t, s.q, s.v) for s in steps[:-1]]
    for (t, q, v), step in zip(starts, steps):
        assert step.time_error <= tolerance
        # the true local error of the step: the exact motion from where it started
        x = q[0] * np.cos(OMEGA * step.h) + v[0] / OMEGA * np.sin(OMEGA * step.h)
        assert abs(step.q[0] - x) <= 3 * tolerance
    h = np.array([s.h for s in steps[:-1]])        # the last one lands on t_end
    assert h.max() > 1.5 * h.min()                 # longer steps where x''' is small


def test_steps_are_sized_for_the_tolerance_within_shrink_and_grow():
    control = TimeErrorControl(1.0, tolerance=1e-6)
    assert control.dt_max == 100.0
    too_large = SimpleNamespace(h=1.0, time_error=1.25e-6)
    assert control.reason_to_reject(too_large) == TIME_ERROR
    assert control.reject(1.0, TIME_ERROR) == pytest.approx(0.8 * 0.8 ** (1 / 3))
    far_too_large = SimpleNamespace(h=1.0, time_error=1e-3)
    control.reason_to_reject(far_too_large)
    assert control.reject(1.0, TIME_ERROR) == 0.5                 # at most by ``shrink``
    small = SimpleNamespace(h=1.0, time_error=1e-9)
    assert control.reason_to_reject(small) == ""
    assert control.accept(1.0, small) == 2.0                      # at most by ``grow``
    with pytest.raises(ValueError):
        TimeErrorControl(1.0, tolerance=0.0)


PAPER = ["analysis.t_end=0.2", "analysis.output_every=1000"]


def test_the_scenes_step_on_the_paper_drive_gives_no_warning(tmp_path):
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml", PAPER)
    sb.run(scene, out=tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["warnings"] == []
    assert summary["time_error_max"] > 0.0
    header = (tmp_path / "history.csv").read_text().splitlines()[0].split(",")
    assert "time_error" in header


@pytest.mark.parametrize("dt", [10e-3, 20e-3, 50e-3])
def test_oversized_steps_on_the_paper_drive_warn(dt):
    """The watch as ``run_dynamic`` sets it up, on the loop alone (no output files), over
    0.2 s.  (dt = 5 ms sits at the threshold over 0.2 s, 0.99 % of the displacement's range;
    over the whole 1 s run it warns, 0.064 rad/s off the converged omega: the hard-case test
    "large step dt = 5 ms" in tests/test_hard_cases.py.)  Steps this long may also stop the
    run (50 ms: Newton fails at 0.18 s at every step down to dt_min); the warning is due
    either way, as ``run_dynamic`` writes it beside the failure."""
    scene = sb.load_scene(EXAMPLES / "paper_belt_drive_ale.toml", PAPER + [f"analysis.dt={dt}"])
    model = build_model(scene)
    analysis = scene["analysis"]
    q0, v0 = model.initial(), np.zeros(model.n)
    watch = OversizedSteps(watched_groups(model), q0, v0)
    try:
        integrate(model, q0, v0, 0.0, analysis["t_end"], make_scheme(analysis),
                  step_control(analysis), newton_settings(analysis), observer=watch,
                  stops=model.breakpoints())
    except SolverError as err:
        assert "dt_min" in str(err) and dt >= 20e-3
    assert any("the belt's displacement" in w for w in watch.warnings())


def test_every_analysis_has_a_warnings_list(tmp_path):
    out = tmp_path / "static"
    sb.run(sb.load_scene(EXAMPLES / "cantilever_tip_load.toml"), out=out)
    assert json.loads((out / "summary.json").read_text())["warnings"] == []
