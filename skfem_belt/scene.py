"""Scene files (TOML): what a run needs, checked before anything runs.  SI units throughout.

``load_scene(path)`` / ``Scene.from_dict(data)`` return a ``Scene`` whose ``data`` is the scene
as read with defaults filled in.  ``skfem-belt --help`` prints ``reference()``.
"""
import copy
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .overrides import apply_overrides, as_pairs
from .scene_files import resolve_files
from .schema import Key, Problems, SceneError, Table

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
    "kind": Key("string", "shape of the path; 'pulleys': an open belt counter-clockwise around "
                "the [[pulley]]s (centreline at radius r + thickness/2), x = 0 where it leaves "
                "the first one", default="line",
                choices=("line", "arc", "circle", "chain", "pulleys")),
    "stress_free": Key("string", "'straight': the stress-free belt is straight (reference "
                       "curvature 0); 'path': the path itself is stress-free (as the mesh "
                       "interpolates it: K0 is the curvature of the interpolated path); "
                       "'released': the path is stress-free at first and its curvature is "
                       "released to straight over release_times", default="straight",
                       choices=("straight", "path", "released")),
    "release_times": Key("numbers", "[t0, t1] of the release (stress_free = \"released\")",
                         unit="s", default=[0.0, 0.05], minimum=0.0),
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
    "pulleys": {"pulleys": Key("strings", "pulley names in counter-clockwise order (default: "
                               "all [[pulley]]s as listed)")},
})

MESH = Table("mesh", "nodes along the reference arc length (give one of elements, "
             "element_size, nodes, file, or contact_size + span_size)", {
    "elements": Key("integer", "number of equal elements", minimum=1),
    "element_size": Key("number", "target element length (rounded to fit the path)", unit="m",
                        minimum=0.0, exclusive=True),
    "nodes": Key("numbers", "node arc lengths from 0 (graded meshes; for a closed path without "
                 "the end point)", unit="m", minimum=0.0),
    "file": Key("string", "a mesh written by skfem-belt (meshio .vtu with point data x), "
                "looked for relative to the scene file, the working directory, then the "
                "meshes shipped with skfem-belt"),
    "contact_size": Key("number", "element size on the pulley wraps (path kind \"pulleys\"; "
                        "with span_size)", unit="m", minimum=0.0, exclusive=True),
    "span_size": Key("number", "element size in the free spans", unit="m", minimum=0.0,
                     exclusive=True),
    "grading": Key("number", "largest size ratio of neighbouring elements between wraps and "
                   "spans (default: sizes jump at the region borders)", minimum=1.0,
                   exclusive=True),
    "contact_margin": Key("number", "extend the fine wrap regions by this much at both ends",
                          unit="m", default=0.0, minimum=0.0),
    "gauss_points": Key("integer", "Gauss points per element", default=4, minimum=2, maximum=10),
    "adapt": Key("table", "adapt the mesh automatically (static and stationary analyses; a "
                 "dynamic run adapts on its initial stationary or static state at the scene's "
                 "full speed before it starts), starting from the mesh given here: solve, "
                 "estimate the error of the axial force per element (N recovered from each "
                 "element's equilibrium, its end forces, against N_h; skfem_belt/estimate.py), "
                 "size every element for the "
                 "tolerance (an error ~ h^3 per element, neighbours within 2x), solve again "
                 "from the transferred state; each level's mesh is written to "
                 "meshes/level_<k>.vtu and summary.json \"adapt\" lists the levels, e.g. "
                 "{ tolerance = 0.01, max_elements = 400 }", item=Table(
                     "mesh.adapt", "adaptation targets", {
                         "tolerance": Key("number", "stop when the estimated max |N_h - N| "
                                          "along the belt is at most this times the largest "
                                          "axial force max |N_h|", default=0.01, minimum=0.0,
                                          exclusive=True),
                         "max_elements": Key("integer", "never more elements than this; if "
                                             "the tolerance needs more, the last mesh is kept "
                                             "and a warning is written (summary.json "
                                             "adapt.warning, stderr)", default=400,
                                             minimum=1)})),
})

SUPPORT = Table("support", "fixed DOFs at a node", {
    "at": Key("location", '"start", "end" or the arc length of a node', required=True, unit="m"),
    "fix": Key("strings", "fixed nodal DOFs: position rx, ry and slope drx, dry (both slope "
               "components also fix the stretch; a direction-only clamp along x fixes dry)",
               required=True,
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

_NEWTON = {
    "kind": Key("string", "analysis", default="static",
                choices=("static", "stationary", "dynamic", "modes")),
    "tolerance": Key("number", "Newton tolerance on the update (positions relative to the belt "
                     "length)", default=1e-10, minimum=0.0, exclusive=True),
    "max_iterations": Key("integer", "Newton iterations per step", default=25, minimum=1),
    "active_set_passes": Key("integer", "Newton passes on frozen contact branches before a "
                             "semi-smooth iteration on the law itself finishes (see "
                             "solvers/newton.py)", default=3, minimum=1),
    "load_steps": Key("integer", "load steps from 0 to the full load (halved on failure)",
                      default=10, minimum=1),
    "assembly": Key("string", "'fast': the built-in terms by their compiled kernels; 'forms': "
                    "every built-in term assembled from its scikit-fem form in forms.py in "
                    "every evaluation (the math as written, slower; tests hold the two equal)",
                    default="fast", choices=("fast", "forms")),
}
_SPEED_STEPS = Key("integer", "continuation steps in v0 from the static state to the "
                   "transport speed", default=10, minimum=1)

ANALYSIS = Table("analysis", "what to compute", _NEWTON, variants={
    "static": {
        "stability": Key("bool", "track the lowest eigenvalue of the tangent along the load path "
                         "and report where it becomes singular (buckling)", default=False)},
    "stationary": {"speed_steps": _SPEED_STEPS},
    "dynamic": {
        "t_end": Key("number", "end time", unit="s", required=True, minimum=0.0, exclusive=True),
        "dt": Key("number", "initial time step", unit="s", required=True, minimum=0.0,
                  exclusive=True),
        "dt_min": Key("number", "smallest step before giving up (default dt/1e4)", unit="s",
                      minimum=0.0, exclusive=True),
        "dt_max": Key("number", "largest step (default dt; 100 dt with time_tolerance)",
                      unit="s", minimum=0.0, exclusive=True),
        "time_tolerance": Key("number", "control the step on its local time error: the "
                              "estimate's max over the unknowns (positions relative to the "
                              "belt length, angles and slopes as they are) stays below this; "
                              "dt is then the first step", minimum=0.0, exclusive=True),
        "scheme": Key("string", "time integrator", default="trapezoidal",
                      choices=("trapezoidal", "newmark", "hht", "generalized_alpha")),
        "rho_inf": Key("number", "spectral radius at infinite frequency (hht: 0.5-1, "
                       "generalized_alpha: 0-1)", default=0.8, minimum=0.0, maximum=1.0),
        "beta": Key("number", "Newmark beta", default=0.25, minimum=0.0, exclusive=True,
                    maximum=0.5),
        "gamma": Key("number", "Newmark gamma", default=0.5, minimum=0.5, maximum=1.0),
        "output_every": Key("integer", "write a .vtu frame every N steps", default=10,
                            minimum=1),
        "output_interval": Key("number", "write a .vtu frame at every multiple of this time "
                               "instead (the steps land on them)", unit="s", minimum=0.0,
                               exclusive=True),
        "history_every": Key("integer", "write a history.csv row every N steps", default=1,
                             minimum=1),
        "initial": Key("string", "initial state: at rest in the reference configuration, the "
                       "static or stationary solution, or a saved state.npz", default="rest",
                       choices=("rest", "static", "stationary", "file")),
        "initial_state": Key("string", "state.npz of an earlier run (with initial = \"file\")"),
        "speed_steps": _SPEED_STEPS},
    "modes": {
        "modes": Key("integer", "how many eigenmodes to report per speed", default=6, minimum=1),
        "v0_values": Key("numbers", "transport speeds of a sweep (default: [transport] v0)",
                         unit="m/s"),
        "speed_steps": _SPEED_STEPS},
})

TRANSPORT = Table("transport", "axial transport speed of the material through the mesh "
                  "(give v0 or follow)", {
    "v0": Key("time_function", "speed v0 (a number, or {times = [...], values = [...]} for a "
              "piecewise linear v0(t))", unit="m/s"),
    "follow": Key("string", "name of a driven pulley: v0(t) = (r + H/2) omega(t) / stretch, "
                  "stretch = belt length around the shifted pulleys / reference length, in a "
                  "dynamic run steered to the drift-free speed (drift_time)"),
    "drift_time": Key("number", "with follow, in dynamic runs: time constant of the control "
                      "that steers v0 to the speed at which the belt's shape does not drift "
                      "through the mesh (drift.py; at least 100 time steps); 0 switches it off",
                      unit="s", default=0.1,
                      minimum=0.0),
    "form": Key("string", "transport terms as eq 30 or as eq 29 with its surface terms",
                default="eq30", choices=("eq30", "eq29")),
})

PULLEY = Table("pulley", "a rigid pulley: driven (omega given) or free (inertia given)", {
    "name": Key("string", "name (history columns <name>.angle, <name>.omega, <name>.torque)",
                required=True),
    "center": Key("vector2", "centre", unit="m", required=True),
    "radius": Key("number", "radius", unit="m", required=True, minimum=0.0, exclusive=True),
    "omega": Key("time_function", "prescribed angular velocity, counter-clockwise (driven "
                 "pulley)", unit="rad/s"),
    "inertia": Key("number", "moment of inertia (free pulley)", unit="kg m^2", minimum=0.0,
                   exclusive=True),
    "damping": Key("number", "viscous bearing torque per angular velocity (free pulley)",
                   unit="N m s", default=0.0, minimum=0.0),
    "load_torque": Key("time_function", "load torque opposing the rotation (free pulley)",
                       unit="N m", minimum=0.0),
    "shift": Key("vector2", "centre displacement, applied linearly over shift_times", unit="m",
                 default=[0.0, 0.0]),
    "shift_times": Key("numbers", "[t0, t1] of the shift", unit="s", default=[0.0, 0.0],
                       minimum=0.0),
})

CONTACT = Table("contact", "penalty roll contact with regularised Coulomb friction (paper "
                "section 5)", {
    "c_c": Key("number", "contact stiffness (pressure per penetration)", unit="N/m^3",
               required=True, minimum=0.0, exclusive=True),
    "c_cT": Key("number", "tangential creep factor (stress per slip speed)", unit="kg/(m^2 s)",
                required=True, minimum=0.0),
    "mu": Key("number", "friction coefficient", required=True, minimum=0.0),
    "friction": Key("string", "'vector': eq 49 as written, friction from the whole relative "
                    "velocity; 'tangential': from its tangential part only", default="vector",
                    choices=("vector", "tangential")),
    "points_per_element": Key("integer", "contact points per element, at the midpoints of "
                              "equal parts, each with the area A_c = W L / points (2: the "
                              "paper's, at +-L/4)", default=2, minimum=1),
    "law": Key("string", "a user's friction law instead of friction, \"file.py:function\" "
               "(looked for relative to the scene file, then the working directory) or "
               "\"package.module:function\": called with keyword arguments over the contact "
               "points in contact, relative (n, 2) v_roll - v_c [m/s], tangent (n, 2) the "
               "roll's unit tangent, normal_force (n,) |F_N| [N], area (n,) [m^2], pressure "
               "(n,) [Pa], mu, c_cT and law_parameters, it returns the friction force on the "
               "belt (n, 2) [N]; a law with stick/slip takes branch and returns (force, branch) "
               "(see skfem_belt.friction_laws)"),
    "law_parameters": Key("number_table", "numbers the law (and law_tangent) is called with "
                          "as keyword arguments, e.g. { v_s = 0.01 }"),
    "law_tangent": Key("string", "the law's derivatives, same arguments, returning "
                       "(d_relative (n, 2, 2), d_normal_force (n, 2)[, d_tangent (n, 2, 2)]) "
                       "(default: by complex step, exact)"),
})

PROBE = Table("probe", "a named point whose values go into history.csv as <name>.<quantity>", {
    "name": Key("string", "column prefix", required=True),
    "at": Key("location", '"start", "end" or an arc length', required=True, unit="m"),
    "quantities": Key("strings", "what to record", default=["rx", "ry"],
                      choices=("rx", "ry", "drx", "dry", "axial_force", "bending_moment",
                               "curvature", "speed")),
})

TERM = Table("term", "a user's own weak form as a model term (skfem_belt.FormTerm); a form "
             "is \"file.py:name\" (looked for relative to the scene file, then the working "
             "directory) or \"package.module:name\"", {
    "name": Key("string", "prefix of its history columns <name>.power and <name>_energy",
                required=True),
    "force": Key("string", "generalised force, a scikit-fem LinearForm added to the internal "
                 "forces (M q'' + f_int + f_term = f_ext); its w holds r, r0, rdot (the velocity "
                 "at a fixed mesh point), velocity (the material velocity r_t + v0 r'), "
                 "acceleration (the material acceleration), x, h, t (0 in steady analyses), "
                 "v0, EA, EI, rhoA and the parameters", required=True),
    "tangent": Key("string", "its derivative with respect to the DOFs, a BilinearForm "
                   "(default: exact, by complex steps of the force)"),
    "damping": Key("string", "its derivative with respect to the DOF velocities, a "
                   "BilinearForm (default: exact, by complex steps of the force, if it reads "
                   "rdot, velocity or acceleration)"),
    "load": Key("bool", "an external load: statics steps it with the load factor, as gravity "
                "and [[load]] (the force keeps the sign of f_term: a load along +y is "
                "-q * v[1])", default=False),
    "energy": Key("string", "its energy, a scikit-fem Functional (history column "
                  "<name>_energy)", unit="J"),
    "parameters": Key("number_table", "numbers the forms read as w[\"k\"], e.g. { k = 1.0e4 }"),
})

OUTPUT = Table("output", "where and how finely results are written", {
    "dir": Key("string", "output folder (overridden by --out)", default="out"),
    "points_per_element": Key("integer", "samples per element in profile.csv", default=8,
                              minimum=1),
    "vtu_points_per_element": Key("integer", "samples per element in the .vtu files",
                                  default=16, minimum=1),
})

TABLES = {"belt": BELT, "path": PATH, "mesh": MESH, "support": SUPPORT, "load": LOAD,
          "gravity": GRAVITY, "pulley": PULLEY, "contact": CONTACT, "transport": TRANSPORT,
          "analysis": ANALYSIS, "probe": PROBE, "term": TERM, "output": OUTPUT}
ARRAYS = ("support", "load", "pulley", "probe", "term")   # [[support]] etc.: arrays of tables
REQUIRED = ("belt", "path", "mesh")


@dataclass
class Scene:
    """A checked scene: ``data`` holds every table with defaults filled in."""

    data: dict
    source: Path = None

    @classmethod
    def from_dict(cls, data, source=None, overrides=()):
        """``overrides``: (key, value) pairs set before the check (see ``overrides``)."""
        data = apply_overrides(copy.deepcopy(data), overrides)
        _switch_kinds(data, overrides)
        return cls(resolve_files(check(data), source), source)

    @classmethod
    def from_file(cls, path, overrides=()):
        return cls.from_dict(read_toml(path), Path(path), overrides)

    def __getitem__(self, table):
        return self.data[table]

    def get(self, table, default=None):
        return self.data.get(table, default)


def _switch_kinds(data, overrides):
    """A table's kind set from outside (``--set analysis.kind=stationary`` on a dynamic
    scene) drops the keys the file gives for another kind that the new one does not use,
    with a one-line note on stderr; keys the overrides set themselves are checked as usual."""
    pairs = [(key.partition(".")[0], key.partition(".")[2], value) for key, value in overrides]
    for name, leaf, value in pairs:
        table, section = TABLES.get(name), data.get(name)
        if table is None or not table.variants or leaf != table.variant_key \
                or not isinstance(section, dict):
            continue
        allowed = table.allowed(section)
        set_too = {key for other, key, _ in pairs if other == name}
        other_kinds = {key for keys in table.variants.values() for key in keys}
        dropped = [key for key in section
                   if key not in allowed and key in other_kinds and key not in set_too]
        for key in dropped:
            del section[key]
        if dropped:
            shown = f'"{value}"' if isinstance(value, str) else value
            print(f"note: {name}.{leaf} = {shown}: dropped {', '.join(dropped)} (not used by "
                  f"this {leaf})", file=sys.stderr)


def read_toml(path):
    """The scene file as written (a dict, unchecked)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise SceneError(f"cannot read scene {path}: {err.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path} is not valid TOML: {err}") from None


def load_scene(path, overrides=()):
    """The scene of a TOML file; ``overrides``: ``["contact.mu=0.5", ...]`` or (key, value)
    pairs, checked as if written in the file."""
    return Scene.from_file(path, as_pairs(overrides))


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
    problems = Problems()                  # tables are independent: report all their problems
    for name, value in copy.deepcopy(data).items():
        if name in ARRAYS:
            items = value if isinstance(value, list) else [value]
            out[name] = []
            for i, item in enumerate(items):
                with problems.collect():
                    out[name].append(TABLES[name].check(f"{name}[{i}]", item))
        else:
            with problems.collect():
                out[name] = TABLES[name].check(name, value)
    problems.raise_any()
    for name in ("analysis", "output"):
        out.setdefault(name, TABLES[name].check(name, {}))
    for name in ARRAYS:
        out.setdefault(name, [])
    for verify, part in ((_check_belt, out["belt"]), (_check_mesh, out["mesh"]),
                         (_check_chain, out["path"]), (_check_analysis, out["analysis"]),
                         (_check_pulleys, out), (_check_names, out), (_check_adapt, out)):
        with problems.collect():
            verify(part)
    problems.raise_any()
    return out


def _check_names(scene):
    for table in ("probe", "pulley", "term"):
        names = [p["name"] for p in scene[table]]
        if len(set(names)) != len(names):
            raise SceneError(f"{table} names must be distinct, got {names}")
    if "transport" in scene and ("v0" in scene["transport"]) == ("follow" in scene["transport"]):
        raise SceneError("transport: give exactly one of v0 and follow")


def _check_pulleys(scene):
    for i, p in enumerate(scene["pulley"]):
        where = f"pulley[{i}] ({p['name']})"
        if ("omega" in p) == ("inertia" in p):
            raise SceneError(f"{where}: give omega (a driven pulley) or inertia (a free one)")
        if "omega" in p and ("load_torque" in p or p["damping"] > 0):
            raise SceneError(f"{where}: a driven pulley takes no load_torque or damping")
        t = p["shift_times"]
        if len(t) != 2 or t[1] < t[0]:
            raise SceneError(f"{where}.shift_times = {t}: must be [t0, t1] with t0 <= t1")
    _check_overlaps(scene["pulley"])
    path = scene["path"]
    if path["kind"] == "pulleys":
        names = [p["name"] for p in scene["pulley"]]
        chosen = path.get("pulleys", names)
        unknown = [n for n in chosen if n not in names]
        if unknown:
            raise SceneError(f"path.pulleys = {chosen}: no [[pulley]] named \"{unknown[0]}\"")
        if len(chosen) < 2:
            raise SceneError(f"path.pulleys = {chosen}: a belt needs at least two pulleys")
        if "thickness" not in scene["belt"]:
            raise SceneError("belt.thickness is missing: a belt around pulleys needs it")
    if path["stress_free"] == "released":
        t = path["release_times"]
        if len(t) != 2 or not t[1] > t[0]:
            raise SceneError(f"path.release_times = {t}: must be [t0, t1] with t0 < t1")
    mesh = scene["mesh"]
    if ("contact_size" in mesh) != ("span_size" in mesh):
        raise SceneError("mesh: contact_size and span_size go together")
    if "contact_size" in mesh and path["kind"] != "pulleys":
        raise SceneError('mesh.contact_size: adaptive meshes need path kind = "pulleys"')
    if "contact" in scene and not scene["pulley"]:
        raise SceneError("[contact] without any [[pulley]]")


def _check_adapt(scene):
    if "adapt" not in scene["mesh"]:
        return
    analysis = scene["analysis"]
    if analysis["kind"] == "modes":
        raise SceneError('mesh.adapt: not for analysis.kind = "modes" (adapt a stationary '
                         "run and give its mesh file)")
    if analysis["kind"] == "dynamic" and analysis["initial"] == "file":
        raise SceneError('mesh.adapt: a dynamic run adapts before it starts, and a state from '
                         'analysis.initial = "file" belongs to the mesh it was saved on')


def _check_overlaps(pulleys):
    """Rigid pulleys may not overlap, at the start or after their shifts."""
    for j, b in enumerate(pulleys):
        for i, a in enumerate(pulleys[:j]):
            for shifted in (False, True):
                ca, cb = (np.add(p["center"], p["shift"] if shifted else 0.0) for p in (a, b))
                distance = float(np.hypot(*(cb - ca)))
                if distance < a["radius"] + b["radius"]:
                    how = "coincides with" if distance == 0.0 else "overlaps"
                    when = " after its shift" if shifted else ""
                    raise SceneError(
                        f"pulley[{j}] ({b['name']}).center = {b['center']}: {how} pulley[{i}] "
                        f"({a['name']}){when} (centre distance {distance:.6g} m < sum of radii "
                        f"{a['radius'] + b['radius']:.6g} m)")


def _check_analysis(analysis):
    if analysis["kind"] == "dynamic":
        if analysis["dt"] > analysis["t_end"]:
            raise SceneError(f"analysis.dt = {analysis['dt']}: must be <= t_end = "
                             f"{analysis['t_end']} s")
        if analysis.get("dt_min", 0.0) > analysis["dt"]:
            raise SceneError(f"analysis.dt_min = {analysis['dt_min']}: must be <= dt = "
                             f"{analysis['dt']} s")
        if (analysis["initial"] == "file") != ("initial_state" in analysis):
            raise SceneError('analysis.initial_state: give it exactly when analysis.initial = '
                             '"file"')
        if analysis.get("dt_max", analysis["dt"]) < analysis["dt"]:
            raise SceneError(f"analysis.dt_max = {analysis['dt_max']}: must be >= dt = "
                             f"{analysis['dt']}")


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
    given = [k for k in ("elements", "element_size", "nodes", "file", "contact_size") if k in mesh]
    if len(given) != 1:
        raise SceneError("mesh: give exactly one of elements, element_size, nodes, file, "
                         f"contact_size + span_size (got {', '.join(given) or 'none'})")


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
