"""The allocator thresholds of aspiration.solver.allocator: set on glibc, once per process."""

from __future__ import annotations

import platform

import pytest

from aspiration.solver.allocator import steady_allocator


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_the_thresholds_are_set_on_glibc():
    steady_allocator.cache_clear()
    assert steady_allocator()  # mallopt returned 1 for both
    assert steady_allocator.cache_info().misses == 1
    assert steady_allocator() and steady_allocator.cache_info().hits == 1
