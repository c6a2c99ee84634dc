"""Ctrl-C and SIGTERM ask a run to stop after the state it is solving (not inside PETSc)."""

from __future__ import annotations

import signal

_stop = {"requested": False}


def request_stop() -> None:
    """Ask the running continuation to stop after the state it is solving. Safe in a signal
    handler: raising there instead would surface inside PETSc's callbacks as a PETSc error."""
    _stop["requested"] = True


def stop_requested() -> bool:
    return _stop["requested"]


def clear_stop() -> None:
    _stop["requested"] = False


class StopOnSignals:
    """`with StopOnSignals() as stop:` Ctrl-C or SIGTERM asks the continuation to stop after its
    state (request_stop) and sets stop.asked; a second Ctrl-C raises KeyboardInterrupt at once.
    The previous handlers come back, and the request is cleared, on leaving."""

    def __init__(self):
        self.asked = False

    def __call__(self, signum, frame):
        if signum == signal.SIGINT and frame is not None and self.asked:
            raise KeyboardInterrupt  # a second Ctrl-C does not wait
        self.asked = True
        request_stop()

    def __enter__(self) -> StopOnSignals:
        self.previous = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        clear_stop()
