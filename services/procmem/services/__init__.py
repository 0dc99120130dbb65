"""One module per process (capture, segmentation, recognition, voting, memory, router).

Each is a thin ``Service``: it subscribes, adapts messages to core types, calls the core and
publishes; ``procmem.bus`` runs it on Zenoh and ``pipeline.InProcessPipeline`` wires the same objects
in one process.
"""
