"""What every analysis shares: the result object, output folder and the written state."""
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..mesh import DOF_NAMES
from ..output import belt_polyline, write_csv, write_json, write_vtu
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
    return NewtonSettings(tol=analysis["tolerance"], max_iterations=analysis["max_iterations"])


def nodal_table(model, q_full):
    mesh = model.mesh
    table = {"x": mesh.x}
    for row, name in enumerate(DOF_NAMES):
        table[name] = q_full[mesh.nodal_dofs[row]]
    return table


def write_state(out, scene, model, q_full, v_full=None, t=0.0, extra_columns=()):
    """nodes.csv, profile.csv and belt.vtu of one state; returns (nodes, profile)."""
    settings = scene["output"]
    nodes = nodal_table(model, q_full)
    write_csv(out / "nodes.csv", nodes)
    fields = model.fields(q_full, model.mesh.sample(settings["points_per_element"]), v_full, t)
    profile = {name: fields[name] for name in PROFILE_COLUMNS + tuple(extra_columns)}
    write_csv(out / "profile.csv", profile)
    write_vtu(out / "belt.vtu", belt_polyline(model, q_full, v_full, t,
                                              settings["vtu_points_per_element"]))
    return nodes, profile


def finish(out, result, message=None):
    """Write summary.json; raise AnalysisFailed if the run did not converge."""
    write_json(out / "summary.json", result.summary)
    if not result.converged:
        raise AnalysisFailed(message or "the analysis did not converge", result)
    return result
