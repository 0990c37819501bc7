"""Friction laws of the roll contact, by name: the two readings of eq 49 and a user's own.

A friction law gives the friction force F_T on the belt at each contact point in contact from
the relative velocity w = v_roll - v_c (eqs 47-48), the roll's unit tangent t_roll and the
normal force |F_N| (eqs 43-44).  ``RollContact`` takes a law by name ("vector", "tangential")
or as an object; what it asks of a law is here, so that a new law is one entry, not another
comparison of strings:

- ``kernel``: the friction function the compiled contact loop runs (``contact_kernels``);
  a user's law is evaluated in numpy and its force and derivatives handed to the loop;
- ``damps_normal``: whether the law damps the contact's normal vibration (the vector law's
  friction acts on the rate of penetration too; None: not known);
- ``start_from``: a law whose steady state is a good start for this one's;
- ``held_direction``: whether a slipping point keeps its slip direction within a solver pass.

A user's law (``UserLaw``, ``[contact] law = "file.py:function"`` in a scene) is a numpy
function called with keyword arguments over the n contact points in contact:

    relative (n, 2) [m/s] v_roll - v_c;  tangent (n, 2) t_roll;  normal_force (n,) |F_N| [N];
    area (n,) A_c [m^2];  pressure (n,) |F_N| / A_c [Pa];  mu;  c_cT [kg/(m^2 s)];  and the
    law's parameters ([contact] law_parameters)

and returns F_T (n, 2) [N], the force on the belt.  It must be pointwise (point k's force from
point k's inputs only).  The normal force is negative at a point the solver holds in contact
past g = 0 (a frozen branch, extended past its switch): the law must stay smooth there (the
built-in slip force mu |F_N| turns into a pull; a Coulomb bound of mu max(|F_N|, 0) is zero).

Its derivatives by relative, normal_force (with pressure) and tangent are computed by complex
step, exactly (to round-off) and in one call of the law on 4 n points; |x|, sign, hypot and
np.linalg.norm are continued analytically there, so that a law may use them, but the law must
not leave complex arithmetic (float(), math.*, np.real): ``check`` says so if it does.
``law_tangent`` (same arguments) gives them instead: (d_relative (n, 2, 2), d_normal_force
(n, 2)[, d_tangent (n, 2, 2)]), d_relative[k, i, j] = dF_T,i / d relative_j.

Switches (stick/slip): a law with kinks declares them.  If the function takes an argument
``branch``, it returns (F_T, branch): branch (n,) integers >= 0 naming the smooth piece each
point is on by the law, 0 being sticking (``slipping_points`` counts the others); called with
``branch`` an integer array it evaluates every point on that piece, extended smoothly past
its switch (as a piecewise-smooth law's frozen branches, see ``solvers.newton``).  The solver
then freezes the pieces within a pass, checks them after it converged and solves again if
they changed, and finishes with semi-smooth Newton where they do not settle.  A law whose
slip force is singular where w = 0 (mu |F_N| w / |w|: Newton's iterates may cross it) also
takes ``direction``: on frozen pieces the unit direction of w at each point when its piece
was set (zero where that piece is 0), to slip along within the pass; None when the law
evaluates on its own.  A slip that has turned by more than 90 degrees since (it passed
through w = 0) is set to piece 0, sticking, as the built-in vector law does.  A law without
``branch`` is taken as smooth: its kinks are crossed by semi-smooth Newton alone, with the
derivative of the piece a point is on.
"""
import inspect
import numbers
from dataclasses import dataclass

import numpy as np

from . import contact_kernels as kernel
from .terms.base import UserCodeFailure


@dataclass(frozen=True)
class FrictionLaw:
    """A built-in reading of eq 49 (see the module's docstring for the attributes)."""

    name: str
    kernel: int
    damps_normal: bool
    start_from: str = None
    held_direction: bool = False

    @property
    def where(self):
        return f'friction law "{self.name}"'

    def describe(self):
        return f"{self.name} friction law"


LAWS = {
    "vector": FrictionLaw("vector", kernel.VECTOR_LAW, damps_normal=True,
                          start_from="tangential", held_direction=True),
    "tangential": FrictionLaw("tangential", kernel.TANGENTIAL_LAW, damps_normal=False),
}


def friction_law(law):
    """The law of a name in ``LAWS`` or a law object itself."""
    if isinstance(law, str):
        if law not in LAWS:
            raise ValueError(f"friction must be one of {', '.join(map(repr, LAWS))} or a law, "
                             f"got {law!r}")
        return LAWS[law]
    return law


# what a user's law is called with besides its parameters
INPUTS = ("relative", "tangent", "normal_force", "area", "pressure", "mu", "c_cT")
FROZEN = ("branch", "direction")      # what a law with switches is given on frozen pieces
_STEP = 1e-20       # complex step: no cancellation, so any step far below the inputs' scale


class LawError(UserCodeFailure):
    """A user's friction law failed while a model was evaluated (its exception, or a result
    that is not finite)."""

    def __init__(self, where, problem, t=None):
        super().__init__(f"{where}: {problem}")
        self.where, self.problem, self.t = where, problem, t

    def in_analysis(self, kind):
        t = 0.0 if self.t is None else self.t
        return f"{self.where}: {self.problem} at t = {t:.6g} s in the {kind} analysis"


class LawDefinitionError(ValueError):
    """A user's law that cannot be called as declared (its parameters)."""


class _ComplexStep(np.ndarray):
    """Complex arrays on which |x|, sign, hypot and np.linalg.norm are the analytic
    continuations of their real versions (|x| = x sign(Re x), ...), so that the imaginary
    part of a law evaluated on them is the derivative times the step."""

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        plain = [x.view(np.ndarray) if type(x) is _ComplexStep else x for x in inputs]
        if "out" in kwargs:
            kwargs["out"] = tuple(x.view(np.ndarray) if type(x) is _ComplexStep else x
                                  for x in kwargs["out"])
        if method == "__call__" and ufunc in _CONTINUED and not kwargs:
            result = _CONTINUED[ufunc](*plain)
        else:
            result = getattr(ufunc, method)(*plain, **kwargs)
        return _wrap(result)

    def __array_function__(self, func, types, args, kwargs):
        if func is np.linalg.norm:
            return _norm(*args, **kwargs)
        return super().__array_function__(func, types, args, kwargs)


def _wrap(result):
    if isinstance(result, tuple):
        return tuple(_wrap(r) for r in result)
    if type(result) is np.ndarray and result.dtype.kind == "c":
        return result.view(_ComplexStep)
    return result


def _norm(x, ord=None, axis=None, keepdims=False):
    if ord not in (None, 2, "fro"):
        raise TypeError("a friction law differentiated by complex step can take only the "
                        "2-norm (give law_tangent for other norms)")
    x = np.asarray(x)
    return _wrap(np.sqrt(np.sum(x * x, axis=axis, keepdims=keepdims)))


_CONTINUED = {
    np.absolute: lambda x: np.where(np.real(x) < 0.0, -x, x),
    np.sign: lambda x: np.sign(np.real(x)),
    np.hypot: lambda x, y: np.sqrt(x * x + y * y),
}


def _parameters(function):
    try:
        return inspect.signature(function).parameters
    except (TypeError, ValueError):
        return {}


def _signature_problem(function, parameters):
    """Why ``function`` cannot be called with the inputs and ``parameters``, or None.  A
    parameter must be a named argument even if the function takes ``**inputs`` (which is for
    the inputs it does not use): a misspelt parameter is not swallowed."""
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):
        return None
    named = {n: p for n, p in signature.parameters.items()
             if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    open_ended = any(p.kind == p.VAR_KEYWORD for p in signature.parameters.values())
    name = getattr(function, "__name__", "the law")
    given = ", ".join(parameters) or "none"
    own = [n for n in named if n not in INPUTS + FROZEN]
    for key in parameters:
        if key not in named:
            return (f"parameter {key!r} is not an argument of {name} (its parameters: "
                    f"{', '.join(own) or 'none'}; law_parameters given: {given})")
    missing = [n for n in INPUTS if n not in named]
    if missing and not open_ended:
        return (f"{name} must take every input ({', '.join(INPUTS)}), or **inputs for those it "
                f"does not use; it does not take {', '.join(missing)}")
    supplied = set(INPUTS) | set(parameters) | set(FROZEN)
    for arg, p in named.items():
        if p.default is p.empty and arg not in supplied:
            return (f"{name} needs the parameter {arg!r}, which it is not given "
                    f"(law_parameters given: {given})")
    return None


class UserLaw:
    """A user's friction law (see the module's docstring for its contract).

    Parameters
    ----------
    function : the law, ``function(relative=, tangent=, normal_force=, area=, pressure=, mu=,
        c_cT=, **parameters[, branch=])`` -> F_T (n, 2) [N] (or (F_T, branch))
    tangent : its derivatives, same arguments -> (d_relative, d_normal_force[, d_tangent]);
        None: by complex step
    name : what messages call it
    parameters : numbers passed to both as keyword arguments
    """

    kernel = kernel.GIVEN_LAW
    damps_normal = None
    start_from = None

    def __init__(self, function, tangent=None, *, name=None, **parameters):
        if not callable(function) or (tangent is not None and not callable(tangent)):
            raise LawDefinitionError("a friction law and its tangent must be functions")
        self.function, self.tangent = function, tangent
        self.name = name or getattr(function, "__name__", "law")
        self.where = f'friction law "{self.name}"'
        for key, value in parameters.items():
            if key in INPUTS + FROZEN:
                raise LawDefinitionError(f"{self.where}: parameter {key!r} would hide the "
                                         "input of that name")
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
                    not np.isfinite(value):
                raise LawDefinitionError(f"{self.where}: parameter {key} = {value!r} must be a "
                                         "finite number")
        self.parameters = {k: float(v) for k, v in parameters.items()}
        # which of FROZEN each function takes
        self._frozen = {f: [k for k in FROZEN if k in _parameters(f)] for f in (function, tangent)
                        if f is not None}
        self.branched = "branch" in self._frozen[function]
        self.held_direction = "direction" in self._frozen[function]
        if self.held_direction and not self.branched:
            raise LawDefinitionError(f"{self.where}: a law that takes direction must take "
                                     "branch too (the direction is held on frozen branches)")
        for f in (function, tangent):
            problem = f is not None and _signature_problem(f, self.parameters)
            if problem:
                raise LawDefinitionError(f"{self.where}: {problem}")

    # ---- evaluation -----------------------------------------------------------------------

    def forces(self, inputs, frozen=None, derivatives=False, t=None):
        """(F_T (n, 2), branch (n,) or None, given (n, len(contact_kernels.GIVEN))) at the
        points of ``inputs`` (a dict of INPUTS); ``frozen``: (branch, direction), the pieces
        to evaluate on and the held slip directions (None: the law's own).  ``given`` holds
        F_T, the branch and, with ``derivatives``, the derivatives of F_T (else zeros).
        Raises ``LawError`` (at time t) if the law fails."""
        n = len(inputs["normal_force"])
        given = np.zeros((n, len(kernel.GIVEN)))
        if derivatives and self.tangent is None:
            found = self._complex_step(inputs, frozen, t, given)
        else:
            given[:, 0:2], found = self._call(inputs, frozen, t, n)
            if derivatives:
                self._given_tangent(inputs, frozen, t, n, given)
        given[:, 10] = kernel.STICK if found is None else kernel.STICK + found
        if derivatives and not np.isfinite(given[:, 2:10]).all():
            raise LawError(self.where, "its derivatives are not finite"
                           + _first_bad(inputs, np.isfinite(given[:, 2:10]).all(axis=1)), t)
        return given[:, 0:2], found, given

    def _arguments(self, function, inputs, frozen):
        arguments = {**inputs, **self.parameters}
        for k, key in enumerate(FROZEN):
            if key in self._frozen[function]:
                arguments[key] = None if frozen is None else frozen[k]
        return arguments

    def _run(self, function, arguments, t):
        try:
            with np.errstate(all="ignore"):           # a NaN or Inf is reported by the caller
                return function(**arguments)
        except LawError:
            raise
        except Exception as err:                    # the user's code: any error is reported
            first = str(err).splitlines()[0] if str(err) else ""
            raise LawError(self.where, f"{type(err).__name__}: {first}".rstrip(": "), t) \
                from None

    def _call(self, inputs, frozen, t, n):
        """F_T (n, 2) and the branch of the law's evaluation (checked)."""
        value = self._run(self.function, self._arguments(self.function, inputs, frozen), t)
        return self._checked(value, inputs, t, n)

    def _checked(self, value, inputs, t, n, copies=1):
        """F_T and branch of a law's ``value`` on ``copies`` of the n points of ``inputs``."""
        found, calls = None, copies * n
        if self.branched:
            if not (isinstance(value, tuple) and len(value) == 2):
                raise LawError(self.where, "takes a branch, so it must return (force, branch)",
                               t)
            value, found = value
            found = np.asarray(found)
            whole = found.dtype.kind in "iub" or (
                found.dtype.kind in "fc" and np.array_equal(found, np.round(np.real(found))))
            if found.shape != (calls,) or not whole:
                raise LawError(self.where, f"returns a branch of shape {found.shape} "
                               f"({found.dtype}); it must be whole numbers, one per point, "
                               f"({calls},)", t)
            found = found.astype(np.int64)
            if found.min(initial=0) < 0:
                raise LawError(self.where, "returns a negative branch (they are >= 0, 0 "
                               "sticking)", t)
        force = np.asarray(value)
        if force.shape != (calls, 2):
            raise LawError(self.where, f"returns shape {force.shape} for {calls} points; it must "
                           f"return the friction force on the belt, (points, 2) = ({calls}, 2) "
                           "[N]", t)
        if copies == 1 and np.iscomplexobj(force):
            raise LawError(self.where, "returns complex numbers", t)
        if not np.isfinite(force).all():
            finite = np.isfinite(force).all(axis=1).reshape(copies, n).all(axis=0)
            raise LawError(self.where, "returns NaN or Inf" + _first_bad(inputs, finite), t)
        return force, found

    def _complex_step(self, inputs, frozen, t, given):
        """F_T and dF_T / d(relative_x, relative_y, |F_N|, tangent along its turn) into
        ``given``, from one call on the points repeated 4 times, each copy stepped in one
        direction; returns the branch."""
        n = len(inputs["normal_force"])
        stepped = {key: _repeat(value, complex) if np.ndim(value) else value
                   for key, value in inputs.items()}
        h = 1j * _STEP
        tangent = inputs["tangent"]
        stepped["relative"][0:n, 0] += h
        stepped["relative"][n:2 * n, 1] += h
        stepped["normal_force"][2 * n:3 * n] += h
        stepped["pressure"][2 * n:3 * n] += h / inputs["area"]
        stepped["tangent"][3 * n:, 0] -= h * tangent[:, 1]          # t_roll^perp
        stepped["tangent"][3 * n:, 1] += h * tangent[:, 0]
        stepped = {key: value.view(_ComplexStep) if isinstance(value, np.ndarray) else value
                   for key, value in stepped.items()}
        held = None if frozen is None else tuple(_repeat(f) for f in frozen)
        value = self._run(self.function, self._arguments(self.function, stepped, held), t)
        force, found = self._checked(value, inputs, t, n, copies=4)
        if not np.iscomplexobj(force) and np.any(force != 0.0):
            raise LawError(self.where, "leaves complex arithmetic (float(), math.*, np.real "
                           "...), so its derivatives cannot come by complex step: use numpy "
                           "functions, or give law_tangent", t)
        given[:, 0:2] = np.real(force[:n])
        derivative = np.imag(force) / _STEP
        # as GIVEN: dF_x/dw_x, dF_x/dw_y, dF_y/dw_x, dF_y/dw_y, then by |F_N| and the turn
        given[:, 2], given[:, 4] = derivative[0:n, 0], derivative[0:n, 1]
        given[:, 3], given[:, 5] = derivative[n:2 * n, 0], derivative[n:2 * n, 1]
        given[:, 6:8] = derivative[2 * n:3 * n]
        given[:, 8:10] = derivative[3 * n:]
        return None if found is None else found[:n]

    def _given_tangent(self, inputs, frozen, t, n, given):
        """The derivatives of F_T by ``law_tangent`` into ``given``."""
        value = self._run(self.tangent, self._arguments(self.tangent, inputs, frozen), t)
        if not (isinstance(value, tuple) and len(value) in (2, 3)):
            raise LawError(self.where, "law_tangent must return (d_relative, d_normal_force"
                           "[, d_tangent])", t)
        parts = [np.asarray(v, float) for v in value]
        for got, shape, what in zip(parts, ((n, 2, 2), (n, 2), (n, 2, 2)),
                                    ("d_relative", "d_normal_force", "d_tangent")):
            if got.shape != shape:
                raise LawError(self.where, f"law_tangent's {what} has shape {got.shape}, not "
                               f"{shape}", t)
        given[:, 2:6] = parts[0].reshape(n, 4)
        given[:, 6:8] = parts[1]
        if len(parts) == 3:                 # t_roll turns along t_roll^perp only
            tangent = inputs["tangent"]
            given[:, 8:10] = parts[2][:, :, 1] * tangent[:, :1] - parts[2][:, :, 0] * tangent[:, 1:]

    def verify(self, inputs):
        """Evaluate the law and its derivatives at the points of ``inputs`` (raises
        ``LawError`` if it fails) and compare the derivatives with central differences, on the
        law's own branches; at the points as given and again with relative velocities swept
        from 1e-6 to 1 m/s in every direction (a state at rest shows only a law's sticking).
        Returns the largest difference relative to the largest derivative of each kind
        (relative velocity, normal force, tangent)."""
        self.forces(inputs, t=None)                  # a failure at the points as they are
        inputs = _with_swept_slip(inputs)
        n = len(inputs["normal_force"])
        given = self.forces(inputs, derivatives=True)[2]
        turn = np.stack((-inputs["tangent"][:, 1], inputs["tangent"][:, 0]), axis=1)
        speed = np.linalg.norm(inputs["relative"], axis=1)
        step = np.finfo(float).eps ** (1.0 / 3.0)
        h_w = step * np.maximum(speed, 1e-6)
        h_n = step * np.maximum(np.abs(inputs["normal_force"]), 1e-6)
        directions = (("relative", np.stack((h_w, 0 * h_w), axis=1), None),
                      ("relative", np.stack((0 * h_w, h_w), axis=1), None),
                      ("normal_force", h_n, h_n / inputs["area"]),
                      ("tangent", step * turn, None))
        differences = []
        for key, h, pressure in directions:
            sides = []
            for sign in (1.0, -1.0):
                shifted = dict(inputs)
                shifted[key] = inputs[key] + sign * h
                if pressure is not None:
                    shifted["pressure"] = inputs["pressure"] + sign * pressure
                sides.append(self._call(shifted, None, None, n)[0])
            size = h if h.ndim == 1 else (h_w if key == "relative" else np.full(n, step))
            differences.append((sides[0] - sides[1]) / (2.0 * size[:, None]))
        expected = (np.stack(differences[:2], axis=2).reshape(n, 4), differences[2],
                    differences[3])
        given = (given[:, 2:6], given[:, 6:8], given[:, 8:10])
        errors = {}
        for what, a, b in zip(("relative", "normal_force", "tangent"), given, expected):
            scale = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0))
            errors[what] = float(np.abs(a - b).max(initial=0.0) / scale) if scale > 0 else 0.0
        return errors

    def describe(self):
        parts = ["branches declared" if self.branched else "smooth (no branches declared)",
                 f"derivatives by {self.tangent.__name__}" if self.tangent is not None
                 else "derivatives by complex step"]
        if self.parameters:
            parts.append(", ".join(f"{k} = {v:g}" for k, v in self.parameters.items()))
        return f"user friction law {self.name} ({'; '.join(parts)})"


def _with_swept_slip(inputs):
    """``inputs`` and a copy whose relative velocities run from 1e-6 to 1 m/s, turning by the
    golden angle from point to point against the roll's tangent."""
    n = len(inputs["normal_force"])
    speed = np.geomspace(1e-6, 1.0, n)
    angle = 2.399963229728653 * np.arange(n)
    t = inputs["tangent"]
    swept = dict(inputs, relative=speed[:, None] * (np.cos(angle)[:, None] * t + np.sin(
        angle)[:, None] * np.stack((-t[:, 1], t[:, 0]), axis=1)))
    return {key: np.concatenate((value, swept[key])) if np.ndim(value) else value
            for key, value in inputs.items()}


def _repeat(value, dtype=None, times=4):
    """``value`` (n, ...) repeated ``times`` along its first axis (a new array)."""
    value = np.asarray(value)
    out = np.empty((times,) + value.shape, dtype=dtype or value.dtype)
    out[...] = value
    return out.reshape((times * value.shape[0],) + value.shape[1:])


def _first_bad(inputs, good):
    """' at k of n points (the first: ...)' for the points where ``good`` is False."""
    bad = np.flatnonzero(~good)
    k = bad[0]
    w = np.real(inputs["relative"][k])
    return (f" at {bad.size} of {good.size} contact points (the first: relative = "
            f"({w[0]:.4g}, {w[1]:.4g}) m/s, normal_force = "
            f"{np.real(inputs['normal_force'][k]):.4g} N)")
