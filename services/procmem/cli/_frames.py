"""The flags that name a folder of real RGB-D images, shared by ``import frames`` and ``eval plane``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from procmem.errors import ConfigError

INTRINSICS = ("fx", "fy", "cx", "cy")


def _vector(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not three comma-separated numbers") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not three comma-separated numbers")
    return values


def add_frame_args(p: argparse.ArgumentParser) -> None:
    """DIR, ``--color``/``--depth`` globs, depth scale, intrinsics or camera file, poses or gravity."""
    p.add_argument("folder", type=Path, metavar="DIR")
    p.add_argument("--color", required=True, metavar="GLOB", help="colour images, relative to DIR")
    p.add_argument("--depth", required=True, metavar="GLOB", help="depth images or .npy, relative to DIR")
    p.add_argument("--depth-scale", type=float, metavar="UNITS_PER_METRE", help="depth units per metre")
    for name in INTRINSICS:
        p.add_argument(f"--{name}", type=float, help=f"intrinsic {name}, pixels")
    p.add_argument("--camera", type=Path, metavar="FILE", help="JSON camera file instead of the flags")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--pose", metavar="GLOB", help="camera-to-world transforms (world z up), relative to DIR"
    )
    where.add_argument("--gravity", type=_vector, metavar="X,Y,Z", help="gravity in the camera frame")
    p.add_argument("--swap-rb", action="store_true", help="colour files hold R and B swapped")


def camera_of(args: argparse.Namespace) -> Any:
    """The Camera of the flags over the ``--camera`` file (either may be partial)."""
    from procmem.recording.importers import Camera, read_camera

    given = {k: getattr(args, k) for k in INTRINSICS}
    scale = args.depth_scale
    if args.camera is not None:
        path = args.camera if args.camera.exists() or args.camera.is_absolute() else args.folder / args.camera
        cam = read_camera(path)
        given = {k: v if v is not None else getattr(cam, k) for k, v in given.items()}
        scale = scale if scale is not None else cam.depth_scale
    missing = [k for k, v in given.items() if v is None]
    if missing:
        raise ConfigError("intrinsics", None, f"give --{' --'.join(missing)} or --camera FILE")
    if not (given["fx"] > 0 and given["fy"] > 0) or (scale is not None and not scale > 0):
        raise ConfigError("intrinsics", given, "fx, fy and --depth-scale must be positive")
    return Camera(**given, depth_scale=scale)


def frame_files(args: argparse.Namespace, fps: float, frame_id: str = "camera") -> Any:
    """The checked ``FrameFiles`` of the flags."""
    from procmem.recording import importers

    return importers.frame_files(
        args.folder,
        args.color,
        args.depth,
        camera_of(args),
        fps,
        poses=args.pose,
        gravity=args.gravity,
        swap_rb=args.swap_rb,
        frame_id=frame_id,
    )
