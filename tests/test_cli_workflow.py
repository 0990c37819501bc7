"""The command line as a user drives it (subprocesses): bad input, overrides, output folders,
scene files found from anywhere, Ctrl-C and --resume, pictures redone from results."""
import csv
import fcntl
import json
import os
import pty
import shutil
import signal
import subprocess
import struct
import sys
import termios
import time
from pathlib import Path

import numpy as np
import pytest

from skfem_belt.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
DRIVE = EXAMPLES / "paper_belt_drive_ale.toml"
STATIC = EXAMPLES / "cantilever_tip_load.toml"
SMALL = ["--set", "mesh.elements=8", "--set", "analysis.load_steps=2"]     # a 1 s static run
COMMAND = [str(Path(sys.executable).parent / "skfem-belt")]


def interruptible():
    """In the child before it starts: SIGINT as a terminal delivers it.  A test run started in
    the background of a non-interactive shell (a CI script's ``&``) inherits SIGINT ignored,
    and Python then installs no KeyboardInterrupt for it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cli(*args, cwd=None, timeout=300):
    return subprocess.run(COMMAND + [str(a) for a in args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def one_line_error(done):
    lines = done.stderr.strip().splitlines()
    assert "Traceback" not in done.stderr
    assert len(lines) == 1, done.stderr
    return lines[0]


def test_version_and_every_help_has_an_example(capsys):
    done = cli("--version")
    assert done.returncode == 0 and done.stdout.startswith("skfem-belt ")
    for command in ("run", "check", "sweep", "plot", "render", "mesh"):
        with pytest.raises(SystemExit) as exit_info:      # in-process: --help only prints
            main([command, "--help"])
        assert exit_info.value.code == 0
        text = capsys.readouterr().out
        assert "example" in text and "skfem-belt " + command in text


@pytest.mark.parametrize("args, named", [
    (["--set", "pulley.driven.center=[0.1, 0.0]"], "pulley[1] (driven).center"),
    (["--set", "pulley[1].center=[0.0, 0.0]"], "coincides"),
    (["--set", "analysis.dt=2.0"], "analysis.dt"),
    (["--set", "analysis.dt_min=0.01"], "analysis.dt_min"),
    (["--set", 'mesh.file="missing.vtu"'], "missing.vtu"),
    (["--set", f'mesh.file="{DRIVE}"'], "cannot read it as a mesh"),
    (["--out", DRIVE], f"{DRIVE}: is a file"),
    (["--out", DRIVE / "out"], "cannot be created"),
])
def test_bad_input_is_one_line_and_exit_2_in_check_and_run(tmp_path, args, named):
    for command in ("check", "run"):
        extra = [] if "--out" in args else ["--out", tmp_path / "out"]
        done = cli(command, DRIVE, *args, *extra)
        assert done.returncode == 2, (command, done.stderr)
        assert named in one_line_error(done)
    assert not (tmp_path / "out").exists()


def test_check_lists_every_problem_and_describes_a_good_scene(tmp_path):
    done = cli("check", STATIC, "--set", "belt.EA=-1", "--set", "mesh.elements=0",
               "--set", "analysis.load_steps=1.5")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 3
    for key in ("belt.EA", "mesh.elements", "analysis.load_steps"):
        assert sum(key in line for line in lines) == 1
    done = cli("check", DRIVE, "--set", "contact.mu=0.5", "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert "ok (dynamic analysis)" in done.stdout
    assert not (tmp_path / "out").exists()           # check leaves no folder behind


def test_set_overrides_are_checked_and_reach_the_run(tmp_path):
    done = cli("run", STATIC, "--set", "contact.mu=x", "--out", tmp_path / "bad")
    assert done.returncode == 2 and "contact" in one_line_error(done)
    done = cli("run", STATIC, "--set", "load[0].at=0.3", "--out", tmp_path / "bad")
    assert done.returncode == 2 and "load[0].at" in one_line_error(done)
    out = tmp_path / "out"
    done = cli("run", STATIC, *SMALL, "--set", "load[0].force=[0.0, -4.0]", "--out", out)
    assert done.returncode == 0, done.stderr
    scene = json.loads((out / "summary.json").read_text())["scene"]
    assert scene["load"][0]["force"] == [0.0, -4.0] and scene["mesh"]["elements"] == 8


def test_output_folder_starts_empty(tmp_path):
    out = tmp_path / "out"
    assert cli("run", STATIC, *SMALL, "--out", out).returncode == 0
    (out / "stale.png").write_text("from an earlier run")
    assert cli("run", STATIC, *SMALL, "--out", out).returncode == 0
    assert not (out / "stale.png").exists() and (out / "summary.json").exists()

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("not skfem-belt's")
    done = cli("run", STATIC, *SMALL, "--out", mine)
    assert done.returncode == 2 and "--force" in one_line_error(done)
    assert cli("check", STATIC, "--out", mine).returncode == 2
    assert (mine / "notes.txt").exists()
    assert cli("run", STATIC, *SMALL, "--out", mine, "--force").returncode == 0
    assert not (mine / "notes.txt").exists()
    assert not list(out.rglob(".*.partial"))         # atomic writes leave no temporaries


def test_example_copied_elsewhere_finds_the_shipped_mesh(tmp_path):
    copy = tmp_path / "elsewhere" / DRIVE.name
    copy.parent.mkdir()
    shutil.copy(DRIVE, copy)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    done = cli("run", copy, "--set", "analysis.t_end=0.005", "--quiet", cwd=cwd)
    assert done.returncode == 0, done.stderr
    summary = json.loads((cwd / "out" / "paper_belt_drive_ale" / "summary.json").read_text())
    assert Path(summary["scene"]["mesh"]["file"]).name == "paper_ale_40.vtu"
    # a mesh beside the scene comes first
    local = copy.parent / "paper_ale_40.vtu"
    shutil.copy(ROOT / "skfem_belt" / "meshes" / "paper_ale_40.vtu", local)
    done = cli("check", copy, "--out", tmp_path / "o2", cwd=cwd)
    assert done.returncode == 0, done.stderr


def _last_row(path):
    with open(path) as f:
        return list(csv.DictReader(f))[-1]


def test_ctrl_c_stops_cleanly_and_resume_gives_the_uninterrupted_result(tmp_path):
    """SIGINT after the first history rows: exit 130, valid files, summary "interrupted";
    --resume ends where an uninterrupted run ends: the restart state holds the scheme's
    acceleration, the contact branches and the drift control, and with constant steps
    (dt_max = dt) the resumed run repeats the uninterrupted one to round-off (the issue asks
    1e-3 rad/s)."""
    args = ["--set", "analysis.t_end=0.2", "--set", "analysis.output_every=8", "--quiet"]
    out = tmp_path / "stopped"
    process = subprocess.Popen(COMMAND + ["run", str(DRIVE), "--out", str(out)] + args,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=interruptible)
    history = out / "history.csv"
    deadline = time.monotonic() + 120
    while not (history.exists() and len(history.read_text().splitlines()) > 3):
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["t"] < 0.2
    state = np.load(out / "state.npz")
    assert float(state["t"]) == pytest.approx(summary["t"])
    assert float(_last_row(history)["t"]) == pytest.approx(summary["t"])
    import pyvista
    series = pyvista.PVDReader(str(out / "belt.pvd"))
    assert series.time_values == sorted(series.time_values)
    assert series.time_values[-1] <= summary["t"] + 1e-12
    for t in series.time_values:
        series.set_active_time_value(t)
        (frame,) = series.read()
        assert all(frame[part].n_points > 0 for part in ("belt", "pulleys"))

    resumed = cli("run", DRIVE, "--out", out, "--resume", *args)
    assert resumed.returncode == 0, resumed.stderr
    whole = tmp_path / "whole"
    assert cli("run", DRIVE, "--out", whole, *args).returncode == 0
    end, reference = _last_row(history), _last_row(whole / "history.csv")
    assert float(end["t"]) == pytest.approx(0.2)
    assert abs(float(end["driven.omega"]) - float(reference["driven.omega"])) < 1e-9
    times = [float(r["t"]) for r in csv.DictReader(open(history))]
    assert np.all(np.diff(times) > 0)                 # no row twice, none out of order
    assert json.loads((out / "summary.json").read_text())["interrupted"] is False


def test_progress_bar_on_a_terminal_and_quiet_off_it(tmp_path):
    args = ["run", DRIVE, "--set", "analysis.t_end=0.01", "--set", "analysis.output_every=100"]
    done = cli(*args, "--out", tmp_path / "piped")
    assert done.returncode == 0                   # off a terminal: no bar (warnings may be)
    assert "\r" not in done.stderr and "Newton iterations" not in done.stderr
    main, side = pty.openpty()
    fcntl.ioctl(side, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 160, 0, 0))
    process = subprocess.Popen(COMMAND + [str(a) for a in args] + ["--out", str(tmp_path / "tty")],
                               stdin=side, stdout=side, stderr=side)
    os.close(side)
    said = b""
    while True:
        try:
            chunk = os.read(main, 4096)
        except OSError:                                  # the terminal closed
            break
        if not chunk:
            break
        said += chunk
    os.close(main)
    assert process.wait(timeout=60) == 0
    bar = [part for part in said.decode(errors="replace").split("\r") if " of 0.01 s" in part][-1]
    for part in ("t = 0.01 of 0.01 s", "left", "step ", "Newton iterations", "dt = "):
        assert part in bar, bar


def test_resume_needs_a_stopped_run(tmp_path):
    done = cli("run", DRIVE, "--out", tmp_path / "none", "--resume", "--quiet")
    assert done.returncode == 2 and "nothing to resume" in one_line_error(done)


def test_plot_redoes_the_pictures(tmp_path):
    out = tmp_path / "out"
    assert cli("run", STATIC, *SMALL, "--out", out).returncode == 0
    for picture in out.glob("*.png"):
        picture.unlink()
    done = cli("plot", out)
    assert done.returncode == 0, done.stderr
    assert list(out.glob("*.png"))
    done = cli("plot", tmp_path / "nothing")
    assert done.returncode == 2 and "nothing" in one_line_error(done)


def test_render_redoes_stills(tmp_path):
    out = tmp_path / "out"
    assert cli("run", STATIC, *SMALL, "--out", out).returncode == 0
    done = cli("render", out)
    assert done.returncode == 0, done.stderr
    assert list((out / "render").glob("*.png"))


def test_ctrl_c_in_a_static_solve_says_so_in_the_summary(tmp_path):
    """A static solve (here the paper's drive on 10^4 elements in 100 load steps, ten seconds
    or so: in its 10 steps it may end before the signal) stopped by SIGINT: exit 130, one
    line, summary.json with "interrupted": true and nothing else pretending to be a result."""
    out = tmp_path / "stopped"
    scene = ROOT / "tests" / "data" / "belt_drive_stationary.toml"
    process = subprocess.Popen(COMMAND + ["run", str(scene), "--out", str(out), "--quiet",
                                          "--set", 'analysis.kind="static"',
                                          "--set", "mesh={elements = 10000}",
                                          "--set", "analysis.load_steps=100"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=interruptible)
    deadline = time.monotonic() + 120
    while not (out / ".skfem-belt").exists():        # the solve starts after the folder
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.02)
    time.sleep(0.5)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["converged"] is False
    assert not (out / "state.npz").exists()
