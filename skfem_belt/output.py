"""Writers: CSV tables, summary.json, the belt as .vtu (meshio) and .pvd time series.

Writers only read results; they never call a solver.
"""
import json
import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np


def _plain(value):
    """JSON-safe copy: numpy scalars and arrays to Python, non-finite floats to null."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path, data):
    Path(path).write_text(json.dumps(_plain(data), indent=2) + "\n")


def write_csv(path, columns):
    """CSV with a header row from a dict of equally long columns."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")


class CsvAppender:
    """A CSV file that grows row by row and is flushed each time (nothing lost if a run dies)."""

    def __init__(self, path, names):
        self.names = list(names)
        self.file = open(path, "w", buffering=1)
        self.file.write(",".join(self.names) + "\n")

    def append(self, row):
        self.file.write(",".join(f"{float(row[n]):.12g}" for n in self.names) + "\n")

    def close(self):
        self.file.close()


def belt_polyline(model, q_full, v_full=None, t=None, points_per_element=16, v0=None):
    """meshio mesh of the deformed centreline, sampled finely enough to show the cubic shape."""
    mesh = model.mesh
    x = mesh.sample(points_per_element)
    f = model.fields(q_full, x, v_full, t, v0)
    points = np.column_stack((f["rx"], f["ry"], np.zeros_like(x)))
    n = x.size
    cells = np.column_stack((np.arange(n - 1), np.arange(1, n)))
    if mesh.closed:
        cells = np.vstack((cells, [n - 1, 0]))
    ref = mesh.evaluate(model.reference, x, 0)[0]
    point_data = {
        "x": x,
        "displacement": np.column_stack((f["rx"] - ref[0], f["ry"] - ref[1], np.zeros_like(x))),
        "axial_force": f["axial_force"],
        "bending_moment": f["bending_moment"],
        "curvature": f["curvature"],
        "speed": f["speed"],
    }
    return meshio.Mesh(points, [("line", cells)], point_data=point_data)


def scene_mesh(model, q_full, v_full=None, t=None, points_per_element=16, v0=None):
    """The belt and, if the model has pulleys, each pulley as a circle with a spoke that shows
    its rotation; point data ``part`` is 0 on the belt and k + 1 on pulley k."""
    belt = belt_polyline(model, q_full, v_full, t, points_per_element, v0)
    drive = next((term for term in model.terms if hasattr(term, "pulleys")
                  and hasattr(term, "state")), None)
    if drive is None:
        return belt
    v_full = np.zeros_like(q_full) if v_full is None else v_full
    state = drive.state(q_full, v_full, t)
    points, cells = [belt.points], [belt.cells[0].data]
    part = [np.zeros(len(belt.points))]
    offset = len(belt.points)
    phi = np.linspace(0.0, 2.0 * np.pi, 65)[:-1]
    for k, radius in enumerate(state.radius):
        c = state.center[k]
        circle = c + radius * np.column_stack((np.cos(phi), np.sin(phi)))
        spoke_end = c + radius * np.array([np.cos(state.angle[k]), np.sin(state.angle[k])])
        ring = np.vstack((circle, c, spoke_end))
        n = len(phi)
        segs = np.column_stack((np.arange(n), (np.arange(n) + 1) % n))
        segs = np.vstack((segs, [n, n + 1])) + offset
        points.append(np.column_stack((ring, np.zeros(len(ring)))))
        cells.append(segs)
        part.append(np.full(len(ring), k + 1.0))
        offset += len(ring)
    extra = offset - len(belt.points)
    point_data = {"part": np.concatenate(part)}
    for name, values in belt.point_data.items():
        pad = np.zeros((extra,) + values.shape[1:])
        point_data[name] = np.concatenate((values, pad))
    return meshio.Mesh(np.vstack(points), [("line", np.vstack(cells))], point_data=point_data)


def write_vtu(path, mesh):
    meshio.write(path, mesh, file_format="vtu")


class PvdSeries:
    """A ParaView collection (.pvd) of .vtu files, rewritten after every frame."""

    def __init__(self, path):
        self.path = Path(path)
        self.frames = []

    def add(self, time, vtu_path):
        self.frames.append((float(time), Path(vtu_path).name))
        rows = "\n".join(f'    <DataSet timestep="{t:.9g}" part="0" file={quoteattr(f)}/>'
                         for t, f in self.frames)
        self.path.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                             f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
