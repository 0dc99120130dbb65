"""``procmem eval plane``: the table plane and hypotheses on real RGB-D frames, with overlays.

Examples::

    procmem eval plane --frames ../shared/data/ucn-tabletop --out plane-overlays
    procmem eval plane --frames ../shared/data/tum-fr2-desk --depth-scale 5000 \\
        --fx 520.9 --fy 521.0 --cx 325.1 --cy 249.7 --json
    procmem eval plane --frames ../shared/data/pcl-kinect/grabber_sequences/tiff \\
        --fx 525 --fy 525 --cx 320 --cy 240
    procmem eval plane --frames ../shared/data/pcl-kinect/table_scene_mug_stereo_textured_rgb.png \\
        --fx 964.36 --fy 964.36 --cx 319.8 --cy 223.4

``--frames`` is a folder (every colour/depth pair in it) or one colour image. Pairs are found by
name: ``N.png``/``N_depth.png``, ``N_rgb.*``/``N_depth.*`` or ``N-color.*``/``N-depth.*``. Depth
is uint16 in ``--depth-scale`` units per metre (default 1000, mm; TUM uses 5000). Intrinsics come
from the flags, or from a ``camera_params.json`` next to the frames (UCN format: fx, fy,
x_offset, y_offset). Per frame it prints the plane inlier fraction, the normal and the number
of object and hand hypotheses, and with ``--out DIR`` writes ``<name>-plane.png`` there: table inliers
tinted green, objects boxed in yellow, the hand boxed in magenta.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

_PAIRS = (("_rgb", "_depth"), ("-color", "-depth"), ("", "_depth"))


def register(sub: Any) -> None:
    p = sub.add_parser(
        "plane",
        help="plane fit and hypotheses on real RGB-D frames, with overlay images",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--frames", required=True, action="append", metavar="DIR|IMAGE", help="frames (repeatable)"
    )
    p.add_argument("--depth-scale", type=float, default=1000.0, help="depth units per metre (default 1000)")
    for name in ("fx", "fy", "cx", "cy"):
        p.add_argument(f"--{name}", type=float, help=f"intrinsic {name} in pixels")
    p.add_argument("--out", metavar="DIR", help="write an overlay image per frame into DIR (default: none)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def find_pairs(path: Path) -> list[tuple[Path, Path]]:
    """(colour, depth) image pairs in a folder, or the pair of one colour image."""
    from procmem.errors import InputError

    candidates = sorted(path.iterdir()) if path.is_dir() else [path]
    pairs = []
    for colour in candidates:
        if colour.suffix.lower() not in (".png", ".tif", ".tiff", ".jpg") or "depth" in colour.stem:
            continue
        for c_tag, d_tag in _PAIRS:
            if colour.stem.endswith(c_tag) or not c_tag:
                stem = colour.stem[: len(colour.stem) - len(c_tag)] if c_tag else colour.stem
                depth = next(iter(sorted(colour.parent.glob(f"{stem}{d_tag}.*"))), None)
                if depth is not None:
                    pairs.append((colour, depth))
                    break
    if not pairs:
        raise InputError(f"no colour/depth image pairs in {path}")
    return pairs


def _intrinsics(args: argparse.Namespace, folder: Path) -> Any:
    from procmem.core.plane import Intrinsics
    from procmem.errors import ConfigError

    values = {k: getattr(args, k) for k in ("fx", "fy", "cx", "cy")}
    params = folder / "camera_params.json"
    if any(v is None for v in values.values()) and params.is_file():
        cam = json.loads(params.read_text())
        found = {
            "fx": cam.get("fx"),
            "fy": cam.get("fy"),
            "cx": cam.get("x_offset"),
            "cy": cam.get("y_offset"),
        }
        values = {k: v if v is not None else found[k] for k, v in values.items()}
    missing = [k for k, v in values.items() if v is None]
    if missing:
        raise ConfigError("intrinsics", str(folder), f"give --{' --'.join(missing)} or a camera_params.json")
    return Intrinsics(**{k: float(v) for k, v in values.items()})


def overlay(bgr: Any, seg: Any) -> Any:
    import cv2
    import numpy as np

    out = bgr.copy()
    if seg.heights is not None:
        table = (np.abs(seg.heights) < 0.01) & (seg.heights != 0)
        out[table] = (0.55 * out[table] + 0.45 * np.array([0, 200, 0])).astype(np.uint8)
    for r in seg.objects:
        x, y, w, h = r.box
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (0, 230, 255), 2)
    if seg.hand is not None:
        x, y, w, h = seg.hand.box
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (255, 0, 255), 2)
    text = (
        seg.status
        if seg.plane is None
        else f"inliers {seg.plane.inlier_fraction:.2f}  objects {len(seg.objects)}"
    )
    cv2.putText(out, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def run(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from procmem.core.segment import segment
    from procmem.errors import InputError

    out_dir = Path(args.out) if args.out else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for frames in args.frames:
        path = Path(frames)
        if not path.exists():
            raise InputError(f"{path} does not exist")
        intr = _intrinsics(args, path if path.is_dir() else path.parent)
        for colour, depth_path in find_pairs(path):
            bgr = cv2.imread(str(colour), cv2.IMREAD_COLOR)
            depth = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
            if bgr is None or depth is None or depth.dtype != np.uint16 or depth.shape != bgr.shape[:2]:
                raise InputError(
                    f"{colour} / {depth_path}: need a colour image and a same-size uint16 depth image"
                )
            seg = segment(bgr, depth.astype(np.float32) / np.float32(args.depth_scale), intr)
            drawn = None if out_dir is None else out_dir / f"{colour.stem}-plane.png"
            if drawn is not None:
                cv2.imwrite(str(drawn), overlay(bgr, seg))
            rows.append(
                {
                    "frame": str(colour),
                    "status": seg.status,
                    "inlier_fraction": seg.plane.inlier_fraction if seg.plane else 0.0,
                    "normal": [round(float(v), 4) for v in seg.plane.normal] if seg.plane else None,
                    "d": round(seg.plane.d, 4) if seg.plane else None,
                    "objects": len(seg.objects),
                    "hand": seg.hand is not None,
                    "overlay": None if drawn is None else str(drawn),
                }
            )
    if args.json:
        print(json.dumps({"frames": rows}, indent=2))
        return 0
    for r in rows:
        normal = (
            "-"
            if r["normal"] is None
            else "(" + ", ".join(f"{v:+.3f}" for v in r["normal"]) + f") d={r['d']:.3f}"
        )
        print(
            f"{Path(r['frame']).name:<44} {r['status']:<9} inliers {r['inlier_fraction']:.3f}  "
            f"normal {normal}  objects {r['objects']}  hand {'yes' if r['hand'] else 'no'}"
        )
    return 0
