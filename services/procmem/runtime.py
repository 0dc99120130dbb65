"""Process set-up every procmem program shares: one numerics thread each, and a heap kept mapped.

Several processes share two cores, so each uses one BLAS/OpenMP thread and one OpenCV thread.

The heap is kept mapped: glibc shrinks a heap as soon as its top chunk is free, and in a procmem
process Zenoh's receive thread allocates every payload while the main thread frees it, so each
frame faulted its buffers back in (docs/bus.md has the measurement). A top pad of ``PAD_BYTES``
keeps that memory; resident memory only grows by what the process really used at its peak.
"""

from __future__ import annotations

import ctypes
import os
import threading
import time

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """One BLAS/OpenMP thread unless the environment says otherwise; before numpy is imported."""
    for var in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(var, "1")


def one_opencv_thread() -> None:
    """OpenCV's own thread pool off (several services share the cores)."""
    import cv2

    cv2.setNumThreads(1)


class Clock:
    """Time as pacing code sees it: the monotonic clock, the epoch clock, and waiting.

    Capture and replay pace by it, so tests can give them a ``FakeClock``-like stand-in and check
    deadlines exactly instead of against the wall clock of a loaded machine.
    """

    def monotonic_ns(self) -> int:
        return time.monotonic_ns()

    def time_ns(self) -> int:
        return time.time_ns()

    def wait(self, stop: threading.Event, seconds: float) -> bool:
        """Wait ``seconds`` or until ``stop`` is set; True if it was set."""
        return stop.wait(seconds)


SYSTEM_CLOCK = Clock()


PAD_BYTES = 64 << 20
MMAP_THRESHOLD_BYTES = 32 << 20
"""Blocks below this come from the heap: glibc's largest automatic threshold, fixed from the start
(setting any malloc parameter stops glibc from raising the threshold itself, and a 640x480
frame's buffers would then each be a fresh mmap)."""
_M_TOP_PAD, _M_MMAP_THRESHOLD = -2, -3  # glibc malloc.h


def keep_heap(pad_bytes: int = PAD_BYTES, mmap_threshold: int = MMAP_THRESHOLD_BYTES) -> bool:
    """Set glibc's ``M_TOP_PAD`` and ``M_MMAP_THRESHOLD``; False without glibc (musl, macOS)."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (AttributeError, OSError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, mmap_threshold) and mallopt(_M_TOP_PAD, pad_bytes))
