"""Studies: a scene run for every combination of parameter values (or for a list of
variants), each case in its own folder and one row per case in ``sweep.csv``.

The cases run in local processes (``concurrent.futures``), one after another in the calling
process (``workers=0``: for timed studies, where no other case competes for the cores and
every case sees the kernels the process has compiled already) or, given a scheduler address,
on a Dask distributed cluster; all are used through the same ``submit`` / ``as_completed``
interface, so a study moves from a laptop to a cluster by adding ``--scheduler``.  Workers
need skfem-belt installed and must see the output folder and the scene's mesh files at the
same paths (a shared file system; a local cluster always does).

A case that fails (a value the schema refuses, a solver that stops, a bug) has its one-line
reason in the ``status`` column and what kind of failure it was in ``failure``; the other
cases go on.
"""
import csv
import io
import itertools
import re
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import as_completed as local_as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from .analyses import AnalysisFailed, OutputFolderError, run
from .analyses.common import prepare_output
from .output import atomic
from .overrides import as_pairs, parse_value
from .scene import Scene, read_toml
from .schema import SceneError
from .solvers.newton import SolverError

TABLE = "sweep.csv"


class StudyError(ValueError):
    """A study that cannot start (bad --param, no Dask, no scheduler); names what is wrong."""


@dataclass(frozen=True)
class Case:
    """One combination of parameter values: ``values`` {key: value}, run in ``out/name``."""

    name: str
    values: dict


def parse_param(text):
    """``"key=v1,v2,..."`` -> ``(key, [v1, v2, ...])``; the values are TOML values, split at
    the commas outside brackets and braces (``pulley.driver.shift=[0, 0],[-0.001, 0]``)."""
    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise StudyError(f"--param {text}: must be key=v1,v2,..., e.g. contact.mu=0.3,0.6")
    parts, depth, start = [], 0, 0
    for i, char in enumerate(values):
        depth += {"[": 1, "{": 1, "]": -1, "}": -1}.get(char, 0)
        if char == "," and depth == 0:
            parts.append(values[start:i])
            start = i + 1
    parts.append(values[start:])
    return key.strip(), [parse_value(p.strip()) for p in parts]


def cases(params):
    """The product of ``params`` {key: [values]}, in order (the last key varies fastest); or,
    for a list of {key: value} dicts, one case for each (variants that are no product)."""
    if isinstance(params, dict):
        keys = list(params)
        combos = [dict(zip(keys, combo))
                  for combo in itertools.product(*(params[k] for k in keys))]
    else:
        combos = [dict(variant) for variant in params]
    width = len(str(max(len(combos) - 1, 0)))
    out = []
    for i, values in enumerate(combos):
        label = "_".join(f"{key}={_label(value)}" for key, value in values.items())
        out.append(Case(f"{i:0{width}d}_{label}" if label else f"{i:0{width}d}", values))
    return out


def _label(value):
    # a folder name: no separators or spaces, whatever the TOML value was
    return re.sub(r"[^\w.+-]+", "", str(value))[:40]


def sweep(scene, params, out, scheduler=None, workers=None, overrides=(), force=False,
          progress=None):
    """Run ``scene`` (a TOML path, a ``Scene``, or a dict of tables as read from a TOML file,
    its file names found from the working directory) for every combination of ``params``
    {key: [values]} (keys as for ``--set``: ``contact.mu``, ``pulley.driven.inertia``; a key
    naming a whole table, ``mesh``, replaces it), or for each {key: value} of a list
    ``params``, with ``overrides`` ((key, value) pairs or "key=value" strings) underneath,
    each case in ``out/<case>/``; writes ``out/sweep.csv`` as the cases finish.

    ``scheduler``: address of a Dask distributed scheduler (``tcp://host:8786``) to run the
    cases on; else ``workers`` local processes (default: one per core; 0: one case after
    another in this process).  ``progress(done, total, row)`` is called as each case
    finishes.  Returns the table, one row per case: ``case``, the parameters, ``status``
    ("ok" or why it failed), ``failure`` ("" if ok, else "stopped" by the solver, "refused"
    (the scene, or its output folder) or "crashed"), ``wall_time_s``, ``cpu_time_s`` (of the
    process that ran it) and the headline results (see ``headline``): a pandas DataFrame if
    pandas is installed, else a list of dicts.
    """
    data, source = _scene_data(scene)
    base = as_pairs(overrides)
    if isinstance(params, dict):
        params = {key: list(values) for key, values in params.items()}
        empty = [key for key, values in params.items() if not values]
        if empty:
            raise StudyError(f"--param {empty[0]}: no values")
    todo = cases(params)
    keys = list(dict.fromkeys(key for case in todo for key in case.values))
    rows = {}
    with executor(scheduler, workers) as (submit, as_completed):
        # once the cluster answers; absolute, as the workers may run elsewhere
        out = prepare_output(out, force).resolve()
        futures = {submit(run_case, data, source, base + list(case.values.items()),
                          str(out / case.name)): case for case in todo}
        try:
            for future in as_completed(futures):
                case = futures[future]
                try:
                    result = future.result()
                except Exception as err:            # the worker died; the others go on
                    result = {"status": _one_line(err), "failure": "crashed"}
                first = {key: result.pop(key, float("nan"))
                         for key in ("status", "failure", "wall_time_s", "cpu_time_s")}
                rows[case.name] = {"case": case.name,        # None: the scene's own value
                                   **{key: case.values.get(key) for key in keys},
                                   **first, **result}
                _write_table(out / TABLE, [rows[c.name] for c in todo if c.name in rows])
                if progress is not None:
                    progress(len(rows), len(todo), rows[case.name])
                if workers == 0 and scheduler is None and result.get("interrupted"):
                    # in this process the run took the Ctrl-C and stopped cleanly: so does
                    # the study (local workers and the caller get the signal alike)
                    raise KeyboardInterrupt
        except KeyboardInterrupt:
            # Ctrl-C: the cases not started are dropped (the running ones stop on the signal)
            for future in futures:
                future.cancel()
            raise
    return _table([rows[c.name] for c in todo])


def _scene_data(scene):
    """(raw scene dict, source path) to send to the workers."""
    if isinstance(scene, Scene):
        return scene.data, scene.source
    if isinstance(scene, dict):
        return scene, None
    return read_toml(scene), Path(scene).resolve()


@contextmanager
def executor(scheduler=None, workers=None):
    """``(submit, as_completed)`` of local processes (of this process for ``workers=0``), or
    of the Dask cluster at ``scheduler``: the same interface, so that a study runs on any of
    them unchanged."""
    if scheduler is None and workers == 0:
        yield _in_process()
        return
    if scheduler is None:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            yield pool.submit, local_as_completed
        return
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise StudyError("--scheduler needs Dask: pip install 'skfem-belt[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as err:
        raise StudyError(f"--scheduler {scheduler}: cannot connect ({_one_line(err)})") from None
    with client:
        # pure=False: two cases are never the same task, even with equal arguments
        yield partial(client.submit, pure=False), as_completed


def _in_process():
    """``(submit, as_completed)`` running each case, in the order submitted, when
    ``as_completed`` reaches it (so that the table and ``progress`` follow every case)."""
    calls = {}

    def submit(fn, *args):
        future = Future()
        calls[future] = (fn, args)
        return future

    def as_completed(futures):
        for future in futures:
            fn, args = calls.pop(future)
            if future.set_running_or_notify_cancel():
                future.set_result(fn(*args))
                yield future

    return submit, as_completed


def run_case(data, source, overrides, out):
    """Run one case into ``out``; returns its row without the parameters.  Never raises: a
    failure is the row's ``status`` and ``failure``."""
    start, cpu = time.perf_counter(), time.process_time()
    try:
        scene = Scene.from_dict(data, source, overrides)
        result = run(scene, out=out)
        row = {"status": "ok", "failure": "", **headline(result.summary, result.out)}
    except AnalysisFailed as err:
        row = {"status": _one_line(err), "failure": "stopped",
               **headline(err.result.summary, err.result.out)}
    except SolverError as err:                  # the solver stopped before there was a result
        row = {"status": _one_line(err), "failure": "stopped"}
    except (SceneError, OutputFolderError) as err:
        row = {"status": _one_line(err), "failure": "refused"}
    except Exception as err:                    # a bug in one case must not stop the study
        row = {"status": f"{type(err).__name__}: {_one_line(err)}", "failure": "crashed"}
    row["wall_time_s"] = time.perf_counter() - start
    row["cpu_time_s"] = time.process_time() - cpu
    return row


def headline(summary, out):
    """The headline results of a run: the scalar values of summary.json, how many warnings
    it has and the first, a stationary run's ``<pulley>.omega`` / ``.torque``, and a dynamic
    run's pulley columns at its last step."""
    row = {k: v for k, v in summary.items()
           if isinstance(v, (bool, int, float, str)) and k not in ("error", "wall_time_s")}
    warnings = summary.get("warnings", [])
    row.update(warnings=len(warnings), first_warning=warnings[0] if warnings else "")
    for name, values in summary.get("pulleys", {}).items():
        row.update({f"{name}.{k}": v for k, v in values.items() if k in ("omega", "torque")})
    history = Path(out) / "history.csv"
    names = [p["name"] for p in summary.get("scene", {}).get("pulley", [])]
    if names and history.is_file():
        with open(history) as file:
            rows = list(csv.DictReader(file))
        if rows:
            row.update({k: float(v) for k, v in rows[-1].items()
                        if k.rsplit(".", 1)[0] in names and k.endswith((".omega", ".torque"))})
    return row


def _one_line(err):
    text = " ".join(str(err).split())
    return text or type(err).__name__


def _write_table(path, rows):
    columns = list(dict.fromkeys(k for row in rows for k in row))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    with atomic(path) as temporary:
        temporary.write_text(buffer.getvalue())


def _table(rows):
    try:
        import pandas
    except ImportError:                          # pandas is optional: plain rows then
        return rows
    return pandas.DataFrame(rows)
