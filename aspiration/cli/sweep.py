"""aspirate sweep: the command line of aspiration.studies.sweep."""

from __future__ import annotations

import argparse
from pathlib import Path

from aspiration.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, report_error, say
from aspiration.io.logs import configure, verbosity_level
from aspiration.model.config import ConfigError
from aspiration.studies.sweep import (
    SWEEP_CSV,
    SweepRun,
    fingerprint,
    load_sweep,
    plan_scenes,
    progress_log,
    run_sweep,
)

EXIT_OF = {"completed": EXIT_OK, "failed": EXIT_FAILED, "interrupted": EXIT_INTERRUPTED}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", type=Path, help="the sweep file (base scene plus grid or scenes)")
    parser.add_argument("--out", type=Path, help="output directory (overrides output.directory)")
    parser.add_argument("--force", action="store_true", help="start over: forget the rows already in sweep.csv")
    parser.add_argument(
        "--retry-failed",
        action="store_true",
        help="rerun the scenes whose row says failed (completed ones are still skipped)",
    )
    parser.add_argument("--check", action="store_true", help="validate the sweep and every scene, solve nothing")


def main(args: argparse.Namespace) -> int:
    configure_progress(args)
    try:
        sweep, base, source = load_sweep(args.config)
        scenes = plan_scenes(sweep, base, source)
    except ConfigError as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    if args.check:
        say(f"{args.config}: ok, {len(scenes)} scenes")
        return EXIT_OK
    run = SweepRun(sweep, scenes, args.out or Path(sweep.output.directory), getattr(args, "verbose", False))
    code = solve(run, args, fingerprint(sweep, base))
    if code == EXIT_FAILED:
        return report_error(
            f"some scenes did not complete: their rows in {run.out / SWEEP_CSV} say why (--retry-failed reruns them)",
            code,
        )
    return code


def solve(run: SweepRun, args: argparse.Namespace, stamp: str) -> int:
    """run_sweep with the CLI's exit codes and messages: 2 for an output directory or rank count
    that does not fit, 130 (with the line that says how to resume) if interrupted."""
    try:
        code = EXIT_OF[run_sweep(run, force=args.force, retry_failed=args.retry_failed, stamp=stamp)]
    except ConfigError as exc:
        return report_error(str(exc), EXIT_BAD_INPUT)
    except KeyboardInterrupt:  # a second Ctrl-C
        code = EXIT_INTERRUPTED
    if code == EXIT_INTERRUPTED:
        return report_error(f"interrupted: the finished scenes are in {run.out / SWEEP_CSV}; run again to resume", code)
    return code


def configure_progress(args: argparse.Namespace) -> None:
    """Every group leader reports its own scenes: the "aspiration" logger speaks on rank 0
    only, which would show rank 0's share alone. -q and -v as for the rest."""
    configure(verbosity_level(args), all_ranks=True, name=progress_log.name)
