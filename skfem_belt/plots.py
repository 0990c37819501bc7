"""PNG plots with matplotlib, from results in memory or from the files of a result folder.

Every axis says its quantity and SI unit (``columns.label``).  The figures are drawn on
``matplotlib.figure.Figure`` with the Agg canvas, without pyplot: no screen is needed and the
backend of a session that imports skfem-belt is left alone.
"""
import csv
import json
from pathlib import Path

import numpy as np

from .columns import SWEEP, find, label, unit

# relative size below which a number is the solvers' round-off: a growth rate |Re lambda|
# against |lambda|, the spread of a field against its values
ROUND_OFF = 1e-8


# margins [in] that hold the tick labels and axis labels: ticks print at most 7 characters
# (``ticklabel_format`` below); a layout fitted to the text (``tight_layout``) draws each
# figure once more: a run's two plots took 0.44-0.59 s with it, 0.34-0.44 s without
LEFT, RIGHT, BOTTOM, TOP, GAP = 0.95, 0.2, 0.5, 0.5, 0.12


def _figure(rows, width=7.0, row_height=2.2, titled_rows=False):
    """A figure of ``rows`` axes above each other, sharing x; ``titled_rows``: room for a
    title above every axes."""
    from matplotlib.figure import Figure
    height = row_height * rows + 0.6
    fig = Figure(figsize=(width, height))
    gap = GAP + (0.3 if titled_rows else 0.0)
    axes_height = (height - BOTTOM - TOP - (rows - 1) * gap) / rows
    fig.subplots_adjust(left=LEFT / width, right=1.0 - RIGHT / width, bottom=BOTTOM / height,
                        top=1.0 - TOP / height, hspace=gap / axes_height)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        _style(ax)
    return fig, axes


def _style(ax):
    ax.grid(True, alpha=0.3)
    # a narrow range gets the digits that tell its ticks apart (10.1202, 10.1204), not an
    # offset ("1e-4+1.012e1") to be added in the head
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 5), useOffset=False)


def _save(fig, path):
    fig.savefig(path, dpi=120)


def read_csv(path):
    """{column name: array} of a CSV written by ``output`` (names may hold dots)."""
    with open(path) as file:
        names = file.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(names)}


def significant_growth(omega, growth):
    """Growth rates with those within round-off of zero (|Re lambda| <= ROUND_OFF |lambda|)
    set to zero."""
    omega, growth = np.asarray(omega, dtype=float), np.asarray(growth, dtype=float)
    return np.where(np.abs(growth) > ROUND_OFF * np.hypot(omega, growth), growth, 0.0)


def display_range(values):
    """(low, high) of the finite values to plot or colour; a spread within round-off is
    widened to +-1 % (+-1 about zero), so that a constant shows as one; None if no value is
    finite."""
    values = np.ravel(values)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None
    low, high = float(values.min()), float(values.max())
    if high - low <= ROUND_OFF * max(abs(low), abs(high)):
        middle = 0.5 * (low + high)
        pad = 0.01 * abs(middle) or 1.0
        low, high = middle - pad, middle + pad
    return low, high


def plot_modes(path, rows):
    """Angular frequency and growth rate of each mode against the transport speed."""
    v0, mode = np.asarray(rows["v0"]), np.asarray(rows["mode"])
    omega = np.asarray(rows["omega"])
    growth = significant_growth(omega, rows["growth"])
    fig, (ax1, ax2) = _figure(2, width=6.0, row_height=2.7, titled_rows=True)
    for k in np.unique(mode):
        sel = mode == k
        ax1.plot(v0[sel], omega[sel], "o-", ms=3, label=f"mode {int(k)}")
        ax2.plot(v0[sel], growth[sel], "o-", ms=3)
    ax1.set_ylabel(f"angular frequency Im lambda [{unit('omega')}]")
    ax2.set_ylabel(label("growth"))
    ax2.set_xlabel(label("v0"))
    ax2.set_title(f"growth below {ROUND_OFF:g} |lambda| (round-off) shown as 0",
                  fontsize="small")
    ax1.legend(fontsize="small", ncol=2)
    _save(fig, path)


def plot_pulleys(path, history_csv, names):
    """Angular velocity of every pulley against time (the paper's fig. 7)."""
    history = read_csv(history_csv)
    fig, (ax,) = _figure(1, row_height=3.4)
    for name in names:
        if f"{name}.omega" in history:
            ax.plot(history["t"], history[f"{name}.omega"], label=name)
    ax.set_xlabel(label("t"))
    ax.set_ylabel(f"pulley {label('omega')}")
    ax.legend()
    _save(fig, path)


PROFILE_ROWS = ("axial_force", "bending_moment", "speed", "contact_pressure")


def _wraps(profile, pulleys):
    """(x_start, x_end, pulley name) of every stretch of the belt in contact (pressure > 0),
    named by the nearest pulley centre."""
    if "contact_pressure" not in profile:
        return []
    x, touching = profile["x"], np.asarray(profile["contact_pressure"]) > 0.0
    edges = np.flatnonzero(np.diff(np.concatenate(([0], touching.astype(int), [0]))))
    wraps = []
    for first, end in zip(edges[::2], edges[1::2]):
        middle = (first + end - 1) // 2
        point = np.array([profile["rx"][middle], profile["ry"][middle]])
        name = min(pulleys, key=lambda p: np.hypot(*(point - p[1])))[0] if pulleys else ""
        wraps.append((x[first], x[end - 1], name))
    return wraps


def plot_profile(path, profile, t=None, pulleys=()):
    """Axial force, bending moment, material speed and contact pressure along the belt (the
    paper's figs. 6 and 8), at time t [s]; the wraps (where the belt touches a pulley) are
    shaded and named after their pulley, given ``pulleys`` as (name, centre) pairs."""
    rows = [name for name in PROFILE_ROWS if name in profile]
    fig, axes = _figure(len(rows))
    wraps = _wraps(profile, list(pulleys))
    for ax, name in zip(axes, rows):
        ax.plot(profile["x"], profile[name])
        ax.set_ylabel(label(name))
        low, high = display_range(profile[name])
        ax.set_ylim(low - 0.05 * (high - low), high + 0.05 * (high - low))
        for start, end, _ in wraps:
            ax.axvspan(start, end, color="tab:orange", alpha=0.15, lw=0)
    for start, end, pulley in wraps:
        axes[0].annotate(pulley, ((start + end) / 2, 1.0), xycoords=("data", "axes fraction"),
                         ha="center", va="bottom", fontsize="small", color="tab:orange")
    axes[-1].set_xlabel(label("x"))
    title = "shaded: wrapped on a pulley" if wraps else ""
    if t is not None:
        title = f"t = {t:.4g} s" + (f"; {title}" if title else "")
    fig.suptitle(title, fontsize="medium")
    _save(fig, path)


def plot_belt(path, belt, pulleys=None, t=None, names=(), scalars="axial_force"):
    """The belt's centreline coloured by ``scalars`` and the pulleys (rims, spokes, names)
    in the plane, axes in m at equal scale; ``belt``, ``pulleys``: meshio meshes as written
    (belt.vtu, pulleys.vtu).  False (nothing written) if the field has no finite value."""
    from matplotlib.collections import LineCollection
    values = np.asarray(belt.point_data[scalars], dtype=float)
    limits = display_range(values)
    if limits is None:
        return False
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8.0, 4.8))
    ax = fig.add_axes((0.1, 0.11, 0.7, 0.8))          # the rest: the colour bar and its label
    ax.grid(True, alpha=0.3)
    cells = belt.cells[0].data
    lines = LineCollection(belt.points[cells, :2], cmap="viridis", linewidths=3,
                           capstyle="round")
    lines.set_array(values[cells].mean(axis=1))
    lines.set_clim(*limits)
    ax.add_collection(lines)
    fig.colorbar(lines, cax=fig.add_axes((0.84, 0.11, 0.025, 0.8)), label=label(scalars))
    if pulleys is not None:
        index = np.asarray(pulleys.point_data["pulley"]).astype(int)
        ax.add_collection(LineCollection(pulleys.points[pulleys.cells[0].data, :2],
                                         colors="dimgray", linewidths=1.2))
        for k in np.unique(index):
            centre = pulleys.points[index == k][:-2, :2].mean(axis=0)   # the rim's points
            ax.annotate(names[k] if k < len(names) else f"pulley {k}", centre, ha="center",
                        va="bottom", xytext=(0, 4), textcoords="offset points",
                        fontsize="small")
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if t is not None:
        ax.set_title(f"t = {t:.4g} s", fontsize="medium")
    _save(fig, path)
    return True


def belt_picture(out, names=()):
    """belt.png of a result folder's belt.vtu (and pulleys.vtu), read with meshio."""
    import meshio
    out = Path(out)
    belt = meshio.read(out / "belt.vtu")
    pulleys = meshio.read(out / "pulleys.vtu") if (out / "pulleys.vtu").exists() else None
    time = belt.field_data.get("TimeValue")
    return plot_belt(out / "belt.png", belt, pulleys,
                     None if time is None else float(np.ravel(time)[0]), names)


def scene_pulleys(data):
    """(name, final centre) of the pulleys of scene data (``Scene.data``)."""
    return [(p["name"], np.add(p["center"], p.get("shift", (0.0, 0.0))))
            for p in data.get("pulley", [])]


def plot_results(out_dir):
    """Redo the PNG plots of a result folder from its files (summary.json, profile.csv,
    history.csv, modes.csv), or of a study's folder (sweep.csv: sweep.png, ``plot_study``);
    returns the paths written."""
    out = Path(out_dir)
    if (out / "sweep.csv").exists():
        return [plot_study(out / "sweep.png", out / "sweep.csv")]
    summary = json.loads((out / "summary.json").read_text())
    return plot_files(out, summary.get("t") if summary.get("kind") == "dynamic" else None,
                      scene_pulleys(summary.get("scene", {})))


def plot_files(out, t=None, pulleys=()):
    """The PNG plots of the result files in folder ``out`` (profile.csv at time t, history.csv
    of the ``pulleys``, (name, centre) pairs, modes.csv); returns the paths written."""
    out = Path(out)
    written = []
    if (out / "profile.csv").exists():
        plot_profile(out / "profile.png", read_csv(out / "profile.csv"), t, pulleys)
        written.append(out / "profile.png")
    if pulleys and (out / "history.csv").exists():
        plot_pulleys(out / "omega.png", out / "history.csv", [name for name, _ in pulleys])
        written.append(out / "omega.png")
    if (out / "modes.csv").exists():
        plot_modes(out / "modes.png", read_csv(out / "modes.csv"))
        written.append(out / "modes.png")
    return written


class NothingToPlot(ValueError):
    """A result folder without anything to plot; the message names it."""


def _number(text):
    try:
        return float(text)
    except ValueError:
        return np.nan


def study_table(path):
    """(parameters, {column: values as read}) of a study's sweep.csv: the parameters are the
    columns between ``case`` and ``status``, as the sweep writes them."""
    with open(path, newline="") as file:
        reader = csv.reader(file)
        names = next(reader)
        rows = list(reader)
    table = {name: [row[k] if k < len(row) else "" for row in rows]
             for k, name in enumerate(names)}
    return names[names.index("case") + 1:names.index("status")], table


def _sweep_label(name):
    column = find(name, SWEEP)
    shown = column is not None and column.unit not in ("-", "as the key")
    return f"{name} [{column.unit}]" if shown else name


def plot_study(path, table_csv):
    """Each result column of a study that varies from case to case (a number; failed cases
    left out) against each swept parameter, the cases of equal other parameters joined by a
    line; parameters that are not numbers are spaced evenly, labelled by their values."""
    parameters, table = study_table(table_csv)
    ok = np.array([status == "ok" for status in table["status"]])
    results = []
    for name, values in table.items():
        if name in parameters or name in ("case", "status", "failure"):
            continue
        numbers = np.array([_number(v) for v in values])[ok]
        finite = numbers[np.isfinite(numbers)]
        if finite.size and np.ptp(finite) > 0.0:
            results.append((name, np.array([_number(v) for v in values])))
    if not results or not ok.any():
        raise NothingToPlot(f"{table_csv}: no result that varies between the cases that ran")
    fig = _grid(len(results), len(parameters))
    axes = np.array(fig.axes).reshape(len(results), len(parameters))
    for j, parameter in enumerate(parameters):
        values = table[parameter]
        numeric = np.array([_number(v) for v in values])
        distinct = list(dict.fromkeys(values))
        x = numeric if np.all(np.isfinite(numeric)) else np.array(
            [distinct.index(v) for v in values], dtype=float)
        others = [tuple(table[p][k] for p in parameters if p != parameter)
                  for k in range(len(values))]
        for i, (name, y) in enumerate(results):
            ax = axes[i, j]
            for group in dict.fromkeys(others):
                members = [k for k in range(len(values)) if others[k] == group and ok[k]]
                members.sort(key=lambda k: x[k])
                ax.plot(x[members], y[members], "o-", ms=4,
                        label=", ".join(group) if group else None)
            if j == 0:
                ax.set_ylabel(_sweep_label(name), fontsize="small")
            if not np.all(np.isfinite(numeric)):
                ax.set_xticks(range(len(distinct)), distinct, fontsize="small")
        axes[-1, j].set_xlabel(_sweep_label(parameter))
        if len(parameters) > 1:
            axes[0, j].legend(fontsize="x-small",
                              title=", ".join(p for p in parameters if p != parameter),
                              title_fontsize="x-small")
    _save(fig, path)
    return path


def _grid(rows, columns, width=3.6, row_height=1.9):
    """A figure of rows x columns axes, each column sharing its x axis."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width * columns + 0.6, row_height * rows + 0.8))
    axes = fig.subplots(rows, columns, sharex="col", squeeze=False)
    for ax in axes.ravel():
        _style(ax)
        ax.tick_params(labelsize="small")
    fig.subplots_adjust(left=0.9 / (width * columns + 0.6), right=0.98, wspace=0.35,
                        top=1.0 - 0.2 / (row_height * rows + 0.8),
                        bottom=0.6 / (row_height * rows + 0.8))
    return fig
