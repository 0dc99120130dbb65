"""Print every task procmem recognises, with what comes next (eclipse-zenoh + msgpack only)."""
import msgpack
import zenoh

conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", '["tcp/127.0.0.1:7447"]')
conf.insert_json5("scouting/multicast/enabled", "false")

with zenoh.open(conf) as session:
    for sample in session.declare_subscriber("procmem/default/task/recognized"):
        task = msgpack.unpackb(sample.payload.to_bytes())
        best = task["candidates"][0] if task["candidates"] else None
        print(task["name"], best and round(best["activation"], 4), "next:", task["remaining"], flush=True)
