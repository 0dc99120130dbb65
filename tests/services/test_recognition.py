import dataclasses

import numpy as np
import pytest

from procmem.errors import ModelError
from procmem.persistence.models import load_model, save_model
from procmem.services.recognition import RecognitionService
from procmem.services.segmentation import SegmentationService
from procmem.wire import keys
from tests.services.perception import (
    assert_start_up_error,
    blank_frame,
    run_over_bus,
    scene_frame,
    tiny_model,
)
from tests.validate import validate_message


def _hypotheses(n=4):
    seg = SegmentationService()
    frames = [scene_frame(i, shift=2 * i) for i in range(n)]
    return [seg.handle("frame", f)[0][1] for f in frames] + [seg.handle("frame", blank_frame(n))[0][1]]


def test_handle_labels_the_known_objects_and_keeps_per_stream_state():
    service = RecognitionService(tiny_model())
    hyps = _hypotheses()
    obs = [service.handle("hypotheses", h)[0][1] for h in hyps]
    for o in obs:
        validate_message(o)
    assert [o.label for o in obs[0].objects] == ["right", "left"]  # largest (right) first
    assert [o.box for o in obs[0].objects] == [h.box for h in hyps[0].objects]
    assert obs[-1].objects == [] and obs[-1].action == "idle" and obs[-1].target is None
    assert all(o.action in ("idle", "move") for o in obs)
    # replaying the stream from seq 0 resets the speed history: same outputs again
    again = [service.handle("hypotheses", h)[0][1] for h in hyps]
    assert again == obs
    assert keys.OBSERVATION in RecognitionService.outputs


def test_the_action_prior_of_the_target_class_weighs_the_forest():
    first = _hypotheses()[0]
    near = first.objects[0]
    hyps = []
    for i in range(4):  # a hand moving 5 cm a frame next to the first object
        c = [near.centroid[0] + 0.05 * i, near.centroid[1], near.centroid[2]]
        hand = dataclasses.replace(near, centroid=c)
        hyps.append(dataclasses.replace(first, seq=i, stamp_ns=first.stamp_ns + i * 10**8, hand=hand))
    model = tiny_model()
    service = RecognitionService(model)
    plain = [service.handle("hypotheses", h)[0][1] for h in hyps]
    assert any(o.action == "move" for o in plain)
    never = np.ones((len(model.objects.classes_), len(model.actions.classes_)))
    never[:, list(model.actions.classes_).index("move")] = 0.0  # no object is ever moved
    service = RecognitionService(dataclasses.replace(model, action_prior=never))
    weighed = [service.handle("hypotheses", h)[0][1] for h in hyps]
    assert all(o.action == "idle" for o in weighed)
    assert [o.objects for o in weighed] == [o.objects for o in plain]


def test_a_frame_stamped_before_the_previous_one_is_counted_and_leaves_the_history_alone():
    first = _hypotheses()[0]
    near = first.objects[0]
    hyps = []
    for i in range(6):  # a hand moving 5 cm a frame next to the first object, 0.1 s apart
        c = [near.centroid[0] + 0.05 * i, near.centroid[1], near.centroid[2]]
        hand = dataclasses.replace(near, centroid=c)
        hyps.append(dataclasses.replace(first, seq=i, stamp_ns=first.stamp_ns + i * 10**8, hand=hand))
    clean = RecognitionService(tiny_model())
    expected = [clean.handle("hypotheses", h)[0][1] for h in hyps[:3] + hyps[4:]]
    service = RecognitionService(tiny_model())
    back = dataclasses.replace(hyps[3], stamp_ns=hyps[1].stamp_ns)  # the camera's clock stepped back
    got = [service.handle("hypotheses", h)[0][1] for h in [*hyps[:3], back, *hyps[4:]]]
    assert service.recognizer.dropped == {"stamp_backwards": 1}
    assert got[3].action == "idle" and got[3].target is None and len(got[3].objects) == len(back.objects)
    assert got[:3] + got[4:] == expected  # the frames after it as if it never came
    validate_message(got[3])


def test_model_round_trip_and_clear_errors(tmp_path):
    model = tiny_model()
    path = tmp_path / "m.npz"
    save_model(model, path)
    loaded = load_model(path)
    X = np.random.default_rng(0).normal(0, 1, (3, model.objects.coef_.shape[1]))
    assert np.array_equal(loaded.objects.decision_function(X), model.objects.decision_function(X))
    A = np.random.default_rng(1).normal(0, 1, (3, model.actions.n_features_in_))
    assert np.array_equal(loaded.actions.decision_function(A), model.actions.decision_function(A))
    assert loaded.action_prior is not None and np.all(loaded.action_prior == 1.0)  # none given: 1
    with pytest.raises(ModelError, match="does not exist"):
        load_model(tmp_path / "missing.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelError, match="not a readable npz"):
        load_model(tmp_path / "bad.npz")
    arrays = dict(np.load(path))
    arrays["feature_version"] = np.asarray(99)
    np.savez(tmp_path / "old.npz", **arrays)
    with pytest.raises(ModelError, match="feature version 99"):
        load_model(tmp_path / "old.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ModelError, match="no array"):
        load_model(tmp_path / "other.npz")


@pytest.mark.slow
def test_the_recognition_process_over_the_bus(router, bus_cfg, tmp_path):
    path = tmp_path / "m.npz"
    save_model(tiny_model(), path)
    hyps = _hypotheses()
    service = RecognitionService(load_model(path))
    expected = [service.handle("hypotheses", h)[0][1] for h in hyps]
    got, acks, err, code = run_over_bus(
        bus_cfg,
        router.endpoint,
        "recognition",
        ["--model", str(path)],
        [("hypotheses", h) for h in hyps],
        "observation",
    )
    assert got == expected
    assert [a.frame_seq for a in acks] == [h.seq for h in hyps]
    assert code == 0, err


def test_missing_model_fails_before_going_alive(tmp_path):
    assert_start_up_error("recognition", "--model", str(tmp_path / "none.npz"))
