"""Command line: ``skfem-belt run SCENE.toml [--out DIR]``.

Exit codes: 0 done, 1 the solver stopped early (what was computed is written), 2 the scene is
invalid (nothing runs).
"""
import argparse
import sys

from .analyses import AnalysisFailed, run
from .beltpath import write_mesh
from .build import build_model
from .scene import load_scene, reference
from .schema import SceneError

DESCRIPTION = """Axially moving belts with ANCF cable elements on scikit-fem.

Scene files are TOML, SI units throughout.  Every run writes into its output folder:
summary.json, nodes.csv (x,rx,ry,drx,dry), profile.csv (x,rx,ry,axial_force,bending_moment,
curvature) and belt.vtu (ParaView).  The scene format:
"""


def _parser():
    parser = argparse.ArgumentParser(prog="skfem-belt", description=DESCRIPTION + "\n" + reference(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run_p = sub.add_parser("run", help="run a scene and write its outputs")
    run_p.add_argument("scene", help="scene file (TOML)")
    run_p.add_argument("--out", help="output folder (default: [output] dir of the scene)")
    run_p.add_argument("--quiet", action="store_true", help="no progress messages")
    check_p = sub.add_parser("check", help="check a scene without running it")
    check_p.add_argument("scene", help="scene file (TOML)")
    mesh_p = sub.add_parser("mesh", help="write the belt mesh of a scene (meshio .vtu with the "
                            "reference arc length x and region tags), to reuse or edit")
    mesh_p.add_argument("scene", help="scene file (TOML)")
    mesh_p.add_argument("file", help="mesh file to write (.vtu)")
    return parser


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        scene = load_scene(args.scene)
        if args.command == "check":
            print(f"{args.scene}: ok ({scene['analysis']['kind']} analysis)")
            return 0
        if args.command == "mesh":
            model = build_model(scene)
            write_mesh(args.file, model.mesh, model.path.point(model.mesh.x - model.mesh.x[0]),
                       model.regions)
            print(f"{args.file}: {model.mesh.n_elements} elements, "
                  f"{'closed' if model.mesh.closed else 'open'}, {model.mesh.length:.9g} m")
            return 0
        progress = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
        result = run(scene, out=args.out, progress=progress)
    except SceneError as err:
        print(f"skfem-belt: invalid scene {args.scene}: {err}", file=sys.stderr)
        return 2
    except AnalysisFailed as err:
        print(f"skfem-belt: {err} (partial results in {err.result.out})", file=sys.stderr)
        return 1
    summary = result.summary
    print(f"{summary['kind']} analysis converged in {summary['wall_time_s']:.3g} s "
          f"({summary['newton_iterations']} Newton iterations); results in {result.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
