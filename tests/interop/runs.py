"""A recording of a pipeline run, made with the pipeline's own services in this process.

It holds what ``procmem record`` would have captured while the bundled recordings played into a
live pipeline one after another: frames and marks as recorded, each file logged after the one
before it (its stamps unchanged: capture stamps are what they were), and every output a moment
after its input, as outputs arrive after what caused them.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from procmem.persistence.models import load_model
from procmem.persistence.store import MemoryStore
from procmem.recording.reader import open_recording
from procmem.recording.writer import RecordingWriter
from procmem.services.memory import MemoryService
from procmem.services.pipeline import InProcessPipeline
from procmem.services.recognition import RecognitionService
from procmem.services.segmentation import SegmentationService
from procmem.services.voting import VotingService
from tests.conftest import ROOT

NS = "default"
FILES = ("train/pour-bottle-1.mcap", "cue/pour-bottle-cue2.mcap")
OUTPUT_DELAY_NS = 1_000
"""Each output is logged this much after what caused it (and after the output before it)."""
GAP_NS = 1_000_000_000
"""Between one file's last message and the next file's first."""


def pipeline_run(path: Path, files: tuple[str, ...] = FILES) -> Path:
    """Write the run of ``files`` (under recordings/) through the five services to ``path``."""
    with tempfile.TemporaryDirectory() as tmp, RecordingWriter(path) as writer:
        pipe = InProcessPipeline(
            [
                SegmentationService(),
                RecognitionService(load_model()),
                VotingService(),
                MemoryService(MemoryStore(Path(tmp) / "memory.sqlite3")),
            ]
        )
        last = 0
        for name in files:
            with open_recording(ROOT / "recordings" / name) as rec:
                shift = max(0, last + GAP_NS - (rec.start_ns or 0))
                for m in rec.messages(keys=[f"procmem/*/{k}" for k in ("frame", "demo/control")]):
                    msg = rec.decoded(m)
                    last = m.log_time_ns + shift
                    writer.write_message(m.key, msg, log_time_ns=last)
                    for out in pipe.feed(m.key.split("/", 2)[2], msg):
                        last += OUTPUT_DELAY_NS
                        writer.write_message(f"procmem/{NS}/{out.key}", out.msg, log_time_ns=last)
        pipe.close()
    return path
