"""glibc's allocator set for a Newton loop that factorises a sparse matrix every iteration.

MUMPS allocates its factor workspace (a few MB at the default mesh) afresh for each numeric
factorisation. Under glibc's defaults blocks that large are mapped and unmapped each time, and
freed heap is trimmed back to the system, so every factorisation pays again in page faults: the
elastic example's numeric factorisations took about 30% longer than with the thresholds below
(docs/design.md, "Cost of a run"). Raising them keeps the workspace in the heap between
iterations. Only the allocation changes, not a single number of the solve.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # mallopt parameters (malloc.h)
MMAP_THRESHOLD_BYTES = 32 << 20  # blocks below this come from the heap...
TRIM_THRESHOLD_BYTES = 128 << 20  # ...and this much free heap is kept for the next factorisation


@functools.cache
def steady_allocator() -> bool:
    """Set the thresholds once per process; False where the C library is not glibc."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mapped = mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
    return bool(mapped) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
