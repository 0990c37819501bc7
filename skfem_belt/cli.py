"""Command line: ``skfem-belt run | check | sweep | plot | render | mesh | columns``.

Exit codes: 0 done, 1 the solver stopped early (what was computed is written; for a sweep:
some case failed, its reason is in sweep.csv), 2 bad input
(the scene, an override, a file it names, the output folder: nothing runs), 130 stopped by
Ctrl-C (what was computed is written; ``run --resume`` continues).
"""
import argparse
import sys
from importlib import metadata
from pathlib import Path

from .analyses import AnalysisFailed, OutputFolderError, RunInterrupted, check, run
from .analyses.common import check_output, is_previous_output, output_path
from .beltpath import write_mesh
from .build import build_model
from .columns import markdown, text_table
from .pictures import Painter
from .plots import NothingToPlot, plot_results
from .progress import CaseProgress, on_terminal, terminal_progress
from .render import render_results
from .scene import load_scene, reference
from .schema import Problems, SceneError
from .study import TABLE, StudyError, cases, parse_param, sweep

DESCRIPTION = """Axially moving belts with ANCF cable elements on scikit-fem.

Scene files are TOML, SI units throughout.  Every run writes into its output folder:
summary.json, nodes.csv (x,rx,ry,drx,dry), profile.csv (x,rx,ry,axial_force,bending_moment,
curvature,axial_force_strain,bending_moment_strain), belt.vtu (ParaView) and state.npz; a
dynamic run also history.csv and belt.pvd.
The output folder starts empty: an earlier skfem-belt output there is cleared, a folder
with anything else is refused unless --force.  `skfem-belt columns` prints every output
column and value (name, SI unit, meaning, sign; also docs/columns.md).  The scene format:
"""

SET_HELP = ("override a scene value, as TOML (repeatable): contact.mu=0.5, analysis.t_end=2, "
            "analysis.scheme=hht; arrays of tables by name or index: pulley.driven.inertia=0.5, "
            "pulley[1].inertia=0.5; a new analysis.kind drops the keys of the old one")
EXAMPLES = {
    "run": "examples:\n  skfem-belt run examples/paper_belt_drive_ale.toml --out out/ale "
           "--set contact.mu=0.5 --set analysis.t_end=2\n"
           "  skfem-belt run examples/paper_belt_drive_ale.toml --out out/ale --resume   "
           "# after Ctrl-C",
    "check": "example:\n  skfem-belt check examples/paper_belt_drive_ale.toml --set "
             "pulley.driven.inertia=0.5",
    "sweep": "examples:\n  skfem-belt sweep examples/paper_belt_drive_ale.toml --param "
             "contact.mu=0.3,0.6,1.2 --param pulley.driven.inertia=0.1,0.25 --set "
             "analysis.t_end=0.5 --out out/mu_sweep\n"
             "  skfem-belt sweep ... --scheduler tcp://10.0.0.5:8786   # on a Dask cluster",
    "plot": "example:\n  skfem-belt plot out/paper_belt_drive_ale",
    "render": "example:\n  skfem-belt render out/paper_belt_drive_ale",
    "mesh": "example:\n  skfem-belt mesh examples/paper_belt_drive_ale.toml ale_40.vtu",
    "columns": "examples:\n  skfem-belt columns\n  skfem-belt columns --markdown > docs/columns.md",
}


def _version():
    try:
        return metadata.version("skfem-belt")
    except metadata.PackageNotFoundError:               # run from a source tree
        return "unknown (not installed)"


def _parser():
    parser = argparse.ArgumentParser(prog="skfem-belt",
                                     description=DESCRIPTION + "\n" + reference(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"skfem-belt {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name, help):
        return sub.add_parser(name, help=help, description=help, epilog=EXAMPLES[name],
                              formatter_class=argparse.RawDescriptionHelpFormatter)

    def scene_options(p, out_help):
        p.add_argument("scene", help="scene file (TOML)")
        p.add_argument("--out", help=out_help)
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=SET_HELP)
        p.add_argument("--force", action="store_true",
                       help="clear the output folder even if it holds other files than an "
                       "earlier skfem-belt output (they are deleted)")

    run_p = command("run", "run a scene and write its outputs")
    scene_options(run_p, "output folder (default: [output] dir of the scene)")
    run_p.add_argument("--resume", action="store_true",
                       help="continue a dynamic run stopped by Ctrl-C from the state.npz in "
                       "its output folder (same scene and --set)")
    run_p.add_argument("--quiet", action="store_true", help="no progress bar")
    check_p = command("check", "check a scene, its files and its output folder: build the "
                      "model and evaluate it once; lists every problem found")
    scene_options(check_p, "output folder to check (default: [output] dir of the scene)")
    sweep_p = command("sweep", "run a scene for every combination of parameter values; each "
                      "case in OUT/<case>/, one row per case in OUT/sweep.csv")
    scene_options(sweep_p, "output folder of the study (required)")
    sweep_p.add_argument("--param", action="append", required=True, metavar="KEY=V1,V2,...",
                         help="a parameter and its values (TOML, comma-separated; repeatable: "
                         "the cases are the product)")
    sweep_p.add_argument("--scheduler", metavar="ADDRESS",
                         help="run the cases on the Dask cluster of this scheduler "
                         "(tcp://host:8786; needs pip install 'skfem-belt[dask]')")
    sweep_p.add_argument("--workers", type=int, metavar="N",
                         help="local worker processes (default: one per core; 0: the cases one "
                         "after another in this process, for timings; a Dask cluster has its own)")
    sweep_p.add_argument("--quiet", action="store_true", help="no progress bar")
    for name, what in (("plot", "redo the pictures (PNG) of a result folder"),
                       ("render", "redo the ParaView-style stills and animation of a result "
                        "folder, off-screen")):
        command(name, what).add_argument("dir", help="output folder of a run")
    mesh_p = command("mesh", "write the belt mesh of a scene (meshio .vtu with the reference "
                     "arc length x and region tags), to reuse or edit")
    mesh_p.add_argument("scene", help="scene file (TOML)")
    mesh_p.add_argument("file", help="mesh file to write (.vtu)")
    columns_p = command("columns", "print every column of the output files (history.csv, "
                        "profile.csv, nodes.csv, sweep.csv, modes.csv), value of summary.json "
                        "and .vtu array: name, SI unit, meaning, sign")
    columns_p.add_argument("--markdown", action="store_true",
                           help="as docs/columns.md (which is made so)")
    return parser


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except SceneError as err:
        where = getattr(args, "scene", None) or getattr(args, "dir", "")
        for problem in err.problems:
            _error(f"{where}: {problem}")
        return 2
    except (OutputFolderError, StudyError) as err:
        _error(str(err))
        return 2
    except RunInterrupted as err:
        if err.result.kind == "dynamic":
            _error(f"{err}; the state so far is in {err.result.out} (continue with --resume)")
        else:
            _error(f"{err}; {err.result.summary['error']} ({err.result.out}/summary.json)")
        return 130
    except AnalysisFailed as err:
        _error(f"{err} (partial results in {err.result.out})")
        return 1
    except KeyboardInterrupt:
        _error("interrupted")
        return 130


def _error(message):
    print(f"skfem-belt: {' '.join(message.split())}", file=sys.stderr)


def _run(args):
    scene = load_scene(args.scene, args.set)
    # the pictures' libraries import in a helper process while the run computes
    painter = Painter.with_helper() if scene["analysis"]["kind"] == "dynamic" else None
    progress = terminal_progress(args.quiet)
    try:
        result = run(scene, out=args.out, progress=progress, force=args.force,
                     resume=args.resume, painter=painter)
    finally:
        if progress is not None:
            progress.close()
        if painter is not None:
            painter.close()
    summary = result.summary
    levels = summary.get("adapt", {}).get("levels", [])
    adapting = (f"; the mesh adaptation's {len(levels)} levels: "
                f"{sum(level['newton_iterations'] for level in levels)}" if levels else "")
    print(f"{summary['kind']} analysis converged in {summary['wall_time_s']:.3g} s "
          f"({summary['newton_iterations']} Newton iterations{adapting}); results in "
          f"{result.out}")
    return 0


def _check(args):
    """Every problem ``run`` would stop at, listed together: the scene, then (if it reads)
    the model it builds and its first evaluation; the output folder independently."""
    problems, folder = Problems(), None
    scene = None
    with problems.collect():
        scene = load_scene(args.scene, args.set)
    if scene is not None or args.out is not None:
        try:
            check_output(output_path(scene, args.out), args.force)
        except OutputFolderError as err:
            folder = str(err)
    if scene is not None:
        with problems.collect():
            model = build_model(scene)
            check(scene, model)
    for problem in problems.found:
        _error(f"{args.scene}: {problem}")
    if folder:
        _error(folder)
    if problems.found or folder:
        return 2
    print(f"{args.scene}: ok ({scene['analysis']['kind']} analysis)")
    for line in model.describe():
        print(f"  {line}")
    return 0


def _sweep(args):
    if args.out is None:
        raise StudyError("sweep: --out is required (the study's folder)")
    params = dict(parse_param(p) for p in args.param)
    progress = CaseProgress(len(cases(params))) if on_terminal(args.quiet) else None
    try:
        table = sweep(args.scene, params, args.out, scheduler=args.scheduler,
                      workers=args.workers, overrides=args.set, force=args.force,
                      progress=progress)
    finally:
        if progress is not None:
            progress.close()
    rows = table.to_dict("records") if hasattr(table, "to_dict") else table
    failed = [r for r in rows if r["status"] != "ok"]
    print(f"{len(rows)} cases, {len(rows) - len(failed)} ok, {len(failed)} failed; table in "
          f"{args.out}/sweep.csv")
    return 1 if failed else 0


def _results(path):
    if not is_previous_output(Path(path)):
        raise OutputFolderError(f"{path}: not the output folder of an skfem-belt run")
    return Path(path)


def _plot(args):
    try:
        written = plot_results(_results(args.dir))
    except NothingToPlot as err:
        _error(str(err))
        return 2
    print(f"{len(written)} pictures redone: {', '.join(p.name for p in written)}")
    return 0


def _render(args):
    out = _results(args.dir)
    if (out / TABLE).exists():
        first = next((p for p in sorted(out.iterdir()) if (p / "summary.json").exists()), None)
        raise OutputFolderError(f"{args.dir}: the folder of a study ({TABLE}); render one of "
                                f"its cases{f', e.g. {first}' if first else ''}, or plot "
                                "the study with skfem-belt plot")
    written = render_results(out)
    if not written:
        _error(f"{args.dir}: nothing rendered (no field to show, or no OpenGL here)")
        return 1
    print(f"{len(written)} stills and animations redone in {Path(args.dir) / 'render'}")
    return 0


def _mesh(args):
    model = build_model(load_scene(args.scene))
    write_mesh(args.file, model.mesh, model.path.point(model.mesh.x - model.mesh.x[0]),
               model.regions)
    print(f"{args.file}: {model.mesh.n_elements} elements, "
          f"{'closed' if model.mesh.closed else 'open'}, {model.mesh.length:.9g} m")
    return 0


def _columns(args):
    print(markdown() if args.markdown else text_table() + "\n", end="")
    return 0


COMMANDS = {"run": _run, "check": _check, "sweep": _sweep, "plot": _plot, "render": _render,
            "mesh": _mesh, "columns": _columns}


if __name__ == "__main__":
    sys.exit(main())
