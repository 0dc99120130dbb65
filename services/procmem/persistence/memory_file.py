"""A ProceduralMemory as an npz file of plain arrays (no pickle)."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from procmem.core.emart import ProceduralMemory

FORMAT = 1
"""Version of the file layout."""


def save_memory(mem: ProceduralMemory, path: str | Path) -> None:
    """Write ``mem``'s parameters and learned arrays to ``path``."""
    np.savez(
        path,
        format=np.array(FORMAT),
        params=np.array(json.dumps(mem.get_params())),
        **mem.to_arrays(),  # type: ignore[arg-type]
    )


def load_memory(path: str | Path) -> ProceduralMemory:
    """Read a saved memory; ValueError if it is not one, is damaged or of another format."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if "format" not in z or int(z["format"]) != FORMAT:
                raise ValueError(f"{path}: not a procmem memory file of format {FORMAT}")
            return ProceduralMemory.from_arrays(dict(z), json.loads(str(z["params"])))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a readable procmem memory file ({exc})") from None
