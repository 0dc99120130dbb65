"""Real RGB-D recordings as procmem Frames: the TUM RGB-D folder format and plain PNG pairs.

Both readers check every image before yielding its frame (missing, unreadable, wrong type or a
size that differs from the first frame: ``ConfigError`` naming the file), so a caller writing
them out can stop and delete its partial output. Scale and intrinsics travel in every Frame.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Sequence
from decimal import Decimal
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from procmem.adapters.frames import make_frame
from procmem.errors import ConfigError
from procmem.wire.messages import Frame

TUM_SCALE = 5000.0
"""TUM depth PNGs: 5000 units per metre."""
TUM_INTRINSICS: dict[str, tuple[float, float, float, float]] = {
    "fr1": (517.3, 516.5, 318.6, 255.3),
    "fr2": (520.9, 521.0, 325.1, 249.7),
    "fr3": (535.4, 539.2, 320.1, 247.6),
}
"""fx, fy, cx, cy of the TUM benchmark's three Kinects (its calibration page)."""
PAIRS_EPOCH_NS = 1_767_225_600_000_000_000
INTRINSICS_FILE = "intrinsics.json"
_PAIR_SUFFIXES = (("_rgb", "_depth"), ("-color", "-depth"), ("_color", "_depth"), ("", "_depth"))


def stamp_ns(text: str) -> int:
    """Epoch nanoseconds of a decimal seconds string, exactly (a float would round them)."""
    return int(Decimal(text).scaleb(9).to_integral_value())


def read_list(path: Path) -> list[tuple[float, str, int]]:
    """A TUM ``rgb.txt``/``depth.txt``: (seconds, file, epoch ns) of each ``timestamp filename``
    line (``#`` lines are comments)."""
    if not path.is_file():
        raise ConfigError("TUM folder", str(path.parent), f"{path.name} is missing")
    out = []
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        parts = line.split()
        try:
            out.append((float(parts[0]), parts[1], stamp_ns(parts[0])))
        except (ValueError, IndexError, ArithmeticError):
            raise ConfigError("TUM list", f"{path.name}:{number}", "expected 'timestamp filename'") from None
    return out


def associate(
    rgb: Sequence[tuple[Any, ...]], depth: Sequence[tuple[Any, ...]], max_difference: float
) -> list[tuple[int, int]]:
    """Pairs (rgb index, depth index) by nearest timestamp, each image used once, closest pairs first
    (as the benchmark's associate.py), returned in rgb time order."""
    if not rgb or not depth:
        return []
    ts = np.array([d[0] for d in depth])
    candidates: list[tuple[float, int, int]] = []
    for i, r in enumerate(rgb):
        diff = np.abs(ts - r[0])
        candidates.extend((float(diff[j]), i, int(j)) for j in np.flatnonzero(diff <= max_difference))
    used_rgb: set[int] = set()
    used_depth: set[int] = set()
    pairs = []
    for _, i, j in sorted(candidates):
        if i not in used_rgb and j not in used_depth:
            used_rgb.add(i)
            used_depth.add(j)
            pairs.append((i, j))
    return sorted(pairs)


def load_pair(
    colour_path: Path, depth_path: Path, size: tuple[int, int] | None
) -> tuple[np.ndarray, np.ndarray]:
    """(BGR uint8, depth uint16) of one pair, checked."""
    for p in (colour_path, depth_path):
        if not p.is_file():
            raise ConfigError("image", str(p), "is missing")
    bgr = cv2.imread(str(colour_path), cv2.IMREAD_COLOR)
    depth = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
    if bgr is None:
        raise ConfigError("image", str(colour_path), "cannot be read as an image")
    if depth is None:
        raise ConfigError("image", str(depth_path), "cannot be read as an image")
    if depth.ndim != 2 or depth.dtype != np.uint16:
        raise ConfigError(
            "depth image", str(depth_path), f"must be 16-bit single channel, is {depth.dtype} {depth.shape}"
        )
    if bgr.shape[:2] != depth.shape:
        raise ConfigError(
            "image pair",
            str(colour_path),
            f"colour {bgr.shape[1]}x{bgr.shape[0]} but depth {depth.shape[1]}x{depth.shape[0]}",
        )
    if size is not None and depth.shape != size:
        raise ConfigError(
            "image pair",
            str(colour_path),
            f"size {depth.shape[1]}x{depth.shape[0]} differs from the first frame's {size[1]}x{size[0]}",
        )
    return bgr, depth


def read_tum(folder: Path, camera: str = "fr2", max_difference: float = 0.02) -> Iterator[Frame]:
    """Frames of a TUM RGB-D sequence folder (``rgb.txt``, ``depth.txt``, ``rgb/``, ``depth/``)."""
    if not folder.is_dir():
        raise ConfigError("TUM folder", str(folder), "is not a directory")
    if camera not in TUM_INTRINSICS:
        raise ConfigError("camera", camera, f"use one of {', '.join(TUM_INTRINSICS)}")
    rgb, depth = read_list(folder / "rgb.txt"), read_list(folder / "depth.txt")
    pairs = associate(rgb, depth, max_difference)
    if not pairs:
        raise ConfigError("TUM folder", str(folder), f"no colour and depth images within {max_difference} s")
    fx, fy, cx, cy = TUM_INTRINSICS[camera]
    size = None
    for seq, (i, j) in enumerate(pairs):
        bgr, d = load_pair(folder / rgb[i][1], folder / depth[j][1], size)
        size = d.shape
        stamp = rgb[i][2]
        yield make_frame(
            seq=seq,
            stamp_ns=stamp,
            bgr=bgr,
            depth=d,
            depth_scale=TUM_SCALE,
            fx=fx,
            fy=fy,
            cx=cx,
            cy=cy,
            frame_id=f"tum_{camera}",
        )


def _natural(name: str) -> list[object]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def find_pairs(folder: Path) -> list[tuple[Path, Path]]:
    """Colour/depth PNGs named ``X_rgb.png``/``X_depth.png``, ``X-color.png``/``X-depth.png``,
    ``X_color.png``/``X_depth.png`` or ``X.png``/``X_depth.png``, in natural name order."""
    pngs = {p.name: p for p in folder.glob("*.png")}
    pairs: dict[str, tuple[Path, Path]] = {}
    for name in pngs:
        for colour_suffix, depth_suffix in _PAIR_SUFFIXES:
            stem = name[: -len(".png")]
            if colour_suffix and not stem.endswith(colour_suffix):
                continue
            if not colour_suffix and stem.endswith(tuple(s for pair in _PAIR_SUFFIXES for s in pair if s)):
                continue
            base = stem[: len(stem) - len(colour_suffix)]
            depth_name = f"{base}{depth_suffix}.png"
            if depth_name in pngs:
                pairs.setdefault(base, (pngs[name], pngs[depth_name]))
                break
    return [pairs[k] for k in sorted(pairs, key=_natural)]


def read_intrinsics(path: Path) -> tuple[float, float, float, float, float]:
    """(fx, fy, cx, cy, depth_scale) from a JSON object; depth_scale defaults to 1000 (mm)."""
    if not path.is_file():
        raise ConfigError("intrinsics", str(path), "is missing (JSON {fx, fy, cx, cy, depth_scale})")
    try:
        data = json.loads(path.read_text())
        values = [float(data[k]) for k in ("fx", "fy", "cx", "cy")]
        scale = float(data.get("depth_scale", 1000.0))
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigError(
            "intrinsics", str(path), f"needs numbers fx, fy, cx, cy (and depth_scale): {exc}"
        ) from None
    if values[0] <= 0 or values[1] <= 0 or scale <= 0:
        raise ConfigError("intrinsics", str(path), "fx, fy and depth_scale must be positive")
    return values[0], values[1], values[2], values[3], scale


def read_pairs(folder: Path, fps: float = 30.0, intrinsics: Path | None = None) -> Iterator[Frame]:
    """Frames of a folder of colour/depth PNG pairs with an ``intrinsics.json``; stamps are a fixed
    epoch + seq/fps (the files carry no time)."""
    if not folder.is_dir():
        raise ConfigError("pairs folder", str(folder), "is not a directory")
    fx, fy, cx, cy, scale = read_intrinsics(intrinsics or folder / INTRINSICS_FILE)
    pairs = find_pairs(folder)
    if not pairs:
        raise ConfigError(
            "pairs folder", str(folder), "has no colour/depth PNG pairs (X_rgb.png + X_depth.png, ...)"
        )
    size = None
    for seq, (colour, depth) in enumerate(pairs):
        bgr, d = load_pair(colour, depth, size)
        size = d.shape
        stamp = PAIRS_EPOCH_NS + round(seq * 1e9 / fps)
        yield make_frame(
            seq=seq,
            stamp_ns=stamp,
            bgr=bgr,
            depth=d,
            depth_scale=scale,
            fx=fx,
            fy=fy,
            cx=cx,
            cy=cy,
            frame_id="camera",
        )
