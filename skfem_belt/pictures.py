"""The pictures of a dynamic run (omega.png, profile.png, belt.png), drawn by a helper process
that imports the plotting libraries while the run computes.

Importing matplotlib takes a good part of a second of the paper drive's command, and its time
loop keeps one core busy.  So ``skfem-belt run`` of a dynamic scene starts a
helper process first (``Painter.with_helper``), which imports them on the other core, warms
them up and waits; once the run has written its files, the helper draws from them, as
``skfem-belt plot`` would.  A run from Python (``skfem_belt.run``, a study's many scenes in
one process, which imports the libraries once) draws in its own process, and so does a run
whose helper failed or is late: the pictures are drawn either way.

The helper runs in a session of its own, so that Ctrl-C (which stops the run after its last
step, pictures included) does not reach it; it ends when its input closes, so a run that is
killed leaves no helper behind.
"""
import json
import subprocess
import sys

import numpy as np

DRAWING_TIME = 120.0    # s: a helper that has not drawn by then is killed (and the run draws)
LIBRARIES = ("matplotlib.figure", "matplotlib.backends.backend_agg",
             "matplotlib.collections", "meshio", "skfem_belt.plots")


def draw(out, t, pulleys):
    """The plots of the run's files in folder ``out`` (``plots.plot_files``: profile.png at
    time t, omega.png of the ``pulleys``, (name, centre) pairs) and belt.png."""
    from .plots import belt_picture, plot_files
    plot_files(out, t, pulleys)
    belt_picture(out, [name for name, _ in pulleys])


class Painter:
    """Draws a run's pictures (``draw``): in this process, or by the helper process that
    ``with_helper`` starts (a command that runs one scene: the process has no plotting
    libraries yet and gains nothing from importing them itself); ``close`` ends a helper
    that was not used."""

    def __init__(self, helper=None):
        self.helper = helper

    @classmethod
    def with_helper(cls, command=None):
        if command is None and all(name in sys.modules for name in LIBRARIES):
            return cls()
        try:
            return cls(subprocess.Popen(
                command or [sys.executable, "-m", "skfem_belt.pictures"],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                text=True, start_new_session=True))
        except OSError:
            return cls()

    def draw(self, out, t, pulleys):
        helper, self.helper = self.helper, None
        if helper is not None:
            job = {"out": str(out), "t": t,
                   "pulleys": [[name, [float(c) for c in centre]] for name, centre in pulleys]}
            try:
                helper.communicate(json.dumps(job), timeout=DRAWING_TIME)
                if helper.returncode == 0:
                    return
            except (subprocess.TimeoutExpired, OSError):
                helper.kill()
                helper.wait()
        draw(out, t, pulleys)

    def close(self):
        helper, self.helper = self.helper, None
        if helper is not None:
            helper.kill()
            helper.wait()


def _warm_up():
    """What the first picture of a process costs beyond the imports (fonts, the colour
    bar's first draw): paid while the run computes."""
    import io

    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    figure = Figure(figsize=(2, 2))
    axes = figure.subplots()
    lines = LineCollection([[(0.0, 0.0), (1.0, 1.0)]], cmap="viridis")
    lines.set_array(np.array([0.5]))
    axes.add_collection(lines)
    figure.colorbar(lines, ax=axes, label="N")
    axes.set_xlabel("x [m]")
    figure.savefig(io.BytesIO(), format="png")


def _helper():
    for name in LIBRARIES:
        __import__(name)
    _warm_up()
    text = sys.stdin.read()
    if not text:                          # the run ended without pictures
        return 0
    job = json.loads(text)
    draw(job["out"], job["t"], [(name, centre) for name, centre in job["pulleys"]])
    return 0


if __name__ == "__main__":
    sys.exit(_helper())
