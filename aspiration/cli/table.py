"""aspirate table: the command line of aspiration.studies.table."""

from __future__ import annotations

import argparse
from pathlib import Path

from mpi4py import MPI

from aspiration.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, report_error, say
from aspiration.cli.sweep import configure_progress, solve
from aspiration.model.config import ConfigError
from aspiration.studies.sweep import SWEEP_CSV, SweepRun, fingerprint, plan_scenes
from aspiration.studies.table import (
    DEFAULT_DC_OVER_DP,
    DEFAULT_LOADS,
    DEFAULT_NU,
    TABLE_CSV,
    TABLE_PNG,
    table_sweep,
    write_table,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--nu",
        type=float,
        nargs="+",
        default=DEFAULT_NU,
        metavar="NU",
        help=f"Poisson's ratios (default {' '.join(map(str, DEFAULT_NU))})",
    )
    parser.add_argument(
        "--dc-over-dp",
        type=float,
        nargs="+",
        default=DEFAULT_DC_OVER_DP,
        metavar="RATIO",
        help=f"cell over pipette diameter (default {' '.join(map(str, DEFAULT_DC_OVER_DP))})",
    )
    parser.add_argument(
        "--loads",
        type=float,
        nargs="+",
        default=DEFAULT_LOADS,
        metavar="DP_OVER_E",
        help=f"the pressures of every scene, in units of E (default {' '.join(map(str, DEFAULT_LOADS))})",
    )
    parser.add_argument(
        "--base",
        type=Path,
        help="a scene file for everything else (default: the reference "
        "pipette, Dp = 5 um, E = 480 Pa, tare 10 Pa, neo-Hookean, default mesh)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="settings",
        help="a dotted override of the base, e.g. mesh.mouth_size_over_Rp=0.1 (repeatable)",
    )
    parser.add_argument("--out", type=Path, default=Path("results/table"), help="output directory")
    parser.add_argument("--ranks-per-scene", type=int, default=1, help="ranks that share one scene")
    parser.add_argument("--force", action="store_true", help="start over: forget the scenes already solved")
    parser.add_argument("--retry-failed", action="store_true", help="rerun the scenes that failed last time")


def main(args: argparse.Namespace) -> int:
    configure_progress(args)
    try:
        sweep, base = table_sweep(args)
        run = SweepRun(sweep, plan_scenes(sweep, base, "table"), args.out, getattr(args, "verbose", False))
    except ConfigError as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    code = solve(run, args, fingerprint(sweep, base))
    if code in (EXIT_BAD_INPUT, EXIT_INTERRUPTED):
        return code
    # the completed scenes make the table; the rows of failed ones say where they stopped
    ids = {s.id for s in run.scenes}
    world = MPI.COMM_WORLD
    unfitted = world.bcast(write_table(args.out, base, ids) if world.rank == 0 else None, root=0)
    say(f"wrote {args.out / TABLE_CSV} and {args.out / TABLE_PNG}")
    if unfitted:
        return report_error(
            f"no fit at {'; '.join(unfitted)} (the scene stopped before the last load): their rows in "
            f"{args.out / SWEEP_CSV} say where and why",
            EXIT_FAILED,
        )
    return EXIT_OK
