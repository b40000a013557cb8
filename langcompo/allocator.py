"""glibc ``malloc`` settings for the many large, short-lived tensors of the latent search.

The search allocates activations of tens of megabytes ([P, G, width] floats) on every scoring call.
Under glibc's defaults such blocks are served by ``mmap`` and returned to the kernel on ``free``, so
every call faults its pages in afresh, which on this toolkit's 2-core reference host made the scorer's
bias copies run at under 2 GB/s. :func:`keep_freed_memory` raises the mmap and trim thresholds once
per process, so freed blocks stay in the heap and are reused. It changes no number, only where the
memory comes from; elsewhere than glibc (macOS, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

# mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD = 32 * 1024 * 1024  # glibc's upper limit for M_MMAP_THRESHOLD on 64-bit
TRIM_THRESHOLD = 256 * 1024 * 1024  # freed heap memory kept for reuse before it is returned

_done = False


def keep_freed_memory() -> bool:
    """Keep freed blocks under 32 MiB in the heap (once per process). True where glibc took it."""
    global _done
    if _done:
        return True
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        mallopt = libc.mallopt if libc is not None else None
    except (OSError, AttributeError):
        mallopt = None
    if mallopt is None:
        return False
    mmap_set = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD))
    _done = mmap_set and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _done
