"""Logging: rank 0 speaks unless asked otherwise; the format is one short line per event."""

from __future__ import annotations

import logging
import sys

from mpi4py import MPI


def configure(level: int = logging.INFO, all_ranks: bool = False) -> None:
    comm = MPI.COMM_WORLD
    logger = logging.getLogger("aspiration")
    logger.handlers.clear()
    logger.propagate = False
    if comm.rank != 0 and not all_ranks:
        logger.addHandler(logging.NullHandler())
        logger.setLevel(logging.CRITICAL + 1)
        return
    handler = logging.StreamHandler(sys.stderr)
    prefix = f"[{comm.rank}] " if all_ranks and comm.size > 1 else ""
    handler.setFormatter(logging.Formatter(prefix + "%(message)s"))
    logger.addHandler(handler)
    logger.setLevel(level)
