"""The centreline of an open belt around two or more pulleys, and meshes adapted to it.

The belt runs counter-clockwise around pulleys listed in order (the pulleys inside the loop):
free spans are the outer tangent lines between consecutive pulleys, wraps are arcs of radius
r_i + H/2 (the centreline of a belt of thickness H whose inner surface lies on the pulley).
Arc length x = 0 is where the belt leaves the first pulley; the chain is

    span 0 -> 1, wrap on 1, span 1 -> 2, ..., span n-1 -> 0, wrap on 0.
"""
import contextlib
import io
from dataclasses import dataclass

import numpy as np

from .mesh import BeltMesh
from .path import Arc, Chain, Line


@dataclass(frozen=True)
class Region:
    kind: str            # "span" or "wrap"
    start: float         # arc length [m]
    end: float
    pulley: int          # the pulley wrapped, or the one the span leaves


@dataclass(frozen=True)
class BeltPath:
    path: Chain
    regions: tuple

    @property
    def length(self):
        return self.path.length

    def wraps(self):
        return [r for r in self.regions if r.kind == "wrap"]


def _angle(v):
    return float(np.arctan2(v[1], v[0]))


def belt_around(centers, radii, offset):
    """BeltPath of a counter-clockwise belt around circles (centres, pulley radii) [m].

    ``offset`` is H/2: the centreline runs at radius r + offset.
    """
    centers = np.asarray(centers, dtype=float)
    R = np.asarray(radii, dtype=float) + offset
    n = len(R)
    if n < 2:
        raise ValueError("a belt needs at least two pulleys")
    leave, arrive, heading = [], [], []
    for i in range(n):
        j = (i + 1) % n
        D = centers[j] - centers[i]
        dist = float(np.hypot(*D))
        if dist <= abs(R[i] - R[j]):
            raise ValueError(f"pulleys {i} and {j} overlap: no open belt between them")
        e = D / dist
        beta = np.arcsin((R[i] - R[j]) / dist)
        tau = np.array([np.cos(beta) * e[0] - np.sin(beta) * e[1],
                        np.sin(beta) * e[0] + np.cos(beta) * e[1]])
        right = np.array([tau[1], -tau[0]])                  # pulley centres on the left
        leave.append(centers[i] + R[i] * right)
        arrive.append(centers[j] + R[j] * right)
        heading.append(tau)
    segments, regions, s = [], [], 0.0
    for i in range(n):
        j = (i + 1) % n
        span = Line(leave[i], arrive[i])
        segments.append(span)
        regions.append(Region("span", s, s + span.length, i))
        s += span.length
        start = _angle(arrive[i] - centers[j])
        sweep = np.mod(_angle(heading[j]) - _angle(heading[i]), 2.0 * np.pi)
        if not 0.0 < sweep < 2.0 * np.pi:
            raise ValueError(f"the belt does not wrap pulley {j}: list the pulleys in "
                             "counter-clockwise order around a convex loop")
        wrap = Arc(centers[j], R[j], start, sweep)
        segments.append(wrap)
        regions.append(Region("wrap", s, s + wrap.length, j))
        s += wrap.length
    return BeltPath(Chain(segments), tuple(regions))


def graded_nodes(length, regions, contact_size, span_size, grading=None, margin=0.0):
    """Node arc lengths of a closed loop: ``contact_size`` on wraps (extended by ``margin``),
    ``span_size`` on spans, and sizes growing by at most a factor ``grading`` per element in
    between (None: jump at the region border).
    """
    if not (contact_size > 0 and span_size > 0):
        raise ValueError("mesh sizes must be positive")
    if grading is not None and not grading > 1.0:
        raise ValueError(f"grading must be > 1, got {grading}")
    if grading is None:
        return _piecewise_uniform(length, regions, contact_size, span_size, margin)
    wraps = [(r.start - margin, r.end + margin) for r in regions if r.kind == "wrap"]
    # sample a size field finely and place nodes at equal steps of its integral
    s = np.linspace(0.0, length, 20001)
    dist = np.full_like(s, np.inf)
    for a, b in wraps:
        for shift in (-length, 0.0, length):
            lo, hi = a + shift, b + shift
            dist = np.minimum(dist, np.maximum(np.maximum(lo - s, s - hi), 0.0))
    # sizes h(d) = h_c + (G - 1) d away from the wraps: neighbours differ by about a factor G
    size = np.minimum(span_size, contact_size + (grading - 1.0) * dist)
    density = 1.0 / size
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(s))))
    count = max(3, int(np.ceil(integral[-1] - 1e-9)))
    return np.interp(np.arange(count) * integral[-1] / count, integral, s)


def _piecewise_uniform(length, regions, contact_size, span_size, margin):
    """Uniform elements per region (the paper's mesh): ceil(L / h) elements in each."""
    nodes = []
    for r in regions:
        grow = margin if r.kind == "wrap" else -margin
        a, b = r.start - grow, r.end + grow
        h = contact_size if r.kind == "wrap" else span_size
        n = max(1, int(np.ceil((b - a) / h - 1e-9)))
        nodes.append(np.linspace(a, b, n + 1)[:-1])
    x = np.mod(np.concatenate(nodes), length)
    x = np.unique(np.round(x, 12))
    return x - x[0] if x[0] < 1e-12 else np.concatenate(([0.0], x))


def write_mesh(path, mesh, points, regions=(), cell_data=None):
    """A belt mesh as .vtu: points (the reference centreline), point data ``x`` (reference arc
    length), cell data ``region`` (0 span, k + 1 wrap on pulley k) and ``length`` (element
    reference length; a closed mesh's last cell joins the last node to node 0), and any further
    ``cell_data`` {name: one value per element} (an adapted mesh's error indicators)."""
    n = mesh.n_nodes
    cells = np.column_stack((np.arange(n - 1), np.arange(1, n)))
    if mesh.closed:
        cells = np.vstack((cells, [n - 1, 0]))
    mid = mesh.element_start + 0.5 * mesh.element_length
    tag = np.zeros(mesh.n_elements, dtype=int)
    for r in regions:
        if r.kind == "wrap":
            tag[(mid >= r.start) & (mid < r.end)] = r.pulley + 1
    pts = np.column_stack((points[0], points[1], np.zeros(n)))
    import meshio                          # mesh I/O only: not loaded with the package
    meshio.write(path, meshio.Mesh(pts, [("line", cells)], point_data={"x": mesh.x},
                                   cell_data={"region": [tag], "length": [mesh.element_length],
                                              **{k: [np.asarray(v)] for k, v in
                                                 (cell_data or {}).items()}}),
                 file_format="vtu")


def read_mesh(path, intorder=7):
    """A ``BeltMesh`` from a file written by ``write_mesh`` (or any meshio line mesh with
    point data ``x``)."""
    import meshio                          # mesh I/O only: not loaded with the package
    said = io.StringIO()
    try:
        # meshio prints why a reader failed and may exit (SystemExit) instead of raising
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            m = meshio.read(path)
    except (Exception, SystemExit) as err:
        reason = " ".join((said.getvalue() or str(err)).split())
        raise ValueError(f"cannot read it as a mesh ({reason})") from None
    if "x" not in m.point_data:
        raise ValueError(f"{path}: a belt mesh needs point data 'x' (reference arc length)")
    x = np.asarray(m.point_data["x"], dtype=float)
    cells = np.vstack([c.data for c in m.cells if c.type == "line"])
    closed = bool(np.any((cells[:, 0] == len(x) - 1) & (cells[:, 1] == 0)))
    if closed:
        lengths = np.concatenate([np.asarray(c) for c in m.cell_data["length"]]) \
            if "length" in m.cell_data else None
        if lengths is None:
            raise ValueError(f"{path}: a closed belt mesh needs cell data 'length'")
        return BeltMesh(x, closed=True, length=float(lengths.sum()), intorder=intorder)
    return BeltMesh(x, intorder=intorder)
