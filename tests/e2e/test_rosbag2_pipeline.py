"""A ROS 2 bag through ``procmem import rosbag2`` into the pipeline: the memory learns its task.

The bag is a bundled demonstration written out with ``procmem export ros2`` (sensor_msgs Image
and CameraInfo, as a camera driver records them); imported with ``--task``, replayed in
lockstep into the five processes, it must teach the memory the paper's execution list.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from procmem.bus import Bus, Inbox
from procmem.core.tasks import TASKS
from procmem.recording.replay import ReplayOptions, replay
from procmem.wire import codec, keys
from procmem.wire.messages import ProcedureLearned
from tests.conftest import procmem_cmd
from tests.e2e.conftest import Pipeline, recording

NS = "/procmem/default"


def test_an_imported_bag_teaches_the_memory_its_task(pipeline: Pipeline, tmp_path: Path) -> None:
    bag, demo = tmp_path / "pour-ros2.mcap", tmp_path / "pour.mcap"
    assert (
        subprocess.run(
            procmem_cmd("export", "ros2", str(recording("train/pour-bottle-1.mcap")), "-o", str(bag))
        ).returncode
        == 0
    )
    topics = (
        "--color",
        f"{NS}/color/image_raw",
        "--depth",
        f"{NS}/depth/image_raw",
        "--camera-info",
        f"{NS}/color/camera_info",
    )
    r = subprocess.run(
        procmem_cmd("import", "rosbag2", str(bag), "-o", str(demo), *topics, "--task", "pour-bottle"),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    with Bus(pipeline.cfg, "e2e-bag") as bus:
        inbox = Inbox()
        bus.subscribe([keys.PROCEDURE_LEARNED.key(pipeline.cfg.namespace)], inbox)
        replay(bus, [demo], ReplayOptions(rate=0.0, lockstep=True, window=8, keys=("frame", "demo/control")))
        item = inbox.get(timeout=10.0)  # lockstep has drained the memory; its output is on its way
    assert item is not None
    learned = codec.decode(item[1], item[2], expected=ProcedureLearned)
    assert learned.name == "pour-bottle" and [tuple(s) for s in learned.sequence] == list(
        TASKS["pour-bottle"]
    )
