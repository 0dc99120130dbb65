"""The procedural-memory library: EM-ART (``ProceduralMemory``) on fusion ART (``FusionART``).

What the docs import; cheap (numpy only: no zenoh, no sqlite). The memory *service*, which runs
it on the bus, is ``procmem.services.memory``.
"""

from procmem.core.emart import ProceduralMemory, RecallCandidate
from procmem.core.fusion_art import FusionART
from procmem.persistence.memory_file import load_memory, save_memory

__all__ = ["FusionART", "ProceduralMemory", "RecallCandidate", "load_memory", "save_memory"]
