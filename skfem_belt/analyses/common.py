"""What every analysis shares: the result object, output folder and the written state."""
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..mesh import DOF_NAMES
from ..output import scene_mesh, write_csv, write_json, write_vtu
from ..solvers.newton import NewtonSettings

PROFILE_COLUMNS = ("x", "rx", "ry", "axial_force", "bending_moment", "curvature")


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


class Clock:
    def __init__(self):
        self.start = time.perf_counter()

    @property
    def elapsed(self):
        return time.perf_counter() - self.start


def output_dir(scene, out):
    path = Path(out if out is not None else scene["output"]["dir"])
    path.mkdir(parents=True, exist_ok=True)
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


def write_state(out, scene, model, q_full, v_full=None, t=None, v0=None, extra_columns=()):
    """nodes.csv, profile.csv, belt.vtu and state.npz of one state; returns (nodes, profile)."""
    settings = scene["output"]
    nodes = nodal_table(model, q_full)
    write_csv(out / "nodes.csv", nodes)
    x = model.mesh.sample(settings["points_per_element"])
    fields = model.fields(q_full, x, v_full, t, v0)
    profile = {name: fields[name] for name in PROFILE_COLUMNS + tuple(extra_columns)}
    profile.update(model.term_fields(q_full, x, t))
    write_csv(out / "profile.csv", profile)
    write_vtu(out / "belt.vtu", scene_mesh(model, q_full, v_full, t,
                                           settings["vtu_points_per_element"], v0))
    save_state(out / "state.npz", q_full, v_full, t)
    return nodes, profile


def save_state(path, q_full, v_full=None, t=None):
    """A state to start a later run from ([analysis] initial = "file"); t is NaN if steady."""
    v_full = np.zeros_like(q_full) if v_full is None else v_full
    np.savez(path, q=q_full, v=v_full, t=np.nan if t is None else t)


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
    return q[model.free], v[model.free]


def finish(out, result, message=None):
    """Write summary.json; raise AnalysisFailed if the run did not converge."""
    write_json(out / "summary.json", result.summary)
    if not result.converged:
        raise AnalysisFailed(message or "the analysis did not converge", result)
    return result
