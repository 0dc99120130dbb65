"""The service inbox: arrival order across keys; ring-limited (live frame) keys keep their newest."""

from __future__ import annotations

from procmem.bus import Inbox


def drain(inbox: Inbox) -> list[tuple[str, bytes]]:
    out = []
    while (item := inbox.get(timeout=0.0)) is not None:
        out.append(item[:2])
    return out


def test_ring_keys_keep_the_newest_and_count_the_rest() -> None:
    inbox = Inbox(ring_keys=frozenset({"frame"}), ring=2)
    for i in range(5):
        inbox.put("frame", bytes([i]), "e")
        inbox.put("mark", bytes([i]), "e")
    assert drain(inbox) == [
        ("mark", b"\x00"),
        ("mark", b"\x01"),
        ("mark", b"\x02"),
        ("frame", b"\x03"),
        ("mark", b"\x03"),
        ("frame", b"\x04"),
        ("mark", b"\x04"),
    ]
    assert inbox.dropped.total() == 3


def test_other_keys_are_never_dropped() -> None:
    inbox = Inbox()
    for i in range(100):
        inbox.put("frame", bytes([i]), "e")
    assert [p for _, p in drain(inbox)] == [bytes([i]) for i in range(100)]
    assert inbox.dropped.total() == 0
