"""The procedural-memory library: EM-ART (``ProceduralMemory``) on fusion ART (``FusionART``).

What the docs import; cheap (numpy only: no zenoh, no sqlite). ``tune`` chooses a memory's
settings by cross-validation on the sequences it is given. The memory *service*, which runs it on
the bus, is ``procmem.services.memory``.
"""

from procmem.core.emart import ProceduralMemory, RecallCandidate
from procmem.core.fusion_art import FusionART
from procmem.core.tune import tune
from procmem.persistence.memory_file import load_memory, save_memory

__all__ = ["FusionART", "ProceduralMemory", "RecallCandidate", "load_memory", "save_memory", "tune"]
