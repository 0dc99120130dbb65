"""Keep freed heap memory mapped, so a process does not fault its frame buffers in afresh each frame.

glibc shrinks a heap as soon as its top chunk is free. In a procmem process Zenoh's receive thread
allocates every payload and the main thread frees it, and each 320x240 frame then faulted its
buffers and temporaries back in: about 1000 page faults per frame in segmentation, +30 % of its
CPU time (the same code in a single-threaded loop had none). A top pad of ``PAD_BYTES`` keeps that
memory; resident memory only grows by what the process really used at its peak.
"""

from __future__ import annotations

import ctypes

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
