"""The progress bar's time left: steady where the cost of a step varies from step to step."""
import io
from types import SimpleNamespace

import pytest
import tqdm.std

from skfem_belt.progress import TerminalProgress


def test_time_left_follows_the_mean_rate_of_uneven_steps(monkeypatch):
    """Steps of 2.5 ms simulated time whose wall time alternates between 0.01 s and 0.3 s
    (a landing, a cut step): the time left is the rest of the run at the mean rate so far,
    within 10 %, not the rate of the last few steps."""
    clock = SimpleNamespace(now=0.0)
    monkeypatch.setattr(tqdm.std, "time", lambda: clock.now)
    progress = TerminalProgress(io.StringIO())
    t_end, h, estimates = 1.0, 2.5e-3, []
    for index in range(1, 200):
        clock.now += 0.3 if index % 5 == 0 else 0.01
        progress.time_step(SimpleNamespace(t=index * h, h=h, index=index, iterations=8), t_end)
        info = progress.bar.format_dict
        if index > 1:                   # the bar starts at the first step
            mean_rate = (info["n"] - info["initial"]) / info["elapsed"]
            estimates.append(((t_end - info["n"]) / (info["rate"] or mean_rate),
                              (t_end - info["n"]) / mean_rate))
    for shown, mean in estimates[20:]:
        assert shown == pytest.approx(mean, rel=0.1)
    progress.close()
