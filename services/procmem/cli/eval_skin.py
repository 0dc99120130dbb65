"""``procmem eval skin``: the skin detectors on labelled pixels, and the skin model trained on them.

Examples::

    procmem eval skin --data ../shared/data/uci-skin/Skin_NonSkin.txt
    procmem eval skin --data ../shared/data/uci-skin/Skin_NonSkin.txt \\
        --images ../shared/data/hrt1-pickplace/task_1_4s/rgb --masks labels/hrt1-skin/task_1 \\
        --held-out-images ../shared/data/hrt1-pickplace/task_2_4s/rgb --held-out-masks labels/hrt1-skin/task_2 \\
        --sim 1-3 --sim-held-out 901-903 --within-rule --write-model services/procmem/models/skin.npz

Sources of labelled pixels, each split into what the histogram is trained on and what it is
measured on: ``--data`` (UCI Skin Segmentation format: B, G, R, label 1 skin / 2 not, tab
separated; a seeded split holds out ``--test-fraction``), ``--images DIR --masks DIR`` (a mask
``NAME.png`` per image ``DIR/NAME.*``: 255 skin, 0 not skin, anything else unlabelled; measured on
``--held-out-images``/``--held-out-masks``) and ``--sim A-B`` (the renderer's arm pixels in
random-scenario frames of those seeds; measured on ``--sim-held-out``). The histogram weighs every
source equally (each source's skin and non-skin pixels sum to one), so no source outvotes the
others by its size; ``--within-rule`` makes it call skin only what the YCrCb box also calls skin.
Reported per source: balanced accuracy, true positive and true negative rates of the YCrCb rule
and of the histogram. ``--write-model`` saves the histogram for segmentation.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

SIM_STRIDE = 5
"""Every 5th rendered frame (consecutive frames show nearly the same hand)."""
SIM_EXECUTIONS = 7
"""Executions per rendered recording, as in the bundled random recordings."""
IMAGE_NEGATIVE_STRIDE = 20
"""Every 20th non-skin pixel of a labelled image (they outnumber the skin pixels fifty to one)."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "skin",
        help="skin detector balanced accuracy on labelled pixels; train the skin model",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", metavar="TXT", help="UCI Skin_NonSkin.txt (B G R label per line)")
    p.add_argument("--test-fraction", type=float, default=0.3, help="held-out share of --data (0.3)")
    p.add_argument("--seed", type=int, default=0, help="split seed (default 0)")
    p.add_argument("--images", type=Path, metavar="DIR", help="labelled images for training")
    p.add_argument("--masks", type=Path, metavar="DIR", help="their masks (NAME.png per image NAME.*)")
    p.add_argument("--held-out-images", type=Path, metavar="DIR", help="labelled images to measure on")
    p.add_argument("--held-out-masks", type=Path, metavar="DIR", help="their masks")
    p.add_argument("--sim", metavar="A-B", help="rendered arms of random-scenario seeds A..B for training")
    p.add_argument("--sim-held-out", metavar="A-B", help="rendered arms of these seeds to measure on")
    p.add_argument(
        "--ratio", type=float, default=1.0, help="skin where P(colour|skin) >= RATIO * P(colour|not skin) (1)"
    )
    p.add_argument(
        "--within-rule", action="store_true", help="the histogram calls skin only inside the YCrCb box"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--write-model", metavar="NPZ", help="save the histogram trained on the training pixels")
    p.set_defaults(func=run)


def load_pixels(path: str) -> tuple[Any, Any]:
    """(bgr (N, 3) uint8, is_skin (N,) bool) from a UCI-format file."""
    import warnings

    import numpy as np

    from procmem.errors import InputError

    try:
        with open(path) as fh, warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # an empty file is reported below, in one line
            rows = np.loadtxt((ln for ln in fh if ln[:1].isdigit()), dtype=np.int64, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read skin pixels from {path}: {exc}") from None
    if (
        rows.size == 0
        or rows.shape[1] != 4
        or not np.isin(rows[:, 3], (1, 2)).all()
        or rows[:, :3].min() < 0
        or rows[:, :3].max() > 255
    ):
        raise InputError(f"{path}: expected lines of B G R label (label 1 or 2, colours 0-255)")
    return rows[:, :3].astype(np.uint8), rows[:, 3] == 1


def image_pixels(images: Path, masks: Path, negative_stride: int) -> tuple[Any, Any]:
    """Labelled pixels of every mask in ``masks`` and its image in ``images`` (non-skin thinned)."""
    import cv2
    import numpy as np

    from procmem.errors import ConfigError

    files = sorted(masks.glob("*.png")) if masks.is_dir() else []
    if not files:
        raise ConfigError("masks", str(masks), "is not a folder of NAME.png masks")
    colours, labels = [], []
    for mask_path in files:
        found = sorted(images.glob(f"{mask_path.stem}.*"))
        image = cv2.imread(str(found[0]), cv2.IMREAD_COLOR) if found else None
        mask = cv2.imread(str(mask_path), cv2.IMREAD_GRAYSCALE)
        if image is None or mask is None or mask.shape != image.shape[:2]:
            raise ConfigError(
                "mask", str(mask_path), f"needs a readable image {mask_path.stem}.* of its size in {images}"
            )
        skin, other = image[mask == 255], image[mask == 0][::negative_stride]
        colours += [skin, other]
        labels += [np.ones(len(skin), bool), np.zeros(len(other), bool)]
    return np.vstack(colours), np.concatenate(labels)


def seeds(text: str) -> range:
    from procmem.errors import ConfigError

    first, _, last = text.partition("-")
    try:
        return range(int(first), int(last or first) + 1)
    except ValueError:
        raise ConfigError("seeds", text, "expected A-B or A") from None


def sim_pixels(seed_range: range) -> tuple[Any, Any]:
    """Arm (skin) and other pixels of every ``SIM_STRIDE``-th frame of random-scenario renders."""
    import numpy as np

    from procmem.core.sim import SimConfig, Simulation
    from procmem.core.sim.render import ARM

    colours, labels = [], []
    for seed in seed_range:
        sim = Simulation(SimConfig("random", seed, fps=10.0, distractors=2, executions=SIM_EXECUTIONS))
        for seq in range(0, len(sim), SIM_STRIDE):
            bgr, _, raster = sim.images(seq)
            arm = raster.ids == ARM
            skin, other = bgr[arm], bgr[~arm][::IMAGE_NEGATIVE_STRIDE]
            colours += [skin, other]
            labels += [np.ones(len(skin), bool), np.zeros(len(other), bool)]
    return np.vstack(colours), np.concatenate(labels)


def balanced_accuracy(truth: Any, pred: Any) -> dict[str, float]:
    tpr = float((pred & truth).sum() / max(truth.sum(), 1))
    tnr = float((~pred & ~truth).sum() / max((~truth).sum(), 1))
    return {"balanced_accuracy": (tpr + tnr) / 2, "true_positive_rate": tpr, "true_negative_rate": tnr}


def source_weights(labels: Any) -> Any:
    """Per-pixel weights that make the source's skin and its non-skin pixels each sum to one."""
    import numpy as np

    return np.where(labels, 1.0 / max(int(labels.sum()), 1), 1.0 / max(int((~labels).sum()), 1))


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from procmem.core.skin import SkinHistogram, rule_predict
    from procmem.errors import ConfigError

    train: list[tuple[Any, Any]] = []
    tests: dict[str, tuple[Any, Any]] = {}
    if args.data:
        bgr, skin = load_pixels(args.data)
        order = np.random.default_rng(args.seed).permutation(len(skin))
        n_test = int(round(args.test_fraction * len(skin)))
        test, fit = order[:n_test], order[n_test:]
        train.append((bgr[fit], skin[fit]))
        tests["data"] = (bgr[test], skin[test])
    for images, masks, held_out in (
        (args.images, args.masks, False),
        (args.held_out_images, args.held_out_masks, True),
    ):
        if (images is None) != (masks is None):
            raise ConfigError("images", str(images or masks), "give the images and their masks together")
        if images is None:
            continue
        if held_out:
            tests["images"] = image_pixels(images, masks, 1)
        else:
            train.append(image_pixels(images, masks, IMAGE_NEGATIVE_STRIDE))
    if args.sim:
        train.append(sim_pixels(seeds(args.sim)))
    if args.sim_held_out:
        tests["sim"] = sim_pixels(seeds(args.sim_held_out))
    if not train:
        raise ConfigError("sources", None, "give --data, --images/--masks or --sim to train on")
    colours = np.vstack([c for c, _ in train])
    labels = np.concatenate([y for _, y in train])
    weights = np.concatenate([source_weights(y) for _, y in train])
    hist = SkinHistogram(ratio=args.ratio, within_rule=args.within_rule).fit(
        colours, labels, sample_weight=weights
    )
    report: dict[str, Any] = {
        "pixels": {"train": int(len(labels)), **{k: int(len(y)) for k, (_, y) in tests.items()}}
    }
    for name, (bgr, truth) in tests.items():
        report[name] = {
            "rule": balanced_accuracy(truth, rule_predict(bgr)),
            "histogram": balanced_accuracy(truth, hist.predict(bgr.reshape(-1, 1, 3)).ravel()),
        }
    if args.write_model:
        from procmem.persistence.models import save_skin

        save_skin(hist, args.write_model)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"trained on {report['pixels']['train']} pixels")
    for name in tests:
        print(f"held-out {name}: {report['pixels'][name]} pixels")
        for detector in ("rule", "histogram"):
            r = report[name][detector]
            print(
                f"  {detector:<10} balanced accuracy {r['balanced_accuracy']:.4f}  "
                f"(TPR {r['true_positive_rate']:.4f}, TNR {r['true_negative_rate']:.4f})"
            )
    return 0
