"""skfem-belt: axially moving belts and strips with ANCF cable elements on scikit-fem.

The method is Pechstein & Gerstmayr's Lagrange-Eulerian ANCF beam.  The pieces, from the math
outward:

- ``elastica``  strain measures (eqs 35-38) and their derivatives, pointwise
- ``forms``     the weak forms of the paper as scikit-fem forms (edit here)
- ``kernels``   the same integrals vectorised for the Newton loop
- ``element``, ``mesh``, ``path``, ``section``: discretisation, reference geometry, material
- ``terms``     one module per physical term (inertia, elastica, transport, damping, gravity,
                loads), the term protocol (``terms.base``) and a user's own forms (``FormTerm``)
- ``contact``, ``friction_laws``: roll contact (eqs 40-49); its friction laws by name and a
                user's own (``UserLaw``)
- ``model``     DOF layout, supports; the evaluation loop over the terms
- ``solvers``   Newton, statics, stability, time integration (``solvers.dynamics.integrate``
                returns a ``Solution`` with ``stats``; ``solvers.history.HistoryObserver``)
- ``scene``, ``build``, ``analyses``, ``output``, ``cli``: scene files to results on disk
- ``study``     sweeps: a scene for every combination of parameter values (local or Dask)

The names below are imported when first used (``import skfem_belt`` itself loads neither
scikit-fem nor numba, so a script or the command line pays only for what it touches).

Quick start::

    import skfem_belt as sb
    result = sb.run(sb.load_scene("examples/cantilever_tip_moment.toml"), out="out")
    result.nodes["rx"], result.profile["bending_moment"], result.summary["converged"]
"""
import importlib

# name -> the module that defines it
_API = {
    "AnalysisFailed": "analyses", "Result": "analyses", "run": "analyses",
    "build_model": "build", "UserLaw": "friction_laws", "PiecewiseLinear": "functions",
    "BeltMesh": "mesh",
    "BeltModel": "model", "Support": "model",
    "Arc": "path", "Chain": "path", "Line": "path", "arc": "path", "circle": "path",
    "line": "path", "Scene": "scene", "load_scene": "scene", "SceneError": "schema",
    "Section": "section", "NewtonSettings": "solvers.newton", "SolverError": "solvers.newton",
    "solve_static": "solvers.statics", "sweep": "study", "Conditions": "terms",
    "FormTerm": "terms", "NodalLoad": "terms", "Term": "terms", "Transport": "transport",
}

__all__ = sorted(_API)


def __getattr__(name):
    if name in _API:
        value = getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    else:
        try:                                   # a submodule: skfem_belt.pulleys, ...
            value = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as err:
            if err.name != f"{__name__}.{name}":
                raise                          # the submodule exists but needs a package
            raise AttributeError(f"module 'skfem_belt' has no attribute {name!r}") from None
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))
