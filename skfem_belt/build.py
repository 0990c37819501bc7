"""Turn a checked scene into the objects of the Python API: path, mesh, section and model."""
import inspect
from pathlib import Path

import numpy as np

from . import path as paths
from .beltpath import belt_around, graded_nodes, read_mesh
from .contact import RollContact
from .friction_laws import LawDefinitionError, UserLaw
from .functions import PiecewiseLinear
from .mesh import BeltMesh
from .model import BeltModel, Support
from .pulleys import Pulley, Pulleys
from .schema import SceneError
from .section import Section
from .terms import GaugeSpring, NodalLoad
from .transport import Transport


def _function(value):
    return PiecewiseLinear(value["times"], value["values"])


def build_pulleys(data):
    out = []
    for p in data["pulley"]:
        out.append(Pulley(p["name"], p["center"], p["radius"],
                          omega=_function(p["omega"]) if "omega" in p else None,
                          inertia=p.get("inertia", 0.0), damping=p["damping"],
                          load_torque=_function(p["load_torque"]) if "load_torque" in p else None,
                          shift=p["shift"], shift_times=tuple(p["shift_times"])))
    return out


def _belt_path(data, pulleys, final=False):
    """BeltPath of a [path] kind = "pulleys" (with the shifted centres if ``final``)."""
    by_name = {p.name: p for p in pulleys}
    chosen = [by_name[n] for n in data["path"].get("pulleys", list(by_name))]
    centers = [p.final_center() if final else p.center for p in chosen]
    try:
        return belt_around(centers, [p.radius for p in chosen], 0.5 * data["belt"]["thickness"])
    except ValueError as err:
        raise SceneError(f"path (pulleys): {err}") from None


def build_section(belt):
    overrides = {k: belt.get(k) for k in ("EA", "EI", "rhoA")}
    damping = dict(damping_EA=belt["damping_EA"], damping_EI=belt["damping_EI"])
    if all(k in belt for k in ("E", "density", "width", "thickness")):
        return Section.rectangle(belt["E"], belt["density"], belt["width"], belt["thickness"],
                                 **overrides, **damping)
    return Section(**overrides, width=belt.get("width", 0.0), thickness=belt.get("thickness", 0.0),
                   **damping)


def build_path(p, data=None):
    kind = p["kind"]
    if kind == "pulleys":
        return _belt_path(data, build_pulleys(data)).path
    try:
        if kind == "line":
            return paths.line(p["start"], p["end"])
        if kind == "arc":
            return paths.arc(p["center"], p["radius"], p["start_angle"], p["sweep"])
        if kind == "circle":
            return paths.circle(p["center"], p["radius"], p["start_angle"])
        return _chain(p)
    except ValueError as err:
        raise SceneError(f"path ({kind}): {err}") from None


def _chain(p):
    point = np.asarray(p["start"], dtype=float)
    heading = p["direction"]
    segments = []
    for seg in p["segments"]:
        if "line" in seg:
            end = point + seg["line"] * np.array([np.cos(heading), np.sin(heading)])
            segments.append(paths.Line(point, end))
        else:
            radius, sweep = seg["arc"], seg["angle"]
            normal = np.sign(sweep) * np.array([-np.sin(heading), np.cos(heading)])
            center = point + radius * normal
            start_angle = np.arctan2(*(point - center)[::-1])
            arc = paths.Arc(center, radius, start_angle, sweep)
            segments.append(arc)
            end = arc.point(arc.length)[:, 0]
            heading += sweep
        point = end
    return paths.Chain(segments)


def build_mesh(m, path, regions=(), directory=None):
    closed = path.closed
    order = 2 * m["gauss_points"] - 1
    if "file" in m:
        file = Path(m["file"])
        if not file.is_absolute() and directory is not None:
            file = Path(directory) / file
        try:
            mesh = read_mesh(file, intorder=order)
        except (OSError, ValueError, KeyError) as err:
            raise SceneError(f"mesh.file = \"{m['file']}\": {err}") from None
        if mesh.closed != closed or abs(mesh.length - path.length) > 1e-9 * path.length:
            raise SceneError(f"mesh.file = \"{m['file']}\": the mesh ({'closed' if mesh.closed else 'open'}, "
                             f"{mesh.length:.9g} m) does not fit the path ({path.length:.9g} m)")
        return mesh
    if "contact_size" in m:
        nodes = graded_nodes(path.length, regions, m["contact_size"], m["span_size"],
                             m.get("grading"), m["contact_margin"])
        return BeltMesh(nodes, closed=True, length=path.length, intorder=order)
    if "elements" in m:
        return BeltMesh.uniform(path.length, m["elements"], closed=closed, intorder=order)
    if "element_size" in m:
        n = max(1, int(np.ceil(path.length / m["element_size"] - 1e-9)))
        return BeltMesh.uniform(path.length, n, closed=closed, intorder=order)
    nodes = np.asarray(m["nodes"], dtype=float)
    end = path.length
    try:
        if closed:
            if nodes[0] != 0.0 or nodes[-1] >= end:
                raise ValueError(f"mesh.nodes of a closed path must start at 0 and stay below "
                                 f"the loop length {end:g} m")
            return BeltMesh(nodes, closed=True, length=end, intorder=order)
        if nodes[0] != 0.0 or abs(nodes[-1] - end) > 1e-9 * end:
            raise ValueError(f"mesh.nodes must run from 0 to the path length {end:g} m")
        nodes[-1] = end
        return BeltMesh(nodes, intorder=order)
    except ValueError as err:
        raise SceneError(f"mesh.nodes = {list(nodes)}: {err}") from None


def node_of(where, at, mesh):
    """Node index of a scene location ("start", "end" or an arc length)."""
    if at == "start":
        return 0
    if at == "end":
        if mesh.closed:
            raise SceneError(f'{where} = "end": a closed belt has no end; give an arc length')
        return mesh.n_nodes - 1
    try:
        return mesh.node_at(at)
    except ValueError:
        raise SceneError(f"{where} = {at}: no mesh node at that arc length (nodes at "
                         f"{_few(mesh.x)} m)") from None


def _few(x):
    shown = ", ".join(f"{v:g}" for v in x[:6])
    return shown + (", ..." if x.size > 6 else "")


def build_model(scene, terms=(), **options):
    """A ``BeltModel`` for a scene with only the terms it asks for: inertia for dynamic and
    modes analyses, transport terms with [transport] (or a modes sweep over v0), gravity with
    [gravity], contact with [contact] and pulleys; then the scene's [[term]]s and ``terms``
    (``FormTerm``s or other ``terms.base.Term``s from Python).  ``options`` go to the model."""
    data = scene.data if hasattr(scene, "data") else scene
    directory = scene.source.parent if getattr(scene, "source", None) else None
    analysis = data["analysis"]
    section = build_section(data["belt"])
    pulleys = build_pulleys(data)
    regions = ()
    if data["path"]["kind"] == "pulleys":
        belt = _belt_path(data, pulleys)
        path, regions = belt.path, belt.regions
    else:
        path = build_path(data["path"])
    mesh = build_mesh(data["mesh"], path, regions, directory)
    supports = [Support(node_of(f"support[{i}].at", s["at"], mesh), tuple(s["fix"]),
                        tuple(s["displacement"]))
                for i, s in enumerate(data["support"])]
    nodes = [s.node for s in supports]
    for i, s in enumerate(supports):
        if nodes.count(s.node) > 1:
            raise SceneError(f"support[{i}].at: two supports at the same node; list all fixed "
                             "DOFs of a node in one [[support]]")
    loads = [NodalLoad(node_of(f"load[{i}].at", l["at"], mesh), tuple(l["force"]), l["moment"],
                       l["follower"])
             for i, l in enumerate(data["load"])]
    gravity = data["gravity"]["g"] if "gravity" in data else None
    stress_free = data["path"]["stress_free"]
    reference = mesh.nodal_values(path)
    K0 = _reference_curvature(mesh, reference) if stress_free != "straight" else 0.0
    release = data["path"]["release_times"] if stress_free == "released" else None
    transport, form = None, "eq30"
    if "transport" in data:
        transport = Transport(_transport_speed(data, pulleys))
        form = data["transport"]["form"]
    moving = (transport is not None and not transport.function.is_zero) or any(
        v != 0.0 for v in analysis.get("v0_values", ()))
    extra = []
    if pulleys:
        drive = Pulleys(pulleys)
        extra.append(drive)
        if "contact" in data:
            c = data["contact"]
            if not (section.width > 0 and section.thickness > 0):
                raise SceneError("[contact] needs belt.width and belt.thickness")
            unused = [k for k in ("law_parameters", "law_tangent") if k in c and "law" not in c]
            if unused:
                raise SceneError(f"contact.{unused[0]} is given without contact.law")
            law = _user_law(c, directory) if "law" in c else c["friction"]
            extra.append(RollContact(drive, c["c_c"], c["c_cT"], c["mu"], law,
                                     points_per_element=c["points_per_element"]))
            if mesh.closed and not supports:
                extra.append(GaugeSpring(_gauge_node(mesh, regions), 1e-2 * section.EA / mesh.length))
    if data.get("term"):
        from .terms.form_term import terms_from_scene
        extra += terms_from_scene(data["term"], directory)
    extra += list(terms)
    options.setdefault("assembly", analysis["assembly"])
    model = BeltModel(mesh, section, reference, K0=K0, supports=supports,
                      loads=loads, gravity=gravity, transport=transport, transport_form=form,
                      terms=extra, path=path, regions=regions, K0_release=release,
                      moving=moving,
                      inertia=analysis["kind"] in ("dynamic", "modes"), **options)
    model.built_with = (tuple(terms), dict(options))   # to build it again on an adapted mesh
    for term in model.terms:
        if analysis["kind"] not in term.analyses:
            raise SceneError(f"analysis.kind = \"{analysis['kind']}\": the term {term.name} "
                             f"supports only {', '.join(sorted(term.analyses))}")
    return model


def _user_law(contact, directory):
    """The ``UserLaw`` of [contact] law (and law_tangent, law_parameters)."""
    from .terms.form_term import _module
    functions, modules = {}, {}
    for key in ("law", "law_tangent"):
        if key not in contact:
            continue
        spec = contact[key]
        source, _, attribute = spec.rpartition(":")
        if not source or not attribute:
            raise SceneError(f'contact.{key} = "{spec}": give "file.py:function" or '
                             '"package.module:function"')
        module = _module("contact", key, spec, source, directory, modules)
        function = getattr(module, attribute, None)
        if not callable(function):
            defined = sorted(k for k, v in vars(module).items()
                             if inspect.isfunction(v) and not k.startswith("_"))
            raise SceneError(f'contact.{key} = "{spec}": {source} has no function {attribute!r} '
                             f"(its functions: {', '.join(defined) or 'none'})")
        functions[key] = function
    try:
        return UserLaw(functions["law"], functions.get("law_tangent"), name=contact["law"],
                       **contact.get("law_parameters", {}))
    except LawDefinitionError as err:
        raise SceneError(str(err)) from None


def _transport_speed(data, pulleys):
    transport = data["transport"]
    if "v0" in transport:
        return _function(transport["v0"])
    name = transport["follow"]
    by_name = {p.name: p for p in pulleys}
    if name not in by_name or not by_name[name].driven:
        raise SceneError(f"transport.follow = \"{name}\": must name a driven [[pulley]]")
    if data["path"]["kind"] != "pulleys":
        raise SceneError('transport.follow needs path kind = "pulleys"')
    stretch = _belt_path(data, pulleys, final=True).length / _belt_path(data, pulleys).length
    radius = by_name[name].radius + 0.5 * data["belt"]["thickness"]
    omega = by_name[name].omega
    return PiecewiseLinear(omega.times, tuple(radius * w / stretch for w in omega.values))


def _gauge_node(mesh, regions):
    """The node nearest the middle of the first free span (or node 0)."""
    spans = [r for r in regions if r.kind == "span"]
    if not spans:
        return 0
    middle = 0.5 * (spans[0].start + spans[0].end)
    return int(np.argmin(np.abs(mesh.x - middle)))


def _reference_curvature(mesh, reference):
    """K0 at reference arc lengths x [1/m]: the curvature (eq 36) of the initial configuration
    as the mesh interpolates it, not the path's own.  The path's curvature jumps where a span
    meets a wrap, which a cubic element cannot follow: K0 from the path would put bending
    forces of the size EI / h^2 into the element holding the jump (1e12 rad/s^2 of slope
    acceleration on 10^4 elements), and the initial state would not be stress-free."""
    def K0(x):
        x = np.asarray(x, dtype=float)
        at = np.mod(x.ravel(), mesh.length) if mesh.closed else x.ravel()
        _, r_x, r_xx = mesh.evaluate(reference, at)
        K = (r_x[0] * r_xx[1] - r_x[1] * r_xx[0]) / (r_x[0] ** 2 + r_x[1] ** 2)
        return K.reshape(x.shape)
    return K0
