"""procmem: robots that learn procedures by watching people.

Layers, bottom up (docs/layers.md): ``core`` (pure algorithms on numpy arrays and small
dataclasses), ``wire`` (messages, codec, schemas, keys), ``adapters`` (messages <-> core),
``persistence`` (the memory database, model files), ``services`` (one module per process), the
shell (``bus``, ``recording``, ``launcher``), ``workflows`` and ``cli``. ``procmem.memory`` is the
procedural-memory library.
"""

__version__ = "0.1.0"
