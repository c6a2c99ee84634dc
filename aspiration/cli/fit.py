"""aspirate fit: the command line of aspiration.studies.fit."""

from __future__ import annotations

import argparse
from pathlib import Path

from mpi4py import MPI

from aspiration.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, report_error, say
from aspiration.io.outputs import OutputError, make_directory
from aspiration.model.config import ConfigError, Scene, load_scene
from aspiration.solver.signals import StopOnSignals
from aspiration.studies.fit import (
    RESULT_FILES,
    DataError,
    FitFailed,
    FitResult,
    Measured,
    check_data,
    classic_estimates,
    data_path,
    fit_scene,
    read_data,
    scatter,
    write_outputs,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", type=Path, help="a scene with a fit: section")
    parser.add_argument("--out", type=Path, help="output directory (overrides output.directory)")
    parser.add_argument("--force", action="store_true", help="overwrite an earlier fit in the output directory")


def main(args: argparse.Namespace) -> int:
    """Exit codes: 0 fitted, 1 the fit failed or did not converge (fit.json says which), 2 bad input."""
    comm = MPI.COMM_WORLD
    try:
        scene, data, out = _inputs(args)
    except (ConfigError, DataError, OutputError) as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    try:
        with StopOnSignals():
            result = fit_scene(scene, data, comm)
    except FitFailed as exc:
        return report_error(f"fit failed: {exc}", EXIT_FAILED)
    except KeyboardInterrupt:
        return report_error("interrupted: nothing was written", EXIT_INTERRUPTED)
    classic = classic_estimates(scene, data)
    write_outputs(out, result, classic, comm)
    _report(result, out)
    return (
        EXIT_OK
        if result.limit is None
        else report_error(f"the fit is not a free minimum: {result.limit} (fit.json has where it stopped)", EXIT_FAILED)
    )


def _inputs(args: argparse.Namespace) -> tuple[Scene, Measured, Path]:
    scene = load_scene(args.config)
    if scene.fit is None:
        raise ConfigError(f"{args.config}: no fit: section (fit.data and fit.parameters; see docs/fitting.md)")
    data = read_data(data_path(Path(args.config), scene))
    check_data(data, scene)
    out = args.out or Path(scene.output.directory)
    if not getattr(args, "force", False) and any((out / name).exists() for name in RESULT_FILES):
        raise ConfigError(f"{out} already holds a fit: choose another --out (or output.directory), or pass --force")
    make_directory(out, MPI.COMM_WORLD)  # before the solves, not after them
    return scene, data, out


def _report(result: FitResult, out: Path) -> None:
    Rp = result.scene.pipette.inner_radius_um
    lines = [f"{n} = {result.fit.values[n]:.5g} +- {result.fit.stderr[n]:.2g}" for n in result.fit.stderr]
    sigma = scatter(result.fit.residuals, len(result.fit.stderr)) * Rp
    say(
        f"{result.status}: {', '.join(lines)}; scatter {sigma:.3g} um; {result.solves} solves, "
        f"{result.wall_seconds:.0f} s; results in {out}"
    )
