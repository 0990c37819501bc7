"""Dynamic analysis: Newton-Newmark (generalised-alpha family) time stepping with output."""

import numpy as np

from .. import diagnostics
from ..adapt import AdaptSettings, adapt, model_on_nodes
from ..balance import ENERGY_GAIN, EnergyBalance, EnergyGuard
from ..beltpath import read_mesh
from ..build import node_of
from ..contact import RollContact
from ..pulleys import Pulleys
from ..drift import ContactDriftWatch, DriftControl
from ..landings import LandingWatch
from ..output import CsvAppender, PvdSeries, scene_parts, write_parts
from ..pictures import Painter
from ..plots import scene_pulleys
from ..schema import Problems, SceneError
from ..solvers.dynamics import (NonFiniteState, Stats, Step, StepControl, TimeErrorControl,
                               integrate)
from ..solvers.history import HistoryObserver
from ..solvers.newton import SolverError, Work
from ..solvers.oversized_steps import POSITION, RATE, OversizedSteps
from ..solvers.schemes import Scheme
from ..solvers.statics import solve_static
from ..terms.base import UserCodeFailure
from .common import (Clock, OutputFolderError, Result, finish, load_state, newton_settings,
                     non_finite_message, save_state, stop_on_interrupt, warn, write_state)
from .static import StaticProblem
from .stationary import StationaryProblem, stationary_state, target_speed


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


def step_control(analysis):
    """``StepControl``, or with ``time_tolerance`` a ``TimeErrorControl``."""
    steps = (analysis["dt"], analysis.get("dt_min"), analysis.get("dt_max"))
    try:
        if analysis.get("time_tolerance") is not None:
            return TimeErrorControl(*steps, tolerance=analysis["time_tolerance"])
        return StepControl(*steps)
    except ValueError as err:
        raise SceneError(f"analysis.dt: {err}") from None


def check_dynamic(scene, model):
    """Raise what ``run_dynamic`` would refuse before its first step, all problems at once."""
    analysis = scene["analysis"]
    problems = Problems()
    with problems.collect():
        make_scheme(analysis)
    with problems.collect():
        step_control(analysis)
    for probe in scene["probe"]:
        with problems.collect():
            Recorder.probe_x(probe, model)
    if analysis["initial"] == "file":
        with problems.collect():
            load_state(analysis["initial_state"], model)
    problems.raise_any()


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


def adapt_before_start(scene, model, out=None, progress=None):
    """The model on the mesh adapted (``[mesh] adapt``) to the steady state at the scene's
    full speed: the stationary state with transport elements (a belt drive's, which keeps the
    contact where it is in the mesh), else the static one; and summary.json's "adapt".  The
    run then starts from its own ``[analysis] initial`` state on that mesh."""
    analysis = scene["analysis"]
    if model.transport is not None:
        problem = StationaryProblem(scene, target_speed(model), progress)
    else:
        problem = StaticProblem(analysis["load_steps"], newton_settings(analysis), progress)
    adapted = adapt(scene, model, problem, out, progress)
    return adapted.model, adapted.summary(AdaptSettings.of(scene))


def _resumed_mesh_model(scene, model, out):
    """A resumed run continues on the last mesh its adaptation wrote."""
    levels = sorted((out / "meshes").glob("level_*.vtu"), key=lambda p: int(p.stem[6:]))
    if not levels:
        raise OutputFolderError(f"{out}: no meshes/level_<k>.vtu of the adapted mesh to resume on")
    return model_on_nodes(scene, read_mesh(levels[-1]).x, like=model)


class Recorder:
    """Keeps the history (a ``HistoryObserver``, written row by row to history.csv) every
    ``history_every`` steps and writes a .vtu frame (in a .pvd series) every ``output_every``
    steps, or at the multiples of ``output_interval`` (``frame_times``: where the steps must
    land)."""

    def __init__(self, out, scene, model):
        self.out, self.model = out, model
        self.offset = 0                 # steps taken before a resumed run started
        self.every = scene["analysis"]["output_every"]
        self.interval = scene["analysis"].get("output_interval")
        self.history_every = scene["analysis"]["history_every"]
        self.points = scene["output"]["vtu_points_per_element"]
        self.probes = [(p["name"], self.probe_x(p, model), p["quantities"])
                       for p in scene["probe"]]
        self.frames = out / "frames"
        self.frames.mkdir(exist_ok=True)
        self.series = PvdSeries(out / "belt.pvd")
        self.history = HistoryObserver(self.row)
        self.penetration = diagnostics.PenetrationWatch(model)
        self.history_csv = None
        self.last_row = None
        self.accepted = None            # the last step observed (the initial state's first)
        self.steps = 0
        self.iterations = 0
        self.time_error_max = 0.0       # of the steps of this run (after a resume: since it)
        self.restart_parts = []         # callables: further arrays a resumed run needs
        self.balance = None             # the run's ``EnergyBalance``, booked before each row

    @staticmethod
    def probe_x(probe, model):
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

    def row(self, step):
        t, q_full, v_full = step.t, self.model.expand(step.q), self.model.expand_rate(step.v)
        energies = self.balance.energy_columns         # of this step's end, booked before
        row = {"t": t, "dt": step.h, "newton_iterations": step.iterations,
               "time_error": step.time_error}
        row.update({f"{k}_energy": v for k, v in energies.items()})
        row["belt_angular_momentum"] = self.model.angular_momentum(q_full, v_full, t)
        row["tangential_displacement"] = self.model.tangential_displacement(q_full)
        row.update(self.model.term_state(q_full, v_full, t))
        # torques, forces and powers where the step enforced its equations (the initial
        # state's own at the start): what the scheme applied over the step
        row.update(self.balance.applied)
        row.update(self.balance.works)
        if self.probes:                 # one evaluation for all: the forces' recovery is global
            f = self.model.fields(q_full, np.array([x for _, x, _ in self.probes]), v_full, t)
            for k, (name, _, quantities) in enumerate(self.probes):
                row.update({f"{name}.{qty}": f[qty][k] for qty in quantities})
        return row

    def frame_times(self, t_end):
        """The times [s] the steps land on for the frames (none without an interval)."""
        if self.interval is None:
            return ()
        return self.interval * np.arange(1, int(np.floor(t_end / self.interval * (1 + 1e-12)))
                                         + 1)

    def _frame_due(self, step, index):
        if self.interval is None:
            return index % self.every == 0
        multiple = step.t / self.interval
        return abs(multiple - round(multiple)) <= 1e-9 * max(1.0, multiple)

    def __call__(self, step):
        self.accepted = step
        self.steps = index = self.offset + step.index
        self.iterations += step.iterations
        self.time_error_max = max(self.time_error_max, step.time_error)
        self._record(step, index % self.history_every == 0, self._frame_due(step, index))

    def finish(self, step):
        """The last state goes into history.csv and the .pvd series if it is not there yet."""
        self._record(step, self.last_row != step.t,
                     not self.series.times or step.t > self.series.times[-1])

    def _record(self, step, history, frame):
        if history:
            row = self.history.record(step)
            self.penetration(step, row)
            if self.history_csv is None:
                self.history_csv = CsvAppender(self.out / "history.csv", self.history.columns)
            self.history_csv.append(row)
            self.last_row = step.t
        if frame:
            q_full, v_full = self.model.expand(step.q), self.model.expand_rate(step.v)
            self.frame(step.t, q_full, v_full)
            if step.a is not None:     # a restart state beside each frame: --resume's start
                save_state(self.out / "state.npz", q_full, v_full, step.t,
                           **self.restart(step))

    def restart(self, step):
        """What state.npz needs besides q, v and t for a run to resume at ``step``: the
        scheme's acceleration, the step size, the step-size controller's state and the counts
        so far."""
        if step.a is None:
            return {}
        out = {"a": self.model.expand_rate(step.a), "h": step.h, "index": self.steps,
               "iterations": self.iterations}
        if step.active is not None:
            out["active"] = step.active
        if step.control is not None:     # the step-size controller's: the next step, a streak
            out.update({f"control_{key}": value for key, value in step.control.items()})
        for part in self.restart_parts:
            out.update(part())
        return out

    def resume(self, state):
        """Continue the files of a run stopped at ``state`` (the ``Step`` saved in its
        state.npz): history rows and frames after it (written after it was saved) are
        dropped."""
        self.offset, self.steps, self.iterations = state.index, state.index, state.iterations
        self.series = PvdSeries.resume(self.out / "belt.pvd", until=state.t)
        columns, rows = _read_history(self.out / "history.csv", until=state.t)
        if rows:
            self.history.columns, self.history.rows = columns, rows
            self.history_csv = CsvAppender(self.out / "history.csv", columns)
            for row in rows:
                self.history_csv.append(dict(zip(columns, row)))
            self.last_row = rows[-1][columns.index("t")]
            if "max_penetration" in columns:
                depth = self.history["max_penetration"]
                if depth.max() > 0.0:
                    self.penetration.resume(float(depth.max()),
                                            float(self.history["t"][np.argmax(depth)]))

    def frame(self, t, q_full, v_full):
        parts = scene_parts(self.model, q_full, v_full, t, self.points)
        self.series.add(t, write_parts(self.frames, parts, t, f"_{len(self.series.times):05d}"))

    def close(self):
        if self.history_csv is not None:
            self.history_csv.close()


def run_dynamic(scene, model, out=None, progress=None, resume=False, painter=None):
    """``resume``: continue from the state.npz in ``out`` of a run that was stopped;
    ``painter`` draws the pictures at the end (``pictures.Painter``; default: this process)."""
    painter = Painter() if painter is None else painter
    try:
        return _run_dynamic(scene, model, out, progress, resume, painter)
    finally:
        painter.close()


def _run_dynamic(scene, model, out, progress, resume, painter):
    analysis = scene["analysis"]
    clock = Clock()
    scheme = make_scheme(analysis)
    control = step_control(analysis)
    settings = newton_settings(analysis)
    summary = {"kind": "dynamic", "scheme": scheme.name, "alpha_m": scheme.alpha_m,
               "alpha_f": scheme.alpha_f, "beta": scheme.beta, "gamma": scheme.gamma}
    adapt_warnings, start_warnings = [], []
    if AdaptSettings.of(scene) is not None:
        if resume:
            model = _resumed_mesh_model(scene, model, out)
        else:
            model, summary["adapt"] = adapt_before_start(scene, model, out, progress)
            adapt_warnings = [summary["adapt"]["warning"]] if "warning" in summary["adapt"] else []
    recorder = Recorder(out, scene, model)
    failure, last, interrupted, user_failure = None, None, False, None
    balance = guard = None
    watch = landings = None             # oversized steps and landings, without a time tolerance
    stats = Stats()                     # counted into as the loop goes: kept if it stops
    ticker = getattr(progress, "time_step", None)   # a progress bar that wants every step

    drift = drift_control(scene, model)
    if drift is not None:
        recorder.restart_parts.append(drift.state)
    contact_watch = None

    def observe(step):
        balance(step)                   # before drift control steers the transport speed
        if drift is not None:
            drift(step)
        recorder(step)
        if watch is not None:
            watch(step)
        if landings is not None:
            landings(step)
        if contact_watch is not None:
            contact_watch(step)
        if ticker is not None:
            ticker(step, analysis["t_end"])
        if stop.requested:
            raise _Stopped(step)

    try:
        with stop_on_interrupt() as stop:
            if resume:
                last = _load_restart(out / "state.npz", model)
                if drift is not None:
                    with np.load(out / "state.npz") as saved:
                        drift.restore(saved)
                balance = EnergyBalance(model, last.q, last.v, last.t)
                with np.load(out / "state.npz") as saved:
                    balance.restore(saved)
                recorder.balance = balance
                recorder.resume(last)
                summary["resumed_at_t"] = last.t
            else:
                q0, v0, note = initial_state(scene, model, progress)
                summary.update(note)
                last = _Start(q0, v0)
                start_warnings = diagnostics.at_start(model, model.expand(q0), analysis["dt"])
                balance = recorder.balance = EnergyBalance(model, q0, v0, 0.0)
                recorder(last)
                contact = model.term_of(RollContact)
                if contact is not None:
                    contact_watch = ContactDriftWatch(model, contact, model.expand(q0),
                                                      model.expand_rate(v0))
                if not isinstance(control, TimeErrorControl):
                    groups = watched_groups(model)
                    watch = OversizedSteps(groups, q0, v0)
                    if contact is not None:
                        names = [p.name for p in model.term_of(Pulleys).pulleys]
                        landings = LandingWatch(model, contact, names, groups[DISPLACEMENT][1],
                                                q0, v0)
            recorder.restart_parts.append(balance.state)
            guard = EnergyGuard(control, balance)
            if last.t < analysis["t_end"]:
                last = integrate(model, last.q, last.v, last.t, analysis["t_end"], scheme,
                                 guard, settings, observer=observe, a0=last.a,
                                 stops=model.breakpoints(),
                                 save_at=recorder.frame_times(analysis["t_end"]),
                                 progress=progress, stats=stats,
                                 active0=last.active, control_state=last.control)
    except _Stopped as stopped:
        last, interrupted = stopped.step, True
    except NonFiniteState as err:
        failure = non_finite_message(model, err.what, err.dofs,
                                     f"at t = {err.t:.6g} s (step {recorder.offset + err.step})",
                                     err.state)
        last = err.last if err.last is not None else last
    except SolverError as err:
        failure = str(err)
        if guard is not None and guard.last_gain is not None and f"({ENERGY_GAIN})" in failure:
            failure = guard.explain()
        last = err.last if err.last is not None else last
    except UserCodeFailure as err:
        failure, user_failure = err.in_analysis("dynamic"), err
        last = recorder.accepted or last
    finally:
        try:
            if last is not None:
                recorder.finish(last)
        except UserCodeFailure:
            if user_failure is None:
                raise
        recorder.close()
    # what follows evaluates the model at the last accepted state again: a user's code that
    # failed may fail there too, and then its first failure is the one to report
    try:
        if last is None:                                   # the initial state could not be found
            last = _Start(model.initial(), np.zeros(model.n))
        q_full, v_full = model.expand(last.q), model.expand_rate(last.v)
        summary.update({"converged": failure is None and not interrupted, "t": last.t,
                        "steps": recorder.steps, "newton_iterations": recorder.iterations,
                        "wall_time_s": clock.elapsed, "stats": stats.summary(),
                        "time_error_max": recorder.time_error_max,
                        "warnings": warn(adapt_warnings + start_warnings
                                         + (watch.warnings() if watch is not None else [])
                                         + (landings.warnings(watch.ranges()[DISPLACEMENT])
                                            if landings is not None else [])
                                         + (contact_watch.warnings() if contact_watch else [])
                                         + recorder.penetration.warnings()
                                         + diagnostics.steady_window(model, recorder.history,
                                                                     q_full)
                                         + diagnostics.at_state(model, q_full, v_full, last.t,
                                                                model.speed(last.t)[0])
                                         + (balance.warnings() if balance is not None else []))})
        if balance is not None:
            summary["balance"] = balance.summary(
                {f"{k}_energy": v for k, v in model.energies(q_full, v_full, last.t).items()})
        if model.term_of(RollContact) is not None:
            summary.update(recorder.penetration.summary())
        if failure:
            summary["error"] = failure
        summary["interrupted"] = interrupted
        summary["scene"] = scene.data
        nodes, profile = write_state(out, scene, model, q_full, v_full, last.t,
                                     extra_columns=("speed",), restart=recorder.restart(last))
        painter.draw(out, last.t, scene_pulleys(scene.data))
        result = Result("dynamic", failure is None, summary, model, q_full, v_full, nodes=nodes,
                        profile=profile, out=out, extra={"history": out / "history.csv"})
        return finish(out, result, failure)
    except UserCodeFailure:
        if user_failure is None:
            raise
        raise user_failure from None


def drift_control(scene, model):
    """The control of the transport speed that keeps a belt following a pulley from drifting
    through its mesh ([transport] follow and drift_time > 0), or None."""
    transport = scene.get("transport")
    if not transport or "follow" not in transport or transport["drift_time"] == 0.0:
        return None
    return DriftControl(model, transport["drift_time"])


DISPLACEMENT = "the belt's displacement"       # the positions' group of ``OversizedSteps``


def watched_groups(model):
    """What ``OversizedSteps`` watches: each free pulley's angular velocity and the belt's
    positions (free indices)."""
    groups = {}
    drive = model.term_of(Pulleys)
    if drive is not None:
        for k, dof in zip(drive.free, drive.dofs()):
            groups[f"{drive.pulleys[k].name}.omega"] = (RATE, model.pattern.reduced[dof])
    positions = model.pattern.reduced[model.mesh.nodal_dofs[:2].ravel()]
    groups[DISPLACEMENT] = (POSITION, positions[positions >= 0])
    return groups


class _Start:
    """The initial state, recorded like a step (t = 0, no step taken; the scheme's
    acceleration comes from the equations of motion)."""

    def __init__(self, q, v):
        self.t, self.q, self.v, self.h, self.iterations, self.index = 0.0, q, v, 0.0, 0, 0
        self.a = self.active = self.control = None
        self.time_error = 0.0


class _Stopped(Exception):
    """Ctrl-C was pressed: the loop stops after ``step``, which is recorded."""

    def __init__(self, step):
        super().__init__()
        self.step = step


def _load_restart(path, model):
    q, v = load_state(path, model)
    with np.load(path) as data:
        if "a" not in data:
            raise OutputFolderError(f"{path}: not the state of a stopped dynamic run "
                                    "(nothing to resume)")
        control = {key[len("control_"):]: data[key].item() for key in data.files
                   if key.startswith("control_")}
        return Step(float(data["t"]), q, v, data["a"][model.free], float(data["h"]),
                    int(data["index"]), Work(iterations=int(data["iterations"])),
                    active=data["active"] if "active" in data else None,
                    control=control or None)


def _read_history(path, until):
    """(columns, rows as tuples) of history.csv up to time ``until``; ([], []) if none."""
    if not path.is_file():
        return [], []
    with open(path) as file:
        lines = file.read().splitlines()
    if not lines:
        return [], []
    columns = lines[0].split(",")
    at = columns.index("t")
    rows = []
    for line in lines[1:]:
        values = line.split(",")
        if len(values) != len(columns):          # a row cut short when the run was killed
            break
        row = tuple(float(v) for v in values)
        if row[at] > until * (1.0 + 1e-10):      # the csv rounds t to 12 digits
            break
        rows.append(row)
    return columns, rows
