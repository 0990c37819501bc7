"""Shared helpers of the test modules."""
import numpy as np


def graded_nodes(start, length, n_elements, seed, jitter=0.3):
    """Nodes of a random non-uniform mesh: uniform nodes moved by up to ``jitter`` h."""
    rng = np.random.default_rng(seed)
    h = length / n_elements
    x = start + h * (np.arange(n_elements + 1) + jitter * rng.uniform(-1, 1, n_elements + 1))
    x[0], x[-1] = start, start + length
    return x
