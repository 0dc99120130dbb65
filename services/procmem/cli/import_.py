"""``procmem import``: real RGB-D recordings into procmem MCAP files (frames on ``procmem/<ns>/frame``).

``tum`` reads the TUM RGB-D folder format (``rgb.txt``, ``depth.txt``, ``rgb/``, ``depth/``;
depth 5000 units per metre; colour and depth associated by nearest timestamp, at most
``--max-difference`` seconds apart; intrinsics of the fr1, fr2 or fr3 Kinect). ``pairs`` reads
a folder of PNG pairs (``X_rgb.png``+``X_depth.png``, ``X-color.png``+``X-depth.png``,
``X_color.png``+``X_depth.png`` or ``X.png``+``X_depth.png``) with ``intrinsics.json``:
``{"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "depth_scale": 1000}``.

Examples::

    procmem import tum rgbd_dataset_freiburg2_desk -o desk.mcap
    procmem import tum rgbd_dataset_freiburg1_xyz --camera fr1 -o xyz.mcap
    procmem import pairs ../shared/data/pcl-kinect --intrinsics pcl.json -o pcl.mcap
    procmem replay desk.mcap
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "import",
        help="import real RGB-D recordings (TUM folders, PNG pairs) into MCAP",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    kinds = p.add_subparsers(dest="import_kind", metavar="FORMAT", required=True)
    tum = kinds.add_parser("tum", help="a TUM RGB-D sequence folder")
    tum.add_argument("folder", type=Path)
    tum.add_argument("--camera", default="fr2", choices=("fr1", "fr2", "fr3"), help="Kinect intrinsics (fr2)")
    tum.add_argument("--max-difference", type=float, default=0.02, help="association tolerance, s")
    pairs = kinds.add_parser("pairs", help="a folder of colour/depth PNG pairs with intrinsics.json")
    pairs.add_argument("folder", type=Path)
    pairs.add_argument(
        "--intrinsics", type=Path, help="JSON {fx, fy, cx, cy, depth_scale} (FOLDER/intrinsics.json)"
    )
    pairs.add_argument("--fps", type=float, default=30.0, help="frame rate the stamps are spaced at")
    for q in (tum, pairs):
        q.add_argument("-o", "--out", type=Path, required=True, help="output .mcap file")
        q.add_argument("--namespace", default="default", help="key namespace inside the file")
        q.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import itertools

    from procmem.errors import ConfigError, RecordingError
    from procmem.recording import importers
    from procmem.recording.writer import RecordingWriter
    from procmem.wire import keys

    if args.import_kind == "tum":
        frames = importers.read_tum(args.folder, args.camera, args.max_difference)
    else:
        if not args.fps > 0:
            raise ConfigError("fps", args.fps, "must be positive")
        frames = importers.read_pairs(args.folder, args.fps, args.intrinsics)
    key = keys.FRAME.key(keys.resolve_namespace(args.namespace))
    out: Path = args.out
    tmp = out.with_name(f".{out.name}.partial")
    n = 0
    try:
        first = next(frames)  # validate the input before creating any file
        with RecordingWriter(tmp) as writer:
            for frame in itertools.chain([first], frames):
                writer.write_message(key, frame, log_time_ns=frame.stamp_ns)
                n += 1
        tmp.replace(out)
    except OSError as exc:
        raise RecordingError(f"cannot write {out}: {exc.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)
    print(f"{out}: {n} frames from {args.folder}")
    return 0
