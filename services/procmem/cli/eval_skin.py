"""``procmem eval skin``: balanced accuracy of the skin detectors on labelled pixels (UCI data).

Examples::

    procmem eval skin --data ../shared/data/uci-skin/Skin_NonSkin.txt
    procmem eval skin --data ../shared/data/uci-skin/Skin_NonSkin.txt --json
    procmem eval skin --data ../shared/data/uci-skin/Skin_NonSkin.txt \\
        --write-model services/procmem/models/skin.npz

The file has one pixel per line: B, G, R, label (1 skin, 2 non-skin), tab separated, as UCI
documents it (a leading header line is skipped). A seeded split holds out ``--test-fraction``
of the pixels; the YCrCb rule and the colour histogram trained on the rest are both measured
on the held-out pixels. ``--write-model`` saves that histogram for ``segmentation --skin
histogram``.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "skin",
        help="skin detector balanced accuracy on labelled pixels",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", required=True, metavar="TXT", help="UCI Skin_NonSkin.txt (B G R label per line)")
    p.add_argument("--test-fraction", type=float, default=0.3, help="held-out share (default 0.3)")
    p.add_argument("--seed", type=int, default=0, help="split seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--write-model", metavar="NPZ", help="save the histogram trained on the training split")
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


def balanced_accuracy(truth: Any, pred: Any) -> dict[str, float]:
    tpr = float((pred & truth).sum() / max(truth.sum(), 1))
    tnr = float((~pred & ~truth).sum() / max((~truth).sum(), 1))
    return {"balanced_accuracy": (tpr + tnr) / 2, "true_positive_rate": tpr, "true_negative_rate": tnr}


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from procmem.core.skin import SkinHistogram, rule_predict

    bgr, skin = load_pixels(args.data)
    order = np.random.default_rng(args.seed).permutation(len(skin))
    n_test = int(round(args.test_fraction * len(skin)))
    test, train = order[:n_test], order[n_test:]
    hist = SkinHistogram().fit(bgr[train], skin[train])
    report = {
        "pixels": {"train": int(len(train)), "test": int(len(test)), "skin_share": float(skin.mean())},
        "rule": balanced_accuracy(skin[test], rule_predict(bgr[test])),
        "histogram": balanced_accuracy(skin[test], hist.predict(bgr[test])),
    }
    if args.write_model:
        from procmem.persistence.models import save_skin

        save_skin(hist, args.write_model)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"held-out pixels: {report['pixels']['test']} (trained on {report['pixels']['train']})")
    for name in ("rule", "histogram"):
        r = report[name]
        print(
            f"{name:<10} balanced accuracy {r['balanced_accuracy']:.4f}  "
            f"(TPR {r['true_positive_rate']:.4f}, TNR {r['true_negative_rate']:.4f})"
        )
    return 0
