"""Messages <-> core: turn wire messages into the arrays and dataclasses the core computes on, and back."""
