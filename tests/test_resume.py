"""``run --resume`` continues with the steps the uninterrupted run takes (issue 10).

The step-size controller's state after the last accepted step, the step it proposes next and
its streak of steps that succeeded, goes into state.npz beside the scheme's acceleration, so a
run stopped (Ctrl-C) and resumed repeats the uninterrupted run's step sequence, not only its
end state.  Both controllers: ``StepControl`` growing the step (dt_max > dt, doubled after
every 4 steps) and ``TimeErrorControl`` ([analysis] time_tolerance), whose next step is sized
from the last step's error estimate and is not the step taken.
"""
import csv
import os
import signal
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.analyses.common import RunInterrupted

ROOT = Path(__file__).resolve().parents[1]
SPAN = ROOT / "benchmarks" / "hard" / "moving_span.toml"     # a moving span started at rest
MOVING = {"transport.v0": 1.0, "analysis.kind": "dynamic", "analysis.t_end": 0.04,
          "analysis.scheme": "newmark"}


class StopAt:
    """A progress callback that presses Ctrl-C (SIGINT to this process) after step ``at``."""

    def __init__(self, at):
        self.at = at

    def __call__(self, message):
        pass

    def time_step(self, step, t_end):
        if step.index == self.at:
            os.kill(os.getpid(), signal.SIGINT)


def steps(out):
    with open(out / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["t"]), float(r["dt"])] for r in rows])


@pytest.mark.parametrize("control", [
    {"analysis.dt": 0.001, "analysis.dt_max": 0.004},
    {"analysis.dt": 0.001, "analysis.time_tolerance": 1e-2},
], ids=["growing steps", "time tolerance"])
def test_resumed_run_takes_the_uninterrupted_runs_steps(tmp_path, control):
    scene = sb.load_scene(SPAN, overrides=list({**MOVING, **control}.items()))
    whole = sb.run(scene, out=tmp_path / "whole")
    reference = steps(tmp_path / "whole")
    assert np.unique(np.round(reference[1:, 1], 12)).size > 2     # the steps do vary

    with pytest.raises(RunInterrupted):
        sb.run(scene, out=tmp_path / "resumed", progress=StopAt(3))
    stopped = steps(tmp_path / "resumed")
    assert len(stopped) == 4                                      # t = 0 and 3 steps
    resumed = sb.run(scene, out=tmp_path / "resumed", resume=True)
    sequence = steps(tmp_path / "resumed")
    assert sequence.shape == reference.shape
    np.testing.assert_allclose(sequence, reference, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resumed.q, whole.q, rtol=0, atol=1e-12)
