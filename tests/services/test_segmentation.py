import pytest

from procmem.services.segmentation import SegmentationService
from procmem.wire import keys, messages
from tests.services.perception import assert_start_up_error, blank_frame, run_over_bus, scene_frame
from tests.validate import validate_message


def test_handle_gives_one_valid_hypotheses_per_frame_with_status():
    service = SegmentationService()
    out = service.handle("frame", scene_frame(0))
    assert [t for t, _ in out] == [keys.HYPOTHESES]
    hyps = out[0][1]
    validate_message(hyps)
    assert hyps.status == "ok" and len(hyps.objects) == 2 and hyps.hand is not None
    assert all(len(h.patch) == 1024 for h in [*hyps.objects, hyps.hand])
    assert hyps.objects[0].area >= hyps.objects[1].area
    blank = service.handle("frame", blank_frame(1))[0][1]
    assert (blank.status, blank.plane, blank.objects, blank.hand) == ("no_depth", None, [], None)
    assert service.ack("frame", blank_frame(1)) == messages.Ack(
        seq=0,
        service="segmentation",
        frame_seq=1,
        controls=None,
        emitted=None,
        stream=None,
        qos="deterministic",
        dropped={},
    )


@pytest.mark.slow
def test_the_segmentation_process_over_the_bus(router, bus_cfg):
    frames = [scene_frame(0), scene_frame(1, shift=3), blank_frame(2), scene_frame(3, shift=-4)]
    expected = [SegmentationService().handle("frame", f)[0][1] for f in frames]
    got, acks, err, code = run_over_bus(
        bus_cfg, router.endpoint, "segmentation", [], [("frame", f) for f in frames], "hypotheses"
    )
    assert got == expected
    assert [a.frame_seq for a in acks] == [0, 1, 2, 3]
    assert [h.status for h in got] == ["ok", "ok", "no_depth", "ok"]
    assert code == 0, err
    assert "rejected" in err


def test_bad_skin_model_is_a_start_up_error(tmp_path):
    assert_start_up_error("segmentation", "--skin", str(tmp_path / "none.npz"))
