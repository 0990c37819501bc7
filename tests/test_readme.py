"""Every command the README shows runs, as a user would type it: the lines of its code blocks
(and the parts of a line joined by &&) that start with ``skfem-belt``, in order, in a fresh
working directory (the README's scenes taken from the tree); dynamic runs and studies are cut
to a few steps (``--set analysis.t_end``)."""
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from skfem_belt import load_scene

ROOT = Path(__file__).resolve().parents[1]
COMMAND = str(Path(sys.executable).parent / "skfem-belt")
SHORT = "analysis.t_end=0.01"        # s: four steps of the paper's drive


def readme_commands():
    blocks = re.findall(r"^```[a-z]*\n(.*?)^```", (ROOT / "README.md").read_text(), re.M | re.S)
    return [part.strip() for block in blocks for line in block.splitlines()
            for part in line.split("&&") if part.strip().startswith("skfem-belt ")]


def runnable(command):
    """The command's arguments, its scene from the tree, cut short where it runs in time."""
    args = [str(ROOT / a) if a.startswith("examples/") else a for a in shlex.split(command)]
    if args[1] in ("run", "sweep"):
        sets = [args[k + 1] for k, a in enumerate(args) if a == "--set"]
        if load_scene(args[2], sets)["analysis"]["kind"] == "dynamic":
            args += ["--set", SHORT]
    return [COMMAND] + args[1:]


def test_the_readme_shows_the_commands_of_a_tour():
    verbs = {shlex.split(c)[1] for c in readme_commands()}
    assert {"run", "check", "sweep", "plot", "render", "columns"} <= verbs


@pytest.mark.slow           # every command of the README, a study among them
def test_every_command_of_the_readme_runs(tmp_path):
    for command in readme_commands():
        done = subprocess.run(runnable(command), cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, f"{command}:\n{done.stderr}"
        assert "Traceback" not in done.stderr, command
