"""What every analysis shares: the result object, output folder and the written state."""
import json
import os
import shutil
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..mesh import DOF_NAMES
from ..output import atomic, scene_parts, write_csv, write_json, write_parts
from ..solvers.newton import NewtonSettings
from ..terms import Accumulator

PROFILE_COLUMNS = ("x", "rx", "ry", "axial_force", "bending_moment", "curvature",
                   "axial_force_strain", "bending_moment_strain")


@dataclass
class Result:
    """What a run produced.  Arrays are in SI units; ``nodes`` and ``profile`` as written."""

    kind: str
    converged: bool
    summary: dict
    model: object
    q: np.ndarray                       # final full DOF vector
    v: np.ndarray = None                # final full DOF velocity (dynamic runs)
    nodes: dict = None
    profile: dict = None
    out: Path = None
    extra: dict = field(default_factory=dict)


class AnalysisFailed(RuntimeError):
    """The solver stopped early; ``result`` holds (and the folder has) what was computed."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


class RunInterrupted(AnalysisFailed):
    """Ctrl-C (SIGINT): the run stopped after its last accepted step; that state is written."""


class StopRequest:
    """Set by Ctrl-C while a run is inside ``stop_on_interrupt``: the time loop finishes the
    step it is in, records it and stops, so that every file stays valid.  A second Ctrl-C
    interrupts at once."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        self.requested = True
        signal.signal(signal.SIGINT, signal.default_int_handler)


@contextmanager
def stop_on_interrupt():
    request = StopRequest()
    # signal handlers can only be set from the main thread (not in a Dask worker's threads)
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    previous = signal.signal(signal.SIGINT, request)
    try:
        yield request
    finally:
        signal.signal(signal.SIGINT, previous)


class Clock:
    def __init__(self):
        self.start = time.perf_counter()

    @property
    def elapsed(self):
        return time.perf_counter() - self.start


# written first into every output folder, so that the next run knows it may clear the folder
MARKER = ".skfem-belt"


class OutputFolderError(ValueError):
    """An output folder that cannot be used; the message names the path."""


def output_path(scene, out=None):
    return Path(out if out is not None else scene["output"]["dir"])


def is_previous_output(path):
    """Whether ``path`` holds an skfem-belt output (which the next run may clear)."""
    if (path / MARKER).is_file():
        return True
    # written before the marker existed: its summary.json, and no scene beside that would go
    try:
        summary = json.loads((path / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and {"kind", "scene"} <= set(summary) \
        and not any(path.glob("*.toml"))


def check_output(path, force=False, resume=False):
    """Raise OutputFolderError if ``path`` cannot be a run's output folder; changes nothing."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputFolderError(f"output folder {path}: is a file")
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputFolderError(f"output folder {path}: not writable")
        if resume:
            if not (path / "state.npz").is_file():
                raise OutputFolderError(f"output folder {path}: no state.npz, nothing to "
                                        "resume")
        elif any(path.iterdir()) and not is_previous_output(path) and not force:
            raise OutputFolderError(f"output folder {path}: not empty and not an skfem-belt "
                                    "output; give another --out, or --force to clear it")
        return
    if resume:
        raise OutputFolderError(f"output folder {path}: does not exist, nothing to resume")
    first = path.absolute()
    while not first.parent.exists():
        first = first.parent
    if not first.parent.is_dir():
        raise OutputFolderError(f"output folder {path}: cannot be created ({first.parent} is "
                                "a file)")
    try:                                 # the one sure test (root passes os.access anywhere)
        first.mkdir()
        first.rmdir()
    except OSError as err:
        raise OutputFolderError(f"output folder {path}: cannot be created "
                                f"({err.strerror})") from None


def prepare_output(path, force=False, resume=False):
    """The output folder, empty (a previous output, or with ``force`` anything, is cleared)
    unless ``resume``; raises OutputFolderError if it cannot be used."""
    path = Path(path)
    check_output(path, force, resume)
    if resume:
        return path
    if path.exists():
        for entry in path.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    try:
        path.mkdir(parents=True, exist_ok=True)
        (path / MARKER).write_text("output of skfem-belt: cleared by the next run into it\n")
    except OSError as err:
        raise OutputFolderError(f"output folder {path}: {err.strerror}") from None
    return path


def newton_settings(analysis):
    return NewtonSettings(tol=analysis["tolerance"], max_iterations=analysis["max_iterations"],
                          max_passes=analysis["active_set_passes"])


def nodal_table(model, q_full):
    mesh = model.mesh
    table = {"x": mesh.x}
    for row, name in enumerate(DOF_NAMES):
        table[name] = q_full[mesh.nodal_dofs[row]]
    return table


def write_state(out, scene, model, q_full, v_full=None, t=None, v0=None, extra_columns=(),
                restart=None):
    """nodes.csv, profile.csv, belt.vtu (pulleys.vtu) and state.npz of one state; returns
    (nodes, profile).
    ``restart``: further arrays for state.npz (see ``save_state``)."""
    settings = scene["output"]
    nodes = nodal_table(model, q_full)
    write_csv(out / "nodes.csv", nodes)
    x = model.mesh.sample(settings["points_per_element"])
    fields = model.fields(q_full, x, v_full, t, v0)
    profile = {name: fields[name] for name in PROFILE_COLUMNS + tuple(extra_columns)}
    profile.update(model.term_fields(q_full, x, t, v_full, v0))
    write_csv(out / "profile.csv", profile)
    write_parts(out, scene_parts(model, q_full, v_full, t, settings["vtu_points_per_element"],
                                 v0), t)
    save_state(out / "state.npz", q_full, v_full, t, **(restart or {}))
    return nodes, profile


def save_state(path, q_full, v_full=None, t=None, **restart):
    """A state to start a later run from ([analysis] initial = "file"); t is NaN if steady.
    ``restart``: what a dynamic run needs besides to resume (see ``dynamic``)."""
    v_full = np.zeros_like(q_full) if v_full is None else v_full
    with atomic(path) as temporary, open(temporary, "wb") as file:
        np.savez(file, q=q_full, v=v_full, t=np.nan if t is None else t, **restart)


def load_state(path, model):
    """(q_free, v_free) of a saved state; checks that it fits the model."""
    from ..schema import SceneError
    try:
        data = np.load(path)
        q, v = data["q"], data["v"]
    except (OSError, KeyError, ValueError) as err:
        raise SceneError(f"analysis.initial_state = \"{path}\": cannot read a saved state "
                         f"({err})") from None
    if q.shape != (model.n_full,) or v.shape != (model.n_full,):
        raise SceneError(f"analysis.initial_state = \"{path}\": the state has {q.size} DOFs, "
                         f"the model {model.n_full}")
    q, v = q[model.free], v[model.free]
    bad = np.flatnonzero(~(np.isfinite(q) & np.isfinite(v)))
    if bad.size:
        raise SceneError(f"analysis.initial_state = \"{path}\": NaN or Inf at "
                         f"{', '.join(model.dof_names(bad[:6]))}"
                         f"{f' and {bad.size - 6} more' if bad.size > 6 else ''}")
    return q, v


def non_finite_message(model, what, dofs, when, state=None, conditions=None):
    """One line for NaN or Inf met by a solver: ``what`` is not finite ``when`` (e.g. "at
    t = 0.1 s (step 40)") at the unknowns ``dofs`` (free-DOF indices), named by the model,
    and, given the ``state`` (q, v, a, t) evaluated, the terms whose own contributions there
    are not finite."""
    names = model.dof_names(dofs[:6])
    more = f" and {len(dofs) - 6} more" if len(dofs) > 6 else ""
    line = f"the {what} is not finite {when}, at {', '.join(names)}{more}"
    if state is not None and what in ("residual", "tangent"):
        terms = non_finite_terms(model, *state, conditions)
        if terms:
            line += f"; not finite in the term{'s' if len(terms) > 1 else ''} " + \
                ", ".join(f'"{name}"' for name in terms)
    return line


def non_finite_terms(model, q, v, a, t, conditions=None):
    """Names of the model's terms whose residual or matrices at (q, v, a, t) are not finite,
    each evaluated on its own."""
    state = model.state(q, v, a, t, conditions)
    out = []
    for term in model.terms:
        if not term.applies(state):
            continue
        acc = Accumulator(model.n_full, model.pattern.nnz, True, separate=True)
        state.active = None
        with np.errstate(all="ignore"):
            term.add(model, state, acc)
        if not (np.all(np.isfinite(acc.residual))
                and all(np.all(np.isfinite(data)) for data in acc.data.values())):
            out.append(term.name)
    return out


def warn(messages):
    """summary.json's "warnings": the one-line ``messages``, each also printed to stderr."""
    for message in messages:
        print(f"warning: {message}", file=sys.stderr)
    return list(messages)


def finish(out, result, message=None):
    """Write summary.json; raise RunInterrupted if the run was stopped by Ctrl-C, else
    AnalysisFailed if it did not converge."""
    write_json(out / "summary.json", result.summary)
    if result.summary.get("interrupted"):
        when = f" at t = {result.summary['t']:.6g} s" if "t" in result.summary else ""
        raise RunInterrupted(f"interrupted{when}", result)
    if not result.converged:
        raise AnalysisFailed(message or "the analysis did not converge", result)
    return result
