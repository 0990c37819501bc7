"""Writers: CSV tables, summary.json, the belt and pulleys as .vtu (meshio) and .pvd series.

Writers only read results; they never call a solver.

ParaView output.  A state is written as two parts, each a .vtu of line cells: ``belt`` (the
deformed centreline, ``vtu_points_per_element`` points per element) and, if the model has
pulleys, ``pulleys`` (each pulley's rim and one spoke at its rotation angle, so that the
rotation, and slip against the belt, shows).  ``belt.vtu`` / ``pulleys.vtu`` hold the final
state; a dynamic run's ``belt.pvd`` names, at strictly increasing times, a multiblock
``frames/frame_NNNNN.vtm`` of ``frames/belt_NNNNN.vtu`` and ``frames/pulleys_NNNNN.vtu``,
its blocks named after the parts.  The point data, their SI units
and meanings: ``columns.COLUMNS`` (files belt.vtu and pulleys.vtu).

ParaView does not show units, so each array also carries its unit as VTK's ``UNITS_LABEL``
information key (``array.GetInformation().Get(vtkDataArray.UNITS_LABEL())``; meshio ignores
it), and every frame its time [s] as field data ``TimeValue``.
"""
import json
import math
import os
from contextlib import contextmanager
from pathlib import Path
from xml.etree import ElementTree
from xml.sax.saxutils import quoteattr

import numpy as np

from .columns import BELT_VTU, PULLEYS_VTU, find
from .pulleys import Pulleys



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


@contextmanager
def atomic(path):
    """Yields a temporary name beside ``path``, renamed over it once written: a reader, or a
    run stopped half-way, never sees half a file."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.partial")
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_json(path, data):
    with atomic(path) as temporary:
        temporary.write_text(json.dumps(_plain(data), indent=2) + "\n")


def write_csv(path, columns):
    """CSV with a header row from a dict of equally long columns."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    with atomic(path) as temporary:
        np.savetxt(temporary, data, delimiter=",", header=",".join(names), comments="",
                   fmt="%.12g")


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


def pulley_term(model):
    """The model's ``Pulleys`` term, or None."""
    return next((term for term in model.terms if isinstance(term, Pulleys)), None)


def _vectors(planar):
    """(n, 3) point vectors (z = 0) from a (2, n) array: VTK's vectors are 3D."""
    return np.column_stack((planar[0], planar[1], np.zeros(planar.shape[1])))


def _perp(a):
    """e_z x a for (2, n) arrays."""
    return np.stack((-a[1], a[0]))


def _lines(n, closed):
    """Line cells joining n points in order (and the last to the first if closed)."""
    cells = np.column_stack((np.arange(n - 1), np.arange(1, n)))
    return np.vstack((cells, [n - 1, 0])) if closed else cells


def belt_mesh(model, q_full, v_full=None, t=None, points_per_element=16, v0=None):
    """meshio mesh of the deformed centreline, sampled finely enough to show the cubic shape,
    with the belt's fields (see the module docstring)."""
    import meshio
    mesh = model.mesh
    x = mesh.sample(points_per_element)
    f = model.fields(q_full, x, v_full, t, v0)
    r = np.stack((f["rx"], f["ry"]))
    reference = mesh.evaluate(model.reference, x, 0)[0]
    point_data = {"x": x, "displacement": _vectors(r - reference),
                  "velocity": _vectors(f["velocity"])}
    point_data.update({name: f[name] for name in
                       ("speed", "axial_force", "bending_moment", "curvature",
                        "axial_force_strain", "bending_moment_strain")})
    point_data.update(model.term_fields(q_full, x, t, v_full, v0))
    return meshio.Mesh(_vectors(r), [("line", _lines(x.size, mesh.closed))],
                       point_data=point_data)


RIM_POINTS = 64             # a 64-gon: round at any zoom ParaView is likely to be used at


def pulley_mesh(model, q_full, v_full=None, t=None):
    """meshio mesh of every pulley: its rim and a spoke from the centre at its rotation angle,
    so that the rotation (and slip against the belt) shows; None without pulleys."""
    import meshio
    pulleys = pulley_term(model)
    if pulleys is None:
        return None
    state = pulleys.state(q_full, np.zeros_like(q_full) if v_full is None else v_full, t)
    phi = np.linspace(0.0, 2.0 * np.pi, RIM_POINTS, endpoint=False)
    rim = np.stack((np.cos(phi), np.sin(phi)))
    points, cells, data = [], [], {"pulley": [], "angle": [], "omega": [], "velocity": []}
    for k, (m, m_t, angle, omega, radius) in enumerate(zip(
            state.center, state.center_velocity, state.angle, state.omega, state.radius)):
        spoke = np.array([[0.0, np.cos(angle)], [0.0, np.sin(angle)]])
        relative = radius * np.hstack((rim, spoke))           # rim, centre, spoke end
        offset = sum(len(p) for p in points)
        points.append(_vectors(m[:, None] + relative))
        cells.append(np.vstack((_lines(RIM_POINTS, True), [RIM_POINTS, RIM_POINTS + 1]))
                     + offset)
        n = relative.shape[1]
        data["pulley"].append(np.full(n, k))
        data["angle"].append(np.full(n, angle))
        data["omega"].append(np.full(n, omega))
        data["velocity"].append(_vectors(m_t[:, None] + omega * _perp(relative)))
    return meshio.Mesh(np.vstack(points), [("line", np.vstack(cells))],
                       point_data={name: np.concatenate(v) for name, v in data.items()})


def scene_parts(model, q_full, v_full=None, t=None, points_per_element=16, v0=None):
    """{"belt": mesh, "pulleys": mesh}, the pulleys only if the model has them."""
    parts = {"belt": belt_mesh(model, q_full, v_full, t, points_per_element, v0)}
    pulleys = pulley_mesh(model, q_full, v_full, t)
    if pulleys is not None:
        parts["pulleys"] = pulleys
    return parts


def write_vtu(path, mesh, t=None):
    """A .vtu (meshio) whose arrays carry their units as VTK's UNITS_LABEL information key,
    with the time t [s] as field data ``TimeValue`` (ParaView's name for it) if given.
    Uncompressed: zlib took 3.9 of the 5.1 ms that meshio spends on a frame of the paper's
    belt, for a file 1.7 times smaller (83 against 138 kB)."""
    import meshio
    with atomic(path) as temporary:
        meshio.write(temporary, mesh, file_format="vtu", compression=None)
        tree = ElementTree.parse(temporary)
        for array in tree.getroot().iter("DataArray"):
            column = find(array.get("Name"), BELT_VTU) or find(array.get("Name"), PULLEYS_VTU)
            if column is not None and column.unit != "-":
                # after the data: meshio reads the element's leading text, VTK the key
                key = ElementTree.SubElement(array, "InformationKey", name="UNITS_LABEL",
                                             location="vtkDataArray")
                key.text = column.unit
        if t is not None:
            grid = tree.getroot().find("UnstructuredGrid")
            field = ElementTree.Element("FieldData")
            value = ElementTree.SubElement(field, "DataArray", type="Float64", Name="TimeValue",
                                           NumberOfTuples="1", format="ascii")
            value.text = repr(float(t))
            grid.insert(0, field)
        tree.write(temporary, xml_declaration=True, encoding="utf-8")


def write_parts(directory, parts, t=None, suffix=""):
    """Each part as ``<directory>/<name><suffix>.vtu``; returns {name: path}."""
    files = {}
    for name, mesh in parts.items():
        files[name] = Path(directory) / f"{name}{suffix}.vtu"
        write_vtu(files[name], mesh, t)
    return files


def write_vtm(path, files):
    """A VTK multiblock (.vtm) of the .vtu ``files`` {part name: path}, each block named after
    its part (relative file names: the .vtm moves with them)."""
    rows = "\n".join(f'    <DataSet index="{k}" name={quoteattr(name)} '
                      f'file={quoteattr(os.path.relpath(file, Path(path).parent))}/>'
                      for k, (name, file) in enumerate(files.items()))
    with atomic(path) as temporary:
        temporary.write_text('<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" '
                             f'version="1.0">\n  <vtkMultiBlockDataSet>\n{rows}\n'
                             "  </vtkMultiBlockDataSet>\n</VTKFile>\n")


class PvdSeries:
    """A ParaView collection (.pvd) of one named multiblock (.vtm) per time, whose blocks are
    the parts (belt, pulleys): readers show the parts by name (ParaView, and pyvista's
    ``PVDReader``, which ignores the names of a .pvd's own datasets, one level down:
    ``reader.read()[0]["belt"]``).  Rewritten (atomically) after every frame, so that it
    always opens."""

    def __init__(self, path):
        self.path = Path(path)
        self.times = []
        self.datasets = []                   # (time, .vtm file relative to the .pvd)

    @classmethod
    def resume(cls, path, until):
        """The series of an existing .pvd, without its frames after time ``until`` [s]."""
        series = cls(path)
        for element in ElementTree.parse(series.path).getroot().iter("DataSet"):
            time = float(element.get("timestep"))
            if time <= until:
                series.datasets.append((time, element.get("file")))
        series.times = [time for time, _ in series.datasets]
        return series

    def add(self, time, files):
        """Files {part name: .vtu path} of the state at ``time`` [s], after every earlier one:
        their .vtm is written beside the first."""
        time = float(time)
        if self.times and not time > self.times[-1]:
            raise ValueError(f"a frame at t = {time!r} s after t = {self.times[-1]!r} s: the "
                             "times of a series must increase")
        first = Path(next(iter(files.values())))
        frame = first.with_name(f"frame_{len(self.times):05d}.vtm")
        write_vtm(frame, files)
        self.times.append(time)
        self.datasets.append((time, Path(os.path.relpath(frame, self.path.parent)).as_posix()))
        rows = "\n".join(f'    <DataSet timestep="{t!r}" part="0" file={quoteattr(file)}/>'
                         for t, file in self.datasets)
        with atomic(self.path) as temporary:
            temporary.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" '
                                 'version="0.1">\n'
                                 f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
