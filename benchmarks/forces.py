"""The axial force recovered from element equilibrium (profile.csv's ``axial_force``) against
the strain's pointwise force (``axial_force_strain``): its error beside the wall time.

What it measures
----------------
1. The stationary paper drive (``examples/paper_belt_drive_ale.toml`` as a stationary run,
   driven pulley loaded by 3 N m) on the paper's 40-element mesh, piecewise-uniform and graded
   meshes, against 630 elements (0.00125 m on the wraps, 0.00625 m in the spans): max |N_h -
   N_ref| over the belt relative to max |N_ref|, N_ref the reference's recovered force, both
   read from profile.csv (16 points per element; the reference's interpolated linearly at the
   case's arc lengths).
2. The cantilever under a dead tip load (``examples/cantilever_tip_load.toml``, k = 2, EA L^2 /
   EI = 1e7) on uniform meshes against the closed form N = P sin psi.

Every run is a case of ``studies.run_variants``; the wall time is the case's (``sb.run``:
solve and output files).  Timings are of a shared machine (see the machine line).

Run:  python benchmarks/forces.py [--out DIR]     writes DIR/forces.md (default benchmarks/reports)
"""
import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

import skfem_belt as sb
from studies import ROOT, log, machine, run_variant, run_variants, table

sys.path.insert(0, str(ROOT / "tests"))
from test_verification_statics import tip_load_axial_force  # noqa: E402  (the closed form)

DRIVE = ROOT / "examples" / "paper_belt_drive_ale.toml"
CANTILEVER = ROOT / "examples" / "cantilever_tip_load.toml"
STATIONARY = {"analysis": {"kind": "stationary", "tolerance": 1e-6},
              "pulley.driven.load_torque": 3.0, "output.points_per_element": 16}
REFERENCE = {"contact_size": 0.00125, "span_size": 0.00625}
MESHES = [None,                                                    # the paper's 40 elements
          {"contact_size": 0.02, "span_size": 0.04, "grading": 1.5},
          {"contact_size": 0.01, "span_size": 0.0525},
          {"contact_size": 0.01, "span_size": 0.05, "grading": 1.5},
          {"contact_size": 0.0085, "span_size": 0.05, "grading": 2.0},
          {"contact_size": 0.007, "span_size": 0.07, "grading": 1.5},
          {"contact_size": 0.005, "span_size": 0.025},
          {"contact_size": 0.005, "span_size": 0.05, "grading": 1.5},
          {"contact_size": 0.0025, "span_size": 0.0125}]
CANTILEVER_ELEMENTS = (8, 16, 32, 64)


def label(mesh):
    if mesh is None:
        return "paper 40"
    grading = f", grading {mesh['grading']:g}" if "grading" in mesh else ""
    return f"{mesh['contact_size']:g} / {mesh['span_size']:g}{grading}"


def drive_variant(mesh):
    variant = dict(STATIONARY)
    if mesh is not None:
        variant["mesh"] = dict(mesh)
    return variant


def errors(profile, x_ref, N_ref, scale, closed_length=None):
    x = profile["x"]
    reference = (np.interp(x, x_ref, N_ref, period=closed_length) if closed_length
                 else N_ref(x))
    return tuple(float(np.max(np.abs(profile[name] - reference)) / scale)
                 for name in ("axial_force", "axial_force_strain"))


def drive_study(workdir):
    (ref,) = run_variant(DRIVE, drive_variant(REFERENCE), workdir, tables=("profile",))
    assert ref.finished, ref.message
    x_ref, N_ref = ref.column("profile", "x"), ref.column("profile", "axial_force")
    loop = sb.build_model(sb.load_scene(DRIVE)).mesh.length       # the closed belt's length
    scale = float(np.max(np.abs(N_ref)))
    log(f"reference: {ref.wall:.1f} s, max N {scale:.3f} N")
    runs = run_variants(DRIVE, [drive_variant(m) for m in MESHES], workdir, tables=("profile",))
    rows = []
    for mesh, (run,) in zip(MESHES, runs):
        if not run.finished:
            rows.append([label(mesh), "-", f"failed: {run.message}", "", "", ""])
            continue
        profile = run.tables["profile"]
        elements = len(profile["x"]) // 16
        recovered, strain = errors(profile, x_ref, N_ref, scale, loop)
        rows.append([label(mesh), elements, f"{recovered:.4f}", f"{strain:.4f}",
                     f"{strain / recovered:.1f}", f"{run.wall:.2f}"])
        log(f"  {label(mesh)}: {elements} elements, recovered {recovered:.4f}, strain {strain:.4f}")
    return rows, scale, ref.wall


def cantilever_study(workdir):
    k, P = 2.0, 2.0
    variants = [{"mesh.elements": n, "output.points_per_element": 16} for n in CANTILEVER_ELEMENTS]
    rows = []
    for n, (run,) in zip(CANTILEVER_ELEMENTS, run_variants(CANTILEVER, variants, workdir,
                                                         tables=("profile",))):
        profile = run.tables["profile"]
        recovered, strain = errors(profile, None, lambda x: P * tip_load_axial_force(k, x),
                                   P)
        rows.append([n, f"{recovered:.2e}", f"{strain:.2e}",
                     f"{np.max(np.abs(profile['axial_force'])):.4f}",
                     f"{np.max(np.abs(profile['axial_force_strain'])):.3g}", f"{run.wall:.2f}"])
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "reports")
    args = parser.parse_args()
    info = machine()
    with tempfile.TemporaryDirectory() as workdir:
        drive_rows, scale, reference_wall = drive_study(workdir)
        cantilever_rows = cantilever_study(workdir)
    text = f"""# Axial force: recovered from element equilibrium against the strain's

Written by `benchmarks/forces.py` ({info['date']}; {info['cpu']}, commit {info['commit']};
usable cores {info['usable_cpus']}, load at start {info['load_start'][0]:.1f}: timings of a
shared machine).
`axial_force` in profile.csv is recovered from each element's equilibrium
(`skfem_belt/recovery.py`), `axial_force_strain` is EA eps at the point.

## Stationary paper drive, 3 N m

max |N_h - N_ref| / max |N_ref| over the belt, N_ref the recovered force of 630 elements
(max {scale:.3f} N; its run {reference_wall:.1f} s), at profile.csv's 16 points per element.
Wall time: the case's `sb.run` (solve and output).

{table(["mesh", "elements", "recovered", "strain", "strain / recovered", "wall [s]"],
       drive_rows, ["---", "---:", "---:", "---:", "---:", "---:"])}

Where the recovered force's error stays: the nodal forces of element equilibrium are those of
the discrete state, and where that state is off, so are they.  On the paper's mesh the
driver's slip zone (N falls from 68 to 30 N over three 19 mm elements) sits a few millimetres
from the reference's: the nodal forces there are 4.0 N (6.0 %) off, of the 6.7 % above (two
contact points per element: 4 points give 5.6 %).  On the graded meshes the strain's force is
the closer one (its error 0.4-0.8 times the recovered one's).  Looked at on 0.005 / 0.05,
grading 1.5: the largest error is at the V of N where the friction reverses at the driver's
exit; the coarse state has the V's tip on a node about a millimetre from the reference's,
the recovered interpolant follows the nodes (nodal values within 0.16 N, 0.39 N off inside
the element next to the tip), and there the strain's force, which follows the element's own
field, happens to be closer.  The strain's error is that of the element's parasitic
oscillation, which on the cantilever below is many times the force itself.

## Cantilever under a dead tip load (k = 2)

max |N_h - P sin psi| / P against the closed form (elliptic integrals), and the largest |N|
(exactly P sin alpha = 1.4092 N at most).

{table(["elements", "recovered", "strain", "max abs N recovered [N]", "max abs N strain [N]",
        "wall [s]"], cantilever_rows)}
"""
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "forces.md").write_text(text)
    log(f"wrote {args.out / 'forces.md'}")


if __name__ == "__main__":
    main()
