"""Session modes: ``--mode``/``$PROCMEM_MODE``, and peers behind procmem's router reaching each other."""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys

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


@pytest.mark.slow
def test_a_command_leaves_zenoh_logging_to_rust_log(bus_cfg) -> None:  # type: ignore[no-untyped-def]
    """Zenoh's Rust log writes to stdout, which is a command's output (``--json``, watched messages):
    opening a session installs no zenoh log writer unless RUST_LOG asks (services install theirs).

    Seen: a zenoh ERROR line ahead of ``bench pipeline --json``'s document. Proof here: a writer
    installed after the command's session still takes effect (the first one installed wins).
    """
    code = (
        "import sys, zenoh\n"
        "from procmem.bus import Bus\n"
        "from procmem.settings import BusConfig\n"
        f"cfg = BusConfig(connect=({bus_cfg.connect[0]!r},), namespace={bus_cfg.namespace!r})\n"
        "with Bus(cfg, 'probe'):\n"
        "    pass\n"
        "zenoh.init_log_from_env_or('info')\n"
        "with Bus(cfg, 'probe'):\n"
        "    pass\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "INFO" in r.stdout
