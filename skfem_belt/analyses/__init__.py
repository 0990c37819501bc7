"""Analyses a scene can ask for: ``[analysis] kind``."""
from ..build import build_model
from .common import AnalysisFailed, Result
from .static import run_static

ANALYSES = {"static": run_static}


def run(scene, out=None, progress=None, **model_options):
    """Run a scene (a ``Scene``) and write its outputs; returns a ``Result``.

    Raises ``AnalysisFailed`` (with the partial result, already written) if the solver stops.
    """
    model = build_model(scene, **model_options)
    return ANALYSES[scene["analysis"]["kind"]](scene, model, out, progress)


__all__ = ["ANALYSES", "AnalysisFailed", "Result", "run"]
