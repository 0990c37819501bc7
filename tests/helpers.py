"""Shared helpers of the test modules."""
import importlib.util
from functools import cache
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@cache
def example(name):
    """The module examples/<name>.py (examples double as the tests' building blocks)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def graded_nodes(start, length, n_elements, seed, jitter=0.3):
    """Nodes of a random non-uniform mesh: uniform nodes moved by up to ``jitter`` h."""
    rng = np.random.default_rng(seed)
    h = length / n_elements
    x = start + h * (np.arange(n_elements + 1) + jitter * rng.uniform(-1, 1, n_elements + 1))
    x[0], x[-1] = start, start + length
    return x
