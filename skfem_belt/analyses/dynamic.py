"""Dynamic analysis: Newton-Newmark (generalised-alpha family) time stepping with output."""
import numpy as np

from ..build import node_of
from ..output import CsvAppender, PvdSeries, scene_mesh, write_vtu
from ..plots import plot_profile, plot_pulleys, render
from ..schema import SceneError
from ..solvers.dynamics import StepControl, integrate
from ..solvers.newton import SolverError
from ..solvers.schemes import Scheme
from ..solvers.statics import solve_static
from .common import (Clock, Result, finish, load_state, newton_settings, output_dir,
                     write_state)
from .stationary import stationary_state


def make_scheme(analysis):
    name = analysis["scheme"]
    try:
        if name == "trapezoidal":
            return Scheme.trapezoidal()
        if name == "newmark":
            return Scheme.newmark(analysis["beta"], analysis["gamma"])
        if name == "hht":
            return Scheme.hht(analysis["rho_inf"])
        return Scheme.generalized_alpha(analysis["rho_inf"])
    except ValueError as err:
        raise SceneError(f"analysis.scheme = \"{name}\": {err}") from None


def initial_state(scene, model, progress=None):
    """(q, v) on the free DOFs from ``[analysis] initial``, and a note for the summary."""
    analysis = scene["analysis"]
    kind = analysis["initial"]
    zero = np.zeros(model.n)
    if kind == "rest":
        return model.initial(), zero, {}
    if kind == "file":
        q, v = load_state(analysis["initial_state"], model)
        return q, v, {"initial_state": analysis["initial_state"]}
    if kind == "static":
        try:
            path = solve_static(model, analysis["load_steps"], settings=newton_settings(analysis),
                                v0=0.0, progress=progress)
        except SolverError as err:
            raise SolverError(f"initial static state: {err}", last=None) from None
        return path.final, zero, {"initial_newton_iterations": path.newton_iterations}
    v0 = model.speed(0.0)[0]
    z, info, failure = stationary_state(scene, model, v0, progress)
    if failure:
        raise SolverError(f"initial stationary state: {failure}", last=None)
    q, v = model.split_stationary(z)
    return q, v, {"initial_newton_iterations": info["newton_iterations"]}


class Recorder:
    """Writes history.csv after every step and a .vtu frame (in a .pvd series) every N steps."""

    def __init__(self, out, scene, model):
        self.out, self.model = out, model
        self.every = scene["analysis"]["output_every"]
        self.history_every = scene["analysis"]["history_every"]
        self.points = scene["output"]["vtu_points_per_element"]
        self.probes = [(p["name"], self._probe_x(p, model), p["quantities"])
                       for p in scene["probe"]]
        self.frames = out / "frames"
        self.frames.mkdir(exist_ok=True)
        self.series = PvdSeries(out / "belt.pvd")
        self.history = None
        self.last_row = None
        self.steps = 0
        self.iterations = 0

    @staticmethod
    def _probe_x(probe, model):
        at = probe["at"]
        mesh = model.mesh
        if at == "start":
            return mesh.x[0]
        if at == "end":
            return mesh.x[node_of(f"probe {probe['name']}.at", "end", mesh)]
        if not mesh.closed and at > mesh.length * (1 + 1e-12):
            raise SceneError(f"probe {probe['name']}.at = {at}: beyond the belt end "
                             f"({mesh.length:g} m)")
        return at

    def row(self, t, q_full, v_full, h, iterations):
        energies = self.model.energies(q_full, v_full, t)
        row = {"t": t, "dt": h, "newton_iterations": iterations}
        row.update({f"{k}_energy": v for k, v in energies.items()})
        row["belt_angular_momentum"] = self.model.angular_momentum(q_full, v_full, t)
        row["tangential_displacement"] = self.model.tangential_displacement(q_full)
        row.update(self.model.term_history(q_full, v_full, t))
        for name, x, quantities in self.probes:
            f = self.model.fields(q_full, np.array([x]), v_full, t)
            row.update({f"{name}.{qty}": f[qty][0] for qty in quantities})
        return row

    def __call__(self, step):
        self.steps = step.index
        self.iterations += step.iterations
        self._record(step, step.index % self.history_every == 0, step.index % self.every == 0)

    def finish(self, step):
        """The last state goes into history.csv and the .pvd series if it is not there yet."""
        self._record(step, self.last_row != step.t,
                     bool(self.series.frames) and self.series.frames[-1][0] != step.t)

    def _record(self, step, history, frame):
        if not (history or frame):
            return
        q_full = self.model.expand(step.q)
        v_full = self.model.expand_rate(step.v)
        if history:
            row = self.row(step.t, q_full, v_full, step.h, step.iterations)
            if self.history is None:
                self.history = CsvAppender(self.out / "history.csv", row)
            self.history.append(row)
            self.last_row = step.t
        if frame:
            self.frame(step.t, q_full, v_full)

    def frame(self, t, q_full, v_full):
        path = self.frames / f"belt_{len(self.series.frames):05d}.vtu"
        write_vtu(path, scene_mesh(self.model, q_full, v_full, t, self.points))
        self.series.add(t, path.relative_to(self.out))

    def close(self):
        if self.history is not None:
            self.history.close()


def run_dynamic(scene, model, out=None, progress=None):
    analysis = scene["analysis"]
    out = output_dir(scene, out)
    clock = Clock()
    scheme = make_scheme(analysis)
    try:
        control = StepControl(analysis["dt"], analysis.get("dt_min"), analysis.get("dt_max"))
    except ValueError as err:
        raise SceneError(f"analysis.dt: {err}") from None
    settings = newton_settings(analysis)
    summary = {"kind": "dynamic", "scheme": scheme.name, "alpha_m": scheme.alpha_m,
               "alpha_f": scheme.alpha_f, "beta": scheme.beta, "gamma": scheme.gamma}
    recorder = Recorder(out, scene, model)
    failure, last = None, None
    try:
        q0, v0, note = initial_state(scene, model, progress)
        summary.update(note)
        last = _Start(q0, v0)
        recorder(last)
        last = integrate(model, q0, v0, 0.0, analysis["t_end"], scheme, control, settings,
                         observer=recorder, stops=model.breakpoints(), progress=progress)
    except SolverError as err:
        failure = str(err)
        last = err.last if err.last is not None else last
    finally:
        if last is not None:
            recorder.finish(last)
        recorder.close()
    if last is None:                                   # the initial state could not be found
        last = _Start(model.initial(), np.zeros(model.n))
    q_full, v_full = model.expand(last.q), model.expand_rate(last.v)
    summary.update({"converged": failure is None, "t": last.t, "steps": recorder.steps,
                    "newton_iterations": recorder.iterations, "wall_time_s": clock.elapsed})
    if failure:
        summary["error"] = failure
    summary["scene"] = scene.data
    nodes, profile = write_state(out, scene, model, q_full, v_full, last.t,
                                 extra_columns=("speed",))
    _pictures(out, scene, model, q_full, v_full, last.t, profile)
    result = Result("dynamic", failure is None, summary, model, q_full, v_full, nodes=nodes,
                    profile=profile, out=out, extra={"history": out / "history.csv"})
    return finish(out, result, failure)


def _pictures(out, scene, model, q_full, v_full, t, profile):
    """omega.png (pulleys), profile.png (along the belt) and belt.png (pyvista)."""
    names = [p["name"] for p in scene["pulley"]]
    if names and (out / "history.csv").exists():
        plot_pulleys(out / "omega.png", out / "history.csv", names)
    plot_profile(out / "profile.png", profile)
    render(str(out / "belt.png"), scene_mesh(model, q_full, v_full, t))


class _Start:
    """The initial state, recorded like a step (t = 0, no step taken)."""

    def __init__(self, q, v):
        self.t, self.q, self.v, self.h, self.iterations, self.index = 0.0, q, v, 0.0, 0, 0
