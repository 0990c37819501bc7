"""A small declarative schema for scene tables: types, ranges, choices, defaults and docs.

Each problem is reported as one ``SceneError`` naming the key, the value found and what is
allowed.  The same declarations print the scene reference of ``skfem-belt --help``.
"""
import math
from contextlib import contextmanager
from dataclasses import dataclass, field


class SceneError(ValueError):
    """A scene that cannot be run; the message names the key, the value and what is allowed.
    One line: characters that are not printable (a key named with a control character) are
    shown escaped."""

    def __init__(self, message):
        super().__init__("".join(c if c.isprintable() else c.encode("unicode_escape").decode()
                                 for c in str(message)))

    @property
    def problems(self):
        return [str(self)]


class SceneErrors(SceneError):
    """Several independent problems of one scene, listed together (``problems``)."""

    def __init__(self, problems):
        super().__init__("; ".join(problems))
        self._problems = list(problems)

    @property
    def problems(self):
        return self._problems


class Problems:
    """Collects the SceneErrors of independent checks, so that a user sees them all at once."""

    def __init__(self):
        self.found = []

    @contextmanager
    def collect(self):
        try:
            yield
        except SceneError as err:
            self.found += err.problems

    def raise_any(self):
        if len(self.found) == 1:
            raise SceneError(self.found[0])
        if self.found:
            raise SceneErrors(self.found)


def _fmt(value):
    return repr(value) if not isinstance(value, str) else f'"{value}"'


@dataclass(frozen=True)
class Key:
    """One key of a table.

    kind: "number", "integer", "bool", "string", "vector2", "numbers", "strings", "location"
    ("start", "end" or an arc length), "time_function" (a number, or a table
    {times = [...], values = [...]}), "tables" (a list of inline tables checked by ``item``),
    "table" (one inline table checked by ``item``) or "number_table" (an inline table of named
    numbers, {k = 1.0e4}).
    """

    kind: str
    doc: str
    default: object = None
    required: bool = False
    minimum: float = None          # inclusive unless ``exclusive``
    exclusive: bool = False
    maximum: float = None
    choices: tuple = None
    item: object = None            # Table for "tables" and "table"
    unit: str = ""

    def describe(self):
        parts = [self.kind]
        if self.unit:
            parts.append(self.unit)
        if self.choices:
            parts.append("one of " + ", ".join(_fmt(c) for c in self.choices))
        if self.minimum is not None:
            parts.append(("> " if self.exclusive else ">= ") + f"{self.minimum:g}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum:g}")
        if self.required:
            parts.append("required")
        elif self.default is not None:
            parts.append(f"default {_fmt(self.default)}")
        return "; ".join(parts)

    def check(self, where, value):
        kind = self.kind
        if kind == "number":
            value = _number(where, value)
            self._range(where, value)
        elif kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                raise SceneError(f"{where} = {_fmt(value)}: must be a whole number")
            self._range(where, value)
        elif kind == "bool":
            if not isinstance(value, bool):
                raise SceneError(f"{where} = {_fmt(value)}: must be true or false")
        elif kind == "string":
            if not isinstance(value, str):
                raise SceneError(f"{where} = {_fmt(value)}: must be a string")
            if self.choices and value not in self.choices:
                raise SceneError(f"{where} = {_fmt(value)}: must be one of "
                                 + ", ".join(_fmt(c) for c in self.choices))
        elif kind == "vector2":
            if not isinstance(value, list) or len(value) != 2:
                raise SceneError(f"{where} = {_fmt(value)}: must be two numbers [x, y]")
            value = [_number(f"{where}[{i}]", v) for i, v in enumerate(value)]
        elif kind == "numbers":
            if not isinstance(value, list) or not value:
                raise SceneError(f"{where} = {_fmt(value)}: must be a non-empty list of numbers")
            value = [_number(f"{where}[{i}]", v) for i, v in enumerate(value)]
            for v in value:
                self._range(where, v)
        elif kind == "strings":
            if (not isinstance(value, list) or not value
                    or not all(isinstance(v, str) for v in value)):
                raise SceneError(f"{where} = {_fmt(value)}: must be a non-empty list of strings")
            if self.choices:
                bad = [v for v in value if v not in self.choices]
                if bad:
                    raise SceneError(f"{where} = {_fmt(value)}: {_fmt(bad[0])} is not one of "
                                     + ", ".join(_fmt(c) for c in self.choices))
        elif kind == "location":
            if value not in ("start", "end"):
                value = _number(where, value)
                if value < 0:
                    raise SceneError(f'{where} = {_fmt(value)}: must be "start", "end" or an '
                                     "arc length >= 0 m")
        elif kind == "time_function":
            value = _time_function(where, value)
            for v in value["values"]:
                self._range(where, v)
        elif kind == "number_table":
            if not isinstance(value, dict):
                raise SceneError(f"{where} = {_fmt(value)}: must be a table of numbers "
                                 "{name = value, ...}")
            value = {k: _number(f"{where}.{k}", v) for k, v in value.items()}
        elif kind == "table":
            value = self.item.check(where, value)
        elif kind == "tables":
            if isinstance(value, dict):
                value = [value]
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise SceneError(f"{where} = {_fmt(value)}: must be a list of tables")
            value = [self.item.check(f"{where}[{i}]", v) for i, v in enumerate(value)]
        else:                                                       # pragma: no cover
            raise AssertionError(kind)
        return value

    def _range(self, where, value):
        lo, hi = self.minimum, self.maximum
        if lo is not None and (value < lo or (self.exclusive and value == lo)):
            raise SceneError(f"{where} = {_fmt(value)}: must be {'>' if self.exclusive else '>='} "
                             f"{lo:g}{(' ' + self.unit) if self.unit else ''}")
        if hi is not None and value > hi:
            raise SceneError(f"{where} = {_fmt(value)}: must be <= {hi:g}")


def _number(where, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"{where} = {_fmt(value)}: must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise SceneError(f"{where} = {_fmt(value)}: must be finite")
    return value


def _time_function(where, value):
    """A number (constant) or {times = [...], values = [...]} (piecewise linear in time)."""
    if not isinstance(value, dict):
        return {"times": [0.0], "values": [_number(where, value)]}
    extra = set(value) - {"times", "values"}
    if extra or "times" not in value or "values" not in value:
        raise SceneError(f"{where} = {_fmt(value)}: must be a number or a table "
                         "{times = [t0, t1, ...], values = [y0, y1, ...]}")
    times = Key("numbers", "").check(f"{where}.times", value["times"])
    values = Key("numbers", "").check(f"{where}.values", value["values"])
    if len(times) != len(values):
        raise SceneError(f"{where}: times and values must have the same length "
                         f"({len(times)} and {len(values)})")
    if any(b <= a for a, b in zip(times, times[1:])):
        raise SceneError(f"{where}.times = {times}: must increase")
    return {"times": times, "values": values}


@dataclass(frozen=True)
class Table:
    """A table of ``keys``; ``variants`` picks extra keys by the value of a ``kind`` key."""

    name: str
    doc: str
    keys: dict = field(default_factory=dict)
    variants: dict = None          # {"kind value": {key: Key}}
    variant_key: str = "kind"

    def allowed(self, data):
        keys = dict(self.keys)
        if self.variants:
            kind = data.get(self.variant_key, self.keys[self.variant_key].default)
            keys.update(self.variants.get(kind, {}))
        return keys

    def check(self, where, data):
        if not isinstance(data, dict):
            raise SceneError(f"[{where}] must be a table, got {_fmt(data)}")
        if self.variants:
            self.keys[self.variant_key].check(f"{where}.{self.variant_key}",
                                              data.get(self.variant_key,
                                                       self.keys[self.variant_key].default))
        keys = self.allowed(data)
        unknown = [k for k in data if k not in keys]
        if unknown:
            raise SceneError(f"{where}.{unknown[0]} = {_fmt(data[unknown[0]])}: unknown key; "
                             f"allowed keys of [{self.name}] are " + ", ".join(keys))
        out = {}
        for name, key in keys.items():
            if name in data:
                out[name] = key.check(f"{where}.{name}", data[name])
            elif key.required:
                raise SceneError(f"{where}.{name} is missing: {key.doc} ({key.describe()})")
            elif key.default is not None:
                out[name] = key.check(f"{where}.{name}", key.default)
        return out

    def help(self, header=None):
        lines = [header or f"[{self.name}]  {self.doc}"]
        for name, key in self.keys.items():
            lines.append(f"  {name:<22} {key.doc} ({key.describe()})")
            if key.kind == "table":                  # its keys, as they are part of the table
                lines += [f"    {name}.{sub:<{18 - len(name)}} {k.doc} ({k.describe()})"
                          for sub, k in key.item.keys.items()]
        for kind, keys in (self.variants or {}).items():
            lines.append(f"  with {self.variant_key} = \"{kind}\":")
            for name, key in keys.items():
                lines.append(f"    {name:<20} {key.doc} ({key.describe()})")
        return "\n".join(lines)
