"""The warning for a landing of the belt on a pulley that the step does not resolve
(``skfem_belt.landings``, issue 9's slack belt).

The paper's drive with the driver shifted 5 mm towards the driven pulley: the belt lifts off
both pulleys by 0.03 s and lands at 0.05 s.  At the scene's dt = 2.5 ms the landing step's
local displacement error is 1.5 mm, 4 % of the displacement's range (the typical step's is
under 1 %, so the oversized-step watch, a median, stays silent; the driven omega ends up 0.1
to 0.3 rad/s off converged runs); at a quarter of the step it is 0.06 mm, 0.2 %, and nothing
warns.
"""
import re
from pathlib import Path

import pytest

import skfem_belt as sb

DRIVE = Path(__file__).resolve().parents[1] / "examples" / "paper_belt_drive_ale.toml"
SLACK = [("pulley.driver.shift", [0.005, 0.0]), ("analysis.t_end", 0.06),
         ("analysis.output_every", 1000)]
LANDING = re.compile(r"the belt lands on pulley (\w+) at t = ([\d.]+) s .* local displacement "
                     r"error of ([\d.e-]+) m, ([\d.]+)% of the displacement's range")


def landings(tmp_path, dt):
    scene = sb.load_scene(DRIVE, SLACK + [("analysis.dt", dt)])
    warnings = sb.run(scene, out=tmp_path / f"dt{dt}").summary["warnings"]
    return [LANDING.search(w).groups() for w in warnings if "lands on pulley" in w]


def test_an_unresolved_landing_warns_and_a_resolved_one_does_not(tmp_path):
    (found,) = landings(tmp_path, 2.5e-3)
    pulley, t, error, percent = found[0], float(found[1]), float(found[2]), float(found[3])
    assert pulley == "driver" and t == pytest.approx(0.0525)
    assert error == pytest.approx(1.5e-3, rel=0.1) and percent > 3.0
    assert landings(tmp_path, 6.25e-4) == []
