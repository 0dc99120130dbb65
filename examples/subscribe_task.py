"""Print every task procmem recognises, with what comes next (eclipse-zenoh + msgpack only)."""
import msgpack
import zenoh

conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", '["tcp/127.0.0.1:7447"]')
conf.insert_json5("scouting/multicast/enabled", "false")

with zenoh.open(conf) as session, session.declare_subscriber("procmem/default/task/recognized") as subscriber:
    for sample in subscriber:
        task = msgpack.unpackb(sample.payload.to_bytes())
        top = task["candidates"][0]["activation"] if task["candidates"] else None
        print(task["name"], top and round(top, 4), "next:", task["remaining"], flush=True)
