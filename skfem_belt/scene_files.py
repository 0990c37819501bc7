"""Files a scene names (a mesh, a saved state): where they are looked for.

A relative name is looked for relative to the scene file, then the working directory, then
the meshes shipped with skfem-belt (``skfem_belt/meshes``), so that an example scene copied
anywhere still finds ``paper_ale_40.vtu``.  The scene keeps the absolute path found, which
is also what a sweep sends to its workers.
"""
from pathlib import Path

from .schema import SceneError

SHIPPED_MESHES = Path(__file__).resolve().parent / "meshes"
FILE_KEYS = (("mesh", "file"), ("analysis", "initial_state"))


def search_folders(source=None):
    """The folders in order, each once (a scene in the working directory names it once)."""
    folders = [Path(source).resolve().parent] if source is not None else []
    return list(dict.fromkeys(folders + [Path.cwd().resolve(), SHIPPED_MESHES]))


def find_file(name, where, source=None):
    """Absolute path of the file ``name`` (the value of scene key ``where``)."""
    path = Path(name).expanduser()
    candidates = [path] if path.is_absolute() else [f / path for f in search_folders(source)]
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    looked = ", ".join(str(c.parent) for c in candidates)
    raise SceneError(f"{where} = \"{name}\": no such file (looked in {looked})")


def resolve_files(data, source=None):
    """The scene dict with the file keys it has made absolute (in place)."""
    for table, key in FILE_KEYS:
        if key in data.get(table, {}):
            data[table][key] = str(find_file(data[table][key], f"{table}.{key}", source))
    return data
