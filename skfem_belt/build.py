"""Turn a checked scene into the objects of the Python API: path, mesh, section and model."""
import numpy as np

from . import path as paths
from .functions import PiecewiseLinear
from .loads import NodalLoad
from .mesh import BeltMesh
from .model import BeltModel, Support
from .schema import SceneError
from .section import Section
from .transport import Transport


def build_section(belt):
    overrides = {k: belt.get(k) for k in ("EA", "EI", "rhoA")}
    damping = dict(damping_EA=belt["damping_EA"], damping_EI=belt["damping_EI"])
    if all(k in belt for k in ("E", "density", "width", "thickness")):
        return Section.rectangle(belt["E"], belt["density"], belt["width"], belt["thickness"],
                                 **overrides, **damping)
    return Section(**overrides, width=belt.get("width", 0.0), thickness=belt.get("thickness", 0.0),
                   **damping)


def build_path(p):
    kind = p["kind"]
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


def build_mesh(m, path):
    closed = path.closed
    order = 2 * m["gauss_points"] - 1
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


def build_model(scene, **options):
    """A ``BeltModel`` for a scene (``options`` go to the model, e.g. assembly="forms")."""
    data = scene.data if hasattr(scene, "data") else scene
    section = build_section(data["belt"])
    path = build_path(data["path"])
    mesh = build_mesh(data["mesh"], path)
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
    K0 = _reference_curvature(path) if data["path"]["stress_free"] == "path" else 0.0
    transport, form = None, "eq30"
    if "transport" in data:
        speed = data["transport"]["v0"]
        transport = Transport(PiecewiseLinear(speed["times"], speed["values"]))
        form = data["transport"]["form"]
    return BeltModel(mesh, section, mesh.nodal_values(path), K0=K0, supports=supports,
                     loads=loads, gravity=gravity, transport=transport, transport_form=form,
                     path=path, **options)


def _reference_curvature(path):
    def K0(x):
        x = np.asarray(x, dtype=float)
        return path.curvature(np.mod(x.ravel(), path.length)).reshape(x.shape)
    return K0
