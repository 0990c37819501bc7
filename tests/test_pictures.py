"""Pictures from the files of a result folder: matplotlib plots (``plot_results``) and pyvista
stills and an animation rendered off screen (``render_results``): not blank, of the expected
size and frame count; labels with units, readable ticks, growth only above round-off; a run's
pictures drawn by the ``pictures.Painter``'s helper process, or by the run where that fails;
and ``import skfem_belt`` loads none of the plotting and mesh-I/O libraries."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt import pictures
from skfem_belt.columns import label
from skfem_belt.plots import (_wraps, display_range, plot_results, read_csv, scene_pulleys,
                              significant_growth)

PIL = pytest.importorskip("PIL.Image")
pytest.importorskip("pyvista")
from skfem_belt.render import render_results, tick_format  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SMALL = (480, 300)


def not_blank(path):
    """An image whose pixels vary (a blank or one-colour picture has variance 0)."""
    image = np.asarray(PIL.open(path).convert("L"), dtype=float)
    return image.std() > 5.0


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """The paper's drive for 0.1 s, a frame every 8 steps."""
    scene = sb.Scene.from_file(ROOT / "examples" / "paper_belt_drive_ale.toml",
                               overrides=[("analysis.t_end", 0.1),
                                          ("analysis.output_every", 8)])
    return sb.run(scene, out=tmp_path_factory.mktemp("drive")).out


def test_a_run_writes_its_pictures(drive):
    for name in ("profile.png", "omega.png", "belt.png"):
        assert not_blank(drive / name), name


def test_the_run_draws_belt_png_in_metres_without_pyvista(drive, tmp_path):
    """belt.png is a matplotlib figure (axes x, y in m at equal scale, the colour bar's
    quantity and unit): drawing a run's pictures loads no VTK."""
    folder = tmp_path / "run"
    shutil.copytree(drive, folder, ignore=shutil.ignore_patterns("*.png"))
    code = ("import sys; from skfem_belt.pictures import draw; "
            f"draw({str(folder)!r}, 0.1, [('driver', (0.0, 0.0))]); "
            "print('pyvista' in sys.modules, 'vtkmodules' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "False"]
    assert not_blank(folder / "belt.png")


PICTURES = ("profile.png", "omega.png", "belt.png")
HELPER = [sys.executable, "-m", "skfem_belt.pictures"]


def repaint(drive, tmp_path, painter):
    """The drive's result files in a new folder, drawn there by ``painter``."""
    folder = tmp_path / "run"
    shutil.copytree(drive, folder, ignore=shutil.ignore_patterns("*.png"))
    summary = json.loads((folder / "summary.json").read_text())
    painter.draw(folder, summary["t"], scene_pulleys(summary["scene"]))
    return folder


def test_the_painters_helper_draws_the_pictures(drive, tmp_path, monkeypatch):
    """The helper process (``skfem-belt run`` starts it before the run: it imports the
    plotting libraries meanwhile) draws all three pictures; the run itself draws none."""
    def in_process(*args):
        raise AssertionError("drawn in the run's process")

    painter = pictures.Painter.with_helper(command=HELPER)
    monkeypatch.setattr(pictures, "draw", in_process)
    folder = repaint(drive, tmp_path, painter)
    for name in PICTURES:
        assert not_blank(folder / name), name
        assert PIL.open(folder / name).size == PIL.open(drive / name).size, name


def test_the_painter_draws_itself_when_its_helper_fails(drive, tmp_path):
    painter = pictures.Painter.with_helper(command=[sys.executable, "-c", "raise SystemExit(3)"])
    folder = repaint(drive, tmp_path, painter)
    for name in PICTURES:
        assert not_blank(folder / name), name


def test_an_unused_helper_is_ended(tmp_path):
    """A run that stops before its pictures (``close``) leaves no helper; one whose input
    closes without a job ends by itself."""
    painter = pictures.Painter.with_helper(command=HELPER)
    helper = painter.helper
    painter.close()
    assert helper.poll() is not None
    alone = subprocess.run([sys.executable, "-m", "skfem_belt.pictures"], input="",
                           capture_output=True, text=True, timeout=60)
    assert alone.returncode == 0 and not list(tmp_path.iterdir())


def test_render_writes_stills_and_an_animation_from_the_files(drive):
    for stale in (drive / "render").glob("*"):
        stale.unlink()
    written = render_results(drive, size=SMALL)
    names = {path.name for path in written}
    assert {"axial_force.png", "bending_moment.png", "speed.png", "contact_pressure.png",
            "slip_velocity.png", "belt.gif"} <= names
    for path in written:
        assert path.is_file() and path.parent == drive / "render"
        image = PIL.open(path)
        assert image.size == SMALL
        assert not_blank(path), path.name
    gif = PIL.open(drive / "render" / "belt.gif")
    frames = sum(1 for line in (drive / "belt.pvd").read_text().splitlines()
                 if "<DataSet " in line)
    assert gif.n_frames == frames >= 3


def test_plot_redoes_the_plots_from_the_files(drive, tmp_path):
    for name in ("profile.png", "omega.png"):
        (drive / name).unlink()
    written = plot_results(drive)
    assert {p.name for p in written} == {"profile.png", "omega.png"}
    assert all(not_blank(p) for p in written)


def test_wraps_are_found_and_named_by_their_pulley(drive):
    import json
    summary = json.loads((drive / "summary.json").read_text())
    wraps = _wraps(read_csv(drive / "profile.csv"), scene_pulleys(summary["scene"]))
    assert sorted(name for _, _, name in wraps) == ["driven", "driver"]
    for start, end, _ in wraps:              # each wrap about half the pulley's circumference
        assert 0.2 < end - start < 0.4


def test_modes_plot_shows_growth_only_above_round_off(tmp_path):
    out = tmp_path / "modes"
    sb.run(sb.load_scene(str(ROOT / "examples" / "moving_string_modes.toml")), out=out)
    rows = read_csv(out / "modes.csv")
    assert np.all(significant_growth(rows["omega"], rows["growth"]) == 0.0)  # all round-off
    assert significant_growth([10.0], [1e-3])[0] == 1e-3
    (out / "modes.png").unlink()
    assert {p.name for p in plot_results(out)} == {"profile.png", "modes.png"}
    assert not_blank(out / "modes.png")


def test_labels_carry_units_and_ticks_stay_apart():
    assert label("axial_force") == "axial force [N]"
    assert label("contact_pressure") == "contact pressure [Pa]"
    low, high = 120.2, 120.8
    ticks = [tick_format(low, high) % v for v in np.linspace(low, high, 5)]
    assert len(set(ticks)) == 5, ticks
    # a spread of round-off shows as a constant, not as noise
    low, high = display_range(10.0 + 1e-11 * np.sin(np.arange(50)))
    assert low == pytest.approx(9.9) and high == pytest.approx(10.1)
    assert display_range(np.full(3, np.nan)) is None


def test_import_loads_no_plotting_or_mesh_io():
    code = ("import sys, skfem_belt; print(' '.join(m for m in ('matplotlib', 'pyvista', "
            "'vtkmodules', 'meshio', 'PIL', 'scipy.spatial') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.split()
    assert loaded == []


def test_the_stills_length_scale_is_a_round_quarter_of_the_width():
    from skfem_belt.render import scale_length
    for width, length in ((0.53, 0.1), (1.0, 0.2), (3.0, 0.5), (0.04, 0.01), (400.0, 100.0)):
        assert scale_length(width) == pytest.approx(length, rel=1e-12)
        assert width / 10 < scale_length(width) <= width / 4
