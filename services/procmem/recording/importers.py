"""Real RGB-D recordings as procmem Frames: any folder of colour and depth images (``read_frames``),
the TUM RGB-D folder format and plain PNG pairs.

Every reader checks each image before yielding its frame (missing, unreadable, wrong type or a
size that differs from the first frame: ``ConfigError`` naming the file), so a caller writing
them out can stop and delete its partial output. Scale, intrinsics and (when the source has
camera poses) gravity travel in every Frame.
"""

from __future__ import annotations

import itertools
import json
import re
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from procmem.adapters.frames import make_frame
from procmem.errors import ConfigError
from procmem.wire import keys
from procmem.wire.messages import DemoCommand, DemoControl, Frame

TUM_SCALE = 5000.0
"""TUM depth PNGs: 5000 units per metre."""
TUM_INTRINSICS: dict[str, tuple[float, float, float, float]] = {
    "fr1": (517.3, 516.5, 318.6, 255.3),
    "fr2": (520.9, 521.0, 325.1, 249.7),
    "fr3": (535.4, 539.2, 320.1, 247.6),
}
"""fx, fy, cx, cy of the TUM benchmark's three Kinects (its calibration page)."""
PAIRS_EPOCH_NS = 1_767_225_600_000_000_000
"""First stamp of frames whose files carry no time (2026-01-01T00:00Z); later ones are seq/fps on."""
MM_PER_METRE = 1000.0
"""Depth units of the pairs folders' intrinsics.json when it names none, and of imported metric depth."""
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


@dataclass(frozen=True, slots=True)
class Camera:
    """Pinhole intrinsics in pixels and, when the file gives it, the depth images' units per metre."""

    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale: float | None = None


_CAMERA_KEYS = (("fx", "fy", "cx", "cy"), ("fx", "fy", "x_offset", "y_offset"), ("_fx", "_fy", "_cx", "_cy"))
"""Names of fx, fy, cx, cy in camera files: procmem's, UCN's camera_params.json, autolab's .intr."""


def read_camera(path: Path) -> Camera:
    """Intrinsics from a JSON camera file: ``{fx, fy, cx, cy[, depth_scale]}``, UCN's
    ``camera_params.json`` (``x_offset``/``y_offset``), autolab's ``.intr`` (``_fx`` ...) or a 3x3
    ``K`` matrix (nested or row-major flat)."""
    if not path.is_file():
        raise ConfigError("camera file", str(path), "is missing (JSON {fx, fy, cx, cy[, depth_scale]})")
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            raise TypeError("not a JSON object")
        names = next((n for n in _CAMERA_KEYS if all(k in data for k in n)), None)
        if names is not None:
            fx, fy, cx, cy = (float(data[k]) for k in names)
        else:
            k = np.asarray(data["K"], np.float64).reshape(3, 3)
            fx, fy, cx, cy = float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2])
        scale = float(data["depth_scale"]) if "depth_scale" in data else None
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigError(
            "camera file",
            str(path),
            f"needs numbers fx, fy, cx, cy (or a 3x3 K) and optionally depth_scale: {exc}",
        ) from None
    if fx <= 0 or fy <= 0 or (scale is not None and scale <= 0):
        raise ConfigError("camera file", str(path), "fx, fy and depth_scale must be positive")
    return Camera(fx, fy, cx, cy, scale)


def read_pairs(folder: Path, fps: float = 30.0, intrinsics: Path | None = None) -> Iterator[Frame]:
    """Frames of a folder of colour/depth PNG pairs with an ``intrinsics.json``; stamps are a fixed
    epoch + seq/fps (the files carry no time)."""
    if not folder.is_dir():
        raise ConfigError("pairs folder", str(folder), "is not a directory")
    camera = read_camera(intrinsics or folder / INTRINSICS_FILE)
    fx, fy, cx, cy, scale = camera.fx, camera.fy, camera.cx, camera.cy, camera.depth_scale or MM_PER_METRE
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


def natural_key(path: Path) -> list[object]:
    """Sort key of a path that orders ``frame_2`` before ``frame_10`` (zero-padded names sort as
    plain text does)."""
    return _natural(path.as_posix())


def match(folder: Path, pattern: str, flag: str) -> list[Path]:
    """Files under ``folder`` matching the glob ``pattern`` (``**`` recurses), in natural order."""
    if Path(pattern).is_absolute():
        raise ConfigError(flag, pattern, f"is a glob relative to {folder}, not an absolute path")
    files = [p for p in folder.glob(pattern) if p.is_file()]
    if not files:
        raise ConfigError(flag, pattern, f"matches no file in {folder}")
    return sorted(files, key=lambda p: natural_key(p.relative_to(folder)))


def load_colour(path: Path, swap_rb: bool) -> np.ndarray:
    """BGR uint8 of a JPEG/PNG/TIFF (grey and 16-bit images converted); ``swap_rb`` for files that
    hold an RGB array written as if it were BGR."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ConfigError("colour image", str(path), "cannot be read as an image")
    return np.ascontiguousarray(bgr[..., ::-1]) if swap_rb else bgr


def load_depth(path: Path, units_per_metre: float | None) -> tuple[np.ndarray, float]:
    """(uint16 depth, its units per metre) of a 16-bit image or a ``.npy`` array.

    A 16-bit image (or integer array) is kept as it is, in ``units_per_metre`` (which it needs);
    a float array is in metres unless ``units_per_metre`` says otherwise and is stored in
    millimetres, non-finite or non-positive values as 0 (no return).
    """
    if path.suffix.lower() == ".npy":
        try:
            raw = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise ConfigError("depth array", str(path), f"cannot be read: {exc}") from None
    else:
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise ConfigError("depth image", str(path), "cannot be read as an image")
    raw = raw.reshape(raw.shape[:2]) if raw.ndim == 3 and raw.shape[2] == 1 else raw
    if raw.ndim != 2:
        raise ConfigError("depth image", str(path), f"must have one channel, has shape {raw.shape}")
    if raw.dtype.kind == "f":
        scale = units_per_metre or 1.0
        metres = raw.astype(np.float64) / scale
        metres[~np.isfinite(metres) | (metres <= 0)] = 0.0
        mm = np.rint(metres * MM_PER_METRE)
        if mm.max(initial=0) > np.iinfo(np.uint16).max:
            raise ConfigError(
                "depth array", str(path), f"holds depths beyond {np.iinfo(np.uint16).max / 1000} m"
            )
        return mm.astype(np.uint16), MM_PER_METRE
    in_range = (
        raw.dtype.kind in "iu" and raw.min(initial=0) >= 0 and raw.max(initial=0) <= np.iinfo(np.uint16).max
    )
    if raw.dtype != np.uint16 and not (path.suffix.lower() == ".npy" and in_range):
        raise ConfigError(
            "depth image", str(path), f"must be 16-bit unsigned or float metres, is {raw.dtype}"
        )
    if units_per_metre is None:
        raise ConfigError(
            "depth image",
            str(path),
            "is integer depth: give --depth-scale (units per metre: 1000 for mm, 5000 for TUM)",
        )
    return raw.astype(np.uint16), units_per_metre


def gravity_of_pose(pose: np.ndarray) -> list[float]:
    """Gravity in the camera frame from a camera-to-world transform (4x4 or 3x4) whose world z
    axis points up (ROS REP 103): the world's -z in camera coordinates, R^T (0, 0, -1)."""
    rotation = np.asarray(pose, np.float64)[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-3):
        raise ValueError("its rotation is not orthonormal")
    down = -rotation[2]
    return [float(v) for v in down / np.linalg.norm(down)]


def load_pose(path: Path) -> np.ndarray:
    """A camera-to-world transform from ``.npz`` (array ``RT_camera``, or its only 4x4/3x4
    array), ``.npy``, an autolab ``.tf`` (from, to, translation, rotation rows) or text."""
    try:
        if path.suffix.lower() == ".npz":
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
            poses = [a for a in arrays.values() if a.shape in ((4, 4), (3, 4))]
            pose = arrays.get("RT_camera", poses[0] if len(poses) == 1 else None)
            if pose is None:
                raise ValueError(f"has no array RT_camera and {len(poses)} 4x4 arrays")
        elif path.suffix.lower() == ".npy":
            pose = np.load(path, allow_pickle=False)
        elif path.suffix.lower() == ".tf":
            rows = path.read_text().split("\n")[2:6]
            t, r = np.array(rows[0].split(), float), np.array(" ".join(rows[1:]).split(), float).reshape(3, 3)
            pose = np.hstack([r, t[:, None]])
        else:
            pose = np.loadtxt(path, ndmin=2)
        pose = np.asarray(pose, np.float64)
        if pose.size in (12, 16) and pose.ndim != 2:
            pose = pose.reshape(-1, 4)
        if pose.shape not in ((4, 4), (3, 4)):
            raise ValueError(f"is {pose.shape}, not a 4x4 or 3x4 transform")
        return pose
    except (OSError, ValueError, IndexError, EOFError, zipfile.BadZipFile) as exc:
        raise ConfigError(
            "pose file", str(path), f"cannot be read as a camera-to-world transform: {exc}"
        ) from None


@dataclass(frozen=True, slots=True)
class FrameFiles:
    """What ``read_frames`` reads: files paired in natural order, and how to interpret them."""

    colour: list[Path]
    depth: list[Path]
    camera: Camera
    fps: float
    poses: list[Path] | None = None
    """Camera-to-world transforms: one per frame, or one for all (a fixed camera)."""
    gravity: list[float] | None = None
    """A fixed gravity direction in the camera frame, when there are no poses."""
    swap_rb: bool = False
    frame_id: str = "camera"
    start_ns: int = PAIRS_EPOCH_NS


def frame_files(
    folder: Path,
    colour: str,
    depth: str,
    camera: Camera,
    fps: float,
    *,
    poses: str | None = None,
    gravity: Sequence[float] | None = None,
    swap_rb: bool = False,
    frame_id: str = "camera",
) -> FrameFiles:
    """Match and check the globs (relative to ``folder``): the same number of colour and depth
    files (and of poses, unless one pose serves every frame)."""
    if not folder.is_dir():
        raise ConfigError("frames folder", str(folder), "is not a directory")
    if not fps > 0:
        raise ConfigError("fps", fps, "must be positive")
    colours, depths = match(folder, colour, "--color"), match(folder, depth, "--depth")
    if len(colours) != len(depths):
        raise ConfigError(
            "--color/--depth", (colour, depth), f"match {len(colours)} colour but {len(depths)} depth files"
        )
    pose_files = match(folder, poses, "--pose") if poses is not None else None
    if pose_files is not None and len(pose_files) not in (1, len(colours)):
        raise ConfigError("--pose", poses, f"matches {len(pose_files)} files for {len(colours)} frames")
    if gravity is not None:
        g = np.asarray(gravity, np.float64)
        if g.shape != (3,) or not np.isfinite(g).all() or not np.linalg.norm(g) > 0:
            raise ConfigError("--gravity", list(gravity), "needs three numbers, not all zero")
        gravity = [float(v) for v in g / np.linalg.norm(g)]
    return FrameFiles(
        colours,
        depths,
        camera,
        fps,
        pose_files,
        None if gravity is None else list(gravity),
        swap_rb,
        frame_id,
    )


def read_frames(files: FrameFiles) -> Iterator[Frame]:
    """Frames of ``files``, each checked as it is read; stamps are ``start_ns`` + seq/fps."""
    size = None
    fixed = None if files.poses is None or len(files.poses) > 1 else files.poses[0]
    gravity = files.gravity
    for seq, (colour, depth) in enumerate(zip(files.colour, files.depth, strict=True)):
        bgr = load_colour(colour, files.swap_rb)
        d, scale = load_depth(depth, files.camera.depth_scale)
        if bgr.shape[:2] != d.shape:
            raise ConfigError(
                "image pair",
                f"{colour.name} / {depth.name}",
                f"colour {bgr.shape[1]}x{bgr.shape[0]} but depth {d.shape[1]}x{d.shape[0]}",
            )
        if size is not None and d.shape != size:
            raise ConfigError(
                "image pair",
                str(colour),
                f"size {d.shape[1]}x{d.shape[0]} differs from the first frame's {size[1]}x{size[0]}",
            )
        size = d.shape
        if files.poses is not None and (fixed is None or seq == 0):
            pose_path = fixed or files.poses[seq]
            try:
                gravity = gravity_of_pose(load_pose(pose_path))
            except ValueError as exc:
                raise ConfigError("pose file", str(pose_path), str(exc)) from None
        c = files.camera
        yield make_frame(
            seq=seq,
            stamp_ns=files.start_ns + round(seq * 1e9 / files.fps),
            bgr=bgr,
            depth=d,
            depth_scale=scale,
            fx=c.fx,
            fy=c.fy,
            cx=c.cx,
            cy=c.cy,
            frame_id=files.frame_id,
            gravity=gravity,
        )


def opening_mark(task: str, demonstration: bool, first: Frame) -> DemoControl:
    """The mark before the first frame: ``start`` of a demonstration of ``task``, or ``reset``
    before a cue (``task`` then only names it)."""
    command: DemoCommand = "start" if demonstration else "reset"
    return DemoControl(seq=0, stamp_ns=first.stamp_ns - 1, command=command, task=task, frame_seq=-1)


def closing_mark(task: str, last: Frame) -> DemoControl:
    """The ``end`` of a demonstration, after its last frame."""
    return DemoControl(seq=1, stamp_ns=last.stamp_ns + 1, command="end", task=task, frame_seq=last.seq)


def write_frames(
    out: Path,
    frames: Iterable[Frame],
    *,
    namespace: str,
    task: str | None = None,
    demonstration: bool = False,
) -> int:
    """Write ``frames`` into ``out`` (with ``task``: after an opening mark, and for a
    demonstration before its end mark); returns the frame count.

    The input is checked before any file exists (the first frame is read first), and the file is
    written under a temporary name and renamed, so bad input or a failure midway leaves nothing.
    """
    from procmem.recording.writer import finished_output

    frame_key, control_key = keys.FRAME.key(namespace), keys.DEMO_CONTROL.key(namespace)
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise ConfigError("frames", str(out), "the input holds no frames")
    n = 0
    with finished_output(out) as writer:
        if task is not None:
            mark = opening_mark(task, demonstration, first)
            writer.write_message(control_key, mark, log_time_ns=mark.stamp_ns)
        last = first
        for last in itertools.chain([first], it):
            writer.write_message(frame_key, last, log_time_ns=last.stamp_ns)
            n += 1
        if task is not None and demonstration:
            mark = closing_mark(task, last)
            writer.write_message(control_key, mark, log_time_ns=mark.stamp_ns)
    return n
