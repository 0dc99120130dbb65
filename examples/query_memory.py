"""Ask procmem's memory which task starts with these executions (eclipse-zenoh + msgpack only)."""
import msgpack
import zenoh

conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", '["tcp/127.0.0.1:7447"]')
conf.insert_json5("scouting/multicast/enabled", "false")

with zenoh.open(conf) as session:
    for reply in session.get("procmem/default/memory/recall?cue=bottle:grasp,bottle:move", timeout=5):
        if reply.ok is not None:
            answer = msgpack.unpackb(reply.ok.payload.to_bytes())
            print(answer["name"], "then", answer["remaining"], flush=True)
