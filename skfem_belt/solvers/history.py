"""An observer of the time loop that keeps a row of named numbers per step, in memory."""
import numpy as np


class HistoryObserver:
    """Rows of ``row(step)`` (a dict name -> number) for every ``every``-th step.

    Pass it as ``integrate(..., observer=history)``; ``record(step)`` adds a row for any
    step (the last one of a run, say).  The first row fixes ``columns``; ``rows`` are tuples
    in that order, ``history[name]`` is a column as an array.
    """

    def __init__(self, row, every=1):
        if int(every) != every or every < 1:
            raise ValueError(f"every must be a positive whole number, got {every!r}")
        self.row, self.every = row, int(every)
        self.columns, self.rows = [], []

    def __call__(self, step):
        if step.index % self.every == 0:
            self.record(step)

    def record(self, step):
        """Add the row of ``step``; returns it as a dict."""
        values = self.row(step)
        if not self.columns:
            self.columns = list(values)
        elif values.keys() != set(self.columns):
            raise ValueError(f"step {step.index}: the row's names {sorted(values)} are not "
                             f"the history's columns {sorted(self.columns)}")
        self.rows.append(tuple(values[name] for name in self.columns))
        return values

    def __len__(self):
        return len(self.rows)

    def __getitem__(self, name):
        return np.array([r[self.columns.index(name)] for r in self.rows], dtype=float)
