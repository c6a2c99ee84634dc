"""The `aspirate` command. `main(argv)` returns the exit code and is tested directly.

Exit codes: 0 success, 1 the run failed (the message names the state reached; results so far
are on disk), 2 bad input (one line per problem), 130 interrupted (Ctrl-C or SIGTERM; results
so far are on disk). Under mpirun, an uncaught error on one rank aborts every rank (exit 1).

`say` (stdout) and `report_error` (stderr) print, on rank 0: they are the command's own output,
what a user or a script reads. Everything else, the library included, logs (aspiration.io.logs).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys
from pathlib import Path

from aspiration.model.config import ConfigError, load_scene

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
# Subcommands that live in their own module: add_arguments(parser) and main(args) -> exit code
MODULE_COMMANDS = {
    "sweep": ("aspiration.cli.sweep", "many scenes over MPI ranks, one CSV row each, resumable"),
    "table": (
        "aspiration.cli.table",
        "the half-space correction table: slope of L/Rp against dp/E over nu and Dc/Dp",
    ),
    "fit": ("aspiration.cli.fit", "fit material parameters to a measured curve (docs/fitting.md)"),
}


def _parser() -> argparse.ArgumentParser:
    from aspiration import __version__

    parser = argparse.ArgumentParser(prog="aspirate", description="Finite-element micropipette aspiration of cells.")
    parser.add_argument("--version", action="version", version=f"aspirate {__version__}")
    # -q and -v before or after the subcommand: the subcommand's copy only sets what it was given
    for verbosity in (parser, logging_flags := argparse.ArgumentParser(add_help=False)):
        default = False if verbosity is parser else argparse.SUPPRESS
        verbosity.add_argument("-v", "--verbose", action="store_true", default=default, help="debug logging")
        verbosity.add_argument("-q", "--quiet", action="store_true", default=default, help="only errors")

    def command(name: str, what: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=what, description=what, parents=[logging_flags])

    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = command("run", "solve one scene")
    run.add_argument("config", type=Path, help="the scene, a YAML file (see the README's config reference)")
    run.add_argument("--out", type=Path, help="output directory (overrides output.directory)")
    run.add_argument("--plot", action="store_true", help="write the plots at the end (as aspirate plot)")
    run.add_argument("--force", action="store_true", help="overwrite results already in the output directory")
    plot = command("plot", "PNG plots of a results directory: length.png and shapes.png")
    plot.add_argument("results", type=Path, help="a results directory, as aspirate run writes it")
    plot.add_argument(
        "--field",
        metavar="NAME",
        help="what colours the cells in shapes.png: an array of fields.xdmf (a tensor as its von "
        "Mises stress, a vector as its magnitude) or NAME.COMPONENT (rr, rz, zz, tt; r, z); "
        "default cauchy_stress_Pa",
    )
    plot.add_argument(
        "--times",
        metavar="T",
        type=float,
        nargs="+",
        help="the snapshots in shapes.png, by XDMF time (s for protocols, 0, 1, 2, ... for "
        "equilibria); default the tare, the end of the first ramp and of the hold after it, "
        "or the tare, the middle and the last requested pressure",
    )
    plot.add_argument(
        "--clip",
        action="store_true",
        help="end the colour scale of shapes.png below the few peaks at the contact corner (at the "
        "value exceeded on 0.5%% of the drawn area); default: the whole range",
    )
    check = command("check", "validate a scene without solving")
    check.add_argument("config", type=Path, help="the scene, a YAML file")
    for name, (module, what) in MODULE_COMMANDS.items():
        importlib.import_module(module).add_arguments(command(name, what))
    return parser


def entry() -> None:
    """The console script (and `python -m aspiration`): main() with every rank stopped when one
    raises, since under mpirun the others would wait in their next collective for ever."""
    abort_all_ranks_on_uncaught_exception()
    code = main()
    # the interpreter's teardown would run full collections over the FEniCS object graph (0.15 s
    # of the elastic example's 2 s); frozen, it skips them. Refcounted objects are still freed,
    # and every output file is closed by now
    gc.freeze()
    sys.exit(code)


def abort_all_ranks_on_uncaught_exception() -> None:
    """On more than one rank, an uncaught exception prints its traceback and aborts the job."""
    import dolfinx_solver  # noqa: F401  (orders MPI ahead of the bindings)

    from mpi4py import MPI

    if MPI.COMM_WORLD.size == 1:
        return
    report = sys.excepthook

    def abort(kind, value, traceback) -> None:
        report(kind, value, traceback)
        sys.stderr.flush()
        MPI.COMM_WORLD.Abort(EXIT_FAILED)

    sys.excepthook = abort


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return EXIT_OK if exc.code == 0 else EXIT_BAD_INPUT
    from aspiration.io.logs import configure, verbosity_level

    configure(verbosity_level(args))
    if args.command in MODULE_COMMANDS:
        return importlib.import_module(MODULE_COMMANDS[args.command][0]).main(args)
    if args.command == "plot":
        return _plot(args.results, args.field, args.times, args.clip)
    try:
        scene = load_scene(args.config)
    except ConfigError as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    if args.command == "check":
        say(f"{args.config}: ok")
        return EXIT_OK
    return _run(scene, args.out or Path(scene.output.directory), args.plot, args.force)


def _plot(results: Path, field: str | None = None, times: list[float] | None = None, clip: bool = False) -> int:
    """length.png, then shapes.png, once every argument has been checked against the results.
    A run without fields (output.fields: false) gets length.png and a notice, unless --field or
    --times asked for the shapes: then that is an error."""
    from mpi4py import MPI

    from aspiration.io.results import NoFields, ResultsError, read_results
    from aspiration.post.plots import draw_shapes, plan_shapes, plot_length

    if MPI.COMM_WORLD.rank != 0:
        return EXIT_OK
    try:
        read = read_results(results)
        try:
            shapes, no_shapes = plan_shapes(results, field, times, read, clip), None
        except NoFields as exc:
            if field is not None or times:
                return report_error(f"{exc}: no shapes to draw", EXIT_BAD_INPUT)
            shapes, no_shapes = None, exc
        say(f"wrote {plot_length(results, results=read)}")
        if shapes is not None:
            say(f"wrote {draw_shapes(shapes, results / 'shapes.png')}")
        else:
            say(f"skipped shapes.png: {no_shapes}")
    except ResultsError as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    except OSError as exc:  # a results directory that can be read but not written
        return report_error(f"{exc.filename or results}: cannot write the plot ({exc.strerror or exc})", EXIT_BAD_INPUT)
    return EXIT_OK


def _run(scene, out: Path, plot: bool = False, force: bool = False) -> int:
    from aspiration.io.outputs import OutputError
    from aspiration.run import ATTEMPTS, OutputExists, run_scene
    from aspiration.solver.driver import StopOnSignals

    try:
        with StopOnSignals():  # Ctrl-C or SIGTERM: finish the current state, write, exit
            result = run_scene(scene, out, force=force)
    except (OutputExists, OutputError) as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        return report_error(f"interrupted: the states finished so far are in {out}", EXIT_INTERRUPTED)
    if plot:
        _plot(out)
    if result.status != "completed":
        return report_error(f"run failed: {result.message} (finished states are in {out})", EXIT_FAILED)
    final = result.states[-1]
    when = f"t = {final.time:g} s" if final.time is not None else f"{scene.loading.pressures_Pa[-1]:g} Pa"
    say(f"done: L/Rp = {final.length:.5f} at {when}; results in {out}")
    if result.mesh_check:  # completed after a repeat (finer sizes or a wider band): where the earlier attempts are
        say(f"{result.message} (the earlier attempts are in {out / ATTEMPTS})")
    return EXIT_OK


def say(message: str) -> None:
    from mpi4py import MPI

    if MPI.COMM_WORLD.rank == 0:
        print(message, file=sys.stdout, flush=True)


def report_error(message: str, code: int = EXIT_FAILED) -> int:
    from mpi4py import MPI

    if MPI.COMM_WORLD.rank == 0:
        for line in message.splitlines():
            print(f"aspirate: error: {line}", file=sys.stderr, flush=True)
    return code
