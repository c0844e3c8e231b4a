"""The C heap's large blocks as mappings of their own, so that a long run's memory stays flat.

glibc's ``malloc`` serves a block above its mmap threshold (128 kB at start) with a mapping of its
own, which ``free`` returns to the system. By default it then raises the threshold to the size of
each such block freed, up to 32 MB, so that later blocks of that size come from the heap instead,
where freed pieces leave holes that the next pieces only partly fill. A run reads and writes its
record a piece at a time (30,000 rows: 27 MB for the whole record's columns), and the heap grew
with the run: the estimators beside a 600 s ``paper`` run took the simulating process's private
memory from 246 to 337 MB over 20 pieces. With the threshold fixed at 1 MB (which also turns off
its adjustment) the same run went from 246 to 279 MB and stayed there.

``mallopt`` is glibc's; elsewhere (musl, macOS) this does nothing.

Arrow's own allocator (mimalloc, its default) keeps the pages a run's analysis frees for its next
allocations: ``mmtele run paper``'s analysing process peaked at 389 MB resident with it and at
322 MB with the C library's (Arrow's ``system`` pool), its simulating process at 379 and 372 MB.
So mmtele asks Arrow for the system pool, unless the user chose one (``ARROW_DEFAULT_MEMORY_POOL``)
or pyarrow was imported before mmtele and has its pool already.
"""

from __future__ import annotations

import ctypes
import os
import platform

M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter number for the mmap threshold (``malloc.h``)."""
MMAP_THRESHOLD = 1 << 20
"""Blocks from this size up [bytes] get a mapping of their own: well above the interpreter's
small objects, well below a record piece."""


def fix_mmap_threshold() -> bool:
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD` for this process; True if it was
    set (False off glibc, or if the C library refused)."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(None)
        return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD))
    except (OSError, AttributeError):
        return False


def prefer_system_arrow_pool() -> None:
    """Ask Arrow for the C library's allocator in this process and its children, unless the
    user named a pool; it takes effect if pyarrow is not imported yet."""
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")


__all__ = ["MMAP_THRESHOLD", "fix_mmap_threshold", "prefer_system_arrow_pool"]
