"""Where Newton cannot go in one solve: a stiff contact penalty and the sharp Coulomb saturation
near the transmissible torque (``solvers.continuation``), a load path that jumps
(``solvers.load_path``).

The solver pieces are checked on toy problems whose answers are known exactly; the analyses
on the paper's drive (examples/paper_belt_drive_ale.toml) and the hard cases' three-pulley
drive (benchmarks/hard/three_pulleys.toml), against refined runs and balance laws.  The
stiff-penalty stationary drives (c_c = 1e9, 1e10) are hard cases of their own
(tests/test_hard_cases.py).
"""
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.solvers.continuation import stiffen
from skfem_belt.solvers.load_path import suspect_steps
from skfem_belt.solvers.newton import SolverError
from skfem_belt.solvers.statics import LoadPath

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper_belt_drive_ale.toml"
THREE_PULLEYS = ROOT / "benchmarks" / "hard" / "three_pulleys.toml"


def scene(path, kind, **overrides):
    """The scene at ``path`` with an [analysis] of ``kind`` and default settings (as the hard
    cases run it), and ``--set``-style overrides."""
    data = tomllib.loads(path.read_text())
    data["analysis"] = {"kind": kind}
    return sb.Scene.from_dict(data, source=path, overrides=list(overrides.items()))


def mean_axial_force(result):
    x, force = result.profile["x"], result.profile["axial_force"]
    return float(np.trapezoid(force, x) / (x[-1] - x[0]))


# ---- the solver pieces on toy problems --------------------------------------------------------

def basin_problem(reach, softest):
    """A toy coefficient continuation: the state is the coefficient it was solved at; a solve
    from scratch works up to ``softest``, one from a state up to ``reach`` times its value."""
    contact = SimpleNamespace(c_c=1e10)

    def solve():
        if contact.c_c > softest:
            raise SolverError("no convergence")
        return contact.c_c

    def resolve(state):
        if contact.c_c > reach * state:
            raise SolverError("no convergence")
        return contact.c_c

    return contact, solve, resolve


def test_stiffen_climbs_from_the_first_softer_value_that_solves():
    """From scratch only c_c <= 2e8 solves: the continuation starts two decades down (1e8),
    climbs in steps no longer than the basin (factor 2) allows, shortened from sqrt(10) by
    square roots, ends exactly at the target and leaves the coefficient as it was."""
    contact, solve, resolve = basin_problem(reach=2.0, softest=2e8)
    state, values = stiffen(contact, "c_c", solve, resolve)
    assert values[0] == pytest.approx(1e8) and values[-1] == state == 1e10
    ratios = np.diff(np.log(values))
    assert np.all(ratios > 0.0) and np.all(np.exp(ratios[:-1]) <= 2.0)
    # sqrt(10) = 3.16 fails, 10 ** (1/4) = 1.78 solves and 1.78 ** 2 fails again: 1.78 each
    assert np.exp(ratios[:-1]) == pytest.approx(10 ** 0.25)
    assert contact.c_c == 1e10


def test_stiffen_says_where_it_stopped_and_restores_the_coefficient():
    contact, solve, resolve = basin_problem(reach=1.01, softest=2e8)    # below SHORTEST
    with pytest.raises(SolverError, match=r"continuation in c_c stopped at 1e\+08 on the way "
                                          r"to 1e\+10"):
        stiffen(contact, "c_c", solve, resolve)
    assert contact.c_c == 1e10
    contact, solve, resolve = basin_problem(reach=2.0, softest=1.0)     # nothing solves
    with pytest.raises(SolverError, match=r"no solution with c_c down to 1e\+07 either"):
        stiffen(contact, "c_c", solve, resolve)
    assert contact.c_c == 1e10


def test_suspect_steps_are_steep_ones_and_those_of_many_passes():
    """States q = load (a smooth path, on uneven steps) but for a jump of 1 at load 0.7, and
    the step to 0.4 took more than one pass's iterations; the first step (into contact) may be
    large without counting."""
    load = np.array([0.0, 0.1, 0.3, 0.4, 0.5, 0.7, 0.8, 1.0])
    path = LoadPath()
    for p in load:
        q = np.full(3, p) + (p >= 0.7)
        q[0] += 5.0 * (p > 0.0)
        path.append(p, q, 40 if p == 0.4 else 3)
    model = SimpleNamespace(dof_scale=np.ones(3))
    assert suspect_steps(model, path, sb.NewtonSettings(max_iterations=25)) == [0.4, 0.7]


# ---- static analysis ----------------------------------------------------------------------------

def test_stiff_penalty_static_state_converges_like_one_over_c_c(tmp_path):
    """c_c = 1e10 fails the load stepping at load factor 0.31 by itself; solved at 1e9 and
    stiffened at the full load it converges.  The penetration falls like 1 / c_c, so the mean
    axial force approaches the rigid-contact value geometrically: its change from 1e9 to 1e10
    is a tenth of that from 1e8 to 1e9 (measured 1.349 N and 0.166 N: 8.1)."""
    forces = {}
    for c_c in (1e8, 1e9, 1e10):
        result = sb.run(scene(PAPER, "static", **{"contact.c_c": c_c}), out=tmp_path / f"{c_c:g}")
        forces[c_c] = mean_axial_force(result)
    assert result.summary["continuation"]["c_c"][-1] == 1e10
    assert result.summary["load_factor"] == 1.0
    ratio = (forces[1e9] - forces[1e8]) / (forces[1e10] - forces[1e9])
    assert 5.0 < ratio < 20.0


def test_static_idler_state_does_not_depend_on_the_load_steps(tmp_path):
    """The small idler (r = 0.03 m): with 10 load steps the last one used to jump to another
    equilibrium, the loop sliding 23 mm around its pulleys (mean axial force 51.81 N, 3
    contact points on the idler; 52.76 N with 20 or more steps, 52.71 N on a mesh twice as
    fine).  That step (60 Newton iterations, 10 times the path's rate) is found and the path
    solved again with 20 steps, where none stands out: the state of 40 steps."""
    results = [sb.run(scene(THREE_PULLEYS, "static", **{"analysis.load_steps": n}),
                      out=tmp_path / str(n)) for n in (10, 40)]
    forces = [mean_axial_force(r) for r in results]
    assert forces[0] == pytest.approx(forces[1], rel=1e-6)
    assert forces[0] == pytest.approx(52.708, rel=0.01)          # the finer mesh's
    assert results[0].summary["load_steps"] == 20
    assert not any("load steps" in w for w in results[0].summary["warnings"])


def test_a_path_that_keeps_jumping_is_reported(tmp_path):
    """On wrap elements of 2.5 mm the idler's path jumps into the full load however short the
    last step (with 10, 20 and 40 steps: 51.5 N; from 160 steps on 52.6 N, the 5 mm mesh's):
    a snap-through, and a warning says that the state depends on the load steps."""
    result = sb.run(scene(THREE_PULLEYS, "static", **{"mesh.contact_size": 0.0025,
                                                        "mesh.span_size": 0.025}), out=tmp_path)
    assert any("the static state may depend on the load steps: the load path jumps at load "
               "factor 1 even with 40 steps" in w for w in result.summary["warnings"])


# ---- stationary drives near the transmissible torque ------------------------------------------

@pytest.fixture(scope="module")
def tangential_sweep(tmp_path_factory):
    """The paper's drive with mu = 0.3 (capstan limit about 3.9 N m) and the tangential law,
    stationary at 2, 2.5 and 3 N m: from about 2.3 N m on the straight solve does not settle
    (most of the driven wrap slips), the creep coefficient's continuation (c_cT from 1e6)
    gets there."""
    out = tmp_path_factory.mktemp("tangential_sweep")
    return {load: sb.run(scene(PAPER, "stationary", **{
        "contact.mu": 0.3, "contact.friction": "tangential",
        "pulley.driven.load_torque": load}), out=out / str(load)).summary
        for load in (2.0, 2.5, 3.0)}


def test_tangential_law_near_the_transmissible_torque(tangential_sweep):
    """Every load balances, the driven omega falls with the load, and at 3 N m it matches
    dynamic runs of the same drive: 11.9163 rad/s (load ramped in over 0.6-1.2 s, dt = 0.5 ms,
    mean over 4.5-5 s) and 11.9155-11.9159 (from the stationary state at full speed and load,
    dt = 0.25 ms, means over 0.5-1.5 s); the stationary analysis gives 11.9265 (the dynamic
    runs' transport speed follows the driver, 0.6 % above the drift-free one, issue 9).
    (At 3.5 N m a steady state is found too, 11.8544 rad/s, but a dynamic run from it at
    dt = 0.25 ms leaves it, to 11.24 rad/s after 1.5 s, and the ramped run slips: it is not a
    stable one.)"""
    omega = {load: s["pulleys"]["driven"]["omega"] for load, s in tangential_sweep.items()}
    for load, summary in tangential_sweep.items():
        assert summary["pulleys"]["driven"]["torque"] == pytest.approx(load, rel=1e-6)
    assert omega[2.0] > omega[2.5] > omega[3.0]
    assert omega[3.0] == pytest.approx(11.916, abs=0.02)
    assert "c_cT" in tangential_sweep[3.0]["continuation"]
