"""Logging: rank 0 speaks unless asked otherwise; the format is one short line per event."""

from __future__ import annotations

import logging
import sys
from typing import TYPE_CHECKING

from mpi4py import MPI

if TYPE_CHECKING:
    import argparse


def verbosity_level(args: argparse.Namespace) -> int:
    """The level -v (debug) and -q (errors only) ask for; info otherwise."""
    if getattr(args, "verbose", False):
        return logging.DEBUG
    return logging.ERROR if getattr(args, "quiet", False) else logging.INFO


def configure(level: int = logging.INFO, all_ranks: bool = False, name: str = "aspiration") -> None:
    """One stderr line per record of logger `name`: on rank 0 only, or on every rank with a
    "[rank] " prefix (all_ranks)."""
    comm = MPI.COMM_WORLD
    logger = logging.getLogger(name)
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


class WarningTally(logging.Handler):
    """`with WarningTally() as tally:` counts the distinct warnings the "aspiration" logger emits
    inside the block, also under -q (the console still shows only what its level lets through),
    so that summaries can count them and the end of a run can repeat them."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.counts: dict[str, int] = {}

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        self.counts[message] = self.counts.get(message, 0) + 1

    def __enter__(self) -> WarningTally:
        logger = logging.getLogger("aspiration")
        self._level = logger.level
        self._handler_levels = {h: h.level for h in logger.handlers}
        if logger.level <= logging.CRITICAL:  # a silenced rank (above CRITICAL) writes no summary
            # warnings reach this handler; the others keep showing only what the logger's level showed
            for handler in logger.handlers:
                handler.setLevel(max(handler.level, logger.level))
            logger.setLevel(min(logger.level or logging.WARNING, logging.WARNING))
        logger.addHandler(self)
        return self

    def __exit__(self, *exc) -> None:
        logger = logging.getLogger("aspiration")
        logger.removeHandler(self)
        for handler, level in self._handler_levels.items():
            handler.setLevel(level)
        logger.setLevel(self._level)

    def as_list(self) -> list[dict]:
        return [{"message": message, "count": count} for message, count in self.counts.items()]

    def repeat(self, what: str) -> None:
        """The warnings once more, at the end, where they are not lost among progress lines."""
        if not self.counts:
            return
        total = sum(self.counts.values())
        log = logging.getLogger("aspiration")
        log.warning("%d warning%s during %s (counted in its summary):", total, "s"[total == 1 :], what)
        for message, count in self.counts.items():
            log.warning("  %s%s", message, f" ({count} times)" if count > 1 else "")
