"""MCAP recording and replay of bus traffic: one channel per key, the verbatim msgpack bytes."""
