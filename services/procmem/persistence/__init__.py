"""Files procmem keeps: the procedural-memory database (SQLite) and model files (npz, never pickle)."""
