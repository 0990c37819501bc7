"""Shared helpers of the test modules."""
import importlib.util
from functools import cache
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from skfem_belt.contact import RollContact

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


# ---- roll contact --------------------------------------------------------------------------

def contact_term(model):
    return model.term_of(RollContact)


def pair_count(contact):
    """(point, pulley) pairs; the branch array holds their codes first, and for the vector
    law the held slip directions (x components, then y components) after them."""
    return contact.n_pairs


def frozen_branches(contact, codes, directions=None):
    """A branch array for ``model.evaluate(active=...)`` from one code per pair (and, for the
    vector law, a unit slip direction per pair)."""
    n = pair_count(contact)
    if contact.n_branches == n:
        return np.asarray(codes, dtype=np.int8)
    out = np.zeros(contact.n_branches)
    out[:n] = codes
    if directions is not None:
        out[n:2 * n], out[2 * n:3 * n] = directions[:, 0], directions[:, 1]
    return out


def contact_part(model, q, v, a, t, active, coefficients=None):
    """Residual (and Jacobian) of the contact alone: the model with the branches ``active``
    (None: those of the law itself) minus the model with every branch frozen off (no contact
    pairs at all)."""
    if active is None:
        off = np.zeros(contact_term(model).n_branches)
    else:
        off = np.zeros(np.shape(active)).astype(np.asarray(active).dtype)
    if coefficients is None:
        return (model.evaluate(q, v, a, t, jacobian=False, active=active)[0]
                - model.evaluate(q, v, a, t, jacobian=False, active=off)[0])
    return (model.evaluate(q, v, a, t, coefficients=coefficients, active=active)[1]
            - model.evaluate(q, v, a, t, coefficients=coefficients, active=off)[1]).toarray()


def central_differences(model, q, v, a, t, active, derivative, h):
    """The contact's Jacobian by DOFs (``derivative`` "q") or velocities ("v"), by central
    differences of step h of ``contact_part``."""
    n = model.n
    J = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        if derivative == "q":
            plus = contact_part(model, q + e, v, a, t, active)
            minus = contact_part(model, q - e, v, a, t, active)
        else:
            plus = contact_part(model, q, v + e, a, t, active)
            minus = contact_part(model, q, v - e, a, t, active)
        J[:, j] = (plus - minus) / (2.0 * h)
    return J


def assert_contact_tangent(model, q, v, a, t, active, steps, omega_column=True):
    """The contact's K and C against central differences of steps (h_q, h_v), with the
    free pulley's torque row and, with ``omega_column``, its omega column (C only: the angle
    is cyclic, nothing depends on it)."""
    pulley = model.cyclic
    for coefficients, h, derivative in (((1.0, 0.0, 0.0), steps[0], "q"),
                                        ((0.0, 1.0, 0.0), steps[1], "v")):
        J = contact_part(model, q, v, a, t, active, coefficients)
        J_fd = central_differences(model, q, v, a, t, active, derivative, h)
        error = np.abs(J - J_fd)
        assert error.max() <= 1e-7 * np.abs(J_fd).max(), (derivative, error.max())
        row, column = J_fd[pulley], J_fd[:, pulley]
        assert np.abs(row).max() > 0.0
        assert error[pulley].max() <= 1e-7 * np.abs(row).max()
        if derivative == "q":
            assert np.abs(J[:, pulley]).max() == 0.0 and np.abs(column).max() == 0.0
        elif omega_column:
            assert np.abs(column).max() > 0.0
            assert error[:, pulley].max() <= 1e-7 * np.abs(column).max()


class Oscillators:
    """x_i'' + omega_i^2 x_i = 0, one linear oscillator per unknown: a problem for the time
    integrator with a closed-form motion."""

    dof_scale, force_scale = 1.0, 1.0

    def __init__(self, omega):
        self.omega = np.asarray(omega, dtype=float)

    def evaluate(self, q, v, a, t, coefficients=(1.0, 0.0, 0.0), jacobian=True, active=None):
        R = a + self.omega**2 * q
        if not jacobian:
            return R, None
        cK, cC, cM = coefficients
        return R, sp.diags(np.broadcast_to(cK * self.omega**2 + cM, q.shape)).tocsr()


def scene_with_term(tmp_path, scene, source, **parameters):
    """A copy of the TOML ``scene`` in tmp_path with a ``[[term]]`` "blows_up" whose forms
    ``force`` and ``tangent`` are the Python ``source`` (written beside it), given
    ``parameters``; returns the new scene's path."""
    (tmp_path / "blows_up.py").write_text(source)
    values = ", ".join(f"{key} = {value}" for key, value in parameters.items())
    path = tmp_path / Path(scene).name
    path.write_text(Path(scene).read_text() + f"""
[[term]]
name = "blows_up"
force = "blows_up.py:force"
tangent = "blows_up.py:tangent"
parameters = {{ {values} }}
""")
    return path
