"""Segmentation replicas take their share of the frames; recognition handles the replicas'
hypotheses in frame order (per stream run), or on a live stream without waiting."""

from __future__ import annotations

import pytest

from procmem import settings
from procmem.errors import ConfigError
from procmem.services.recognition import RecognitionService
from procmem.services.segmentation import SegmentationService
from procmem.wire import keys, messages, streams
from tests.services.perception import scene_frame, tiny_model

FRAMES = 6


def hypotheses() -> list[messages.Hypotheses]:
    seg = SegmentationService()
    return [seg.handle("frame", scene_frame(i, shift=2 * i))[0][1] for i in range(FRAMES)]


def test_each_replica_takes_every_nth_frame_under_its_own_name() -> None:
    replicas = [SegmentationService(replica=(k, 2)) for k in (1, 2)]
    frames = [scene_frame(i, shift=2 * i) for i in range(FRAMES)]
    taken = [[f.seq for f in frames if r.handle("frame", f)] for r in replicas]
    assert taken == [[0, 2, 4], [1, 3, 5]]
    assert [r.process for r in replicas] == ["segmentation-1", "segmentation-2"]
    acks = [replicas[0].ack("frame", f) for f in frames[:2]]
    assert acks[0] is not None and acks[0].service == "segmentation-1" and acks[1] is None
    assert SegmentationService().process == "segmentation"


def test_recognition_restores_frame_order_from_two_replicas() -> None:
    hyps = hypotheses()
    one = RecognitionService(tiny_model())
    expected = [one.handle("hypotheses", h)[0][1] for h in hyps]
    two = RecognitionService(tiny_model(), segmentation_replicas=2)
    two.current = streams.Tag("s", 0, lossless=True)
    arrival = [hyps[i] for i in (1, 3, 0, 2, 5, 4)]  # each replica in its order, interleaved
    got, watermarks = [], []
    for h in arrival:
        outs = two.handle("hypotheses", h)
        got += [o for _, o in outs]
        ack = two.ack("hypotheses", h)
        watermarks.append(None if ack is None else ack.frame_seq)
    assert got == expected
    assert watermarks == [None, None, 1, 3, None, 5]
    # another run of the stream (a rewind) starts over, in order again
    two.current = streams.Tag("s", 1, lossless=True)
    again = [o for h in arrival for _, o in two.handle("hypotheses", h)]
    assert again == expected


def test_on_a_live_stream_nothing_waits_and_a_late_one_is_dropped() -> None:
    hyps = hypotheses()
    rec = RecognitionService(tiny_model(), segmentation_replicas=2)
    rec.current = streams.Tag("camera", 0)
    handled = [o.seq for h in (hyps[1], hyps[0], hyps[2]) for _, o in rec.handle("hypotheses", h)]
    assert handled == [1, 2]
    assert rec.drops() == {"late": 1}


def test_replica_settings() -> None:
    assert settings.replica(None, {}) == (1, 1)
    assert settings.replica("2/3", {}) == (2, 3)
    assert settings.replica(None, {settings.REPLICA_ENV: "1/2"}) == (1, 2)
    assert settings.replicas("segmentation", None, {"PROCMEM_SEGMENTATION_REPLICAS": "4"}) == 4
    assert settings.replicas("segmentation", 2, {"PROCMEM_SEGMENTATION_REPLICAS": "4"}) == 2
    for bad in ("0/2", "3/2", "x", "1/"):
        with pytest.raises(ConfigError, match="--replica"):
            settings.replica(bad, {})
    with pytest.raises(ConfigError, match="replicas"):
        settings.replicas("segmentation", 0, {})
    assert keys.service_of("segmentation-2") == "segmentation"
    assert keys.service_of("recognition") == "recognition"
    assert keys.service_of("voting-2") == "voting-2"
