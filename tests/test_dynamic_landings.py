"""The warning for a landing of the belt on a pulley that the step does not resolve
(``skfem_belt.landings``, issue 9's slack belt).

The paper's drive with the driver shifted 5 mm towards the driven pulley: the belt lifts off
and lands on the pulleys again several times within 0.16 s.  At the scene's dt = 2.5 ms the
worst landing has a local displacement error of 1.0-1.3 mm, 2.7-3.3 % of the displacement's
range, and others exceed 1 % too (the driven omega ends up 0.34 rad/s off the converged run,
benchmarks/hard.py); at a quarter of the step nothing warns.  Which landing is the worst (the
driven pulley at 0.1375 s, or the driver at 0.13 s) changes with any change of the scheme:
the slack belt's motion is that sensitive, so the test asks for the size of the error only.
"""
import re
from pathlib import Path


import skfem_belt as sb

DRIVE = Path(__file__).resolve().parents[1] / "examples" / "paper_belt_drive_ale.toml"
SLACK = [("pulley.driver.shift", [0.005, 0.0]), ("analysis.t_end", 0.16),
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
    assert pulley in ("driver", "driven") and 0.05 < t < 0.16
    assert 0.8e-3 < error < 1.6e-3 and percent > 2.0
    assert landings(tmp_path, 6.25e-4) == []
