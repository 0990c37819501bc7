"""Scene values set from outside the file: ``--set key.sub=value`` and the parameters of sweeps.

A key is a dotted path into the scene as written: ``contact.mu``, ``analysis.t_end``.  Arrays
of tables (``[[pulley]]``, ``[[probe]]``, ...) are picked by name, ``pulley.driven.radius``,
or by position, ``pulley[1].radius``.  A value is read as a TOML value (``0.5``, ``[0, 1]``,
``{times = [0, 1], values = [0, 12]}``, ``true``, ``"hht"``); a bare word that is not TOML is
taken as a string, so ``analysis.scheme=hht`` works.  The scene with its overrides is checked
by the schema as if the values had been written in the file.
"""
import re

from .schema import SceneError

try:
    import tomllib
except ModuleNotFoundError:                                     # Python 3.10
    import tomli as tomllib

_INDEXED = re.compile(r"^([A-Za-z_][\w-]*)\[(\d+)\]$")


def parse_value(text):
    """A TOML value, or the text itself if it is not one."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text):
    """``"key.sub=value"`` -> ``("key.sub", value)``."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise SceneError(f"--set {text}: must be key.sub=value, e.g. contact.mu=0.5")
    return key.strip(), parse_value(value.strip())


def as_pairs(overrides):
    """(key, value) pairs of ``"key=value"`` strings or pairs."""
    return [parse_assignment(o) if isinstance(o, str) else tuple(o) for o in overrides]


def apply_overrides(data, overrides):
    """Set each ``(key, value)`` of ``overrides`` in the raw scene dict ``data`` (in place)."""
    for key, value in overrides:
        _set(data, key, value)
    return data


def _set(data, key, value):
    parts = _split(key)
    node = data
    for part in parts[:-1]:
        node = _child(node, part, key)
    last = parts[-1]
    if isinstance(last, int) or isinstance(node, list):
        raise SceneError(f"{key}: names a table of the array, not a value (add .key)")
    node[last] = value


def _split(key):
    """``"pulley[1].radius"`` -> ``["pulley", 1, "radius"]``."""
    parts = []
    for part in key.split("."):
        match = _INDEXED.match(part)
        if match:
            parts += [match.group(1), int(match.group(2))]
        elif part:
            parts.append(part)
        else:
            raise SceneError(f"{key}: empty part in the key")
    return parts


def _child(node, part, key):
    if isinstance(node, list):
        if isinstance(part, int):
            if part >= len(node):
                raise SceneError(f"{key}: there are {len(node)} tables, no index {part}")
            return node[part]
        named = [item for item in node if isinstance(item, dict) and item.get("name") == part]
        if not named:
            names = [item.get("name") for item in node if isinstance(item, dict)]
            raise SceneError(f"{key}: no table named \"{part}\" (names: "
                             f"{', '.join(map(str, names)) or 'none'})")
        return named[0]
    if not isinstance(node, dict):
        raise SceneError(f"{key}: \"{part}\" is inside a value, not a table")
    if isinstance(part, int):
        raise SceneError(f"{key}: [{part}] indexes a table that is not an array of tables")
    return node.setdefault(part, {})     # a table the file leaves out, e.g. [gravity]
