"""Analyses a scene can ask for: ``[analysis] kind``."""
from ..build import build_model
from .common import AnalysisFailed, Result
from .dynamic import run_dynamic
from .modes import run_modes
from .static import run_static
from .stationary import run_stationary

ANALYSES = {"static": run_static, "stationary": run_stationary, "dynamic": run_dynamic,
            "modes": run_modes}


def run(scene, out=None, progress=None, **model_options):
    """Run a scene (a ``Scene``) and write its outputs; returns a ``Result``.

    Raises ``AnalysisFailed`` (with the partial result, already written) if the solver stops.
    """
    model = build_model(scene, **model_options)
    return ANALYSES[scene["analysis"]["kind"]](scene, model, out, progress)


__all__ = ["ANALYSES", "AnalysisFailed", "Result", "run"]
