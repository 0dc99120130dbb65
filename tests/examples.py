"""One valid example of every message type, shared by the codec and schema tests."""

from __future__ import annotations

from typing import Any

from procmem.wire import messages as m

PATCH = bytes(range(256)) * 4


def hypothesis(x: int = 10) -> m.Hypothesis:
    return m.Hypothesis(
        box=[x, 20, 30, 40], area=900, centroid=[0.1, -0.05, 0.9], height=0.12, angle=5.0, patch=PATCH
    )


EXAMPLES: dict[type, Any] = {
    m.Frame: m.Frame(
        seq=3,
        stamp_ns=1_700_000_000_000_000_000,
        frame_id="camera",
        width=2,
        height=1,
        color_encoding="bgr8",
        color=b"\x01\x02\x03\x04\x05\x06",
        depth=b"\xe8\x03\x00\x00",
        depth_scale=1000.0,
        fx=285.17,
        fy=285.17,
        cx=159.5,
        cy=119.5,
        gravity=[0.0, 0.8, 0.6],
    ),
    m.GroundTruth: m.GroundTruth(
        seq=3,
        stamp_ns=5,
        hand_box=[1, 2, 3, 4],
        object="bottle",
        action="grasp",
        execution=0,
        objects=[
            m.TruthObject(label="bottle", box=[1, 2, 8, 1], mask=b"\xff", visible_fraction=1.0, held=True)
        ],
    ),
    m.DemoControl: m.DemoControl(seq=0, stamp_ns=5, command="start", task="pour-bottle", frame_seq=-1),
    m.Hypotheses: m.Hypotheses(
        seq=3,
        stamp_ns=5,
        frame_id="camera",
        width=320,
        height=240,
        status="ok",
        plane=[0.0, -0.7, -0.7, 0.6],
        inlier_fraction=0.8,
        objects=[hypothesis(), hypothesis(50)],
        hand=hypothesis(90),
    ),
    m.Observation: m.Observation(
        seq=3,
        stamp_ns=5,
        frame_id="camera",
        action="grasp",
        action_score=0.7,
        target=0,
        objects=[m.ObjectLabel(label="bottle", score=1.2, box=[1, 2, 3, 4])],
    ),
    m.Execution: m.Execution(
        seq=0,
        stamp_ns=9,
        object="bottle",
        action="grasp",
        first_seq=1,
        last_seq=9,
        first_stamp_ns=1,
        last_stamp_ns=9,
        frames=9,
        vote_share=0.9,
    ),
    m.TaskRecognition: m.TaskRecognition(
        seq=0,
        stamp_ns=9,
        mode="seed",
        cue=[["bottle", "grasp"]],
        candidates=[m.Candidate(procedure_id=1, name="pour-bottle", activation=0.206, match=0.729)],
        procedure_id=1,
        name="pour-bottle",
        sequence=[["bottle", "grasp"], ["bottle", "move"]],
        remaining=[["bottle", "move"]],
        known=True,
    ),
    m.ProcedureLearned: m.ProcedureLearned(
        seq=0,
        stamp_ns=9,
        procedure_id=0,
        name="pour-bottle",
        sequence=[["bottle", "grasp"]],
        demonstrations=1,
        created=True,
    ),
    m.Procedure: m.Procedure(procedure_id=0, name="t", sequence=[["a", "b"]], demonstrations=3),
    m.ProcedureList: m.ProcedureList(
        procedures=[m.Procedure(procedure_id=0, name="t", sequence=[], demonstrations=1)]
    ),
    m.MemoryStats: m.MemoryStats(
        procedures=1, executions=4, objects=["bottle"], actions=["grasp"], learned=1, recognitions=0
    ),
    m.ReplyError: m.ReplyError(error="unknown procedure 7"),
    m.MissingFrames: m.MissingFrames(
        seq=0, stamp_ns=9, task="pour-bottle", frames=21, longest_gap_s=2.2, max_gap_s=0.25
    ),
    m.Ack: m.Ack(
        seq=0,
        service="voting",
        frame_seq=3,
        controls=1,
        emitted=2,
        stream="r1/0@0",
        qos="live",
        dropped={"qos": 2},
    ),
}
