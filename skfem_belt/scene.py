"""Scene files (TOML): what a run needs, checked before anything runs.  SI units throughout.

``load_scene(path)`` / ``Scene.from_dict(data)`` return a ``Scene`` whose ``data`` is the scene
as read with defaults filled in.  ``skfem-belt --help`` prints ``reference()``.
"""
import copy
from dataclasses import dataclass
from pathlib import Path

from .schema import Key, SceneError, Table

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

BELT = Table("belt", "section and material", {
    "E": Key("number", "Young's modulus", unit="Pa", minimum=0.0, exclusive=True),
    "density": Key("number", "mass density", unit="kg/m^3", minimum=0.0, exclusive=True),
    "width": Key("number", "section width W", unit="m", minimum=0.0, exclusive=True),
    "thickness": Key("number", "section thickness H", unit="m", minimum=0.0, exclusive=True),
    "EA": Key("number", "axial stiffness, overrides E W H", unit="N", minimum=0.0, exclusive=True),
    "EI": Key("number", "bending stiffness, overrides E W H^3/12", unit="N m^2", minimum=0.0,
              exclusive=True),
    "rhoA": Key("number", "mass per length, overrides density W H", unit="kg/m", minimum=0.0,
                exclusive=True),
    "damping_EA": Key("number", "axial strain-rate damping", unit="N s", minimum=0.0, default=0.0),
    "damping_EI": Key("number", "curvature-rate damping", unit="N m^2 s", minimum=0.0, default=0.0),
})

_SEGMENT = Table("path.segments", "one piece of a chain: {line = length} or {arc = radius, angle = sweep}", {
    "line": Key("number", "length of a straight piece", unit="m", minimum=0.0, exclusive=True),
    "arc": Key("number", "radius of a circular piece", unit="m", minimum=0.0, exclusive=True),
    "angle": Key("number", "signed sweep of an arc, > 0 counter-clockwise", unit="rad"),
})

PATH = Table("path", "reference (undeformed, unstressed-length) centreline", {
    "kind": Key("string", "shape of the path", default="line",
                choices=("line", "arc", "circle", "chain")),
    "stress_free": Key("string", "'straight': the stress-free belt is straight (reference "
                       "curvature 0); 'path': the path itself is stress-free", default="straight",
                       choices=("straight", "path")),
}, variants={
    "line": {"start": Key("vector2", "start point", unit="m", required=True),
             "end": Key("vector2", "end point", unit="m", required=True)},
    "arc": {"center": Key("vector2", "centre", unit="m", required=True),
            "radius": Key("number", "radius", unit="m", required=True, minimum=0.0, exclusive=True),
            "start_angle": Key("number", "polar angle of the start point", unit="rad", default=0.0),
            "sweep": Key("number", "signed sweep, > 0 counter-clockwise", unit="rad", required=True)},
    "circle": {"center": Key("vector2", "centre", unit="m", required=True),
               "radius": Key("number", "radius", unit="m", required=True, minimum=0.0,
                             exclusive=True),
               "start_angle": Key("number", "polar angle where x = 0 sits (counter-clockwise "
                                  "loop)", unit="rad", default=-1.5707963267948966)},
    "chain": {"start": Key("vector2", "start point", unit="m", required=True),
              "direction": Key("number", "angle of the start tangent", unit="rad", default=0.0),
              "segments": Key("tables", "pieces in order", required=True, item=_SEGMENT)},
})

MESH = Table("mesh", "nodes along the reference arc length (give one of elements, "
             "element_size, nodes)", {
    "elements": Key("integer", "number of equal elements", minimum=1),
    "element_size": Key("number", "target element length (rounded to fit the path)", unit="m",
                        minimum=0.0, exclusive=True),
    "nodes": Key("numbers", "node arc lengths from 0 (graded meshes; for a closed path without "
                 "the end point)", unit="m", minimum=0.0),
    "gauss_points": Key("integer", "Gauss points per element", default=4, minimum=2, maximum=10),
})

SUPPORT = Table("support", "fixed DOFs at a node", {
    "at": Key("location", '"start", "end" or the arc length of a node', required=True, unit="m"),
    "fix": Key("strings", "fixed nodal DOFs: position rx, ry and slope drx, dry", required=True,
               choices=("rx", "ry", "drx", "dry")),
    "displacement": Key("vector2", "prescribed displacement of the fixed position", unit="m",
                        default=[0.0, 0.0]),
})

LOAD = Table("load", "point load at a node", {
    "at": Key("location", '"start", "end" or the arc length of a node', required=True, unit="m"),
    "force": Key("vector2", "force (dead load unless follower)", unit="N", default=[0.0, 0.0]),
    "moment": Key("number", "moment, counter-clockwise", unit="N m", default=0.0),
    "follower": Key("bool", "the force turns with the belt's tangent", default=False),
})

GRAVITY = Table("gravity", "distributed weight rhoA g", {
    "g": Key("vector2", "gravitational acceleration", unit="m/s^2", required=True),
})

ANALYSIS = Table("analysis", "what to compute", {
    "kind": Key("string", "analysis", default="static", choices=("static",)),
    "load_steps": Key("integer", "load steps from 0 to the full load (halved on failure)",
                      default=10, minimum=1),
    "tolerance": Key("number", "Newton tolerance on the update (positions relative to the belt "
                     "length)", default=1e-10, minimum=0.0, exclusive=True),
    "max_iterations": Key("integer", "Newton iterations per step", default=25, minimum=1),
    "stability": Key("bool", "track the lowest eigenvalues of the tangent along the load path "
                     "and report where it becomes singular (buckling)", default=False),
})

OUTPUT = Table("output", "where and how finely results are written", {
    "dir": Key("string", "output folder (overridden by --out)", default="out"),
    "points_per_element": Key("integer", "samples per element in profile.csv", default=8,
                              minimum=1),
    "vtu_points_per_element": Key("integer", "samples per element in the .vtu files",
                                  default=16, minimum=1),
})

TABLES = {"belt": BELT, "path": PATH, "mesh": MESH, "support": SUPPORT, "load": LOAD,
          "gravity": GRAVITY, "analysis": ANALYSIS, "output": OUTPUT}
ARRAYS = ("support", "load")                 # [[support]], [[load]]: arrays of tables
REQUIRED = ("belt", "path", "mesh")


@dataclass
class Scene:
    """A checked scene: ``data`` holds every table with defaults filled in."""

    data: dict
    source: Path = None

    @classmethod
    def from_dict(cls, data, source=None):
        return cls(check(data), source)

    @classmethod
    def from_file(cls, path):
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as err:
            raise SceneError(f"cannot read scene {path}: {err.strerror}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise SceneError(f"{path} is not valid TOML: {err}") from None
        return cls.from_dict(data, path)

    def __getitem__(self, table):
        return self.data[table]

    def get(self, table, default=None):
        return self.data.get(table, default)


def load_scene(path):
    return Scene.from_file(path)


def check(data):
    """Validate a scene dict; returns a normalised deep copy."""
    if not isinstance(data, dict):
        raise SceneError("a scene must be a table of tables")
    unknown = [k for k in data if k not in TABLES]
    if unknown:
        raise SceneError(f"[{unknown[0]}]: unknown table; allowed tables are " + ", ".join(TABLES))
    for name in REQUIRED:
        if name not in data:
            raise SceneError(f"[{name}] is missing: {TABLES[name].doc}")
    out = {}
    for name, value in copy.deepcopy(data).items():
        if name in ARRAYS:
            items = value if isinstance(value, list) else [value]
            out[name] = [TABLES[name].check(f"{name}[{i}]", item) for i, item in enumerate(items)]
        else:
            out[name] = TABLES[name].check(name, value)
    for name in ("analysis", "output"):
        out.setdefault(name, TABLES[name].check(name, {}))
    for name in ARRAYS:
        out.setdefault(name, [])
    _check_belt(out["belt"])
    _check_mesh(out["mesh"])
    _check_chain(out["path"])
    return out


def _check_belt(belt):
    derived = ("E", "density", "width", "thickness")
    direct = ("EA", "EI", "rhoA")
    for name in direct:
        if name not in belt:
            missing = [k for k in derived if k not in belt]
            if missing:
                raise SceneError(f"belt.{missing[0]} is missing: give E, density, width and "
                                 f"thickness, or {', '.join(direct)} (belt.{name} is not given)")


def _check_mesh(mesh):
    given = [k for k in ("elements", "element_size", "nodes") if k in mesh]
    if len(given) != 1:
        raise SceneError(f"mesh: give exactly one of elements, element_size, nodes (got "
                         f"{', '.join(given) or 'none'})")


def _check_chain(path):
    if path["kind"] != "chain":
        return
    for i, seg in enumerate(path["segments"]):
        if ("line" in seg) == ("arc" in seg) or ("arc" in seg) != ("angle" in seg):
            raise SceneError(f"path.segments[{i}] = {seg}: must be {{line = length}} or "
                             "{arc = radius, angle = sweep}")
        if "arc" in seg and seg["angle"] == 0.0:
            raise SceneError(f"path.segments[{i}].angle = 0.0: an arc needs a non-zero sweep")


def reference():
    """The scene reference printed by ``skfem-belt --help``."""
    parts = []
    for name, table in TABLES.items():
        header = f"[[{name}]]  {table.doc}" if name in ARRAYS else None
        parts.append(table.help(header))
    return "\n\n".join(parts)
