"""Analyses a scene can ask for: ``[analysis] kind``."""
import numpy as np

from ..build import build_model
from ..contact import RollContact
from ..schema import SceneError
from ..terms.base import UserCodeFailure
from .common import (AnalysisFailed, OutputFolderError, Result, RunInterrupted, check_output,
                     finish, output_path, prepare_output)
from .dynamic import check_dynamic, run_dynamic
from .modes import run_modes
from .static import run_static
from .stationary import run_stationary

ANALYSES = {"static": run_static, "stationary": run_stationary, "dynamic": run_dynamic,
            "modes": run_modes}
RESUMABLE = ("dynamic",)
CHECKS = {"dynamic": check_dynamic}      # what an analysis refuses before it starts


def check(scene, model):
    """Raise SceneError(s) for whatever ``run`` would refuse once the model is built: the
    analysis's own settings, and the model evaluated once at its initial state."""
    kind = scene["analysis"]["kind"]
    if kind in CHECKS:
        CHECKS[kind](scene, model)
    q, zero = model.initial(), np.zeros(model.n)
    t = 0.0 if kind == "dynamic" else None
    try:
        _check_friction_law(model, q, t)
        R, J = model.evaluate(q, zero, zero, t)
    except UserCodeFailure as err:
        raise SceneError(err.in_analysis(kind)) from None
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(J.data))):
        raise SceneError("the model's residual or tangent at the initial state is not finite "
                         "(check the material and contact values)")


# a user's law whose derivatives differ more from central differences is reported: central
# differences of a smooth law agree to about 1e-8, a wrong derivative is wrong by O(1)
LAW_MISMATCH = 1e-5


def _check_friction_law(model, q, t):
    """A user's friction law at the initial contact points (and there with swept slip
    velocities, ``UserLaw.verify``): it runs, and its derivatives are those of the force."""
    contact = model.term_of(RollContact)
    if contact is None:
        return
    q_full, v_full = model.expand(q), np.zeros(model.n_full)
    errors = contact.check_law(q_full, v_full, t, model.speed(t)[0])
    if not errors:
        return
    law = contact.law
    by = (f"law_tangent {law.tangent.__name__}" if law.tangent is not None else
          "complex step (does the law leave complex arithmetic: float(), math.*, np.real?)")
    wrong = [f"d/d {what} by {error:.1e}" for what, error in errors.items()
             if not error <= LAW_MISMATCH]
    if wrong:
        raise SceneError(f"{law.where}: its derivatives by {by} differ from central "
                         f"differences at the initial contact points ({', '.join(wrong)}, "
                         "relative to the largest)")


def run(scene, out=None, progress=None, terms=(), force=False, resume=False, painter=None,
        **model_options):
    """Run a scene (a ``Scene``) and write its outputs; returns a ``Result``.

    ``out`` (default: the scene's [output] dir) starts empty: a previous output there is
    cleared, a folder with other files is refused (``OutputFolderError``) unless ``force``;
    ``resume`` continues a dynamic run from the folder's state.npz instead.  ``terms`` are
    further model terms (``FormTerm``s, or any ``terms.base.Term``), added to those the scene
    asks for.  ``painter`` draws a dynamic run's pictures (``pictures.Painter``; default: in
    this process).  Raises ``AnalysisFailed`` (with the partial result, already written) if
    the solver stops, ``RunInterrupted`` (one of them) on Ctrl-C.
    """
    kind = scene["analysis"]["kind"]
    if resume and kind not in RESUMABLE:
        raise OutputFolderError(f"--resume: a {kind} analysis cannot be resumed")
    path = output_path(scene, out)
    check_output(path, force, resume)                # before the model is built: fail fast
    model = build_model(scene, terms, **model_options)
    path = prepare_output(path, force, resume)
    try:
        if kind in RESUMABLE:             # stops cleanly after its current step by itself
            return ANALYSES[kind](scene, model, path, progress, resume=resume, painter=painter)
        return ANALYSES[kind](scene, model, path, progress)
    except KeyboardInterrupt:
        if kind in RESUMABLE:
            raise
        # a static, stationary or modes solve keeps nothing worth resuming from: say so
        summary = {"kind": kind, "converged": False, "interrupted": True,
                   "error": "interrupted before the solve finished; no state was written",
                   "scene": scene.data}
        finish(path, Result(kind, False, summary, model, None, out=path))
    except UserCodeFailure as err:
        # a user's form or law that failed before any state was accepted (a dynamic run keeps
        # the steps it took: see ``dynamic``)
        error = err.in_analysis(kind)
        summary = {"kind": kind, "converged": False, "error": error, "scene": scene.data}
        finish(path, Result(kind, False, summary, model, None, out=path), error)


__all__ = ["ANALYSES", "AnalysisFailed", "OutputFolderError", "Result", "RunInterrupted", "check",
           "run"]
