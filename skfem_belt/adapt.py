"""Automatic mesh adaptation (``[mesh] adapt``): solve, estimate, refine or coarsen, transfer.

The loop
--------
From the scene's own mesh: solve, estimate (``estimate``: max |N_h - N| per element), and
stop once the estimate is at most ``tolerance`` times the largest axial force.  Otherwise
the elements are split (or pairs merged) to the sizes that the estimate asks for, the state
is transferred to the new mesh and solved again from there (not from the reference
configuration), until the estimate is below the tolerance or the mesh would need more than
``max_elements`` (or ``MAX_LEVELS`` levels): then the last mesh is kept with a warning (the
analyses put it into summary.json's "adapt" and "warnings" and print it).

Sizes
-----
The axial force error of an element shrinks like h^ORDER: r' of the cubic Hermite element
converges like h^3, and so does N = EA (|r'| - 1) once the mesh resolves the bending boundary
layers (measured on the paper's drive, meshes 40-78-158-316: orders 1.4, 2.3, 2.8).  An element
with indicator eta is split into k equal parts, k^ORDER >= eta / (SAFETY target) (any k: powers
of 2 would make elements up to 2x smaller than asked); two neighbours whose indicators, scaled
to their merged length, stay below COARSEN times the target are merged.  Then elements longer than GRADING times a neighbour are split.  Nodes that
supports and loads sit on, and the scene's first node, are never removed.  What this costs
against an ideal mesh: on the paper's drive at 1 %, 79 elements where the sizes h^3 ~
1 / error of a fine mesh's true errors ask for about 65 (the error of one element also
depends on its neighbours: a level gets to about 2x the target, not to it, and the next level
adds elements where the first put too few and merges only where it put far too many).

Transfer
--------
Splitting a cubic Hermite element inserts nodes whose position and slope are those of the old
element: the new mesh holds the old configuration exactly.  A merged pair keeps the position
and slope of its outer nodes (the one place where the transfer is an interpolation).  The DOFs
of the terms (pulley angles or their rates) and the transport speed carry over unchanged.
"""
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .build import build_model
from .estimate import estimate

ORDER = 3.0             # convergence order of an element's indicator in its size
SAFETY = 1.0            # refine to the target itself (less: fewer levels, more elements)
COARSEN = 0.8           # merge pairs whose merged indicator is predicted below this x target
                        # (1.0: the next level splits some merged pairs again)
GRADING = 2.0           # largest length ratio of neighbouring elements
MAX_PARTS = 8           # parts one element is split into per level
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

def adapted_lengths(lengths, indicator, target, closed, fixed=()):
    """Element lengths of the adapted mesh, in order from the first node.  ``fixed``: indices
    of nodes (node i starts element i) that must stay."""
    n = lengths.size
    parts = np.ceil((indicator / (SAFETY * target)) ** (1.0 / ORDER) - 1e-9)
    parts = np.clip(parts, 1, MAX_PARTS).astype(int)
    pieces, i = [], 0
    fixed = set(int(f) for f in fixed)
    while i < n:
        j = i + 1
        if j < n and j not in fixed and parts[i] == parts[j] == 1:
            merged = lengths[i] + lengths[j]
            # the pair's indicators scaled to the merged length by h^ORDER
            predicted = max(indicator[i] * (merged / lengths[i]) ** ORDER,
                            indicator[j] * (merged / lengths[j]) ** ORDER)
            if predicted < COARSEN * target:
                pieces.append(merged)
                i += 2
                continue
        pieces += [lengths[i] / parts[i]] * parts[i]
        i += 1
    return _graded(np.array(pieces), closed)


def _graded(lengths, closed):
    """Split elements into equal parts until neighbours differ by at most GRADING in length."""
    while True:
        before = np.roll(lengths, 1) if closed else np.concatenate(([np.inf], lengths[:-1]))
        after = np.roll(lengths, -1) if closed else np.concatenate((lengths[1:], [np.inf]))
        parts = np.ceil(lengths / (GRADING * np.minimum(before, after)) - 1e-9).astype(int)
        parts = np.maximum(parts, 1)
        if np.all(parts == 1):
            return lengths
        lengths = np.repeat(lengths / parts, parts)


def adapted_nodes(mesh, indicator, target, max_elements, fixed=()):
    """Node arc lengths of the adapted mesh and whether ``max_elements`` held it back.

    If the sizes the indicator asks for need more than ``max_elements`` elements, the target
    of the refinement is raised until they fit (the worst elements are refined first)."""
    limited = False
    goal = target
    while True:
        lengths = adapted_lengths(mesh.element_length, indicator, goal, mesh.closed, fixed)
        if lengths.size <= max_elements or goal > indicator.max():
            break
        limited = True
        goal *= 1.25
    if lengths.size > max_elements:            # grading alone exceeds the budget: keep the mesh
        return mesh.x.copy(), True
    x = mesh.x[0] + np.concatenate(([0.0], np.cumsum(lengths)))
    x = x[:-1] if mesh.closed else x
    if not mesh.closed:
        x[-1] = mesh.x[-1]
    return _snap(x, mesh.x), limited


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
    solution)`` the start on a new model (see ``transfer``).  New models are built like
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
