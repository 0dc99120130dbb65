"""Ask procmem's memory which task starts with these executions (eclipse-zenoh + msgpack only).

    python examples/query_memory.py                                          # tcp/127.0.0.1:7447
    python examples/query_memory.py -e tls/127.0.0.1:7447 -c certs/app.json5   # a secured bus
"""
import argparse
import json
import os

import msgpack
import zenoh

parser = argparse.ArgumentParser(description="ask procmem's memory which task starts with a cue")
router = os.environ.get("PROCMEM_CONNECT") or f"tcp/127.0.0.1:{os.environ.get('PROCMEM_PORT') or 7447}"
parser.add_argument("-e", "--connect", default=router, help=f"router endpoint (default {router})")
parser.add_argument("-c", "--config", help="a Zenoh config file, e.g. certs/app.json5 from procmem certs")
args = parser.parse_args()

conf = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps(args.connect.split(",")))
conf.insert_json5("scouting/multicast/enabled", "false")

with zenoh.open(conf) as session:
    for reply in session.get("procmem/default/memory/recall?cue=bottle:grasp,bottle:move", timeout=5):
        if reply.ok is not None:
            answer = msgpack.unpackb(reply.ok.payload.to_bytes())
            print(answer["name"], "then", answer["remaining"], flush=True)
