"""``procmem eval plane``: the table, the objects and the hand on real RGB-D frames, with overlays.

Examples::

    procmem eval plane ../shared/data/ucn-tabletop --color '*-color.png' --depth '*-depth.png' \\
        --depth-scale 1000 --camera camera_params.json --truth labels/ucn-tabletop.json --out /tmp/ucn
    procmem eval plane ../shared/data/gqcnn-clutter/data --color 'examples/clutter/primesense/color_*.png' \\
        --depth 'examples/clutter/primesense/depth_*.npy' --mask 'examples/clutter/primesense/segmask_*.png' \\
        --camera calib/primesense/primesense.intr --pose calib/primesense/primesense.tf --hand-free --out /tmp/gq
    procmem eval plane ../shared/data/hrt1-pickplace/task_2_4s --color 'rgb/*.jpg' --depth 'depth/*.png' \\
        --depth-scale 1000 --fx 574.0527954 --fy 574.0527954 --cx 319.5 --cy 239.5 --pose 'pose/*.npz' \\
        --truth labels/hrt1-task_2.json --out /tmp/hrt1

The frames are named as ``procmem import frames`` names them (DIR, globs, depth scale, intrinsics
or camera file, poses or gravity). Per frame it prints the table plane (normal and offset), how
many planes were considered and whether the chosen one is the table (with ``--truth``: the
labelled tabletop pixels lie on it), the object hypotheses (and the true count), how many lie
outside the table's extent, whether a hand was found (and, with ``--truth``, whether it is on
the hand, on the face or where there is no hand), the foreground IoU against ``--mask`` (one
binary image per frame, objects non-zero) and the segmentation time; then a summary line per
measure. ``--truth`` is JSON ``{"frames": {NAME: {"table": [[x, y], ...], "objects": N,
"apart": bool, "hand": [x, y, w, h] | null, "face": [x, y, w, h]}}}``, NAME the colour file's
path relative to DIR without its suffix (every key optional); ``--hand-free`` says no frame has
a hand. With ``--out DIR`` an overlay per frame goes there (never into the current directory):
table inliers green, the table's space outlined red, objects yellow, the hand magenta.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from procmem.cli._frames import add_frame_args, frame_files

TABLE_TOLERANCE = 0.02
"""Metres: a labelled tabletop pixel lies on the chosen plane when this close to it."""
HIT = 0.5
"""A hand box is on a labelled box when they share this much of the smaller one's area."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "plane",
        help="table, objects and hand on real RGB-D frames, against labels, with overlays",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_frame_args(p)
    p.add_argument("--mask", metavar="GLOB", help="foreground masks relative to DIR, one per frame")
    p.add_argument(
        "--truth", type=Path, metavar="JSON", help="labels: tabletop pixels, counts, hand and face boxes"
    )
    p.add_argument("--hand-free", action="store_true", help="no frame has a hand in view")
    p.add_argument(
        "--skin",
        default="histogram",
        metavar="rule|histogram|NPZ",
        help="skin detector: the YCrCb rule, the bundled skin model (default) or a skin model file",
    )
    p.add_argument("--out", metavar="DIR", help="write an overlay image per frame into DIR (default: none)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def load_truth(path: Path | None) -> dict[str, dict[str, Any]]:
    from procmem.errors import ConfigError

    if path is None:
        return {}
    try:
        frames = json.loads(path.read_text())["frames"]
        if not isinstance(frames, dict) or not all(isinstance(v, dict) for v in frames.values()):
            raise TypeError("frames is not a map of maps")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(
            "--truth", str(path), f"needs JSON {{'frames': {{NAME: {{...}}}}}}: {exc}"
        ) from None
    return frames


def shared(a: list[int], b: list[int]) -> float:
    """Intersection of boxes [x, y, w, h] over the smaller one's area."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(w, 0) * max(h, 0) / max(min(a[2] * a[3], b[2] * b[3]), 1)


def hand_verdict(box: list[int] | None, truth: dict[str, Any], hand_free: bool) -> str | None:
    """``hit``/``miss`` where a hand is in view, ``face`` when the hand found is on the face,
    ``false`` for a hand where there is none, ``none`` for rightly none; None without labels."""
    if "hand" not in truth and not hand_free:
        return None
    face = truth.get("face")
    if box is not None and face is not None and shared(box, face) >= HIT:
        return "face"
    real = None if hand_free else truth.get("hand")
    if real is None:
        return "false" if box is not None else "none"
    return "hit" if box is not None and shared(box, real) >= HIT else "miss"


def evaluate(
    bgr: Any, depth_m: Any, intr: Any, gravity: Any, mask: Any, truth: dict[str, Any], args: Any
) -> tuple[dict[str, Any], Any]:
    import numpy as np

    from procmem.core.plane import heights
    from procmem.core.segment import segment
    from procmem.core.table import covers

    t0 = time.perf_counter()
    seg = segment(bgr, depth_m, intr, skin=args.skin_detector, gravity=gravity)
    ms = (time.perf_counter() - t0) * 1e3
    row: dict[str, Any] = {"status": seg.status, "planes": len(seg.planes), "ms": round(ms, 2)}
    row["plane"] = seg.plane.coefficients() if seg.plane else None
    row["objects"] = len(seg.objects)
    row["outside"] = (
        sum(not covers(seg.extent, np.asarray(r.centroid)) for r in seg.objects) if seg.extent else 0
    )
    row["hand"] = seg.hand.box if seg.hand else None
    if "table" in truth and seg.plane is not None:
        h = heights(depth_m, seg.plane, intr)
        on = [abs(float(h[y, x])) < TABLE_TOLERANCE for x, y in truth["table"] if depth_m[y, x] > 0]
        row["table"] = bool(on) and sum(on) * 2 > len(on)
    elif "table" in truth:
        row["table"] = False
    if "objects" in truth:
        row["true_objects"], row["apart"] = int(truth["objects"]), bool(truth.get("apart", False))
    row["hand_verdict"] = hand_verdict(row["hand"], truth, args.hand_free)
    if mask is not None:
        found = np.zeros(mask.shape, bool)
        for r in seg.objects:
            x, y, w, hh = r.box
            found[y : y + hh, x : x + w] |= r.mask
        union = np.count_nonzero(found | mask)
        row["iou"] = round(float(np.count_nonzero(found & mask)) / union, 4) if union else 1.0
    return row, seg


def overlay(bgr: Any, seg: Any) -> Any:
    import cv2
    import numpy as np

    out = bgr.copy()
    if seg.heights is not None:
        table = (np.abs(seg.heights) < 0.01) & (seg.heights != 0)
        out[table] = (0.55 * out[table] + 0.45 * np.array([0, 200, 0])).astype(np.uint8)
    if seg.above is not None:
        contours, _ = cv2.findContours(seg.above.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (0, 0, 255), 1)
    for r in seg.objects:
        x, y, w, h = r.box
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (0, 230, 255), 2)
    if seg.hand is not None:
        x, y, w, h = seg.hand.box
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (255, 0, 255), 2)
    text = (
        seg.status if seg.plane is None else f"objects {len(seg.objects)}  hand {'yes' if seg.hand else 'no'}"
    )
    cv2.putText(out, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts over the frames that have each label."""
    import numpy as np

    out: dict[str, Any] = {"frames": len(rows)}
    tables = [r["table"] for r in rows if "table" in r]
    if tables:
        out["table"] = [sum(tables), len(tables)]
    apart = [abs(r["objects"] - r["true_objects"]) <= 1 for r in rows if r.get("apart")]
    if apart:
        out["count_within_one_apart"] = [sum(apart), len(apart)]
    counted = [abs(r["objects"] - r["true_objects"]) <= 1 for r in rows if "true_objects" in r]
    if counted:
        out["count_within_one_all"] = [sum(counted), len(counted)]
    out["outside"] = sum(r["outside"] for r in rows)
    verdicts = [r["hand_verdict"] for r in rows if r["hand_verdict"] is not None]
    in_view = [v for v in verdicts if v in ("hit", "miss") or v == "face"]
    if in_view:
        out["hand_found"] = [in_view.count("hit"), len(in_view)]
    free = [v for v in verdicts if v in ("false", "none")]
    if free:
        out["hand_where_none"] = [free.count("false"), len(free)]
    out["hand_on_face"] = verdicts.count("face")
    ious = [r["iou"] for r in rows if "iou" in r]
    if ious:
        out["iou"] = {"mean": round(float(np.mean(ious)), 4), "min": round(float(np.min(ious)), 4)}
    out["median_ms"] = round(float(np.median([r["ms"] for r in rows])), 2) if rows else 0.0
    return out


def run(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from procmem.core.plane import Intrinsics
    from procmem.errors import ConfigError
    from procmem.recording import importers

    cv2.setNumThreads(1)
    files = frame_files(args, fps=1.0)
    masks = importers.match(args.folder, args.mask, "--mask") if args.mask else None
    if masks is not None and len(masks) != len(files.colour):
        raise ConfigError("--mask", args.mask, f"matches {len(masks)} files for {len(files.colour)} frames")
    truth = load_truth(args.truth)
    from procmem.services.segmentation import skin_detector

    args.skin_detector = skin_detector(args.skin)
    out_dir = Path(args.out) if args.out else None
    if out_dir is not None:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError("--out", str(out_dir), exc.strerror or "cannot be created") from None
    rows: list[dict[str, Any]] = []
    for k, frame in enumerate(importers.read_frames(files)):
        name = files.colour[k].relative_to(args.folder).with_suffix("").as_posix()
        from procmem.adapters.frames import bgr_of, frame_arrays

        colour, raw = frame_arrays(frame)
        bgr = np.ascontiguousarray(bgr_of(frame, colour))
        depth_m = raw.astype(np.float32) / np.float32(frame.depth_scale)
        mask = None
        if masks is not None:
            image = cv2.imread(str(masks[k]), cv2.IMREAD_GRAYSCALE)
            if image is None or image.shape != depth_m.shape:
                raise ConfigError("--mask", str(masks[k]), "is not a grey image of the frame's size")
            mask = image > 0
        gravity = None if frame.gravity is None else np.asarray(frame.gravity)
        intr = Intrinsics(frame.fx, frame.fy, frame.cx, frame.cy)
        row, seg = evaluate(bgr, depth_m, intr, gravity, mask, truth.get(name, {}), args)
        picture = None if out_dir is None else out_dir / f"{name.replace('/', '_')}-plane.png"
        if picture is not None:
            cv2.imwrite(str(picture), overlay(bgr, seg))
        rows.append({"frame": name, **row, "overlay": None if picture is None else str(picture)})
    totals = summary(rows)
    if args.json:
        print(json.dumps({"frames": rows, "summary": totals}, indent=2))
        return 0
    for r in rows:
        print(line(r))
    for key, value in totals.items():
        print(f"{key}: {value[0]}/{value[1]}" if isinstance(value, list) else f"{key}: {value}")
    return 0


def line(r: dict[str, Any]) -> str:
    """One frame's text line."""
    plane = (
        "-"
        if r["plane"] is None
        else "(" + ", ".join(f"{v:+.3f}" for v in r["plane"][:3]) + f") d={r['plane'][3]:.3f}"
    )
    parts = [f"{r['frame']:<28}", f"{r['status']:<8}", f"plane {plane}", f"planes {r['planes']}"]
    if "table" in r:
        parts.append(f"table {'yes' if r['table'] else 'NO'}")
    count = f"objects {r['objects']}"
    if "true_objects" in r:
        count += f"/{r['true_objects']}{' apart' if r['apart'] else ''}"
    parts += [count, f"outside {r['outside']}", f"hand {'yes' if r['hand'] else 'no'}"]
    if r["hand_verdict"] is not None:
        parts.append(f"({r['hand_verdict']})")
    if "iou" in r:
        parts.append(f"iou {r['iou']:.3f}")
    parts.append(f"{r['ms']:.1f} ms")
    return "  ".join(parts)
