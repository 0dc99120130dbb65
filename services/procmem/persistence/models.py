"""Model files: the recognition classifiers and the skin histogram as plain npz arrays (no pickle).

Both are checked when a service starts, so a missing, corrupt or mismatched file is one clear
``ModelError`` before the service announces itself alive.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from procmem.core.recognizer import PerceptionModel
from procmem.core.skin import BINS, SkinHistogram
from procmem.errors import ModelError

MODELS = Path(__file__).resolve().parents[1] / "models"
DEFAULT_MODEL = MODELS / "perception.npz"
"""The bundled recognition model (trained on recordings/random/*.mcap)."""
DEFAULT_SKIN = MODELS / "skin.npz"
"""The bundled skin model: a colour histogram trained on UCI Skin Segmentation pixels, the hand
pixels labelled in HRT1 task_1 (labels/hrt1-skin) and the renderer's arms (seeds 1-3), within
the YCrCb box (docs/perception.md gives the command that makes it)."""


def _arrays(path: str | Path) -> dict[str, np.ndarray]:
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"model file {p} does not exist")
    try:
        with np.load(p, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ModelError(f"model file {p} is not a readable npz: {exc}") from None


def load_model(path: str | Path = DEFAULT_MODEL) -> PerceptionModel:
    arrays = _arrays(path)
    try:
        return PerceptionModel.from_arrays(arrays)
    except KeyError as exc:
        raise ModelError(f"model file {path} has no array {exc}; is it a procmem perception model?") from None
    except ValueError as exc:
        raise ModelError(f"model file {path} does not match this code: {exc}") from None


def save_model(model: PerceptionModel, path: str | Path) -> None:
    _save(path, model.to_arrays())


def load_skin(path: str | Path = DEFAULT_SKIN) -> SkinHistogram:
    arrays = _arrays(path)
    if "skin_lut" not in arrays:
        raise ModelError(f"model file {path} has no array 'skin_lut'; is it a procmem skin model?")
    lut = np.unpackbits(np.asarray(arrays["skin_lut"], np.uint8))[: BINS**3].astype(bool)
    if lut.size != BINS**3:
        raise ModelError(f"model file {path}: skin table has {lut.size} entries, expected {BINS**3}")
    skin = SkinHistogram(
        ratio=float(arrays.get("ratio", 1.0)), within_rule=bool(arrays.get("within_rule", False))
    )
    skin.lut_ = lut
    return skin


def save_skin(skin: SkinHistogram, path: str | Path) -> None:
    _save(
        path,
        {
            "skin_lut": np.packbits(skin.lut_),
            "ratio": np.asarray(skin.ratio),
            "within_rule": np.asarray(skin.within_rule),
        },
    )


def _save(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(p, "wb") as fh:
            np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]
    except OSError as exc:
        raise ModelError(f"cannot write model file {p}: {exc.strerror}") from None
