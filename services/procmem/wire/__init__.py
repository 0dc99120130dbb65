"""The wire format: every message type, its msgpack codec, its JSON Schema and the keys it travels on.

This is the contract between processes (and with other apps); nothing here talks to the bus.
"""
