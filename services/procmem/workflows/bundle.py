"""The demo's recordings as the renders that make them, so ``procmem demo`` needs no checkout.

Each bundled demonstration and cue under ``recordings/`` is the output of one ``procmem sim``
command (recordings/README.md) and regenerates byte for byte. ``demo_recordings`` lists them as
SimConfigs (a test checks they are the README's commands); ``recordings_folder`` finds a folder
that holds them or renders them once into the demo's output folder. ``compose_file`` is
./compose.yaml, or the copy of the checkout's installed with the package.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

from procmem import __version__
from procmem.core.sim import SimConfig
from procmem.core.tasks import TASKS

FPS = 10.0
COLOUR_NOISE = 0.0
DISTRACTORS = 1
TRAIN_SEEDS = (1, 2, 3)
CUE_SEEDS = {1: 101, 2: 102, 3: 103}
"""Cue length k (executions) -> its seed."""
STAMP = "BUNDLE.json"
"""Written beside rendered recordings: which procmem and which renders made them."""


def demo_recordings() -> dict[str, SimConfig]:
    """Path under recordings/ -> the SimConfig that renders it, in the demo's order."""
    out: dict[str, SimConfig] = {}
    for task in TASKS:
        for seed in TRAIN_SEEDS:
            out[f"train/{task}-{seed}.mcap"] = SimConfig(
                task, seed, fps=FPS, distractors=DISTRACTORS, colour_noise=COLOUR_NOISE
            )
    for task in TASKS:
        for k, seed in CUE_SEEDS.items():
            out[f"cue/{task}-cue{k}.mcap"] = SimConfig(
                task,
                seed,
                fps=FPS,
                distractors=DISTRACTORS,
                colour_noise=COLOUR_NOISE,
                executions=k,
                cue=True,
            )
    return out


def _stamp() -> str:
    specs = {path: repr(cfg) for path, cfg in demo_recordings().items()}
    digest = hashlib.sha256(json.dumps(specs, sort_keys=True).encode()).hexdigest()[:16]
    return json.dumps({"procmem": __version__, "renders": digest}) + "\n"


def holds_all(folder: Path) -> bool:
    return all((folder / path).is_file() for path in demo_recordings())


def source_checkout() -> Path | None:
    """The recordings/ of the checkout this package runs from (an editable install), if any."""
    folder = Path(__file__).resolve().parents[3] / "recordings"
    return folder if holds_all(folder) else None


def render(folder: Path, progress: Callable[[str], None]) -> Path:
    """Render every demo recording into ``folder`` (skipping none: a stale set is replaced)."""
    from procmem.cli.sim import write_simulation

    specs = demo_recordings()
    progress(f"rendering the {len(specs)} demo recordings into {folder} (once; later runs reuse them)")
    (folder / STAMP).unlink(missing_ok=True)
    for i, (path, cfg) in enumerate(specs.items(), 1):
        out = folder / path
        out.parent.mkdir(parents=True, exist_ok=True)
        frames = write_simulation(cfg, out)
        progress(f"render    [{i:2}/{len(specs)}] {path}: {frames} frames")
    (folder / STAMP).write_text(_stamp())
    return folder


def compose_file(given: Path | None) -> Path:
    """``given``, else ./compose.yaml, else the one installed with the package."""
    if given is not None:
        return given
    local = Path("compose.yaml")
    return local if local.is_file() else Path(__file__).resolve().parents[1] / "compose.yaml"


def recordings_folder(given: Path | None, out: Path, progress: Callable[[str], None]) -> Path:
    """The folder the demo reads: ``given``; else ./recordings, the checkout's, or renders in
    ``out/recordings`` (made now if missing or made by another procmem)."""
    if given is not None:
        return given
    for folder in (Path("recordings"), source_checkout()):
        if folder is not None and holds_all(folder):
            return folder
    rendered = out / "recordings"
    stamp = rendered / STAMP
    if holds_all(rendered) and stamp.is_file() and stamp.read_text() == _stamp():
        progress(f"using the demo recordings rendered earlier in {rendered}")
        return rendered
    return render(rendered, progress)
