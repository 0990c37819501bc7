"""Automatic mesh adaptation (``[mesh] adapt``): solve, estimate, refine or coarsen, transfer.

The loop
--------
From the scene's own mesh: solve, estimate (``estimate``: max |N_h - N| per element), and
stop once the estimate is at most ``tolerance`` times the largest axial force.  Otherwise
the mesh is rebuilt to the sizes that the estimate asks for, the state is transferred to the
new mesh and solved again from there (not from the reference configuration), until the
estimate is below the tolerance or the mesh would need more than ``max_elements`` (or
``MAX_LEVELS`` levels): then the last mesh is kept with a warning (the analyses put it into
summary.json's "adapt" and "warnings" and print it).

Sizes
-----
The axial force error of an element shrinks like h^ORDER: r' of the cubic Hermite element
converges like h^3, and so does N = EA (|r'| - 1) once the mesh resolves the bending boundary
layers (measured on the paper's drive, meshes 40-78-158-316: orders 1.4, 2.3, 2.8).  So an
element with indicator eta above the goal (SAFETY x the target) asks for the size
h (goal / eta)^(1/ORDER); one below it keeps its size, or asks for MAX_COARSEN times it where
eta MAX_COARSEN^ORDER stays below the goal (``asked_sizes``).  The asked sizes become a field
along the belt whose slope is at most SLOPE (``size_field``), and the new nodes equidistribute
it, ceil(int dx / h) elements between consecutive nodes that must stay (``equidistributed``):
one level sizes the elements, where bisection would need a level per halving; neighbours
differ by at most GRADING (split if rounding leaves more).  Nodes that supports and loads
sit on, and the scene's first node, are kept.

What this costs against an ideal mesh (benchmarks/reports/adaptive.md): on the paper's drive
the same equidistribution driven by the true element errors instead of the estimate reaches
1 % with about 65 elements; the loop needs 70-80 (with [contact] points_per_element = 4:
about 55 and 66; more points gain nothing further).  The margin of the coarsening is what keeps
the levels monotone: coarsening to the goal itself (the field aiming at the goal from below
too) gets 64 elements at 0.7 % for one tolerance, but for others swings between 55 and 70
elements for all eight levels without settling, an element's error depending on its
neighbours' sizes and the estimate changing by 30 % between similar meshes.

Transfer
--------
The new nodes take the position and slope of the old solution there (the old element's cubic
Hermite interpolant): where the new mesh refines the old one (nodes inserted into an old
element) it holds the old configuration exactly; elsewhere the new interpolant of those nodal
values differs from the old one by the interpolation error.  The DOFs of the terms (pulley
angles or their rates) and the transport speed carry over unchanged.
"""
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .build import build_model
from .estimate import estimate

ORDER = 3.0             # convergence order of an element's indicator in its size
SAFETY = 0.6            # size elements for this fraction of the target: the error of an
                        # element also depends on its neighbours' sizes
MAX_REFINE = 8          # an element shrinks at most this much per level ...
MAX_COARSEN = 2.0       # ... and grows at most this much
SLOPE = 0.5             # largest rate of change of the size field, |dh/dx|: neighbouring
                        # elements differ by at most about (1 + SLOPE / 2) / (1 - SLOPE / 2)
GRADING = 2.0           # largest length ratio of neighbouring elements (the contract)
SUBSAMPLES = 8          # points per old element where the size field is sampled
MAX_LEVELS = 8


@dataclass(frozen=True)
class AdaptSettings:
    tolerance: float            # target of max |N_h - N| / max |N_h|
    max_elements: int

    @classmethod
    def of(cls, scene):
        """The scene's ``[mesh] adapt`` settings, or None."""
        table = scene["mesh"].get("adapt")
        return None if table is None else cls(table["tolerance"], table["max_elements"])


@dataclass
class Adapted:
    """What the loop ends with: the model on the last mesh, its solution (whatever ``solve``
    returned) and the levels for summary.json."""

    model: object
    solution: object
    levels: list = field(default_factory=list)
    warning: str = None
    failed: bool = False        # the first level did not solve: ``solution`` is that failure's

    def summary(self, settings):
        out = {"tolerance": settings.tolerance, "max_elements": settings.max_elements,
               "levels": self.levels, "elements": self.model.mesh.n_elements,
               "estimate": self.levels[-1]["estimate"] if self.levels else None}
        if self.warning:
            out["warning"] = self.warning
        return out


# ---- meshes -----------------------------------------------------------------------------------

def asked_sizes(lengths, indicator, target):
    """The size each element asks for: above ``target``, the size at which its indicator,
    scaled by h^ORDER, would be ``target`` (at most MAX_REFINE times smaller); below, its
    own length, or MAX_COARSEN times that where the indicator scaled so stays below
    ``target`` (coarsening only with that margin: sizes that aim at the target from below
    too make the levels swing about it, an element's error depending on its neighbours')."""
    refine = np.maximum(target / np.maximum(indicator, 1e-300), 1.0 / MAX_REFINE ** ORDER)
    coarsen = np.where(indicator * MAX_COARSEN ** ORDER <= target, MAX_COARSEN, 1.0)
    return lengths * np.where(indicator > target, refine ** (1.0 / ORDER), coarsen)


def size_field(mesh, sizes):
    """The asked sizes as a field along the belt, (x, h) at SUBSAMPLES points per element
    (x from the first node, over the whole loop for a closed belt), made SLOPE-Lipschitz:
    h(x) = min over y of sizes(y) + SLOPE |x - y|, the largest field below the asked sizes
    whose neighbouring elements differ little."""
    s = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES
    x = (mesh.element_start - mesh.x[0])[:, None] + mesh.element_length[:, None] * s
    x, h = x.ravel(), np.repeat(sizes, SUBSAMPLES)
    if mesh.closed:                                   # three laps: the envelope wraps around
        x_all = np.concatenate((x - mesh.length, x, x + mesh.length))
        h_all = np.tile(h, 3)
    else:
        x_all, h_all = x, h
    ahead = SLOPE * x_all + np.minimum.accumulate(h_all - SLOPE * x_all)
    back = -SLOPE * x_all + np.minimum.accumulate((h_all + SLOPE * x_all)[::-1])[::-1]
    field = np.minimum(ahead, back)
    if mesh.closed:
        field = field[x.size:2 * x.size]
    edges = (min(field[0], field[-1]),) * 2 if mesh.closed else (field[0], field[-1])
    return (np.concatenate(([0.0], x, [mesh.length])),
            np.concatenate(([edges[0]], field, [edges[1]])))


def equidistributed(mesh, sizes, fixed=()):
    """Node arc lengths whose element lengths follow the ``size_field`` of ``sizes``: between
    consecutive ``fixed`` nodes (indices; node 0 always), ceil(int 1/h dx) elements, each with
    an equal share of that integral."""
    x, h = size_field(mesh, sizes)
    count = np.concatenate(([0.0], np.cumsum(np.diff(x) * 0.5 * (1 / h[1:] + 1 / h[:-1]))))
    cuts = [mesh.x[int(f)] - mesh.x[0] for f in fixed]
    offsets = np.unique(np.concatenate(([0.0, mesh.length], cuts)))   # an open end is one
    nodes = []
    for lo, hi in zip(offsets[:-1], offsets[1:]):
        c_lo, c_hi = np.interp([lo, hi], x, count)
        parts = max(1, int(np.ceil(c_hi - c_lo - 1e-9)))
        nodes.append(np.interp(c_lo + (c_hi - c_lo) * np.arange(parts) / parts, count, x))
    nodes = mesh.x[0] + np.concatenate(nodes)
    if not mesh.closed:
        nodes = np.append(nodes, mesh.x[-1])
    return _snap(_graded(nodes, mesh), mesh.x)


def _graded(nodes, mesh):
    """Split elements into equal parts until neighbours differ by at most GRADING in length."""
    edges = np.append(nodes, nodes[0] + mesh.length) if mesh.closed else nodes
    lengths = np.diff(edges)
    while True:
        if mesh.closed:
            before, after = np.roll(lengths, 1), np.roll(lengths, -1)
        else:
            before = np.concatenate(([np.inf], lengths[:-1]))
            after = np.concatenate((lengths[1:], [np.inf]))
        parts = np.ceil(lengths / (GRADING * np.minimum(before, after)) - 1e-9).astype(int)
        parts = np.maximum(parts, 1)
        if np.all(parts == 1):
            break
        lengths = np.repeat(lengths / parts, parts)
    out = nodes[0] + np.concatenate(([0.0], np.cumsum(lengths)))
    if mesh.closed:
        return out[:-1]
    out[-1] = nodes[-1]
    return out


def adapted_nodes(mesh, indicator, target, max_elements, fixed=()):
    """Node arc lengths of the adapted mesh and whether ``max_elements`` held it back.

    Each element asks for the size at which its indicator would be SAFETY x ``target``
    (``asked_sizes``); the mesh equidistributes that field (``equidistributed``): one level
    sizes the elements instead of bisecting them, and coarsens where the indicator is far
    below the target.  If that needs more than ``max_elements`` elements, the target is
    raised until it fits (the worst elements are refined first)."""
    limited = False
    goal = SAFETY * target
    while True:
        nodes = equidistributed(mesh, asked_sizes(mesh.element_length, indicator, goal), fixed)
        elements = nodes.size if mesh.closed else nodes.size - 1
        if elements <= max_elements or goal > indicator.max():
            break
        limited = True
        goal *= 1.25
    if elements > max_elements:                # grading alone exceeds the budget: keep the mesh
        return mesh.x.copy(), True
    return nodes, limited


def _snap(x, old):
    """Nodes within round-off of an old node are that node (supports and loads find them)."""
    k = np.clip(np.searchsorted(old, x), 1, old.size - 1)
    nearest = np.where(np.abs(old[k - 1] - x) < np.abs(old[k] - x), old[k - 1], old[k])
    return np.where(np.abs(nearest - x) < 1e-9 * (old[-1] - old[0] + 1.0), nearest, x)


def fixed_nodes(scene, mesh):
    """Indices of the nodes that supports and loads sit on, and node 0."""
    nodes = {0}
    for table in ("support", "load"):
        for item in scene[table]:
            at = item["at"]
            if at == "end":
                nodes.add(mesh.n_nodes - 1)
            elif at != "start":
                nodes.add(mesh.node_at(at))
    return sorted(nodes)


# ---- transfer ---------------------------------------------------------------------------------

def transfer_belt(old_mesh, new_mesh, vector):
    """Belt DOF vector on ``new_mesh`` with the positions and slopes of ``vector`` (on
    ``old_mesh``) at its nodes: exact where the new mesh refines the old one."""
    r, slope = old_mesh.evaluate(vector, new_mesh.x, derivatives=1)
    out = np.zeros(new_mesh.n_dofs)
    for row, values in enumerate((r[0], r[1], slope[0], slope[1])):
        out[new_mesh.nodal_dofs[row]] = values
    return out


def transfer(old_model, new_model, q_full):
    """A full DOF vector (positions or rates) of ``old_model`` on ``new_model``: belt DOFs by
    ``transfer_belt``, the terms' own DOFs (pulleys) as they are."""
    belt = transfer_belt(old_model.mesh, new_model.mesh, q_full[:old_model.n_belt])
    return np.concatenate((belt, q_full[old_model.n_belt:]))


def model_on_nodes(scene, nodes, like=None):
    """The scene's model on a mesh with these nodes (the rest of the scene as it is), with the
    further terms and options that the model ``like`` was built with."""
    data = dict(scene.data)
    data["mesh"] = {"nodes": [float(x) for x in nodes],
                    "gauss_points": scene["mesh"]["gauss_points"]}
    terms, options = getattr(like, "built_with", ((), {}))
    return build_model(replace(scene, data=data), terms, **options)


def write_level(out, level, model, est):
    """meshes/level_<k>.vtu: the mesh (reference arc length x, region tags) with the element
    indicators [N] (and of the contact pressure [Pa])."""
    from .beltpath import write_mesh
    folder = out / "meshes"
    folder.mkdir(exist_ok=True)
    mesh = model.mesh
    cells = {"indicator": est.element}
    if est.pressure is not None:
        cells["pressure_indicator"] = est.pressure
    path = folder / f"level_{level}.vtu"
    write_mesh(path, mesh, model.path.point(mesh.x - mesh.x[0]), model.regions, cells)
    return path


# ---- the loop ---------------------------------------------------------------------------------

def adapt(scene, model, problem, out=None, progress=None):
    """Adapt the mesh of ``model`` to the scene's ``[mesh] adapt`` settings.

    ``problem`` is what the analysis solves: ``problem.solve(model, start)`` returns
    (solution, failure message or None) from ``start`` (None on the first level),
    ``problem.state(model, solution)`` its (q_full, v_full), and ``problem.start(old, new,
    solution)`` the start on a new model (see ``transfer``), ``problem.iterations(solution)``
    its Newton iterations.  New models are built like
    ``model`` (``model_on_nodes``).  Returns an ``Adapted``; a level that fails to solve ends
    the loop with its failure in ``warning`` and the previous level's model and solution kept.
    """
    settings = AdaptSettings.of(scene)
    done = Adapted(model, None)
    start = None
    for level in range(MAX_LEVELS):
        clock = time.perf_counter()
        solution, failure = problem.solve(model, start)
        if failure:
            done.warning = (f"[mesh] adapt: level {level} ({model.mesh.n_elements} elements) "
                            f"did not solve: {failure}")
            if done.solution is None:
                done.model, done.solution = model, solution
            done.failed = done.levels == []
            break
        q_full, _ = problem.state(model, solution)
        est = estimate(model, q_full)
        row = {"level": level, "elements": model.mesh.n_elements, "estimate": est.relative,
               "largest_indicator": est.largest, "axial_force_max": est.scale,
               "newton_iterations": problem.iterations(solution),
               "wall_time_s": time.perf_counter() - clock}
        if est.pressure is not None:
            row["pressure_indicator_max"] = float(est.pressure.max())
        if out is not None:
            row["mesh"] = str(write_level(out, level, model, est).relative_to(out))
        done.levels.append(row)
        done.model, done.solution = model, solution
        if progress is not None:
            progress(f"adapt level {level}: {model.mesh.n_elements} elements, estimated "
                     f"axial force error {est.relative:.3g} of the largest")
        if est.relative <= settings.tolerance:
            break
        target = settings.tolerance * est.scale
        nodes, limited = adapted_nodes(model.mesh, est.element, target, settings.max_elements,
                                       fixed_nodes(scene, model.mesh))
        if nodes.size == model.mesh.x.size and np.array_equal(nodes, model.mesh.x):
            done.warning = (f"[mesh] adapt: max_elements = {settings.max_elements} reached with "
                            f"the estimate at {est.relative:.3g} of the largest axial force "
                            f"(tolerance {settings.tolerance:g})")
            break
        new = model_on_nodes(scene, nodes, like=model)
        start = problem.start(model, new, solution)
        model = new
    else:
        done.warning = (f"[mesh] adapt: {MAX_LEVELS} levels without reaching the tolerance "
                        f"{settings.tolerance:g} (estimate {done.levels[-1]['estimate']:.3g}"
                        + (f"; held back by max_elements = {settings.max_elements})"
                           if limited else ")"))
    return done
