"""A user's own weak form as a model term: ``FormTerm`` from Python, ``[[term]]`` in a scene.

The user writes scikit-fem forms on the belt's basis (numpy and ``skfem.helpers``, as in
``skfem_belt.forms``); the term adds them to the model's residual with the sign convention of
the equation of motion (paper eq 30 with the internal forces of eq 39)

    M q_tt + f_int + lambda f_term = f_ext,     f_term,i = int force(S_i, w) dx,

so a force that resists a displacement (a foundation) is written with a plus sign; lambda is the
load factor of static load stepping for a term declared a ``load``, else 1.  The forms are
evaluated for all basis functions at once (``batched``), and where that gives the same numbers
(checked once) on the unit components of the test and trial functions they read, contracted
with the basis afterwards: a form is linear in them.  The derivatives of the force with respect
to the DOFs, their velocities and accelerations come from the user's ``tangent`` and
``damping`` forms where given, else from complex steps of the force along the components of the
fields it reads (``complex_step``: exact to round-off, all in the same call of the force), or,
for a force that is not complex-analytic (np.abs, ...), from central differences.
"""
import importlib
import importlib.util
import numbers
import warnings
from pathlib import Path

import numpy as np
from skfem import BilinearForm, Functional, LinearForm
from skfem.assembly.form.form import Form, FormExtraParams
from skfem.element import DiscreteField

from .. import complex_step
from ..schema import SceneError
from .base import Term, UserCodeFailure
from .batched import BasisBatch, ElementForm, _parts

# what the forms find in w besides the term's parameters (x and h come from scikit-fem)
STATE = ("r", "rdot", "velocity", "acceleration")      # change with the state
FIELDS = STATE + ("r0", "x", "h", "t", "v0", "EA", "EI", "rhoA")
ROLES = {"force": LinearForm, "tangent": BilinearForm, "damping": BilinearForm,
         "energy": Functional}
# the Jacobians (d/dq, d/dq_t, d/dq_tt): the user's form that may give one, the fields of w
# through which the force depends on those DOF vectors
KINDS = {"K": "tangent", "C": "damping", "M": None}
DEPENDS = {"K": {"r", "velocity", "acceleration"}, "C": {"rdot", "velocity", "acceleration"},
           "M": {"acceleration"}}

# central differences: relative step eps^(1/3), the balance of truncation and round-off
_STEP = np.finfo(float).eps ** (1.0 / 3.0)
# a derivative further than this (relative to its largest entry) from central differences is
# not the force's: a user's form is reported, complex steps are given up for differences
_MISMATCH = 1e-5
_RATE_SCALE = 1.0       # [1/s]: a DOF rate of (DOF size) per second sets its step


class TermError(SceneError):
    """A user term that cannot run; one line naming the term and the problem (a ``SceneError``,
    so that ``skfem-belt check`` and ``run`` report it like any other scene problem)."""

    def __init__(self, where, problem):
        super().__init__(f"{where}: {problem}")
        self.problem = problem


class TermFailure(UserCodeFailure):
    """A user's form that raised during a run: one line naming the term, the form, the time and
    the exception; the analysis stops (no solver retries what the user's code does)."""

    def __init__(self, problem, when):
        super().__init__(f"{problem} ({when})")
        self.problem, self.when = problem, when

    def in_analysis(self, kind):
        """The line with the analysis named: "... (at t = 0.1 s, dynamic analysis)"."""
        return f"{self.problem} ({self.when}, {kind} analysis)"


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


def _first_line(err):
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _when(t):
    return "in a steady state" if t is None else f"at t = {t:.6g} s"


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
    tangent : BilinearForm ``tangent(u, v, w)``, d f_term / d q (u the DOF j, v the DOF i),
        including what ``velocity`` and ``acceleration`` contribute through v0 r';
        None: exact, by complex steps of the force
    damping : BilinearForm, d f_term / d q_t; None: exact, by complex steps of the force (if it
        reads ``rdot``, ``velocity`` or ``acceleration``)
    name : prefix of the history columns ``<name>.power`` and ``<name>_energy``
    energy : Functional ``energy(w)``, the term's potential energy [J] (optional)
    load : True: an external load, scaled by the load factor of static load stepping as
        gravity and nodal loads are (its sign stays that of f_term: a load along +y is
        ``-q * v[1]``); False: an internal force, always at full size
    parameters : numbers the forms read as ``w["k"]`` (each must be read by some form)

    The forms find in ``w``: ``r`` (current configuration, with grad, hess, grad3, as
    ``basis.interpolate(q)`` gives it) [m]; ``r0`` (reference configuration) [m]; ``rdot``,
    the velocity at a fixed mesh point, r_t [m/s]; ``velocity``, the material velocity of the
    belt's point there, r_t + v0 r' [m/s] (v0 r' in a stationary state, 0 in statics, r_t with
    the standard element); ``acceleration``, the material acceleration r_tt + 2 v0 r_t' +
    v0^2 r'' + (dv0/dt) r' [m/s^2], with r_tt the time scheme's acceleration where it evaluates
    the residual (v0^2 r'' in a stationary state; in modes, the derivative by q_tt gives the
    mass matrix); ``x`` (reference arc length) [m]; ``h`` (element length) [m]; ``t`` [s] (a
    steady evaluation, statics, stationary states and modes, passes t = 0); ``v0`` (transport
    speed) [m/s]; ``EA`` [N], ``EI`` [N m^2], ``rhoA`` [kg/m].  ' is d/dx.
    """

    def __init__(self, force, tangent=None, damping=None, *, name="term", energy=None,
                 load=False, **parameters):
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
        if not isinstance(load, bool):
            raise self.error(f"load = {load!r} must be true or false")
        self.load = load
        self.origins = {role: form.form.__name__ for role, form in self.forms.items()
                        if form is not None}
        for key, value in parameters.items():
            if key in FIELDS:
                raise self.error(f"parameter {key!r} would hide the w[{key!r}] the forms get")
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
                    not np.isfinite(value):
                raise self.error(f"parameter {key} = {value!r} must be a finite number")
        self.parameters = {k: float(v) for k, v in parameters.items()}
        self.element, self.kinds, self.automatic = {}, (), ()        # set up with the model
        self.reads = set(FIELDS)
        self.exact, self.inexact_reason = True, None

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
        self._plans = {}
        self._pointwise_units = {}           # role: ``_pointwise_bilinear``'s, where it holds
        self._force_pointwise = False        # the force on unit test components: it holds
        # the parts (value, grad, ...) of w the force reads (all, unless ``_read_parts`` finds
        # fewer): the test function's and those of the fields of q, q_t, q_tt
        every = [k for k, part in enumerate(_parts(self.batch.functions)) if part is not None]
        self.parts = {"test": every, 0: every, 1: every, 2: every}
        self.element = {role: ElementForm(form, self.batch, f"{self.where} {role}")
                        for role, form in self.forms.items()
                        if form is not None and role != "energy"}
        # what the forms see besides the state, with two batch axes (made once)
        self._w_constant = FormExtraParams(self.batch.parameters(
            dict(r0=self.r0, **self.constants), 2))
        speed = model.speed(None)[0] if model.moving else 0.0
        self._validate(model.reference, speed)

    def _validate(self, q, v0):
        """Evaluate every form once on the reference configuration q; raise ``TermError`` on a
        problem.  On a perturbed state at transport speed v0 too: batched against scikit-fem's
        assembly (else fall back to it), complex steps against central differences (else these
        are the automatic derivatives) and the user's derivatives against either (else
        warn)."""
        zero = np.zeros_like(q)
        w = self._w(q, zero, zero, 0.0, 0.0, 0.0)
        reads = {role: self._probe(role, form, w) for role, form in self.forms.items()
                 if form is not None}
        read = set().union(*reads.values())
        unread = sorted(set(self.parameters) - read)
        if unread:
            known = sorted(read & (set(FIELDS) | set(self.parameters)))
            raise self.error(f"parameter {unread[0]!r} is read by no form (they read "
                             f"{', '.join(known) or 'nothing of w'})")
        self.reads = read
        self.kinds = tuple(kind for kind, role in KINDS.items()
                           if reads["force"] & DEPENDS[kind] or role in self.element)
        self.automatic = tuple(kind for kind in self.kinds if KINDS[kind] not in self.element)
        # a state where nothing vanishes shows a form that batches into other numbers
        n = np.arange(q.size)
        size = np.zeros(q.size)
        size[self.element_dofs] = self.dof_size
        shaken = (q + 1e-2 * size * np.sin(1.0 + n), 1e-2 * size * np.cos(n),
                  1e-2 * size * np.cos(2.0 + n))
        local = tuple(vector[self.element_dofs] for vector in shaken)
        w_shaken = self._w(*shaken, 0.0, v0, 0.0)
        for element in self.element.values():
            element.verify(w, w_shaken)
        if not self.kinds:
            return
        try:
            with np.errstate(all="ignore"):
                differences = self._differences(local, 0.0, v0, 0.0, self.kinds)
                given = self._given(self._state_w(local, 0.0, v0, 0.0), self.kinds)
        except Exception:            # the user's code refuses this made-up state: no comparison
            return
        if not self.element["force"].batched:
            self._inexact("the force is not batched")
        else:
            self.parts = self._read_parts(local, v0)
            w_shaken = self._state_w(local, 0.0, v0, 0.0)
            with np.errstate(all="ignore"):
                basis = self._force(w_shaken)
                self._force_pointwise = True
                self._force_pointwise = complex_step.agrees(self._force(w_shaken), basis, 1e-10)
            for role in ("tangent", "damping"):
                if role in self.element and self.element[role].batched:
                    units = self._pointwise_bilinear(role, local, v0)
                    if units is not None:
                        self._pointwise_units[role] = units
            try:
                with np.errstate(all="ignore"):
                    force, exact = self._complex_steps(local, 0.0, v0, 0.0, self.kinds)
            except Exception as err:                  # the user's code: any error is reported
                exact = None
                self._inexact(f"the force does not take complex numbers: {_first_line(err)}")
            if exact is not None:
                if not complex_step.agrees(force, basis, 1e-10):
                    self._inexact("the force is not linear in the test function")
                elif all(complex_step.agrees(exact[k], differences[k], _MISMATCH)
                         for k in self.kinds):
                    differences = exact
                else:
                    self._inexact("the force is not complex-analytic: write |a| as sqrt(a**2) "
                                  "or sqrt(dot(a, a)), not np.abs or np.linalg.norm")
        for kind, values in given.items():
            if not complex_step.agrees(values, differences[kind], _MISMATCH):
                role = KINDS[kind]
                scale = max(np.abs(differences[kind]).max(), np.abs(values).max())
                error = np.abs(values - differences[kind]).max() / scale
                warnings.warn(f"{self.where}: {role} {self.origins[role]} differs from the "
                              f"derivative of the force by {error:.1e} (relative to its largest "
                              "entry)", TangentMismatch, stacklevel=4)

    def _inexact(self, reason):
        self.exact, self.inexact_reason = False, reason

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
        except (KeyError, AttributeError) as err:      # most likely a name not in w
            raise self.error(f"{label} raised {_first_line(err)}: {self._given_names()}") \
                from None
        except Exception as err:                  # the user's code: any error is reported
            raise self.error(f"{label} raised {_first_line(err)}") from None
        shape = self.batch.dx.shape
        if not _broadcasts(value.shape, shape):
            raise self.error(f"{label} returns shape {value.shape}; a form returns one number "
                             f"per element and quadrature point, {shape}")
        if not np.all(np.isfinite(value)):
            raise self.error(f"{label} returns NaN or Inf on the reference configuration")
        return recorder.read

    def _given_names(self):
        parameters = ", ".join(self.parameters) or "none"
        return f"the parameters given are {parameters}; w also holds {', '.join(FIELDS)}"

    # ---- evaluation -----------------------------------------------------------------------------

    def _w(self, q, v, a, t, v0, dv0):
        """What the forms see (no batch axes), for full (or belt) DOF vectors q, v, a."""
        local = (q[self.element_dofs], v[self.element_dofs], a[self.element_dofs])
        return self._plain_w(local, t, v0, dv0)

    def _plain_w(self, local, t, v0, dv0):
        return dict(r0=self.r0, **self._state(local, t, v0, dv0, ()), **self.constants)

    def _state_w(self, local, t, v0, dv0, perturb=None):
        """``w`` with two batch axes for element-local (q, v, a) (nel, 8) each; ``perturb``
        {(field, part): array} adds to a part (value, grad, ...) of the field of q, v or a
        (0, 1, 2): complex steps, or NaN to see whether a form reads it."""
        w = FormExtraParams(self._w_constant)
        w.update(self._state(local, t, v0, dv0, (1, 1), perturb or {}))
        return w

    def _state(self, local, t, v0, dv0, axes, perturb=None):
        """The fields of w that change with the state, those that some form reads."""
        # q always (w has r), q_t and q_tt if read through rdot, velocity, acceleration
        needed = [0] + [i for i in (1, 2) if self.reads & DEPENDS["KCM"[i]]]
        interpolated = self.batch.interpolate(*(local[i] for i in needed), axes=axes)
        fields = [None, None, None]
        for i, field in zip(needed, interpolated if len(needed) > 1 else [interpolated]):
            fields[i] = field
        for i in {i for i, _ in perturb or ()}:
            fields[i] = DiscreteField(*(None if part is None else
                                        part + perturb[i, k] if (i, k) in perturb else part
                                        for k, part in enumerate(_parts(fields[i]))))
        r, rdot, a = fields
        out = dict(r=r, t=0.0 if t is None else float(t), v0=float(v0))
        if rdot is not None:
            out["rdot"] = rdot
        if "velocity" in self.reads:
            out["velocity"] = DiscreteField(np.asarray(rdot) + v0 * r.grad[:, 0])
        if "acceleration" in self.reads:
            # the material derivative of the velocity: r_tt + 2 v0 r_t' + v0^2 r'' + dv0 r'
            out["acceleration"] = DiscreteField(
                np.asarray(a) + 2.0 * v0 * rdot.grad[:, 0] + v0 * v0 * r.hess[:, 0, 0]
                + dv0 * r.grad[:, 0])
        return out

    def _force(self, w):
        """Element forces (nel, 8) for ``w`` with two batch axes (``_state_w``): the test
        functions on the first, as for a tangent, so that one ``w`` serves all forms."""
        b = self.batch
        if not self.element["force"].batched:
            return self.element["force"].looped(_unbatched(w, 2))
        if self._force_pointwise:                # on unit test components (``_complex_steps``)
            plan = self._plan(())
            g = np.broadcast_to(self.forms["force"].form(plan.tests, w), plan.tests.shape[1:2]
                                + (1,) + b.dx.shape)[:, 0] * b.dx
            return np.matmul(plan.S_flat, g.transpose(1, 0, 2).reshape(
                b.dx.shape[0], -1, 1))[:, :, 0]
        return b.integrate(self.forms["force"].form(*b.bilinear_tests, w), (b.n_functions, 1))[
            :, :, 0]

    def _complex_steps(self, local, t, v0, dv0, kinds):
        """Element forces (nel, 8) and {kind: (nel, 8, 8)} of ``kinds`` in one call of the
        force, pointwise: the force is linear in the test function, f_i = int sum_a G_a S_i,a
        over the components a (x, y of value, grad, ...) of the test function that it reads,
        and G depends on the components b of the fields of q, q_t, q_tt that it reads, so

            df_i/dx_j = int sum_a,b S_i,a (dG_a/dy_b) S_j,b,

        with G called once on unit test components and a complex step along each b."""
        plan = self._plan(kinds)
        w = self._state_w(local, t, v0, dv0, plan.perturb)
        g = np.broadcast_to(self.forms["force"].form(plan.tests, w),
                            plan.tests.shape[1:2] + (plan.size,) + self.batch.dx.shape)
        g = g * self.batch.dx
        nel = g.shape[2]
        # batched matrix products over elements and points (einsum costs several times more)
        force = np.matmul(plan.S_flat, g[:, 0].real.transpose(1, 0, 2).reshape(nel, -1, 1))
        return force[:, :, 0], {
            kind: contraction(g.imag[:, start:stop]) / complex_step.STEP
            for kind, (start, stop, contraction) in plan.kinds.items()}

    def _plan(self, kinds):
        """What ``_complex_steps`` needs for ``kinds``, made once: unit test components (a
        field with T test functions on the first batch axis), their basis values S (T, 8, nel,
        nq), the complex steps of the read field components (on the second batch axis) and
        per kind its directions' range and their ``_Contraction``."""
        if kinds in self._plans:
            return self._plans[kinds]
        functions = _parts(self.batch.functions)
        plan = _Plan(*self._units(self.parts["test"], 0))
        for kind in kinds:
            field = "KCM".index(kind)
            directions = [(k, c) for k in self.parts[field] for c in range(2)]
            plan.kinds[kind] = (plan.size, plan.size + len(directions),
                                _Contraction(plan.S, _components(functions, directions)))
            plan.size += len(directions)
        plan.size = max(plan.size, 1)             # the force's own column, if nothing is read
        for kind in kinds:
            field = "KCM".index(kind)
            start = plan.kinds[kind][0]
            for d, (k, c) in enumerate((k, c) for k in self.parts[field] for c in range(2)):
                shape = functions[k].shape[:-3] + (1, plan.size, 1, 1)
                step = plan.perturb.setdefault((field, k), np.zeros(shape, dtype=complex))
                step[(c,) + (0,) * (len(shape) - 5) + (0, start + d)] = 1j * complex_step.STEP
        self._plans[kinds] = plan
        return plan

    def _units(self, parts, axis):
        """The unit components (x, y of each of ``parts``, indices into ``astuple``) of a test
        (``axis`` 0, the first batch axis) or trial function (1, the second), as a field of T
        such functions, and their basis values (T, 8, nel, nq)."""
        functions = _parts(self.batch.functions)
        components = [(k, c) for k in parts for c in range(2)]
        unit = []
        for k, part in enumerate(functions):
            if part is None or (k not in parts and k != 0):
                unit.append(None)
                continue
            batch = (len(components), 1) if axis == 0 else (1, len(components))
            array = np.zeros(part.shape[:-3] + batch + (1, 1))
            for a, (kk, c) in enumerate(components):
                if kk == k:
                    array[(c,) + (0,) * (part.ndim - 4) + ((a,) if axis == 0 else (0, a))] = 1.0
            unit.append(array)
        return DiscreteField(*unit), _components(functions, components)

    def _pointwise_bilinear(self, role, local, v0):
        """The user's ``role`` form on unit test and trial components (what it reads of them,
        found by NaN probes at the state ``local``), if that gives its numbers there; else
        None (then it is called with the 8 x 8 basis functions)."""
        b, form = self.batch, self.forms[role]
        w = self._state_w(local, 0.0, v0, 0.0)
        every = [k for k, part in enumerate(_parts(b.functions)) if part is not None]

        def reads(trials, tests):
            try:
                with np.errstate(all="ignore"):
                    return not np.all(np.isfinite(form.form(trials, tests, w)))
            except Exception:                        # it reads the part, and chokes on NaN
                return True

        def spoilt(field, k):
            return DiscreteField(*(np.full_like(p, np.nan) if i == k else p
                                   for i, p in enumerate(_parts(field))))

        trial, test = b.bilinear_trials[0], b.bilinear_tests[0]
        if reads(trial, test):
            return None
        tests, S = self._units([k for k in every if reads(trial, spoilt(test, k))], 0)
        trials, Phi = self._units([k for k in every if reads(spoilt(trial, k), test)], 1)
        units = (tests, trials, _Contraction(S, Phi))
        with np.errstate(all="ignore"):
            basis = self._bilinear(role, w)
            pointwise = self._pointwise(units, form, w)
        return units if complex_step.agrees(pointwise, basis, 1e-10) else None

    def _pointwise(self, units, form, w):
        """int sum_a,b S_i,a B_ab S_j,b dx (nel, 8, 8) of a bilinear form B on unit
        components (``_pointwise_bilinear``)."""
        tests, trials, contraction = units
        values = np.broadcast_to(form.form(trials, tests, w), tests.shape[1:2]
                                 + trials.shape[2:3] + self.batch.dx.shape) * self.batch.dx
        return contraction(values)

    def _read_parts(self, local, v0):
        """{"test": parts of the test function, 0, 1, 2: parts of the fields of q, q_t, q_tt}
        that the force reads (indices into ``DiscreteField.astuple``), found by setting each
        to NaN at the state ``local``; all of them if the force is not finite there."""
        every = self.parts["test"]
        b = self.batch

        def reads(tests, perturb):
            try:
                with np.errstate(all="ignore"):
                    value = self.forms["force"].form(*tests, self._state_w(local, 0.0, v0, 0.0,
                                                                           perturb))
                return not np.all(np.isfinite(value))
            except Exception:                        # it reads the part, and chokes on NaN
                return True

        parts = {"test": every, 0: every, 1: every, 2: every}
        if reads(b.bilinear_tests, {}):
            return parts
        tests = _parts(b.bilinear_tests[0])
        parts["test"] = [k for k in every if reads(
            (DiscreteField(*(np.full_like(p, np.nan) if i == k else p
                             for i, p in enumerate(tests))),), {})]
        for field in range(3):
            interpolated = field == 0 or self.reads & DEPENDS["KCM"[field]]
            parts[field] = [k for k in every if "KCM"[field] in self.kinds and interpolated
                            and reads(b.bilinear_tests, {(field, k): np.nan})]
        return parts

    def _given(self, w, kinds):
        """{kind: (nel, 8, 8)} of the user's tangent and damping forms among ``kinds``."""
        return {kind: self._bilinear(KINDS[kind], w) for kind in kinds
                if KINDS[kind] in self.element}

    def _bilinear(self, role, w):
        element = self.element[role]
        if not element.batched:
            return element.looped(_unbatched(w, 2))
        if role in self._pointwise_units:
            return self._pointwise(self._pointwise_units[role], element.form, w)
        b = self.batch
        return b.integrate(element.form.form(*b.bilinear_trials, *b.bilinear_tests, w),
                           (b.n_functions,) * 2)

    def _differences(self, local, t, v0, dv0, kinds):
        """{kind: d(element force)/d(local DOFs of the kind's vector) (nel, 8, 8)} by central
        differences; every element's DOF k is perturbed at once (element forces depend on their
        own DOFs only)."""
        out = {}
        for kind in kinds:
            which = "KCM".index(kind)
            x = local[which]
            step = _STEP * np.maximum(np.abs(x), (1.0 if kind == "K" else _RATE_SCALE)
                                      * self.dof_size)
            jacobian = np.empty(x.shape + x.shape[-1:])
            for k in range(x.shape[1]):
                plus, minus = x.copy(), x.copy()
                plus[:, k] += step[:, k]
                minus[:, k] -= step[:, k]
                f = [self._force(self._state_w(local[:which] + (y,) + local[which + 1:], t,
                                               v0, dv0))
                     for y in (plus, minus)]
                jacobian[:, :, k] = (f[0] - f[1]) / (plus[:, k] - minus[:, k])[:, None]
            out[kind] = jacobian
        return out

    def evaluate(self, q, v, a, t=None, v0=0.0, dv0=0.0, kinds=()):
        """Element forces (nel, 8) [N] and {kind: (nel, 8, 8)} of the Jacobians ``kinds`` (of
        "K", "C", "M": by q, q_t, q_tt) at full DOF vectors q, v, a, time t [s] (None: steady),
        transport speed v0 [m/s] and its rate dv0 [m/s^2]; not scaled by a load factor.
        Raises ``TermFailure`` if the user's code raises (NaN and Inf are the solvers' to
        report: they name the DOFs and the term)."""
        local = (q[self.element_dofs], v[self.element_dofs], a[self.element_dofs])
        kinds = tuple(kind for kind in kinds if kind in self.kinds)
        automatic = tuple(kind for kind in kinds if kind in self.automatic)
        role = "force"
        try:
            with np.errstate(all="ignore"):             # NaN and Inf: see the docstring
                w = self._state_w(local, t, v0, dv0) if len(automatic) < len(kinds) or \
                    not (automatic and self.exact) else None
                if automatic and self.exact:
                    force, out = self._complex_steps(local, t, v0, dv0, automatic)
                else:
                    force = self._force(w)
                    out = self._differences(local, t, v0, dv0, automatic)
                if w is not None and len(automatic) < len(kinds):
                    role = "tangent or damping"
                    out.update(self._given(w, kinds))
        except Exception as err:                      # the user's code: any error stops it
            raise TermFailure(f"{self.where}: {self._label(role)} raised {_first_line(err)}",
                              _when(t)) from err
        return force, out

    def _label(self, role):
        if role not in self.origins:
            return " or ".join(f"{r} {self.origins[r]}" for r in ("tangent", "damping")
                               if r in self.origins)
        return f"{role} {self.origins[role]}"

    def element_forces(self, q, v, t=None, v0=0.0):
        """Element forces (nel, 8) [N] at full DOF vectors q, v, time t [s] (None: steady)
        and transport speed v0 [m/s] (zero accelerations)."""
        return self.evaluate(q, v, np.zeros_like(q), t, v0)[0]

    def add(self, model, s, acc):
        kinds = tuple(kind for kind in self.kinds if acc.wants(kind))
        force, jacobians = self.evaluate(s.q, s.v, s.a, s.t, s.v0, s.dv0, kinds)
        scale = s.load if self.load else 1.0
        acc.add_element_forces(self.element_dofs, scale * force if self.load else force)
        for kind, values in jacobians.items():
            acc.add(kind, model.element_positions, scale * values if self.load else values)

    # ---- outputs ----------------------------------------------------------------------------

    def energies(self, model, q_full, v_full, t):
        if self.forms["energy"] is None:
            return {}
        zero = np.zeros_like(q_full)
        w = self._w(q_full, v_full, zero, t, model.speed(t)[0], 0.0)
        return {self.name: float(self.forms["energy"].assemble(self.batch.basis, **w))}

    def applied(self, model, q_full, v_full, t):
        """``<name>.power`` = -f_term . q_t [W], the power the term puts into the belt."""
        f = self.element_forces(q_full, v_full, t, model.speed(t)[0])
        return {f"{self.name}.power": -float(np.sum(f * v_full[self.element_dofs]))}

    def describe(self):
        parts = [f"force {self.origins['force']}" + (" (a load, stepped with the load factor)"
                                                     if self.load else "")]
        for kind in self.kinds:
            role = KINDS[kind]
            what = role or "d/dq_tt"
            if role in self.origins:
                parts.append(f"{role} {self.origins[role]}")
            elif self.exact:
                parts.append(f"{what} automatic (complex steps of the force: exact)")
            else:
                parts.append(f"{what} automatic by central differences of the force: "
                             f"approximate ({self.inexact_reason})")
        if not self.kinds:
            parts.append("independent of the state")
        if "energy" in self.origins:
            parts.append(f"energy {self.origins['energy']}")
        looped = [f"{role} ({e.reason})" for role, e in self.element.items() if not e.batched]
        parts.append("batched" if not looped else "scikit-fem loop for " + ", ".join(looped))
        if self.parameters:
            parts.append(", ".join(f"{k} = {v:g}" for k, v in self.parameters.items()))
        return f"{self.name}: user forms ({'; '.join(parts)})"


_BY = {"K": "q", "C": "q_t", "M": "q_tt"}


class _Plan:
    """See ``FormTerm._plan``; S (T, 8, nel, nq) also as (nel, 8, T nq), for the force."""

    def __init__(self, tests, S):
        self.tests = tests
        self.S_flat = np.ascontiguousarray(S.transpose(2, 1, 0, 3)).reshape(S.shape[2], 8, -1)
        self.S = S
        self.kinds, self.perturb, self.size = {}, {}, 0


class _Contraction:
    """int sum_a,b S_i,a V_ab S_j,b dx (nel, 8, 8) for values V (T, D, nel, nq) with dx in
    them, S the basis values of T test components and D trial components (n, 8, nel, nq).
    Small meshes: the products S_i,a S_j,b of every point made once, then one matrix-vector
    product per element (the fixed cost of numpy calls dominates there); larger ones: the
    few test components summed elementwise, then one matrix product per element."""

    LIMIT = 2 ** 22          # entries of the products kept (32 MB)

    def __init__(self, S, Phi):
        T, n, nel, nq = S.shape
        D = Phi.shape[0]
        self.shape = (nel, n, n)
        if nel * T * D * nq * n * n <= self.LIMIT:
            products = np.einsum("aien,bjen->eabnij", S, Phi)
            self.products = products.reshape(nel, T * D * nq, n * n)
        else:
            self.products = None
            self.S = np.ascontiguousarray(S.transpose(0, 2, 1, 3))          # (T, nel, 8, nq)
            self.Phi = np.ascontiguousarray(Phi.transpose(2, 3, 0, 1)).reshape(nel, nq * D, n)

    def __call__(self, values):
        nel = self.shape[0]
        if self.products is not None:
            flat = np.ascontiguousarray(values.transpose(2, 0, 1, 3)).reshape(nel, 1, -1)
            return np.matmul(flat, self.products).reshape(self.shape)
        weighted = np.zeros((nel, self.shape[1]) + values.shape[3:] + values.shape[1:2])
        for a in range(values.shape[0]):                                   # (nel, 8, nq, D)
            weighted += self.S[a][:, :, :, None] * values[a].transpose(1, 2, 0)[:, None]
        return np.matmul(weighted.reshape(nel, self.shape[1], -1), self.Phi)


def _components(parts, components):
    """Basis values (n, 8, nel, nq) of the components [(part index, x or y), ...] of the
    stacked basis functions' parts (value, grad, ...)."""
    return np.stack([parts[k][(c,) + (0,) * (parts[k].ndim - 4)] for k, c in components]) \
        if components else np.zeros((0,) + parts[0].shape[1:])


def _unbatched(w, count):
    """``w`` with ``count`` singleton batch axes taken off its fields again."""
    out = {}
    for key, value in w.items():
        if isinstance(value, DiscreteField):
            value = DiscreteField(*(None if a is None else a.reshape(a.shape[:-2 - count]
                                                                      + a.shape[-2:])
                                    for a in value.astuple))
        out[key] = value
    return out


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
                            name=table["name"], energy=forms.get("energy"), load=table["load"],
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
