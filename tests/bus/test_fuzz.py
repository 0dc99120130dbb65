"""Generated messages thrown at every service's ``handle`` through the path ``serve`` takes
(``bus.serve.handle_payload``): whatever arrives, nothing raises, a message the codec lets through
is handled and acknowledged, every output is valid against its JSON Schema. Seeded and bounded:
the same examples every run, a fixed number of them."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import msgpack
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from procmem.bus.serve import Rejections, handle_payload
from procmem.core.tasks import ACTIONS, IDLE, OBJECTS
from procmem.persistence.models import load_model
from procmem.persistence.store import MemoryStore
from procmem.services.memory import MemoryService
from procmem.services.recognition import RecognitionService
from procmem.services.segmentation import SegmentationService
from procmem.services.service import Service
from procmem.services.voting import VotingService
from procmem.wire import codec, messages
from tests.examples import EXAMPLES
from tests.validate import validate_message

EXAMPLES_PER_SERVICE = 120
MIN_HANDLED = 10
"""At least this many generated messages must pass the codec and reach ``handle``."""
SEED = 13
SETTINGS = settings(
    max_examples=EXAMPLES_PER_SERVICE,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

seqs = st.integers(-2, 40)
stamps = st.integers(0, 2**62)
floats = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([0.0, float("nan"), float("inf"), -0.0]))
labels = st.sampled_from([*OBJECTS, "unknown", ""])
actions = st.sampled_from([*ACTIONS, IDLE, "juggle"])
good_boxes = st.lists(st.integers(0, 320), min_size=4, max_size=4)
boxes = st.one_of(good_boxes, good_boxes, good_boxes, st.lists(st.integers(-2, 320), min_size=3, max_size=5))


@st.composite
def frames(draw: Any) -> messages.Frame:
    w, h = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    return messages.Frame(
        seq=draw(seqs),
        stamp_ns=draw(stamps),
        frame_id="cam",
        width=w,
        height=h,
        color_encoding=draw(st.sampled_from(["rgb8", "bgr8"])),
        color=draw(st.binary(min_size=w * h * 3, max_size=w * h * 3)),
        depth=draw(st.binary(min_size=w * h * 2, max_size=w * h * 2)),
        depth_scale=draw(st.sampled_from([1000.0, 5000.0, 1e-9, 1000.0, 0.0])),
        fx=draw(st.floats(0.5, 2000.0)),
        fy=draw(st.floats(0.5, 2000.0)),
        cx=draw(st.floats(-50.0, 50.0)),
        cy=draw(st.floats(-50.0, 50.0)),
        gravity=draw(st.sampled_from([None, [0.0, 1.0, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 0.0]])),
    )


@st.composite
def hypothesis_(draw: Any) -> messages.Hypothesis:
    return messages.Hypothesis(
        box=draw(boxes),
        area=draw(st.integers(-1, 10_000)),
        centroid=draw(st.lists(st.floats(-5, 5), min_size=3, max_size=3)),
        height=draw(floats),
        angle=draw(st.floats(-90, 89.9) | st.floats(-120, 120)),
        patch=draw(st.binary(min_size=1024, max_size=1024) | st.binary(max_size=8)),
    )


@st.composite
def hypotheses(draw: Any) -> messages.Hypotheses:
    return messages.Hypotheses(
        seq=draw(seqs),
        stamp_ns=draw(stamps),
        frame_id="cam",
        width=draw(st.integers(-1, 640)),
        height=draw(st.integers(-1, 480)),
        status=draw(st.sampled_from(["ok", "no_plane", "no_depth", "size_mismatch"])),
        plane=draw(st.one_of(st.none(), st.lists(floats, min_size=4, max_size=4))),
        inlier_fraction=draw(st.floats(0, 1) | st.floats(-0.5, 1.5)),
        objects=draw(st.lists(hypothesis_(), max_size=3)),
        hand=draw(st.one_of(st.none(), hypothesis_())),
    )


@st.composite
def observations(draw: Any) -> messages.Observation:
    objects = draw(
        st.lists(st.builds(messages.ObjectLabel, label=labels, score=floats, box=boxes), max_size=4)
    )
    return messages.Observation(
        seq=draw(seqs),
        stamp_ns=draw(stamps),
        frame_id="cam",
        objects=objects,
        action=draw(actions),
        action_score=draw(floats),
        target=draw(st.one_of(st.none(), st.integers(-1, 5))),
    )


marks = st.builds(
    messages.DemoControl,
    seq=st.integers(0, 9),
    stamp_ns=stamps,
    command=st.sampled_from(["start", "end", "reset"]),
    task=st.sampled_from(["pour-bottle", "toast-bread", ""]),
    frame_seq=st.integers(-2, 40),
)


@st.composite
def executions(draw: Any) -> messages.Execution:
    first = draw(seqs)
    return messages.Execution(
        seq=draw(seqs),
        stamp_ns=draw(stamps),
        object=draw(labels),
        action=draw(actions),
        first_seq=first,
        last_seq=first + draw(st.integers(-1, 20)),
        first_stamp_ns=draw(stamps),
        last_stamp_ns=draw(stamps),
        frames=draw(st.integers(0, 30)),
        vote_share=draw(st.floats(-0.1, 1.1) | st.just(float("nan"))),
    )


acks = st.builds(
    lambda seq, w, c, e: dataclasses.replace(
        EXAMPLES[messages.Ack], seq=seq, frame_seq=w, controls=c, emitted=e, stream=None, dropped={}
    ),
    st.integers(0, 9),
    seqs,
    st.one_of(st.none(), st.integers(-1, 9)),
    st.one_of(st.none(), st.integers(-1, 40)),
)


def encoded(msg: Any) -> tuple[bytes, str]:
    """Packed as it would travel, without the codec's checks on the way out."""
    body = codec.to_dict(msg)
    body["schema"] = f"{msg.SCHEMA}/{msg.MAJOR}"
    return msgpack.packb(body, use_bin_type=True), codec.encoding_of(type(msg))


garbage = st.tuples(
    st.binary(max_size=40), st.sampled_from([codec.encoding_of(messages.Frame), "text/plain"])
)
INPUTS = {
    "segmentation": st.tuples(
        st.just("frame"), st.one_of(frames().map(encoded), frames().map(encoded), garbage)
    ),
    "recognition": st.tuples(
        st.just("hypotheses"), st.one_of(hypotheses().map(encoded), hypotheses().map(encoded), garbage)
    ),
    "voting": st.one_of(
        st.tuples(st.just("observation"), observations().map(encoded)),
        st.tuples(st.just("demo/control"), st.one_of(marks.map(encoded), garbage)),
    ),
    "memory": st.one_of(
        st.tuples(st.just("execution"), executions().map(encoded)),
        st.tuples(st.just("execution/demo"), marks.map(encoded)),
        st.tuples(st.just("ack/voting"), st.one_of(acks.map(encoded), garbage)),
    ),
}


def build(name: str, tmp: Path) -> Service:
    if name == "segmentation":
        return SegmentationService()
    if name == "recognition":
        return RecognitionService(load_model())
    if name == "voting":
        return VotingService()
    return MemoryService(MemoryStore(tmp / "fuzz.sqlite3"))


@pytest.mark.parametrize("name", list(INPUTS))
def test_no_generated_message_breaks_a_service(name: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    service = build(name, tmp_path_factory.mktemp(name))
    rejections = Rejections(name)
    handled: list[str] = []

    @seed(SEED)
    @SETTINGS
    @given(st.lists(INPUTS[name], min_size=1, max_size=6))
    def run(stream: list[tuple[str, tuple[bytes, str]]]) -> None:
        for key, (payload, encoding) in stream:
            before = rejections.total
            outputs, ack, kind = handle_payload(service, key, payload, encoding, rejections)
            if kind is None:  # let through by the codec: handled without error, outputs valid
                assert rejections.total == before
                handled.append(key)
                for topic, out in outputs:
                    assert topic in service.outputs
                    validate_message(out)
            if ack is not None:
                validate_message(ack)
                assert ack.service == name

    run()
    # the codec's rejections have snake_case kinds; anything else is an exception a service raised
    crashes = {kind: n for kind, n in rejections.counts.items() if kind[0].isupper()}
    assert crashes == {}, f"{name} raised on messages the codec accepted: {dict(rejections.counts)}"
    assert len(handled) >= MIN_HANDLED, (
        len(handled),
        dict(rejections.counts),
    )  # not all rejected
