"""A user's own weak form as a model term: ``FormTerm`` from Python, ``[[term]]`` in a scene.

The user writes scikit-fem forms on the belt's basis (numpy and ``skfem.helpers``, as in
``skfem_belt.forms``); the term adds them to the model's residual with the sign convention of
the equation of motion (paper eq 30 with the internal forces of eq 39)

    M q_tt + f_int + f_term = f_ext,     f_term,i = int force(S_i, w) dx,

so a force that resists a displacement (a foundation) is written with a plus sign.  The forms
are evaluated for all basis functions at once (``batched``); their tangents come from the user
or from central differences of the force.
"""
import importlib
import importlib.util
import numbers
import time
import warnings
from pathlib import Path

import numpy as np
from skfem import BilinearForm, Functional, LinearForm
from skfem.assembly.form.form import Form, FormExtraParams

from ..schema import SceneError
from .base import Term
from .batched import BasisBatch, ElementForm

# names the forms find in w besides the term's parameters (x and h come from scikit-fem)
FIELDS = ("r", "r0", "rdot", "x", "h", "t", "v0", "EA", "EI", "rhoA")
ROLES = {"force": LinearForm, "tangent": BilinearForm, "damping": BilinearForm,
         "energy": Functional}

# central differences: relative step eps^(1/3), the balance of truncation and round-off
_STEP = np.finfo(float).eps ** (1.0 / 3.0)
# a user's derivative further than this (relative) from central differences is reported
_MISMATCH = 1e-5
_VELOCITY_SCALE = 1.0       # [1/s]: a DOF velocity of (DOF size) per second sets its step


class TermError(SceneError):
    """A user term that cannot run; one line naming the term and the problem (a ``SceneError``,
    so that ``skfem-belt check`` and ``run`` report it like any other scene problem)."""

    def __init__(self, where, problem):
        super().__init__(f"{where}: {problem}")
        self.problem = problem


class FiniteDifferenceTangent(UserWarning):
    """A term whose tangent comes from finite differences of its force (and what that costs)."""


class TangentMismatch(UserWarning):
    """A user's tangent or damping form that is not the derivative of the force (Newton then
    converges slowly or not at all)."""


def form_problem(role, form):
    """Why ``form`` cannot be the term's ``role`` ("is ..., not ..."), or None if it can."""
    expected = ROLES[role].__name__
    if isinstance(form, ROLES[role]):
        return None
    what = (f"a {type(form).__name__}" if isinstance(form, Form) else
            "a plain function" if callable(form) else f"{form!r}")
    return f"is {what}, not a scikit-fem {expected} (decorate the function with @{expected})"


def _broadcasts(shape, target):
    try:
        return np.broadcast_shapes(shape, target) == target
    except ValueError:
        return False


class _ReadRecorder(FormExtraParams):
    """``w`` that remembers which names a form read (to find parameters no form uses)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.read = set()

    def __getitem__(self, key):
        self.read.add(key)
        return super().__getitem__(key)

    def __contains__(self, key):
        self.read.add(key)
        return super().__contains__(key)

    def get(self, key, default=None):
        self.read.add(key)
        return super().get(key, default)


class FormTerm(Term):
    """A generalised force given as scikit-fem forms on the belt's basis.

    Parameters
    ----------
    force : LinearForm ``force(v, w)``, the generalised force f_term [N per unit of the DOF]
        added to the internal forces (M q_tt + f_int + f_term = f_ext)
    tangent : BilinearForm ``tangent(u, v, w)``, d f_term / d q (u the DOF j, v the DOF i);
        None: central differences of the force (costs 16 force evaluations per Jacobian)
    damping : BilinearForm, d f_term / d q_t; None: central differences if the force reads
        ``rdot``, else no velocity dependence
    name : prefix of the history columns ``<name>.power`` and ``<name>_energy``
    energy : Functional ``energy(w)``, the term's potential energy [J] (optional)
    parameters : numbers the forms read as ``w["k"]`` (each must be read by some form)

    The forms find in ``w``: ``r`` (current configuration, with grad, hess, grad3, as
    ``basis.interpolate(q)`` gives it) [m], ``r0`` (reference configuration) [m], ``rdot``
    (velocity at the mesh point) [m/s], ``x`` (reference arc length) [m], ``h`` (element
    length) [m], ``t`` [s] (a steady evaluation, statics, stationary states and modes, passes
    t = 0), ``v0`` (transport speed) [m/s], ``EA`` [N], ``EI`` [N m^2], ``rhoA`` [kg/m].
    The force is not scaled by the load factor of static load stepping (it is an internal
    force: write an external load as a ``[gravity]`` or ``[[load]]``).
    """

    def __init__(self, force, tangent=None, damping=None, *, name="term", energy=None,
                 **parameters):
        super().__init__()
        self.name = name
        self.where = f'term "{name}"'
        if not isinstance(name, str) or not name or any(c in name for c in ', \t\n"'):
            raise self.error(f"name {name!r} must be a word (it prefixes history columns)")
        self.forms = {"force": force, "tangent": tangent, "damping": damping, "energy": energy}
        for role, form in self.forms.items():
            problem = (form is not None or role == "force") and form_problem(role, form)
            if problem:
                raise self.error(f"{role} {problem}")
        self.origins = {role: form.form.__name__ for role, form in self.forms.items()
                        if form is not None}
        for key, value in parameters.items():
            if key in FIELDS:
                raise self.error(f"parameter {key!r} would hide the w[{key!r}] the forms get")
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
                    not np.isfinite(value):
                raise self.error(f"parameter {key} = {value!r} must be a finite number")
        self.parameters = {k: float(v) for k, v in parameters.items()}
        self.element, self.velocity_dependent = {}, False          # set up with the model

    def error(self, problem):
        return TermError(self.where, problem)

    # ---- set-up and validation ----------------------------------------------------------------

    def setup(self, model):
        mesh = model.mesh
        self.batch = BasisBatch(mesh.basis)
        self.n_belt = model.n_belt
        self.element_dofs = model.tables.element_dofs               # (nel, 8), local order
        self.constants = dict(EA=model.section.EA, EI=model.section.EI,
                              rhoA=model.section.rhoA, **self.parameters)
        self.r0 = self.batch.constant(
            self.batch.interpolate(model.reference[self.element_dofs]))
        # size of each local DOF: the element length for positions, 1 for slopes
        is_position = np.isin(mesh.element_dofs[:, 0], mesh.nodal_dofs[:2])
        self.dof_size = np.where(is_position[None, :], mesh.element_length[:, None], 1.0)
        self.element = {role: ElementForm(form, self.batch, f"{self.where} {role}")
                        for role, form in self.forms.items()
                        if form is not None and role != "energy"}
        self._validate(model.reference)
        if self.forms["tangent"] is None:
            warnings.warn(f"{self.where}: no tangent form; the tangent comes from central "
                          f"differences of the force, {self._cost(model.reference)} per "
                          "Jacobian", FiniteDifferenceTangent, stacklevel=2)

    def _validate(self, q):
        """Evaluate every form once on the reference configuration q; raise ``TermError`` on a
        problem.  On a perturbed state too: batched against scikit-fem's assembly (else fall
        back to it) and the user's derivatives against central differences (else warn)."""
        w = self._w(q, np.zeros_like(q), 0.0, 0.0)
        reads = {role: self._probe(role, form, w) for role, form in self.forms.items()
                 if form is not None}
        read = set().union(*reads.values())
        unread = sorted(set(self.parameters) - read)
        if unread:
            known = sorted(read & (set(FIELDS) | set(self.parameters)))
            raise self.error(f"parameter {unread[0]!r} is read by no form (they read "
                             f"{', '.join(known) or 'nothing of w'})")
        self.velocity_dependent = "damping" in reads or "rdot" in reads["force"]
        # a state where nothing vanishes shows a form that batches into other numbers
        n = np.arange(q.size)
        size = np.zeros(q.size)
        size[self.element_dofs] = self.dof_size
        q_shaken, v_shaken = q + 1e-2 * size * np.sin(1.0 + n), 1e-2 * size * np.cos(n)
        shaken = self._w(q_shaken, v_shaken, 0.0, 0.0)
        for element in self.element.values():
            element.verify(w, shaken)
        for role, key, vector, unit in (("tangent", "r", q_shaken, 1.0),
                                        ("damping", "rdot", v_shaken, _VELOCITY_SCALE)):
            if role in self.element:
                self._compare_with_differences(role, shaken, key, vector, unit)

    def _compare_with_differences(self, role, w, key, vector, unit):
        """Warn if the user's ``role`` form is not the derivative of the force (a sign, a
        factor, rows and columns swapped)."""
        given = self.element[role](w)
        expected = self._differences(w, key, vector[self.element_dofs], unit)
        scale = max(np.abs(expected).max(), np.abs(given).max())
        error = np.abs(given - expected).max() / scale if scale > 0.0 else 0.0
        if not error <= _MISMATCH:
            warnings.warn(f"{self.where}: {role} {self.origins[role]} differs from central "
                          f"differences of the force by {error:.1e} (relative to its largest "
                          "entry)", TangentMismatch, stacklevel=4)

    def _probe(self, role, form, w):
        """Call the form as scikit-fem does (with one basis function), check what it returns;
        the names of w it read."""
        recorder = _ReadRecorder({**self.batch.defaults, **w})
        v = self.batch.basis.basis[0]
        args = (recorder,) if role == "energy" else (*v, recorder) if role == "force" else \
            (*v, *v, recorder)
        label = f"{role} {self.origins[role]}"
        try:
            with np.errstate(all="ignore"):         # a NaN or Inf is reported below
                value = np.asarray(form.form(*args))
        except Exception as err:                  # the user's code: any error is reported
            first = str(err).splitlines()[0] if str(err) else ""
            raise self.error(f"{label} raised {type(err).__name__}: {first}") from None
        shape = self.batch.dx.shape
        if not _broadcasts(value.shape, shape):
            raise self.error(f"{label} returns shape {value.shape}; a form returns one number "
                             f"per element and quadrature point, {shape}")
        if not np.all(np.isfinite(value)):
            raise self.error(f"{label} returns NaN or Inf on the reference configuration")
        return recorder.read

    def _cost(self, q):
        """What the finite-difference tangent costs, measured on one force evaluation."""
        w = self._w(q, np.zeros_like(q), 0.0, 0.0)
        start = time.perf_counter()
        self.element["force"](w)
        milliseconds = 1e3 * (time.perf_counter() - start)
        return f"16 force evaluations (about {16 * milliseconds:.2g} ms)"

    # ---- evaluation -----------------------------------------------------------------------------

    def _w(self, q, v, t, v0):
        """What the forms see, for full (or belt) DOF vectors q and v."""
        r, rdot = self.batch.interpolate(q[self.element_dofs], v[self.element_dofs])
        return dict(r=r, r0=self.r0, rdot=rdot, t=0.0 if t is None else float(t),
                    v0=float(v0), **self.constants)

    def element_forces(self, q, v, t=None, v0=0.0):
        """Element forces (nel, 8) [N] at full DOF vectors q, v, time t [s] (None: steady)
        and transport speed v0 [m/s]."""
        return self.element["force"](self._w(q, v, t, v0))

    def add(self, model, s, acc):
        w = self._w(s.q, s.v, s.t, s.v0)
        acc.add_element_forces(self.element_dofs, self.element["force"](w))
        if acc.wants("K"):
            acc.add("K", model.element_positions, self._derivative("tangent", w, "r", s.q, 1.0))
        if self.velocity_dependent and acc.wants("C"):
            acc.add("C", model.element_positions,
                    self._derivative("damping", w, "rdot", s.v, _VELOCITY_SCALE))

    def _derivative(self, role, w, key, vector, unit):
        """The user's ``role`` form, or central differences by the DOFs behind w[key]."""
        if role in self.element:
            return self.element[role](w)
        return self._differences(w, key, vector[self.element_dofs], unit)

    def _differences(self, w, key, local, unit):
        """d(element force)/d(local DOFs behind w[key]) (nel, 8, 8) by central differences;
        every element's DOF k is perturbed at once (element forces depend on their own DOFs
        only)."""
        force = self.element["force"]
        step = _STEP * np.maximum(np.abs(local), unit * self.dof_size)
        out = np.empty(local.shape + local.shape[-1:])
        for k in range(local.shape[1]):
            plus, minus = local.copy(), local.copy()
            plus[:, k] += step[:, k]
            minus[:, k] -= step[:, k]
            f_plus = force({**w, key: self.batch.interpolate(plus)})
            f_minus = force({**w, key: self.batch.interpolate(minus)})
            out[:, :, k] = (f_plus - f_minus) / (plus[:, k] - minus[:, k])[:, None]
        return out

    # ---- outputs ----------------------------------------------------------------------------

    def energies(self, model, q_full, v_full, t):
        if self.forms["energy"] is None:
            return {}
        w = self._w(q_full, v_full, t, model.speed(t)[0])
        return {self.name: float(self.forms["energy"].assemble(self.batch.basis, **w))}

    def applied(self, model, q_full, v_full, t):
        """``<name>.power`` = -f_term . q_t [W], the power the term puts into the belt."""
        f = self.element_forces(q_full, v_full, t, model.speed(t)[0])
        return {f"{self.name}.power": -float(np.sum(f * v_full[self.element_dofs]))}

    def describe(self):
        parts = [f"force {self.origins['force']}"]
        parts.append(f"tangent {self.origins['tangent']}" if "tangent" in self.origins
                     else "tangent by central differences of the force (16 force evaluations "
                          "per Jacobian)")
        if "damping" in self.origins:
            parts.append(f"damping {self.origins['damping']}")
        elif self.velocity_dependent:
            parts.append("damping by central differences")
        if "energy" in self.origins:
            parts.append(f"energy {self.origins['energy']}")
        looped = [f"{role} ({e.reason})" for role, e in self.element.items() if not e.batched]
        parts.append("batched" if not looped else "scikit-fem loop for " + ", ".join(looped))
        if self.parameters:
            parts.append(", ".join(f"{k} = {v:g}" for k, v in self.parameters.items()))
        return f"{self.name}: user forms ({'; '.join(parts)})"


# ---- [[term]] of a scene -------------------------------------------------------------------------

def terms_from_scene(tables, directory=None):
    """``FormTerm``s of a scene's checked ``[[term]]`` list (``scene.TERM``).

    A form is named "file.py:name" (the file looked for relative to ``directory``, the scene
    file's folder, then the working directory) or "package.module:name" of an importable
    module.  Problems raise ``SceneError`` with one line ``term[i] (name): ...``.
    """
    modules, terms = {}, []
    for i, table in enumerate(tables):
        where = f"term[{i}] ({table['name']})"
        forms = {}
        for role in ROLES:
            if role in table:
                forms[role] = _load_form(where, role, table[role], directory, modules)
        try:
            term = FormTerm(forms["force"], forms.get("tangent"), forms.get("damping"),
                            name=table["name"], energy=forms.get("energy"),
                            **table.get("parameters", {}))
        except TermError as err:
            raise SceneError(f"{where}: {err.problem}") from None
        term.where = where
        term.origins.update({role: table[role] for role in forms})
        terms.append(term)
    return terms


def _load_form(where, role, spec, directory, modules):
    source, _, attribute = spec.rpartition(":")
    if not source or not attribute:
        raise SceneError(f'{where}: {role} = "{spec}": give "file.py:name" or '
                         '"package.module:name"')
    module = _module(where, role, spec, source, directory, modules)
    if not hasattr(module, attribute):
        defined = sorted(k for k, v in vars(module).items()
                         if isinstance(v, tuple(ROLES.values())))
        raise SceneError(f'{where}: {role} = "{spec}": {source} has no {attribute!r} (its forms: '
                         + (", ".join(defined) or "none") + ")")
    problem = form_problem(role, getattr(module, attribute))
    if problem:
        raise SceneError(f'{where}: {role} = "{spec}" {problem}')
    return getattr(module, attribute)


def _module(where, role, spec, source, directory, modules):
    if not (source.endswith(".py") or "/" in source or "\\" in source):
        try:
            return importlib.import_module(source)
        except ImportError as err:
            raise SceneError(f'{where}: {role} = "{spec}": cannot import {source} ({err})') \
                from None
    path = Path(source).expanduser()
    folders = [Path(directory)] if directory is not None else []
    candidates = [path] if path.is_absolute() else [f / path for f in folders + [Path.cwd()]]
    found = next((c.resolve() for c in candidates if c.is_file()), None)
    if found is None:
        looked = " and ".join(str(c.parent) for c in candidates)
        raise SceneError(f'{where}: {role} = "{spec}": no file {source} (looked in {looked})')
    if found not in modules:
        name = f"skfem_belt_user.{found.stem}"          # not in sys.modules: no clashes
        module_spec = importlib.util.spec_from_file_location(name, found)
        module = importlib.util.module_from_spec(module_spec)
        try:
            module_spec.loader.exec_module(module)
        except Exception as err:                  # the user's file: any error is reported
            first = str(err).splitlines()[0] if str(err) else ""
            raise SceneError(f'{where}: {role} = "{spec}": {source} raised '
                             f"{type(err).__name__}: {first}") from None
        modules[found] = module
    return modules[found]
