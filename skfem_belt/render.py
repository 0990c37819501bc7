"""Pictures of the belt and pulleys with pyvista, off screen: stills (PNG) and an animation
(GIF), from the files of a result folder alone (``belt.vtu``, ``pulleys.vtu``, ``belt.pvd``,
``summary.json`` for the pulley names).

Colour bars name the quantity and its SI unit (``columns.label``) with enough digits to tell
their ticks apart; every picture shows the time and the pulleys' names.  The animation keeps
one colour range and one view over all frames, so that colours and positions compare.
"""
import json
import os
from pathlib import Path

import numpy as np

from .columns import label
from .output import RIM_POINTS
from .plots import display_range

SIZE = (1024, 640)                      # pixels, width x height
STILL_FIELDS = ("axial_force", "bending_moment", "curvature", "speed", "contact_pressure",
                "slip_velocity")
ANIMATED_FIELD = "axial_force"
FRAME_DURATION_MS = 100                 # per frame of the animation


def _pyvista():
    # without an X server VTK needs to be told to render through EGL, before it is loaded
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista
    return pyvista


def read_state(out_dir):
    """(belt, pulleys or None, time [s] or None) of a folder's belt.vtu / pulleys.vtu."""
    pv = _pyvista()
    out = Path(out_dir)
    belt = pv.read(out / "belt.vtu")
    pulleys = pv.read(out / "pulleys.vtu") if (out / "pulleys.vtu").exists() else None
    time = float(belt.field_data["TimeValue"][0]) if "TimeValue" in belt.field_data else None
    return belt, pulleys, time


def read_series(out_dir):
    """[(time [s], belt, pulleys or None)] of every frame of a folder's belt.pvd."""
    reader = _pyvista().PVDReader(Path(out_dir) / "belt.pvd")
    frames = []
    for time in reader.time_values:
        reader.set_active_time_value(time)
        frame = reader.read()[0]                # the frame's multiblock, blocks by part
        frames.append((time, frame["belt"],
                       frame["pulleys"] if "pulleys" in frame.keys() else None))
    return frames


def pulley_names(out_dir):
    """Names of the pulleys in scene order, from summary.json (empty if it is missing)."""
    path = Path(out_dir) / "summary.json"
    if not path.exists():
        return []
    return [p["name"] for p in json.loads(path.read_text()).get("scene", {}).get("pulley", [])]


def tick_format(low, high, labels=5):
    """printf format with the significant digits that show ``labels`` ticks from low to high
    to their step's second digit (VTK's default, 3 digits, labels 120.2 to 120.8 as
    "120. 120. 121.")."""
    step = (high - low) / (labels - 1)
    digits = int(np.ceil(np.log10(max(abs(low), abs(high)) / step))) + 2
    return f"%.{min(max(digits, 3), 12)}g"


def _draw(plotter, belt, pulleys, scalars, clim, time, names):
    """Add (or replace) the belt coloured by ``scalars``, the pulleys, their names and the
    time, and render once; the camera is left as it is."""
    plotter.suppress_rendering = True      # else every actor added renders the whole scene
    plotter.add_mesh(belt, scalars=scalars, clim=clim, cmap="viridis", line_width=7,
                     render_lines_as_tubes=True, nan_color="lightgray", name="belt",
                     reset_camera=False,
                     # the title's newline keeps it clear of the top label
                     scalar_bar_args={"title": label(scalars) + "\n", "fmt": tick_format(*clim),
                                      "n_labels": 5, "color": "black", "vertical": True,
                                      "position_x": 0.86, "position_y": 0.12, "height": 0.76,
                                      "width": 0.05, "title_font_size": 18,
                                      "label_font_size": 16})
    if pulleys is not None:
        plotter.add_mesh(pulleys, color="dimgray", line_width=3, name="pulleys",
                         reset_camera=False)
        index = pulleys.point_data["pulley"]
        count = int(index.max()) + 1
        centres = [pulleys.points[index == k][:RIM_POINTS].mean(axis=0) for k in range(count)]
        text = [names[k] if k < len(names) else f"pulley {k}" for k in range(count)]
        plotter.add_point_labels(centres, text, name="names", shape=None, show_points=False,
                                 font_size=18, text_color="black", always_visible=True,
                                 reset_camera=False)
    if time is not None:
        plotter.add_text(f"t = {time:.4g} s", position=(12, plotter.window_size[1] - 36),
                         font_size=14, color="black", name="time")
    plotter.renderer.reset_camera_clipping_range()
    plotter.suppress_rendering = False
    plotter.render()                       # once, for the screenshot (a no-op before the first)


def _plotter(size, datasets):
    """An off-screen plotter looking down on the plane, the datasets filling its left 80 %
    (the colour bar takes the rest)."""
    plotter = _pyvista().Plotter(off_screen=True, window_size=size)
    plotter.set_background("white")
    boxes = np.array([d.bounds for d in datasets if d is not None])
    low, high = boxes[:, [0, 2]].min(axis=0), boxes[:, [1, 3]].max(axis=0)
    centre, extent = (low + high) / 2, high - low
    plotter.enable_parallel_projection()
    plotter.camera.focal_point = (centre[0] + 0.1 * extent[0], centre[1], 0.0)
    plotter.camera.position = (centre[0] + 0.1 * extent[0], centre[1], 1.0)
    plotter.camera.up = (0.0, 1.0, 0.0)
    # parallel scale: half the visible height, with a margin for the names, the time and
    # the length scale
    plotter.camera.parallel_scale = 0.6 * max(extent[1], extent[0] * size[1] / (0.8 * size[0]))
    add_length_scale(plotter, low, high)
    return plotter


def scale_length(width):
    """A round length (1, 2 or 5 times a power of ten) [m] of about a quarter of ``width``."""
    quarter = width / 4.0
    power = 10.0 ** np.floor(np.log10(quarter))
    return power * max(m for m in (1.0, 2.0, 5.0) if m * power <= quarter)


def add_length_scale(plotter, low, high):
    """A ruler of ``scale_length`` below the lower left corner of the box (low, high) [m]:
    the stills' length scale (the view looks straight down, so lengths are true)."""
    length = scale_length(high[0] - low[0])
    y = low[1] - 0.08 * (high[1] - low[1])
    plotter.add_ruler((low[0], y, 0.0), (low[0] + length, y, 0.0), title=f"{length:g} m",
                      number_labels=2, label_format="%g", font_size_factor=0.8,
                      label_color="black", tick_color="black")


def render_still(path, belt, pulleys, scalars, time=None, names=(), size=SIZE):
    """A PNG of one state coloured by ``scalars``; False (nothing written) if the field has
    no finite value."""
    clim = display_range(belt.point_data[scalars])
    if clim is None:
        return False
    plotter = _plotter(size, [belt, pulleys])
    _draw(plotter, belt, pulleys, scalars, clim, time, names)
    plotter.screenshot(str(path))
    plotter.close()
    return True


def render_animation(path, frames, scalars=ANIMATED_FIELD, names=(), size=SIZE):
    """A GIF (Pillow, which matplotlib brings) of the frames [(time, belt, pulleys)], one
    colour range and view throughout."""
    from PIL import Image
    clim = display_range(np.concatenate([belt[scalars] for _, belt, _ in frames]))
    plotter = _plotter(size, [d for _, belt, pulleys in frames for d in (belt, pulleys)])
    images = []
    for time, belt, pulleys in frames:
        _draw(plotter, belt, pulleys, scalars, clim, time, names)
        images.append(Image.fromarray(plotter.screenshot(return_img=True)))
    plotter.close()
    images[0].save(path, save_all=True, append_images=images[1:], duration=FRAME_DURATION_MS,
                   loop=0)


def render_results(out_dir, size=SIZE):
    """Stills of the final state, one per field (``render/<field>.png``), and for a dynamic
    run an animation of its .pvd series (``render/belt.gif``); returns the paths written."""
    out = Path(out_dir)
    target = out / "render"
    target.mkdir(exist_ok=True)
    names = pulley_names(out)
    belt, pulleys, time = read_state(out)
    written = []
    for field in STILL_FIELDS:
        path = target / f"{field}.png"
        if field in belt.point_data and render_still(path, belt, pulleys, field, time, names,
                                                     size):
            written.append(path)
    if (out / "belt.pvd").exists():
        render_animation(target / "belt.gif", read_series(out), ANIMATED_FIELD, names, size)
        written.append(target / "belt.gif")
    return written

