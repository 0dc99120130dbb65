"""``procmem sim``: render a synthetic RGB-D demonstration of one of the paper's tasks into an MCAP file.

The file holds ``procmem/<ns>/frame`` (Frame, bgr8, depth in mm), ``procmem/<ns>/truth``
(GroundTruth of each frame: objects' boxes and masks, hand box, current execution) and, for the
tasks, ``procmem/<ns>/demo/control`` marks: ``start``/``end`` around a full demonstration,
``reset`` before a cue (``--executions K`` < the task's length, or ``--cue``). ``random`` has no marks.
Stamps start at a fixed epoch, so the same arguments give a byte-identical file.

Examples::

    procmem sim --list
    procmem sim --contact-sheet docs/contact-sheet.png --seed 1
    procmem sim --scenario water-flower --seed 1 --fps 15 --out water.mcap
    procmem sim --scenario toast-bread --seed 11 --fps 15 --executions 2 --out cue.mcap
    procmem sim --scenario random --seed 3 --fps 15 --distractors 2 --executions 30 --out random.mcap
    procmem sim --scenario pour-bottle --seed 7 --compression none --out fast-replay.mcap
    procmem sim --scenario pour-bottle --seed 5 --fps 30 --drop 0.2 --distractors 3 --out busy.mcap
    procmem sim --scenario sort-toys --seed 5 --skin-tone 3 --table-colour 0.2,0.3,0.5 --camera-height 0.5 --out s.mcap
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from procmem.errors import ConfigError, InputError

SIZES = ("320x240", "640x480")
CHUNK_BYTES = 64 << 20
"""Large chunks: zstd then finds each unchanged pixel run in the previous frames (a 4 MiB chunk
restarts every ~10 frames at 320x240 and makes files about 1.5x larger). Uncompressed and lz4
files keep the writer's default chunk size: a large chunk buys them nothing."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "sim",
        help="render a synthetic RGB-D demonstration (with ground truth) into an MCAP file",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--scenario", help="water-flower, pour-bottle, sort-toys, toast-bread or random")
    p.add_argument("--seed", type=int, default=0, help="scene, camera, demonstrator and noise seed")
    p.add_argument("--out", "-o", type=Path, help="output .mcap file")
    p.add_argument("--size", default="320x240", choices=SIZES, help="image size (default 320x240)")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate; motions keep their duration")
    p.add_argument("--distractors", type=int, default=0, help="extra objects of other classes")
    p.add_argument("--noise", type=float, default=1.0, help="sensor noise level (0 = ideal images)")
    p.add_argument(
        "--colour-noise", type=float, default=1.0, help="colour noise level (0 keeps recordings small)"
    )
    p.add_argument(
        "--executions", type=int, help="tasks: only the first K executions (a cue); random: how many (24)"
    )
    p.add_argument(
        "--cue", action="store_true", help="mark a cue (reset) even when --executions covers the whole task"
    )
    p.add_argument("--namespace", default="default", help="key namespace inside the file (default)")
    p.add_argument(
        "--compression",
        choices=("zstd", "lz4", "none"),
        default="zstd",
        help="chunk compression (default zstd; none: a larger file that replays with less CPU)",
    )
    p.add_argument(
        "--contact-sheet", type=Path, metavar="PNG", help="write a contact sheet of the four tasks (--seed)"
    )
    v = p.add_argument_group("stream and scene variation (each drawn from --seed unless given)")
    v.add_argument(
        "--drop", type=float, default=0.0, metavar="P", help="drop each frame with probability P (seeded)"
    )
    v.add_argument(
        "--jitter", type=float, default=0.0, metavar="S", help="capture stamps off by up to S seconds"
    )
    v.add_argument("--hand-scale", type=float, metavar="S", help="hand and arm size, 1 = average (0.5-1.5)")
    v.add_argument("--skin-tone", type=float, metavar="T", help="0 lightest to 3 darkest")
    v.add_argument("--brightness", type=float, metavar="G", help="lighting gain, 1 = average (0.3-2)")
    v.add_argument("--table-colour", metavar="R,G,B", help="table albedo, each in [0, 1] (default grey)")
    v.add_argument("--camera-height", type=float, metavar="M", help="camera height above the table (m)")
    v.add_argument("--camera-pitch", type=float, metavar="DEG", help="degrees the camera looks down")
    p.set_defaults(func=run)


def _colour(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        r, g, b = (float(c) for c in text.split(","))
    except ValueError:
        raise ConfigError("--table-colour", text, "give three numbers R,G,B in [0, 1]") from None
    return r, g, b


def sim_config(args: argparse.Namespace) -> Any:
    """The SimConfig of the parsed flags (ConfigError on a bad value)."""
    from procmem.core.sim import SimConfig

    w, h = (int(v) for v in args.size.split("x"))
    cfg = SimConfig(
        args.scenario,
        args.seed,
        w,
        h,
        args.fps,
        args.distractors,
        args.noise,
        args.colour_noise,
        args.executions,
        cue=args.cue,
        drop=args.drop,
        jitter=args.jitter,
        hand_scale=args.hand_scale,
        skin_tone=args.skin_tone,
        brightness=args.brightness,
        table=_colour(args.table_colour),
        camera_height=args.camera_height,
        camera_pitch=args.camera_pitch,
    )
    try:
        cfg.validate()
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return cfg


def run(args: argparse.Namespace) -> int:
    from procmem.core.sim import SCENARIOS

    if args.list:
        for name in SCENARIOS:
            print(name)
        return 0
    if args.contact_sheet is not None:
        return write_sheet(args.contact_sheet, args.seed)
    if args.out is None:
        raise ConfigError("--out", None, "give the output file")
    cfg = sim_config(args)
    try:
        n = write_simulation(cfg, args.out, args.namespace, args.compression)
    except ValueError as exc:  # a camera pose the sensor cannot see the table from
        raise InputError(str(exc)) from None
    print(
        f"{args.out}: {n} frames of {cfg.scenario} (seed {cfg.seed}, {cfg.width}x{cfg.height} at {cfg.fps:g} fps)"
    )
    return 0


def write_simulation(cfg: Any, out: Path, namespace: str = "default", compression: str = "zstd") -> int:
    """Render ``cfg`` into ``out`` (written to a temporary name and renamed, so a failure leaves
    nothing behind); returns the number of frames."""
    from procmem.adapters.sim import sim_controls, sim_frames
    from procmem.core.sim import Simulation
    from procmem.recording.writer import CHUNK_SIZE, RecordingWriter
    from procmem.wire import keys

    sim = Simulation(cfg)
    before, after = sim_controls(sim)
    frame_key, truth_key = keys.FRAME.key(namespace), keys.TRUTH.key(namespace)
    control_key = keys.DEMO_CONTROL.key(namespace)
    tmp = out.with_name(f".{out.name}.partial")
    try:
        chunk_size = CHUNK_BYTES if compression == "zstd" else CHUNK_SIZE
        with RecordingWriter(tmp, chunk_size=chunk_size, compression=compression) as writer:
            for mark in before:
                writer.write_message(control_key, mark, log_time_ns=mark.stamp_ns)
            for frame, truth in sim_frames(sim):
                writer.write_message(frame_key, frame, log_time_ns=frame.stamp_ns)
                writer.write_message(truth_key, truth, log_time_ns=truth.stamp_ns)
            for mark in after:
                writer.write_message(control_key, mark, log_time_ns=mark.stamp_ns)
        tmp.replace(out)
    except OSError as exc:
        from procmem.errors import RecordingError

        raise RecordingError(f"cannot write {out}: {exc.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return len(sim.kept)


def write_sheet(path: Path, seed: int) -> int:
    import cv2

    from procmem.core.sim.sheet import contact_sheet
    from procmem.errors import RecordingError

    sheet = contact_sheet(seed)
    try:
        ok = cv2.imwrite(str(path), sheet)
    except cv2.error:
        ok = False
    if not ok:
        raise RecordingError(f"cannot write {path}")
    print(f"{path}: {sheet.shape[1]}x{sheet.shape[0]}")
    return 0
