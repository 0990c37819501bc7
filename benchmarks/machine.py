"""What a benchmark report says about the machine and the code it measured."""
import os
import platform
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            return next(s.split(":", 1)[1].strip() for s in f if s.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or platform.machine()


def commit(paths=("skfem_belt",)):
    """Short HEAD, marked if ``paths`` have uncommitted changes; "unknown" outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                              capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", *paths], cwd=ROOT,
                               text=True, capture_output=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + (f" ({', '.join(paths)} modified)" if dirty else "")


def versions(modules=("numpy", "scipy", "skfem", "matplotlib", "numba", "pyvista")):
    out = {"python": platform.python_version()}
    for name in modules:
        try:
            out[name] = __import__(name).__version__
        except ImportError:
            out[name] = "absent"
    return out


def describe(paths=("skfem_belt",)):
    return dict(cpu=cpu_name(), cores=os.cpu_count(), platform=platform.platform(),
                commit=commit(paths), **versions())
