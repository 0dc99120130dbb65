"""Session modes: ``--mode``/``$PROCMEM_MODE``, and peers behind procmem's router reaching each other."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from procmem.bus import Bus, Inbox, add_bus_args, bus_config_from_args
from procmem.bus import wait_for as bus_wait_for
from procmem.errors import ConfigError
from procmem.wire import keys


def parse(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_bus_args(p)
    return p.parse_args(argv)


def test_mode_comes_from_the_flag_then_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PROCMEM_MODE", raising=False)
    assert bus_config_from_args(parse([])).mode == "client"
    monkeypatch.setenv("PROCMEM_MODE", "peer")
    assert bus_config_from_args(parse([])).mode == "peer"
    assert bus_config_from_args(parse(["--mode", "client"])).mode == "client"
    monkeypatch.setenv("PROCMEM_MODE", "mesh")
    with pytest.raises(ConfigError, match="PROCMEM_MODE"):
        bus_config_from_args(parse([]))


@pytest.mark.slow
def test_peers_link_directly_and_deliver_in_order(bus_cfg) -> None:  # type: ignore[no-untyped-def]
    """Two peers connected to the router find each other (gossip) and get each other's puts.

    Without gossip the router forwards nothing between two peers, so none would arrive.
    """
    peer = dataclasses.replace(bus_cfg, mode="peer")
    key = keys.FRAME.key(peer.namespace)
    with Bus(peer, "sender") as sender, Bus(peer, "receiver") as receiver:
        inbox = Inbox()
        receiver.subscribe([key], inbox)
        assert sender.session is not None
        assert bus_wait_for(lambda: any(True for _ in sender.session.info.peers_zid()), 10.0)
        payloads = [bytes([i]) * 300_000 for i in range(20)]  # frame-sized: fragmented, SHM
        for p in payloads:
            sender.put(key, p, "application/octet-stream")
        got: list[bytes] = []
        while len(got) < len(payloads) and (item := inbox.get(timeout=5.0)) is not None:
            got.append(item[1])
    assert got == payloads
