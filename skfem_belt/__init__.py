"""skfem-belt: axially moving belts and strips with ANCF cable elements on scikit-fem.

The method is Pechstein & Gerstmayr's Lagrange-Eulerian ANCF beam.  The pieces, from the math
outward:

- ``elastica``  strain measures (eqs 35-38) and their derivatives, pointwise
- ``forms``     the weak forms of the paper as scikit-fem forms (edit here)
- ``kernels``   the same integrals vectorised for the Newton loop
- ``element``, ``mesh``, ``path``, ``section``: discretisation, reference geometry, material
- ``terms``     one module per physical term (inertia, elastica, transport, damping, gravity,
                loads), the term protocol (``terms.base``) and a user's own forms (``FormTerm``)
- ``model``     DOF layout, supports; the evaluation loop over the terms
- ``solvers``   Newton, statics, stability, time integration (``solvers.dynamics.integrate``
                returns a ``Solution`` with ``stats``; ``solvers.history.HistoryObserver``)
- ``scene``, ``build``, ``analyses``, ``output``, ``cli``: scene files to results on disk
- ``study``     sweeps: a scene for every combination of parameter values (local or Dask)

Quick start::

    import skfem_belt as sb
    result = sb.run(sb.load_scene("examples/cantilever_tip_moment.toml"), out="out")
    result.nodes["rx"], result.profile["bending_moment"], result.summary["converged"]
"""
from .analyses import AnalysisFailed, Result, run
from .build import build_model
from .functions import PiecewiseLinear
from .mesh import BeltMesh
from .model import BeltModel, Support
from .path import Arc, Chain, Line, arc, circle, line
from .scene import Scene, load_scene
from .schema import SceneError
from .section import Section
from .solvers.newton import NewtonSettings, SolverError
from .solvers.statics import solve_static
from .study import sweep
from .terms import Conditions, FormTerm, NodalLoad, Term
from .transport import Transport

__all__ = ["AnalysisFailed", "Arc", "BeltMesh", "BeltModel", "Chain", "Conditions", "FormTerm", "Line",
           "NewtonSettings",
           "NodalLoad", "PiecewiseLinear", "Result", "Scene", "SceneError", "Section",
           "SolverError", "Support", "Term", "Transport", "arc", "build_model", "circle", "line",
           "load_scene", "run", "solve_static", "sweep"]
