"""``procmem export foxglove|ros2 IN.mcap -o OUT.mcap``: a recording for Foxglove or ROS 2 tools.

``foxglove`` (needs ``procmem[foxglove]``) keeps every original channel byte for byte and adds
twins in Foxglove's well-known schemas under ``/procmem/<ns>/``: ``color`` and ``depth``
(RawImage rgb8 and 16UC1), ``calibration``, ``hypotheses`` and ``labels`` (ImageAnnotations),
``log`` (one line per execution, recognised task, learned procedure and demonstration mark) and
JSON ``execution``, ``task/recognized``, ``procedure/learned``; open the file in Foxglove with
the layout in docs/foxglove-layout.json. ``ros2`` (needs ``procmem[ros2]``) writes a ROS 2 bag:
``/procmem/<ns>/color/image_raw``, ``depth/image_raw`` and their ``camera_info``
(sensor_msgs/msg/Image, CameraInfo), and ``demo/control``, ``execution``, ``task/recognized``,
``procedure/learned`` as std_msgs/msg/String JSON, for ``ros2 bag play`` and Rerun. ``layout``
writes the Foxglove layout for a namespace's twins (docs/foxglove-layout.json is ``default``'s).

Examples::

    procmem export foxglove recordings/cue/pour-bottle-cue3.mcap -o /tmp/pour-foxglove.mcap
    procmem export ros2 recordings/cue/pour-bottle-cue3.mcap -o /tmp/pour-ros2.mcap
    ros2 bag play /tmp/pour-ros2.mcap          # on a machine with ROS 2
    procmem export layout -o /tmp/lab-layout.json --namespace lab
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "export",
        help="write a recording for Foxglove (twin channels) or as a ROS 2 bag",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    kinds = p.add_subparsers(dest="export_kind", metavar="FORMAT", required=True)
    for name, text in (
        ("foxglove", "the recording plus Foxglove twin channels (procmem[foxglove])"),
        ("ros2", "a ROS 2 bag: sensor_msgs Image + CameraInfo, std_msgs String (procmem[ros2])"),
    ):
        q = kinds.add_parser(name, help=text)
        q.add_argument("input", type=Path, metavar="IN.mcap", help="a procmem recording")
        q.add_argument("-o", "--out", type=Path, required=True, metavar="OUT.mcap", help="file to write")
        q.set_defaults(func=run)
    q = kinds.add_parser("layout", help="the Foxglove layout for a namespace's twins (procmem[foxglove])")
    q.add_argument("-o", "--out", type=Path, required=True, metavar="LAYOUT.json", help="file to write")
    q.add_argument("-n", "--namespace", help="the namespace whose twins it shows (default: default)")
    q.set_defaults(func=run_layout)


def run_layout(args: argparse.Namespace) -> int:
    from procmem import settings
    from procmem.errors import ConfigError
    from procmem.interop.layout import layout_json

    try:
        args.out.write_text(layout_json(settings.namespace(args.namespace)))
    except OSError as exc:
        raise ConfigError("--out", str(args.out), exc.strerror or "cannot write") from None
    print(f"wrote {args.out}")
    return 0


def run(args: argparse.Namespace) -> int:
    from procmem.errors import ConfigError

    if args.out.resolve() == args.input.resolve():
        raise ConfigError("--out", str(args.out), "is the input; write to another file")
    if args.export_kind == "foxglove":
        from procmem.interop.foxglove_export import export_foxglove

        twins = export_foxglove(args.input, args.out)
        print(f"{args.out}: the recording and {sum(twins.values())} Foxglove twins")
        for topic, n in sorted(twins.items()):
            print(f"  {topic}: {n}")
        return 0
    from procmem.interop.ros2_export import export_ros2

    ros = export_ros2(args.input, args.out)
    print(f"{args.out}: {sum(ros.written.values())} ROS 2 messages")
    for topic, n in sorted(ros.written.items()):
        print(f"  {topic}: {n}")
    for key, n in sorted(ros.skipped.items()):
        print(f"  not exported: {key} ({n} messages; no ROS 2 counterpart)")
    return 0
