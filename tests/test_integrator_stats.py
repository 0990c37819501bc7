"""The time integrator's interfaces: its statistics, the step-size controller, the history.

A toy problem that is not a belt (uncoupled linear oscillators x'' + omega^2 x = 0) drives
``integrate``: for a linear system the trapezoidal rule is the Cayley map of the first-order
form, y_{n+1} = (I - h A/2)^-1 (I + h A/2) y_n, a closed form for any sequence of steps, so
the integrator is checked to round-off whatever steps a controller picks.  The statistics are
checked against what the observers saw; times only for being non-negative and adding up to at
most the wall time (never their size).
"""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.cli import main
from skfem_belt.solvers.dynamics import NEWTON_FAILED, Solution, Stats, StepControl, integrate
from skfem_belt.solvers.history import HistoryObserver
from skfem_belt.solvers.schemes import Scheme

from helpers import Oscillators

OMEGA = np.array([1.0, 3.0, 7.0])
X0, V0 = np.array([1.0, 0.5, -0.2]), np.array([0.0, 1.0, 0.3])
PERIOD = 2 * np.pi / OMEGA[0]


def cayley(steps):
    """(x, v) after trapezoidal steps of the given lengths, in closed form."""
    x, v = X0.copy(), V0.copy()
    for h in steps:
        for i, w in enumerate(OMEGA):
            A = np.array([[0.0, 1.0], [-w**2, 0.0]])
            I = np.eye(2)
            x[i], v[i] = np.linalg.solve(I - 0.5 * h * A, (I + 0.5 * h * A) @ [x[i], v[i]])
    return x, v


def history():
    return HistoryObserver(lambda s: {"t": s.t, "h": s.h, "iterations": s.iterations,
                                      "x0": s.q[0]})


def assert_times_add_up(stats):
    w = stats.work
    times = (w.assembly_time, w.factorization_time, w.solve_time, stats.observer_time)
    assert min(times) >= 0.0
    assert sum(times) <= stats.wall_time


def test_stats_add_up_and_the_steps_are_the_closed_form():
    observed = history()
    sol = integrate(Oscillators(OMEGA), X0, V0, 0.0, PERIOD, Scheme.trapezoidal(),
                    StepControl(PERIOD / 40), observer=observed)
    assert isinstance(sol, Solution) and sol.t == pytest.approx(PERIOD)
    stats, w = sol.stats, sol.stats.work
    assert stats.steps == len(observed) == 40 == sol.index
    assert stats.rejected_steps == 0 and stats.rejections == {}
    assert w.iterations == observed["iterations"].sum() > 0
    assert w.factorizations <= w.jacobians <= w.evaluations
    # linear: every step takes one iteration, and the simplified Newton correction with its
    # factors (one more solve) ends it; the initial acceleration factorises and solves once
    assert w.iterations == stats.steps
    assert w.factorizations == w.iterations + 1
    assert w.solves == w.iterations + stats.steps + 1
    assert_times_add_up(stats)
    x, v = cayley(np.diff(np.concatenate(([0.0], observed["t"]))))
    assert np.abs(sol.q - x).max() < 1e-10 and np.abs(sol.v - v).max() < 1e-10
    # and the closed form of the slowest oscillator itself, to the scheme's phase error
    # (omega h)^2 / 12 per radian
    exact = X0[0] * np.cos(OMEGA[0] * PERIOD) + V0[0] / OMEGA[0] * np.sin(OMEGA[0] * PERIOD)
    assert abs(sol.q[0] - exact) < (OMEGA[0] * PERIOD / 40) ** 2 / 12 * 2 * np.pi * abs(X0[0])


class RejectOnce(StepControl):
    """The default control, made to refuse the first attempt at step ``index``."""

    def __init__(self, dt, index):
        super().__init__(dt)
        self.index, self.refused = index, []

    def reason_to_reject(self, step):
        if step.index == self.index and not self.refused:
            self.refused.append(step)
            return "forced"
        return ""


def test_a_rejected_step_is_counted_and_retried_shorter():
    observed = history()
    control = RejectOnce(PERIOD / 20, index=3)
    sol = integrate(Oscillators(OMEGA), X0, V0, 0.0, PERIOD, Scheme.trapezoidal(), control,
                    observer=observed)
    stats = sol.stats
    assert stats.rejections == {"forced": 1} and stats.rejected_steps == 1
    assert stats.steps == len(observed)
    assert observed["h"][2] == pytest.approx(0.5 * observed["h"][1])   # halved after it
    # the rejected attempt's Newton iterations are work done too
    refused = control.refused[0].iterations
    assert refused > 0
    assert stats.work.iterations == observed["iterations"].sum() + refused
    x, v = cayley(observed["h"])
    assert np.abs(sol.q - x).max() < 1e-10


def test_newton_failures_shrink_the_step_until_dt_min_and_the_error_keeps_the_stats():
    """One Newton iteration never passes the update test: every attempt fails; the step
    halves from dt to below dt_min = 1e-4 dt (14 halvings).  A caller's own ``Stats`` is
    the one counted into."""
    stats = Stats()
    with pytest.raises(sb.SolverError, match="dt_min") as info:
        integrate(Oscillators(OMEGA), X0, V0, 0.0, PERIOD, Scheme.trapezoidal(),
                  StepControl(PERIOD / 20), sb.NewtonSettings(max_iterations=1), stats=stats)
    last = info.value.last
    assert isinstance(last, Solution) and last.t == 0.0 and last.stats is stats
    assert last.stats.steps == 0
    assert last.stats.rejections == {NEWTON_FAILED: 14}
    assert last.stats.work.iterations == 14
    assert_times_add_up(last.stats)


class Growing:
    """A step-size controller of its own (not a ``StepControl``): steps grow by 10 %."""

    dt_min = 1e-9

    def first_step(self):
        return PERIOD / 200

    def reason_to_reject(self, step):
        return ""

    def accept(self, h, step):
        return 1.1 * h

    def reject(self, h, reason):
        return 0.5 * h


def test_a_controller_of_its_own_drives_the_loop():
    observed = history()
    sol = integrate(Oscillators(OMEGA), X0, V0, 0.0, PERIOD, Scheme.trapezoidal(), Growing(),
                    observer=observed)
    h = observed["h"]
    assert h[1:-1] == pytest.approx(1.1 * h[:-2])            # the last lands on t_end
    assert observed["t"][-1] == pytest.approx(PERIOD) and sol.stats.steps == len(h)
    x, v = cayley(h)
    assert np.abs(sol.q - x).max() < 1e-10 and np.abs(sol.v - v).max() < 1e-10


def test_history_observer_keeps_every_nth_row():
    observed = HistoryObserver(lambda s: {"index": s.index, "x": s.q[1]}, every=3)
    sol = integrate(Oscillators(OMEGA), X0, V0, 0.0, PERIOD, Scheme.trapezoidal(),
                    StepControl(PERIOD / 10), observer=observed)
    assert observed.columns == ["index", "x"]
    assert list(observed["index"]) == [3, 6, 9]
    assert observed.rows[-1] == (9, observed["x"][-1])
    observed.record(sol)
    assert len(observed) == 4 and observed["x"][-1] == sol.q[1]
    changing = HistoryObserver(lambda s: {"index": s.index} if s.index < 2 else {"other": 0.0})
    with pytest.raises(ValueError, match="columns"):
        integrate(Oscillators(OMEGA), X0, V0, 0.0, PERIOD, Scheme.trapezoidal(),
                  StepControl(PERIOD / 10), observer=changing)

def test_a_dynamic_run_writes_its_stats_to_the_summary(tmp_path):
    scene = Path(__file__).resolve().parents[1] / "examples" / "moving_string_steady_run.toml"
    out = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    stats = summary["stats"]
    for key in ("steps", "rejected_steps", "newton_iterations", "jacobians", "factorizations",
                "solves", "assembly_time_s", "factorization_time_s", "solve_time_s",
                "wall_time_s"):
        assert key in stats
    with open(out / "history.csv") as f:
        rows = list(csv.DictReader(f))
    assert stats["steps"] == summary["steps"] == len(rows) - 1        # the first row is t = 0
    assert stats["rejected_steps"] == 0
    assert stats["newton_iterations"] == sum(int(float(r["newton_iterations"])) for r in rows)
    assert stats["factorizations"] <= stats["jacobians"]
    parts = (stats["assembly_time_s"] + stats["factorization_time_s"] + stats["solve_time_s"]
             + stats["observer_time_s"])
    assert parts <= stats["wall_time_s"] <= summary["wall_time_s"]
