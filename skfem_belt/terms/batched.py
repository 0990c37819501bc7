"""scikit-fem forms evaluated for all basis functions of all elements in one call.

scikit-fem's assemblers call a form once per basis function (a ``LinearForm``) or once per
pair of basis functions (a ``BilinearForm``: 64 calls for the 8 DOFs of a Hermite element), in
Python.  A form written with numpy operations and ``skfem.helpers`` broadcasts, so it can
instead be called once with all basis functions stacked along an extra *batch* axis, placed
just before the (element, quadrature point) axes of every array of a ``DiscreteField``:

    test functions                      value (2, 8, 1, nel, nq), grad (2, 1, 8, 1, nel, nq), ...
    trial functions of a BilinearForm   value (2, 1, 8, nel, nq)
    fields in w (r, x, ...)             singleton batch axes, (2, 1, 1, nel, nq)

One call then returns (8, 1, nel, nq) or (8, 8, nel, nq), integrated with ``basis.dx``; the
second batch axis may also carry directions of complex steps (``form_term``), so that a
LinearForm and a BilinearForm see the same ``w``.  The
numbers are those of ``form.elemental(basis, **w)``; a form that does not broadcast this way
(it raises, returns another shape or other numbers: explicit axis indices, ``.shape`` tests)
is evaluated by scikit-fem's loop instead (``ElementForm.verify`` decides, once).
"""
import warnings

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.assembly.form.form import Form, FormExtraParams
from skfem.element import DiscreteField

# tolerance of the check that a batched form gives scikit-fem's numbers (summation order only)
_RTOL = 1e-10


class NotBatchable(UserWarning):
    """A form that cannot be evaluated batched; it runs through scikit-fem's loop instead."""


def _parts(field):
    """Value and derivatives of a DiscreteField as plain arrays (None where it has none);
    unlike ``astuple``, without copying the value."""
    return (field.view(np.ndarray),) + tuple(getattr(field, name)
                                             for name in DiscreteField._extra_attrs)


def _stack(fields):
    """One DiscreteField of a list of fields, stacked along a batch axis before (nel, nq)."""
    parts = zip(*(_parts(f) for f in fields))
    return DiscreteField(*(None if p[0] is None else np.stack(p, axis=-3) for p in parts))


def _batch_axes(field, count):
    """The field with ``count`` singleton axes before the (element, quadrature point) axes."""
    return DiscreteField(*(None if a is None else
                           a.reshape(a.shape[:-2] + (1,) * count + a.shape[-2:])
                           for a in _parts(field)))


class BasisBatch:
    """The basis functions of a scikit-fem ``CellBasis`` stacked for batched form calls, and the
    interpolation of element-local DOF arrays (everything here depends on the mesh only)."""

    def __init__(self, basis):
        if any(len(functions) != 1 for functions in basis.basis):
            raise ValueError("batched forms need a basis of one (possibly vector) field")
        self.basis = basis
        self.n_functions = basis.Nbfun
        self.dx = basis.dx                                         # (nel, nq) [m]
        functions = _stack([functions[0] for functions in basis.basis])
        self.functions = functions                                 # (..., 8, nel, nq)
        self.bilinear_tests = (_batch_axes(functions, 1),)         # (..., 8, 1, nel, nq)
        self.bilinear_trials = (DiscreteField(*(None if a is None else np.expand_dims(a, -4)
                                                for a in _parts(functions))),)
        # value and derivatives in one table (nel, rows * nq, 8): one batched matrix product
        # interpolates them all, for several DOF arrays at once
        table = np.concatenate([a.reshape((-1,) + a.shape[-3:]) for a in _parts(functions)
                                if a is not None])
        self._rows = table.shape[0]
        self._split, start = [], 0                   # rows of each of value, grad, ...
        for a in _parts(functions):
            if a is None:
                self._split.append(None)
                continue
            size = int(np.prod(a.shape[:-3]))
            self._split.append((start, start + size, a.shape[:-3] + a.shape[-2:]))
            start += size
        self._table = np.ascontiguousarray(table.transpose(2, 0, 3, 1)).reshape(
            table.shape[2], -1, table.shape[1])
        self._constants = {}
        self.defaults = {k: self.constant(v) for k, v in basis.default_parameters().items()}

    def constant(self, field):
        """Register a field that does not change between calls (a reference configuration):
        its batched views are made once.  Returns the field."""
        self._constants[id(field)] = (field, {count: _batch_axes(field, count)
                                              for count in (1, 2)})
        return field

    def interpolate(self, *arrays, axes=()):
        """The fields of element-local DOF arrays (nel, 8) each, as ``basis.interpolate`` gives
        them for the global vectors they come from (with grad, hess, grad3); one field for one
        array, else a list.  ``axes``: the batch axes the fields get before (nel, nq), () or
        (1,) or (1, 1)."""
        nel, nq = self.dx.shape
        stacked = arrays[0][:, :, None] if len(arrays) == 1 else np.stack(arrays, axis=2)
        rows = np.matmul(self._table, stacked).reshape(nel, self._rows, nq, len(arrays))
        rows = rows.transpose(3, 1, 0, 2)                           # (fields, rows, nel, nq)
        tail = tuple(axes) + (nel, nq)
        fields = [DiscreteField(*(None if split is None else
                                  field[split[0]:split[1]].reshape(split[2][:-2] + tail)
                                  for split in self._split))
                  for field in rows]
        return fields[0] if len(fields) == 1 else fields

    def integrate(self, values, shape):
        """int values dx over each element: values broadcast to ``shape`` + (nel, nq) ->
        (nel,) + ``shape`` (a batched matrix product: einsum costs twice as much here)."""
        nel, nq = self.dx.shape
        values = np.broadcast_to(values, shape + (nel, nq)).reshape((-1, nel, nq))
        return np.matmul(values.transpose(1, 0, 2), self.dx[:, :, None]).reshape((nel,) + shape)

    def parameters(self, w, count):
        """``w`` as a form sees it (scikit-fem's normalisation, defaults x and h), with
        ``count`` batch axes on every field."""
        out = FormExtraParams()
        for key, value in {**self.defaults, **w}.items():
            if isinstance(value, float):                # most of w: no questions asked
                out[key] = value
                continue
            if not isinstance(value, DiscreteField):
                value = Form._normalize_asm_kwargs({key: value}, self.basis)[key]
            if isinstance(value, DiscreteField):
                known = self._constants.get(id(value))
                value = known[1][count] if known is not None else _batch_axes(value, count)
            out[key] = value
        return out


class ElementForm:
    """Element arrays of one ``LinearForm`` ((nel, 8)) or ``BilinearForm`` ((nel, 8, 8), rows
    from the test function v, columns from the trial function u) in the element's local DOF
    order ``basis.element_dofs.T``; batched unless ``verify`` found that the form does not
    broadcast."""

    def __init__(self, form, batch, label=None):
        if not isinstance(form, (LinearForm, BilinearForm)):
            raise TypeError(f"{form!r} is not a scikit-fem LinearForm or BilinearForm")
        self.form = form
        self.batch = batch
        self.bilinear = isinstance(form, BilinearForm)
        self.label = label or form.form.__name__
        self.batched = True
        self.reason = None

    def __call__(self, w):
        return self._batched(w) if self.batched else self.looped(w)

    def looped(self, w):
        """scikit-fem's own elemental assembly (one form call per basis function or pair)."""
        local = self.form.elemental(self.batch.basis, **w).tolocal()
        return local.transpose(0, 2, 1) if self.bilinear else local

    def _batched(self, w):
        b = self.batch
        n = b.n_functions
        if self.bilinear:
            values = self.form.form(*b.bilinear_trials, *b.bilinear_tests, b.parameters(w, 2))
            return b.integrate(values, (n, n))
        values = self.form.form(*b.bilinear_tests, b.parameters(w, 2))
        return b.integrate(values, (n, 1))[:, :, 0]

    def verify(self, *states):
        """Compare batched with scikit-fem's assembly on the ``w`` of each state; on a failure
        fall back to scikit-fem's loop for good, and warn once.  Returns ``batched``."""
        for w in states:
            with np.errstate(all="ignore"):            # NaN where both give NaN is fine
                try:
                    expected = self.looped(w)
                except Exception:                      # nothing to compare with at this state
                    continue
                try:
                    got = self._batched(w)
                except Exception as err:               # any failure means: not batchable
                    first = str(err).splitlines()[0] if str(err) else ""
                    return self._fall_back(f"{type(err).__name__}: {first}")
            if got.shape != expected.shape or not _close(got, expected):
                return self._fall_back("it gives other numbers when batched")
        return True

    def _fall_back(self, reason):
        self.batched, self.reason = False, reason
        warnings.warn(f"{self.label}: evaluated by scikit-fem's loop over basis functions "
                      f"(not batched: {reason})", NotBatchable, stacklevel=3)
        return False


def _close(a, b):
    finite = np.isfinite(b)
    if not np.array_equal(finite, np.isfinite(a)):
        return False
    scale = np.abs(b[finite]).max(initial=0.0)
    return bool(np.all(np.abs(a[finite] - b[finite]) <= _RTOL * scale))
