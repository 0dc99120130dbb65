"""``procmem import``: real RGB-D recordings into procmem MCAP files (frames on ``procmem/<ns>/frame``).

``frames`` reads any folder of colour and depth images: ``--color`` and ``--depth`` are globs
relative to DIR (``**`` recurses), paired in natural sorted order (``2`` before ``10``). Colour is
JPEG, PNG or TIFF (``--swap-rb`` for files that hold an RGB array saved as BGR); depth is a
16-bit image or ``.npy`` array in ``--depth-scale`` units per metre (required for integer depth:
1000 for mm, 5000 for TUM), or a float ``.npy`` array in metres (stored as mm). Intrinsics come
from ``--fx --fy --cx --cy`` or a ``--camera`` JSON file (``{fx, fy, cx, cy[, depth_scale]}``,
UCN's ``camera_params.json``, autolab's ``.intr`` or a 3x3 ``K``; a path, or a name inside DIR);
flags win over the file. Stamps are a fixed epoch + seq / ``--fps``. Gravity, when the source
knows it: ``--pose GLOB`` (camera-to-world transforms, world z up: ``.npz`` with ``RT_camera``,
``.npy``, text, autolab ``.tf``; one file for a fixed camera) or ``--gravity X,Y,Z`` in the
camera frame. ``--task NAME`` writes the recording as a demonstration of NAME (``start`` and
``end`` marks around the frames); without it the recording is a cue (a ``reset`` mark first).

``tum`` reads the TUM RGB-D folder format (``rgb.txt``, ``depth.txt``, ``rgb/``, ``depth/``;
depth 5000 units per metre; colour and depth associated by nearest timestamp, at most
``--max-difference`` seconds apart; intrinsics of the fr1, fr2 or fr3 Kinect). ``pairs`` reads
a folder of PNG pairs (``X_rgb.png``+``X_depth.png``, ``X-color.png``+``X-depth.png``,
``X_color.png``+``X_depth.png`` or ``X.png``+``X_depth.png``) with ``intrinsics.json``:
``{"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "depth_scale": 1000}``.

``rosbag2`` reads a ROS 2 bag in MCAP storage (a file or a bag folder; needs ``procmem[ros2]``,
no ROS install): colour ``sensor_msgs/msg/Image`` (rgb8, bgr8) or ``CompressedImage`` (jpeg,
png), registered depth ``Image`` (16UC1 millimetres, 32FC1 metres), intrinsics from a
``CameraInfo`` topic or ``--fx --fy --cx --cy``. Header stamps become frame stamps, colour and
depth are paired by stamp within ``--max-difference`` seconds, and what is left out is reported,
one line per kind. ``--task NAME`` makes it a demonstration of NAME; without it, a cue.

A glob that matches nothing, colour and depth counts or sizes that disagree, an unreadable
image: one line naming it, exit status 1, and no output file.

Examples::

    procmem import frames ../shared/data/hrt1-pickplace/task_1_4s --color 'rgb/*.jpg' \\
        --depth 'depth/*.png' --depth-scale 1000 --fx 574.05 --fy 574.05 --cx 319.5 --cy 239.5 \\
        --fps 10 --pose 'pose/*.npz' --task sort-toys -o task1.mcap
    procmem import frames ../shared/data/ucn-tabletop --color '*-color.png' --depth '*-depth.png' \\
        --depth-scale 1000 --camera camera_params.json --fps 1 -o ucn.mcap
    procmem import tum rgbd_dataset_freiburg2_desk -o desk.mcap
    procmem import tum rgbd_dataset_freiburg1_xyz --camera fr1 -o xyz.mcap
    procmem import pairs ../shared/data/pcl-kinect --intrinsics pcl.json -o pcl.mcap
    procmem import rosbag2 realsense.mcap -o demo.mcap --color /camera/color/image_raw \\
        --depth /camera/aligned_depth_to_color/image_raw --camera-info /camera/color/camera_info
    procmem replay desk.mcap
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from procmem.cli._frames import INTRINSICS, add_frame_args, frame_files
from procmem.errors import ConfigError


def register(sub: Any) -> None:
    p = sub.add_parser(
        "import",
        help="import real RGB-D recordings (image folders, TUM folders, PNG pairs) into MCAP",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    kinds = p.add_subparsers(dest="import_kind", metavar="FORMAT", required=True)
    frames = kinds.add_parser("frames", help="any folder of colour and depth images (globs)")
    add_frame_args(frames)
    frames.add_argument("--fps", type=float, required=True, help="frame rate the stamps are spaced at")
    frames.add_argument("--task", metavar="NAME", help="a demonstration of NAME (default: a cue)")
    frames.add_argument("--frame-id", default="camera", help="camera frame name (camera)")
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
    bag = kinds.add_parser("rosbag2", help="a ROS 2 bag (MCAP storage): colour, aligned depth, camera info")
    bag.add_argument("bag", type=Path, metavar="BAG", help="a .mcap bag file or a rosbag2 folder of them")
    bag.add_argument("--color", required=True, metavar="TOPIC", help="colour Image or CompressedImage topic")
    bag.add_argument(
        "--depth", required=True, metavar="TOPIC", help="depth Image topic, registered to colour"
    )
    bag.add_argument("--camera-info", metavar="TOPIC", help="CameraInfo topic of the colour camera")
    for name in INTRINSICS:
        bag.add_argument(f"--{name}", type=float, help="intrinsics in pixels, instead of --camera-info")
    bag.add_argument(
        "--depth-scale",
        type=float,
        default=1000.0,
        help="depth units per metre of the output (and of 16UC1 input)",
    )
    bag.add_argument("--max-difference", type=float, default=0.02, help="colour/depth pairing tolerance, s")
    bag.add_argument("--task", metavar="NAME", help="the task demonstrated (default: a cue named after BAG)")
    for q in (frames, tum, pairs, bag):
        q.add_argument("-o", "--out", type=Path, required=True, help="output .mcap file")
        q.add_argument("--namespace", default="default", help="key namespace inside the file")
        q.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from procmem import settings
    from procmem.recording import importers

    namespace = settings.namespace(args.namespace)
    task, demonstration = None, False
    if args.import_kind == "rosbag2":
        return run_rosbag2(args, namespace)
    if args.import_kind == "frames":
        frames = importers.read_frames(frame_files(args, args.fps, args.frame_id))
        task, demonstration = (args.task, True) if args.task else (args.folder.resolve().name, False)
    elif args.import_kind == "tum":
        frames = importers.read_tum(args.folder, args.camera, args.max_difference)
    else:
        if not args.fps > 0:
            raise ConfigError("fps", args.fps, "must be positive")
        frames = importers.read_pairs(args.folder, args.fps, args.intrinsics)
    n = importers.write_frames(args.out, frames, namespace=namespace, task=task, demonstration=demonstration)
    kind = f"a demonstration of {task}" if demonstration else "a cue" if task is not None else "frames"
    print(f"{args.out}: {n} frames from {args.folder} ({kind})")
    return 0


def run_rosbag2(args: argparse.Namespace, namespace: str) -> int:
    import itertools

    from procmem.errors import RecordingError
    from procmem.interop.rosbag2 import BagTopics, Report, read_bag
    from procmem.recording import importers

    given = [getattr(args, n) for n in INTRINSICS]
    flags = [v for v in given if v is not None]
    if (args.camera_info and flags) or (not args.camera_info and len(flags) != len(given)):
        raise ConfigError("intrinsics", flags, "give --camera-info TOPIC, or all of --fx --fy --cx --cy")
    report = Report()
    frames = read_bag(
        args.bag,
        BagTopics(args.color, args.depth, args.camera_info),
        report,
        intrinsics=None if args.camera_info else (given[0], given[1], given[2], given[3]),
        depth_scale=args.depth_scale,
        max_difference_s=args.max_difference,
    )
    first = next(frames, None)
    if first is None:
        why = "; ".join(report.lines()) or "no messages on the colour or depth topic"
        raise RecordingError(f"{args.bag}: no frames ({why})")
    task = args.task or args.bag.resolve().stem
    n = importers.write_frames(
        args.out,
        itertools.chain([first], frames),
        namespace=namespace,
        task=task,
        demonstration=bool(args.task),
    )
    kind = f"a demonstration of {task}" if args.task else "a cue"
    print(
        f"{args.out}: {n} frames from {args.bag} ({kind}; {report.colour} colour, {report.depth} depth images)"
    )
    for line in report.lines():
        print(f"  {line}")
    return 0
