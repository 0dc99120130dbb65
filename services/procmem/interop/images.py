"""Frames <-> the raw image buffers ROS 2 and Foxglove messages carry. Pure: numpy and OpenCV only.

Conventions are ROS's (REP 118, sensor_msgs image encodings), which Foxglove shares: ``16UC1``
depth is in millimetres, ``32FC1`` depth in metres with NaN for no return, colour is ``rgb8`` or
``bgr8`` rows of ``step`` bytes (rows may be padded).
"""

from __future__ import annotations

import cv2
import numpy as np

from procmem.adapters.frames import frame_arrays
from procmem.wire.messages import Frame

MM_PER_M = 1000.0
"""16UC1 depth units per metre (REP 118)."""
COLOUR_ENCODINGS = ("rgb8", "bgr8")
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")
COMPRESSED_CODECS = ("jpeg", "png")


class Unsupported(Exception):
    """An image this importer does not read (the caller counts it by ``reason``)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def rgb8(frame: Frame) -> bytes:
    """The frame's colour as rgb8 bytes (bgr8 frames are converted)."""
    colour, _ = frame_arrays(frame)
    return (
        frame.color if frame.color_encoding == "rgb8" else cv2.cvtColor(colour, cv2.COLOR_BGR2RGB).tobytes()
    )


def depth_image(frame: Frame) -> tuple[str, int, bytes]:
    """(encoding, step, data) of the frame's depth: its own bytes as 16UC1 when they are millimetres,
    otherwise metres as 32FC1 (no rescaling to millimetres, which would lose precision)."""
    _, depth = frame_arrays(frame)
    if frame.depth_scale == MM_PER_M:
        return "16UC1", 2 * frame.width, frame.depth
    metres = depth.astype("<f4") / np.float32(frame.depth_scale)
    metres[depth == 0] = np.nan
    return "32FC1", 4 * frame.width, metres.tobytes()


PIXEL_BYTES = {"rgb8": 3, "bgr8": 3, "16UC1": 2, "mono16": 2, "32FC1": 4}


def check_size(encoding: str, height: int, width: int, step: int, nbytes: int) -> None:
    """ValueError when ``nbytes`` cannot hold the image (a damaged message); Unsupported encodings."""
    if encoding not in PIXEL_BYTES:
        raise Unsupported(f"encoding {encoding}")
    row = width * PIXEL_BYTES[encoding]
    if width <= 0 or height <= 0:
        raise ValueError(f"empty image {width}x{height}")
    if step < row or nbytes < step * (height - 1) + row:
        raise ValueError(f"{nbytes} bytes cannot hold {width}x{height} {encoding} rows of step {step}")


def _rows(encoding: str, height: int, width: int, step: int, data: bytes) -> np.ndarray:
    """The height x (width * pixel bytes) bytes of an image whose rows are ``step`` bytes apart."""
    check_size(encoding, height, width, step, len(data))
    row = width * PIXEL_BYTES[encoding]
    buf = np.frombuffer(data, np.uint8, count=step * (height - 1) + row)
    return np.lib.stride_tricks.as_strided(buf, (height, row), (step, 1))


def colour_from_raw(encoding: str, height: int, width: int, step: int, data: bytes) -> np.ndarray:
    """H x W x 3 uint8 in ``encoding``'s channel order (rgb8 or bgr8)."""
    if encoding not in COLOUR_ENCODINGS:
        raise Unsupported(f"colour encoding {encoding}")
    return np.ascontiguousarray(_rows(encoding, height, width, step, data)).reshape(height, width, 3)


def depth_from_raw(
    encoding: str, height: int, width: int, step: int, data: bytes, big_endian: bool, depth_scale: float
) -> np.ndarray:
    """H x W uint16 depth in ``depth_scale`` units per metre, 0 = no return.

    16UC1/mono16 values are taken as already being in those units (REP 118: millimetres, 1000);
    32FC1 metres are scaled and rounded, and NaN, infinite, non-positive or out-of-range values
    become 0.
    """
    if encoding in ("16UC1", "mono16"):
        rows = _rows(encoding, height, width, step, data)
        return np.ascontiguousarray(rows).view(">u2" if big_endian else "<u2").astype("<u2")
    if encoding == "32FC1":
        rows = _rows(encoding, height, width, step, data)
        metres = np.ascontiguousarray(rows).view(">f4" if big_endian else "<f4").astype(np.float64)
        units = np.rint(metres * depth_scale)
        ok = np.isfinite(units) & (units > 0) & (units <= np.iinfo(np.uint16).max)
        return np.where(ok, units, 0).astype("<u2")
    raise Unsupported(f"depth encoding {encoding}")


def codec_of(fmt: str) -> str:
    """The codec of a CompressedImage ``format`` ("jpeg", "rgb8; jpeg compressed bgr8", "png", ...)."""
    words = fmt.replace(";", " ").lower().split()
    for codec in COMPRESSED_CODECS:
        if codec in words or (codec == "jpeg" and "jpg" in words):
            return codec
    raise Unsupported(f"compressed format {fmt!r}" if fmt else "compressed format (empty)")


def colour_from_compressed(fmt: str, data: bytes) -> np.ndarray:
    """H x W x 3 uint8 BGR of a jpeg or png CompressedImage."""
    codec_of(fmt)
    if "compresseddepth" in fmt.lower().replace(" ", ""):
        raise Unsupported(f"compressed format {fmt!r} (a depth transport)")
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{len(data)} bytes do not decode as {codec_of(fmt)}")
    return bgr
