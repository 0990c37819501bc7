"""What the benchmarks share: their scene runs, the timing of library calls, the tables and the
machine line of their reports, and the cache of expensive reference runs.

Every scene run of a benchmark is a case of ``skfem_belt.study`` (``sb.sweep``), as a user's
study is: a variant is a dict of ``--set``-style overrides (a key naming a whole table,
``"mesh"`` or ``"analysis"``, replaces it).  The cases run one after another in this process
(``workers=0``), so that a timed case has the cores to itself and sees the kernels a warm-up
run compiled.  Each case's folder is read as soon as the case finishes (its summary.json and
the csv tables asked for) and deleted: frames of long runs would fill the disk.
"""
import csv
import gc
import hashlib
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import skfem_belt as sb
from machine import describe

ROOT = Path(__file__).resolve().parent.parent
_T0 = time.perf_counter()


def log(message):
    """A progress line on stderr, stamped with the seconds since the benchmark started."""
    print(f"[{elapsed():7.1f} s] {message}", file=sys.stderr, flush=True)


def elapsed():
    return time.perf_counter() - _T0


# ---- scene runs ----------------------------------------------------------------------------

@dataclass
class Run:
    """One finished case: its row of the study's table (``status``, ``failure``,
    ``wall_time_s``, ``cpu_time_s``, headline results), the 1-min load average when it started,
    its summary.json (None if it stopped before writing one) and the csv tables read from its
    folder ({table: {column: array}})."""
    row: dict
    load: float
    summary: dict = None
    tables: dict = field(default_factory=dict)

    @property
    def finished(self):
        return self.row["status"] == "ok"

    @property
    def message(self):
        """Why the case failed (one line), None if it finished."""
        return None if self.finished else self.row["status"]

    @property
    def wall(self):
        """Wall time of the case [s]: the scene's check and ``sb.run`` (model, time loop,
        output files and pictures)."""
        return self.row["wall_time_s"]

    @property
    def cpu(self):
        return self.row["cpu_time_s"]

    @property
    def warnings(self):
        return (self.summary or {}).get("warnings", [])

    def column(self, table, name):
        return self.tables[table][name]

    def pulley(self, name, what):
        return self.summary["pulleys"][name][what]


def run_variants(scene, variants, workdir, repeats=1, repeat_below=np.inf,
                 tables=("history", "profile")):
    """Each of ``variants`` (override dicts of ``scene``, a TOML path or an ``sb.Scene``) as
    a case of ``sb.sweep`` in this process; returns, per variant, the list of its ``Run``s.

    ``repeats`` (a number, or one per variant) times each: in rounds, every variant once per
    round, so that load from elsewhere on the machine hits all of them alike; a variant is
    not repeated once it failed or took longer than ``repeat_below`` seconds.
    """
    wanted = repeats if np.iterable(repeats) else [repeats] * len(variants)
    runs = [[] for _ in variants]
    while True:
        todo = [i for i, done in enumerate(runs) if len(done) < wanted[i]
                and (not done or (done[-1].finished and done[0].wall <= repeat_below))]
        if not todo:
            return runs
        out = Path(tempfile.mkdtemp(prefix="study_", dir=workdir))
        loads = [os.getloadavg()[0]]

        def collect(done, total, row, todo=todo, out=out, loads=loads):
            # the next case starts now: the load it sees, and this case's folder read
            folder = out / row["case"]
            summary = folder / "summary.json"
            runs[todo[done - 1]].append(Run(
                row, loads[done - 1],
                json.loads(summary.read_text()) if summary.exists() else None,
                {name: read_columns(folder / f"{name}.csv") for name in tables
                 if (folder / f"{name}.csv").exists()}))
            loads.append(os.getloadavg()[0])
            shutil.rmtree(folder, ignore_errors=True)

        sb.sweep(scene, [variants[i] for i in todo], out, workers=0, progress=collect)
        shutil.rmtree(out, ignore_errors=True)


def run_variant(scene, variant, workdir, **options):
    """The ``Run``s of one variant (see ``run_variants``)."""
    return run_variants(scene, [variant], workdir, **options)[0]


# ---- csv tables and the reference cache -------------------------------------------------------

def read_columns(path, columns=None):
    """{column: float array} of a csv file written by a run or by ``write_columns`` (lines
    starting with ``#`` are comments); ``columns``: only these (those present)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows:
        return {}
    names = [c for c in (columns or rows[0]) if c in rows[0]]
    return {name: np.array([_number(row[name]) for row in rows]) for name in names}


def _number(text):
    try:
        return float(text)
    except ValueError:                          # a text column (a mode's kind, a name)
        return np.nan


def write_columns(path, meta, columns, names):
    """A csv of ``columns[name]`` for ``names`` under a first line ``# <meta as JSON>``."""
    data = np.column_stack([columns[n] for n in names])
    with open(path, "w") as f:
        f.write("# " + json.dumps(meta, default=plain) + "\n")
        f.write(",".join(names) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.12g")


def read_meta(path):
    """The JSON first line of a file written by ``write_columns``."""
    with open(path) as f:
        return json.loads(f.readline()[2:])


def package_files():
    """{path: sha1} of the package's Python sources (the code a cached run was made with)."""
    return {path.relative_to(ROOT).as_posix(): hashlib.sha1(path.read_bytes()).hexdigest()[:12]
            for path in sorted((ROOT / "skfem_belt").rglob("*.py"))}


def package_hash(files=None):
    files = package_files() if files is None else files
    return hashlib.sha1(json.dumps(files, sort_keys=True).encode()).hexdigest()[:12]


def changed_files(theirs, ours):
    """The package files whose hashes differ between two ``package_files`` maps."""
    theirs = theirs or {}
    return sorted(f for f in set(theirs) | set(ours) if theirs.get(f) != ours.get(f))


def plain(x):
    """``json.dumps`` default for numpy values."""
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x))


# ---- timing of library calls --------------------------------------------------------------------

class _GcOff:
    """Python's garbage collector off while timing (as ``timeit`` does)."""

    def __enter__(self):
        self.enabled = gc.isenabled()
        gc.disable()

    def __exit__(self, *exc):
        if self.enabled:
            gc.enable()


def timed(fn, repeats):
    """(median wall time [s] of ``repeats`` calls, result of the last call), gc off: for calls
    too slow to batch (whole solves)."""
    times, result = [], None
    with _GcOff():
        for _ in range(repeats):
            t = time.perf_counter()
            result = fn()
            times.append(time.perf_counter() - t)
    return statistics.median(times), result


def measure_group(fns, repeats, min_batch=0.02, max_number=10000):
    """Time of one call [s] of each function in ``fns`` (a dict), gc off.

    Each function runs in batches of calls long enough to last ``min_batch`` seconds (one call
    per batch for slow functions), after a warm-up call; the functions take turns, one batch
    each per round, for ``repeats`` rounds, so that a burst of load from elsewhere on the
    machine hits all of them alike.  Returns {name: dict(median, min, max, number, repeats)}:
    the median for what a call costs typically, the minimum for the cost of the code itself
    (load from elsewhere only ever adds to it).
    """
    numbers = {}
    for name, fn in fns.items():
        fn()                                                  # warm-up (caches, allocations)
        t = time.perf_counter()
        fn()
        once = time.perf_counter() - t
        numbers[name] = int(min(max_number, max(1, np.ceil(min_batch / max(once, 1e-9)))))
    times = {name: [] for name in fns}
    with _GcOff():
        for _ in range(repeats):
            for name, fn in fns.items():
                number = numbers[name]
                t = time.perf_counter()
                for _ in range(number):
                    fn()
                times[name].append((time.perf_counter() - t) / number)
    return {name: dict(median=statistics.median(v), min=min(v), max=max(v),
                       number=numbers[name], repeats=repeats) for name, v in times.items()}


def measure(fn, repeats, **options):
    """``measure_group`` for one function."""
    return measure_group({"f": fn}, repeats, **options)["f"]


def observed_orders(sizes, errors):
    """log(e_{i-1} / e_i) / log(s_i / s_{i-1}) of successive errors; None for the first and
    where an error is not positive."""
    out = [None]
    for i in range(1, len(errors)):
        ok = errors[i] > 0 and errors[i - 1] > 0
        out.append(float(np.log(errors[i - 1] / errors[i]) / np.log(sizes[i] / sizes[i - 1]))
                   if ok else None)
    return out


# ---- reports ---------------------------------------------------------------------------------

def table(headers, rows, align="---:"):
    """A markdown table; ``align``: the separator cell of every column, or one per column."""
    cells = [align] * len(headers) if isinstance(align, str) else list(align)
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join(cells) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def machine(paths=("skfem_belt",)):
    """The machine and code a report measured (``machine.describe``), with the cores this
    process may use, the BLAS thread settings, the date and the load average at the start."""
    threads = {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                          "MKL_NUM_THREADS") if k in os.environ}
    try:
        usable = len(os.sched_getaffinity(0))                   # what nproc prints
    except AttributeError:
        usable = os.cpu_count()
    return dict(describe(paths), date=time.strftime("%Y-%m-%d %H:%M %Z"), usable_cpus=usable,
                threads=", ".join(f"{k}={v}" for k, v in threads.items()) or "unset",
                load_start=os.getloadavg())
