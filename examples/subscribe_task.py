"""Print every task procmem recognises, with what comes next (eclipse-zenoh + msgpack only).

    python examples/subscribe_task.py                                          # tcp/127.0.0.1:7447
    python examples/subscribe_task.py -e tls/127.0.0.1:7447 -c certs/app.json5   # a secured bus
"""
import argparse
import json
import os

import msgpack
import zenoh

parser = argparse.ArgumentParser(description="print the tasks procmem recognises")
router = os.environ.get("PROCMEM_CONNECT") or f"tcp/127.0.0.1:{os.environ.get('PROCMEM_PORT') or 7447}"
parser.add_argument("-e", "--connect", default=router, help=f"router endpoint (default {router})")
parser.add_argument("-c", "--config", help="a Zenoh config file, e.g. certs/app.json5 from procmem certs")
args = parser.parse_args()

conf = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps(args.connect.split(",")))
conf.insert_json5("scouting/multicast/enabled", "false")

with zenoh.open(conf) as session, session.declare_subscriber("procmem/default/task/recognized") as subscriber:
    for sample in subscriber:
        task = msgpack.unpackb(sample.payload.to_bytes())
        top = task["candidates"][0]["activation"] if task["candidates"] else None
        known = "known" if task["known"] else "unknown"  # unknown: a task never demonstrated
        print(task["name"], top and round(top, 4), known, "next:", task["remaining"], flush=True)
