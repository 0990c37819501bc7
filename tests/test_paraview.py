"""ParaView output: the .pvd series of a dynamic run opens as ParaView opens it (pyvista's PVD
reader, every frame) and every .vtu reads with meshio; frames carry the belt's fields with
their units, the pulleys as a block of their own that turns; the series' times increase."""
from pathlib import Path
from types import SimpleNamespace
from xml.etree import ElementTree

import meshio
import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.analyses.dynamic import Recorder
from skfem_belt.balance import EnergyBalance
from skfem_belt.columns import BELT_VTU, PULLEYS_VTU, find
from skfem_belt.output import RIM_POINTS, PvdSeries

pv = pytest.importorskip("pyvista")
from vtkmodules.vtkCommonCore import vtkDataArray  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DRIVE = ROOT / "examples" / "paper_belt_drive_ale.toml"
BELT_FIELDS = ("x", "displacement", "velocity", "speed", "axial_force", "bending_moment",
               "axial_force_strain", "bending_moment_strain", "curvature", "contact_pressure",
               "slip_velocity")
PULLEY_FIELDS = ("pulley", "angle", "omega", "velocity")


def short_drive(out, t_end=0.1):
    """The paper's drive, the first t_end seconds (the shift and the start of the spin-up),
    a frame every 8 steps."""
    scene = sb.Scene.from_file(DRIVE, overrides=[("analysis.t_end", t_end),
                                                 ("analysis.output_every", 8)])
    return sb.run(scene, out=out)


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    out = tmp_path_factory.mktemp("drive")
    return short_drive(out)


def datasets(pvd):
    return ElementTree.parse(pvd).getroot().findall("./Collection/DataSet")


def units(dataset):
    """{array name: UNITS_LABEL} of a VTK dataset's point data, as VTK read it."""
    data = dataset.GetPointData()
    return {data.GetArrayName(k): data.GetAbstractArray(k).GetInformation().Get(
        vtkDataArray.UNITS_LABEL()) for k in range(data.GetNumberOfArrays())}


def test_every_frame_opens_in_the_pvd_reader_and_in_meshio(drive):
    out = drive.out
    elements = datasets(out / "belt.pvd")
    # every file named by the .pvd, relative to it, exists: a multiblock each time
    for e in elements:
        assert (out / e.get("file")).is_file(), e.get("file")
    times_in_order = [float(e.get("timestep")) for e in elements]
    assert times_in_order[0] == 0.0 and times_in_order[-1] == pytest.approx(0.1)
    assert np.all(np.diff(times_in_order) > 0.0)               # strictly, in file order
    reader = pv.PVDReader(out / "belt.pvd")
    assert reader.time_values == times_in_order
    angles = []
    for time in reader.time_values:
        reader.set_active_time_value(time)
        (frame,) = reader.read()
        assert frame.keys() == ["belt", "pulleys"]             # the blocks by name
        belt, pulleys = frame["belt"], frame["pulleys"]
        assert set(BELT_FIELDS) <= set(belt.point_data.keys())
        assert set(pulleys.point_data.keys()) == set(PULLEY_FIELDS)
        assert belt.field_data["TimeValue"][0] == time
        assert belt.n_points > 40 * 8 and belt.n_cells == belt.n_points   # a closed loop
        angles.append(pulleys.point_data["angle"][pulleys.point_data["pulley"] == 0][0])
    for path in sorted((out / "frames").glob("*.vtu")):
        mesh = meshio.read(path)
        assert mesh.points.shape[1] == 3 and len(mesh.cells[0].data) > 0
        assert "TimeValue" in mesh.field_data
    assert len(list((out / "frames").glob("*.vtu"))) == 2 * len(elements)      # belt, pulleys
    # the driver turns once the spin-up has started at 0.05 s
    assert angles[0] == 0.0 and angles[-1] > 0.0


def test_fields_carry_their_units_and_are_documented(drive):
    belt, pulleys = pv.read(drive.out / "belt.vtu"), pv.read(drive.out / "pulleys.vtu")
    for dataset, file in ((belt, BELT_VTU), (pulleys, PULLEYS_VTU)):
        for name, unit in units(dataset).items():
            expected = find(name, file).unit
            assert unit == (expected if expected != "-" else None), name
    readme = (ROOT / "README.md").read_text()
    for name, file in [(n, BELT_VTU) for n in BELT_FIELDS] + [(n, PULLEYS_VTU)
                                                              for n in PULLEY_FIELDS]:
        assert find(name, file) is not None, f"{name} not in the table"
        assert f"`{name}`" in readme, f"{name} not in the README"


def test_pulleys_are_their_own_block_and_turn(drive):
    """Belt fields are not padded onto the pulleys; each pulley is a rim and a spoke at its
    angle, its points moving with the rigid-body velocity."""
    belt, pulleys = pv.read(drive.out / "belt.vtu"), pv.read(drive.out / "pulleys.vtu")
    assert belt.point_data["axial_force"].min() > 0.0          # tensioned, no zeros padded
    index = pulleys.point_data["pulley"]
    for k in range(2):
        points = pulleys.points[index == k][:, :2]
        angle = pulleys.point_data["angle"][index == k][0]
        omega = pulleys.point_data["omega"][index == k][0]
        centre, spoke_end = points[RIM_POINTS], points[RIM_POINTS + 1]
        radius = np.hypot(*(points[:RIM_POINTS] - centre).T)
        assert np.allclose(radius, 0.09995)
        assert np.allclose(spoke_end - centre, 0.09995 * np.array([np.cos(angle),
                                                                  np.sin(angle)]))
        velocity = pulleys.point_data["velocity"][index == k][:RIM_POINTS, :2]
        relative = points[:RIM_POINTS] - centre
        # (the driver's shift ended at 0.05 s: both centres are at rest)
        rate = (relative[:, 0] * velocity[:, 1] - relative[:, 1] * velocity[:, 0]) / radius**2
        assert np.allclose(rate, omega) and omega > 0.0


def test_slip_velocity_only_where_the_belt_touches(drive):
    belt = pv.read(drive.out / "belt.vtu")
    pressure, slip = belt.point_data["contact_pressure"], belt.point_data["slip_velocity"]
    speed = belt.point_data["speed"]
    assert np.array_equal(np.isfinite(slip), pressure > 0.0)
    assert 0.3 < np.mean(pressure > 0.0) < 0.9                 # both wraps
    # creep, a small part of the belt speed; the belt is running at 0.1 s
    assert 0.0 < np.nanmax(np.abs(slip)) < 0.1 * speed.max()


def test_a_series_never_goes_back_in_time(tmp_path):
    series = PvdSeries(tmp_path / "s.pvd")
    for t in (0.0, 0.1):
        series.add(t, {"belt": tmp_path / f"belt_{t}.vtu"})
    with pytest.raises(ValueError, match="must increase"):
        series.add(0.0, {"belt": tmp_path / "late.vtu"})
    resumed = PvdSeries.resume(tmp_path / "s.pvd", until=0.05)
    assert resumed.times == [0.0] and len(resumed.datasets) == 1
    resumed.add(0.1, {"belt": tmp_path / "belt_again.vtu"})
    assert [float(e.get("timestep")) for e in datasets(tmp_path / "s.pvd")] == [0.0, 0.1]


def test_a_stopped_run_does_not_append_its_start_after_later_frames(tmp_path, drive):
    """As after Ctrl-C before the integrator returned: the last state known is t = 0."""
    scene = sb.Scene.from_file(DRIVE, overrides=[("analysis.output_every", 1)])
    model = drive.model
    recorder = Recorder(tmp_path, scene, model)
    q, v = model.initial(), np.zeros(model.n)
    recorder.balance = EnergyBalance(model, q, v, 0.0)      # the rows' energies and works

    def step(t, index):
        return SimpleNamespace(t=t, q=q, v=v, a=None, h=1e-3, iterations=1, index=index,
                               time_error=0.0, active=None)

    recorder(step(0.0, 0))
    recorder(step(0.15, 1))
    recorder.finish(step(0.0, 0))
    recorder.close()
    assert recorder.series.times == [0.0, 0.15]
    assert [float(e.get("timestep")) for e in datasets(tmp_path / "belt.pvd")] == [0.0, 0.15]


def test_frames_at_the_multiples_of_the_output_interval(tmp_path):
    """The steps land on the frame times even where the step control rejects and resizes
    steps (time-error control: the belt lands on the driver at 0.0075 s), as the PVD reader
    sees them."""
    scene = sb.Scene.from_file(DRIVE, overrides=[("analysis.t_end", 0.03),
                                                 ("analysis.output_interval", 0.01),
                                                 ("analysis.time_tolerance", 1e-3)])
    result = sb.run(scene, out=tmp_path)
    reader = pv.PVDReader(tmp_path / "belt.pvd")
    assert reader.time_values == pytest.approx([0.0, 0.01, 0.02, 0.03], rel=1e-12, abs=1e-15)
    assert result.summary["stats"]["rejected_steps"] > 0      # cut steps did not shift them
