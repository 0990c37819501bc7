"""Progress on a terminal: a tqdm bar with the simulated time, the step, its Newton
iterations and the time left.  Off a terminal (a log, a pipe, a sweep's worker) runs are quiet.
"""
import sys

from tqdm import tqdm


def on_terminal(quiet=False, stream=sys.stderr):
    return not quiet and stream.isatty()


def terminal_progress(quiet=False, stream=sys.stderr):
    """A ``TerminalProgress`` if ``stream`` is a terminal and not ``quiet``, else None."""
    return TerminalProgress(stream) if on_terminal(quiet, stream) else None


class TerminalProgress:
    """The ``progress`` of an analysis: called with messages (load steps, continuation), and
    ``time_step(step, t_end)`` after each time step, which drives the bar.  While the bar runs
    the time loop's own messages are dropped: the bar says the same."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.bar = stream, None

    def __call__(self, message):
        if self.bar is None:
            tqdm.write(message, file=self.stream)

    def time_step(self, step, t_end):
        if self.bar is None:
            # time left from the mean rate since the bar started (smoothing=0): steps cost
            # several times more where the contact changes than between, and a recent rate
            # made the estimate jump back and forth
            self.bar = tqdm(total=t_end, initial=step.t - step.h, file=self.stream,
                            smoothing=0.0,
                            bar_format="t = {n:.4g} of {total:.4g} s |{bar}| {elapsed} "
                                       "elapsed, {remaining} left{postfix}")
        self.bar.set_postfix_str(f"step {step.index}, {step.iterations} Newton iterations, "
                                 f"dt = {step.h:.3g} s", refresh=False)
        self.bar.update(step.t - self.bar.n)
        if step.t >= t_end:              # done: what the run prints next starts a new line
            self.close()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class CaseProgress:
    """A bar of a study's finished cases, with the last one's status: the ``progress`` of
    ``study.sweep``."""

    def __init__(self, total, stream=sys.stderr):
        self.bar = tqdm(total=total, unit="case", file=stream)

    def __call__(self, done, total, row):
        self.bar.update(1)
        self.bar.set_postfix_str(f"{row['case']}: {row['status']}"[:60])

    def close(self):
        self.bar.close()
