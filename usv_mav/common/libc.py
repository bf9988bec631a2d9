"""The C library, for the few calls Python's ``os`` and ``socket`` cannot make: ``connect`` to ``AF_UNSPEC``
(usv_mav.mavlink.link) and ``mlockall`` (usv_mav.common.scheduling)."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools


@functools.cache
def load_libc() -> ctypes.CDLL | None:
    """The process's C library with ``errno`` kept for ``ctypes.get_errno``, or None where it cannot be loaded."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    except OSError:
        return None
