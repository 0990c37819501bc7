"""skfem-belt: axially moving belts and strips with ANCF cable elements on scikit-fem.

The method is Pechstein & Gerstmayr's Lagrange-Eulerian ANCF beam.  The pieces, from the math
outward:

- ``elastica``  strain measures (eqs 35-38) and their derivatives, pointwise
- ``forms``     the weak forms of the paper as scikit-fem forms (edit here)
- ``kernels``   the same integrals vectorised for the Newton loop
- ``element``, ``mesh``, ``path``, ``section``: discretisation, reference geometry, material
- ``model``     DOF layout, supports, loads; the residual the solvers drive to zero
- ``solvers``   Newton, statics, stability (and later time integration)
- ``scene``, ``build``, ``analyses``, ``output``, ``cli``: scene files to results on disk

Quick start::

    import skfem_belt as sb
    result = sb.run(sb.load_scene("examples/cantilever_tip_moment.toml"), out="out")
    result.nodes["rx"], result.profile["bending_moment"], result.summary["converged"]
"""
from .analyses import AnalysisFailed, Result, run
from .build import build_model
from .functions import PiecewiseLinear
from .loads import NodalLoad
from .mesh import BeltMesh
from .model import BeltModel, Support
from .path import Arc, Chain, Line, arc, circle, line
from .scene import Scene, load_scene
from .schema import SceneError
from .section import Section
from .solvers.newton import NewtonSettings, SolverError
from .solvers.statics import solve_static
from .transport import Transport

__all__ = ["AnalysisFailed", "Arc", "BeltMesh", "BeltModel", "Chain", "Line", "NewtonSettings",
           "NodalLoad", "PiecewiseLinear", "Result", "Scene", "SceneError", "Section",
           "SolverError", "Support", "Transport", "arc", "build_model", "circle", "line",
           "load_scene", "run", "solve_static"]
