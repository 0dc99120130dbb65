"""The voting service: handle() on its own (marks, acks, drops), then the real process over Zenoh."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path
from typing import Any

import pytest

from procmem.bus import Bus, Inbox, wait_for
from procmem.core.tasks import TASKS
from procmem.errors import ConfigError
from procmem.services.voting import VotingService
from procmem.wire import codec, keys, messages
from tests.conftest import procmem_cmd
from tests.validate import validate_message, validate_payload

Label = tuple[str, str] | None
WATER = list(TASKS["water-flower"])
SCENE = ("watering_pot", "flowerpot", "bottle")


def observation(seq: int, label: Label) -> messages.Observation:
    """A frame seeing the scene's objects, the hand doing ``label`` (None: idle)."""
    objects = [messages.ObjectLabel(label=o, score=1.0, box=[10 * i, 0, 8, 8]) for i, o in enumerate(SCENE)]
    return messages.Observation(
        seq=seq,
        stamp_ns=1_000_000_000 + seq * 100_000_000,  # 10 frames/s
        frame_id="camera",
        objects=objects,
        action=label[1] if label else messages.IDLE,
        action_score=1.0,
        target=SCENE.index(label[0]) if label else None,
    )


def control(seq: int, command: str, frame_seq: int, task: str = "water-flower") -> messages.DemoControl:
    return messages.DemoControl(seq=seq, stamp_ns=seq + 1, command=command, task=task, frame_seq=frame_seq)  # type: ignore[arg-type]


def demo_labels(steps: list[tuple[str, str]], n: int = 10, idle: int = 8) -> list[Label]:
    labels: list[Label] = [None] * idle
    for step in steps:
        labels += [step] * n
    return labels + [None] * idle


def demo_stream(steps: list[tuple[str, str]], flip_every: int = 0) -> list[tuple[str, Any]]:
    """start(-1), the frames (a wrong label every ``flip_every`` frames), end(last frame)."""
    labels = demo_labels(steps)
    if flip_every:
        labels = [("bottle", "tilt") if i % flip_every == 3 else x for i, x in enumerate(labels)]
    stream: list[tuple[str, Any]] = [("demo/control", control(0, "start", -1))]
    stream += [("observation", observation(i, x)) for i, x in enumerate(labels)]
    return [*stream, ("demo/control", control(1, "end", len(labels) - 1))]


def feed(service: VotingService, stream: list[tuple[str, Any]]) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for key, msg in stream:
        out += [(topic.suffix, m) for topic, m in service.handle(key, msg)]
    return out


def summary(out: list[tuple[str, Any]]) -> list[Any]:
    return [(m.object, m.action) if k == "execution" else m.command for k, m in out]


def test_a_demonstration_gives_its_executions_between_its_marks() -> None:
    clean = feed(VotingService(), demo_stream(WATER))
    assert summary(clean) == ["start", *WATER, "end"]
    executions = [m for k, m in clean if k == "execution"]
    assert [e.seq for e in executions] == [0, 1, 2, 3]
    first = executions[0]
    assert (first.first_seq, first.last_seq, first.frames, first.vote_share) == (8, 17, 10, 1.0)
    assert first.stamp_ns == first.last_stamp_ns == observation(17, None).stamp_ns
    assert first.first_stamp_ns == observation(8, None).stamp_ns
    noisy = feed(VotingService(), demo_stream(WATER, flip_every=7))
    assert summary(noisy) == ["start", *WATER, "end"]
    assert all(0.7 <= m.vote_share < 1.0 for k, m in noisy if k == "execution")
    for _, m in clean + noisy:
        validate_message(m)


def test_a_mark_is_held_until_its_frame_and_then_closes_the_open_execution() -> None:
    service = VotingService(window_s=0.2, min_duration_s=0.2)
    assert feed(service, [("demo/control", control(0, "start", -1))])[0][1].command == "start"
    labels = [WATER[0]] * 6 + [WATER[1]] * 6
    early = feed(service, [("observation", observation(i, x)) for i, x in enumerate(labels[:10])])
    assert summary(early) == [WATER[0]]
    # the end mark arrives before its frames: held, nothing forwarded
    assert feed(service, [("demo/control", control(1, "end", 11))]) == []
    assert service.ack("demo/control", None).controls == 1
    late = feed(service, [("observation", observation(i, labels[i])) for i in range(10, 12)])
    assert summary(late) == [WATER[1], "end"]
    assert late[0][1].last_seq == 11


def test_a_mark_whose_frame_never_came_goes_before_the_next_frame() -> None:
    service = VotingService(window_s=0, min_duration_s=0.1)
    feed(service, [("demo/control", control(0, "start", -1))])
    feed(service, [("observation", observation(i, WATER[0])) for i in range(5)])
    assert feed(service, [("demo/control", control(1, "end", 6))]) == []
    out = feed(
        service, [("observation", observation(7, WATER[1])), ("observation", observation(8, WATER[1]))]
    )
    assert summary(out) == [WATER[0], "end"]
    assert out[0][1].last_seq == 4


def test_a_new_stream_releases_held_marks_and_restarts_seq_tracking() -> None:
    service = VotingService(window_s=0, min_duration_s=0.1)
    feed(service, [("demo/control", control(0, "start", -1))])
    feed(service, [("observation", observation(i, WATER[0])) for i in range(5)])
    feed(service, [("demo/control", control(1, "end", 20))])  # frames 5..20 were lost
    out = feed(service, [("demo/control", control(2, "reset", -1, "pour-bottle"))])
    assert summary(out) == [WATER[0], "end", "reset"]
    assert service.ack("demo/control", None).frame_seq == -1
    out = feed(service, [("observation", observation(i, WATER[0])) for i in range(3)])
    assert service.dropped.total() == 0 and service.last_seq == 2
    assert summary(out + feed(service, [("demo/control", control(3, "end", 2))])) == [WATER[0], "end"]


def test_repeated_and_out_of_order_observations_are_dropped_and_counted() -> None:
    service = VotingService(window_s=0, min_duration_s=0.1)
    feed(service, [("demo/control", control(0, "start", -1))])
    stream = [observation(i, WATER[0]) for i in (0, 1, 2, 2, 1, 3)] + [observation(4, None)] * 3
    out = feed(service, [("observation", o) for o in stream])
    assert service.dropped == {"repeated": 3, "out_of_order": 1}
    ack = service.ack("observation", stream[-1])
    assert (ack.frame_seq, ack.controls, ack.emitted) == (4, 1, 1)
    assert [(m.first_seq, m.last_seq, m.frames) for _, m in out] == []
    (done,) = [m for _, m in feed(service, [("observation", observation(i, None)) for i in (5, 6)])]
    assert (done.first_seq, done.last_seq, done.frames) == (0, 3, 4)


def test_a_gap_in_seq_numbers_does_not_split_an_execution() -> None:
    service = VotingService(window_s=0.2, min_duration_s=0.2)
    seqs = [*range(6), *range(30, 36)]
    stream: list[tuple[str, Any]] = [("demo/control", control(0, "start", -1))]
    stream += [("observation", observation(s, WATER[0])) for s in seqs]
    out = feed(service, [*stream, ("demo/control", control(1, "end", 35))])
    assert [(m.first_seq, m.last_seq, m.frames) for k, m in out if k == "execution"] == [(0, 35, 12)]


def test_acks_count_forwarded_marks_and_everything_emitted() -> None:
    service = VotingService()
    stream = demo_stream(WATER)
    acks = []
    for key, msg in stream:
        service.handle(key, msg)
        acks.append(service.ack(key, msg))
    assert [a.seq for a in acks] == list(range(len(stream)))
    assert acks[0].frame_seq == -1 and acks[0].controls == 1 and acks[0].emitted == 1
    assert acks[-1].frame_seq == stream[-2][1].seq
    assert (acks[-1].controls, acks[-1].emitted) == (2, 6)
    assert all(a.service == "voting" for a in acks)
    validate_message(acks[-1])


def test_bad_input_is_dropped_or_rejected_and_bad_settings_are_config_errors() -> None:
    service = VotingService()
    # a frame with an impossible target is dropped from the vote but still counts as seen for the marks
    service.handle("demo/control", control(0, "start", -1))
    service.handle("demo/control", control(1, "end", 0))
    bad = dataclasses.replace(observation(0, WATER[0]), target=7)
    assert summary(feed(service, [("observation", bad)])) == ["end"]
    unknown = dataclasses.replace(observation(1, WATER[0]), action="juggle")
    assert feed(service, [("observation", unknown)]) == []
    assert service.dropped == {"bad_target": 1, "bad_action": 1} and service.last_seq == 1
    with pytest.raises(ConfigError):
        VotingService(window_s=-1)
    with pytest.raises(ConfigError):
        VotingService(min_duration_s=float("nan"))


def test_a_stamp_that_goes_backwards_is_dropped_and_counted_but_seen() -> None:
    service = VotingService(window_s=0, min_duration_s=0.1)
    feed(service, [("demo/control", control(0, "start", -1))])
    stream = [observation(i, WATER[0]) for i in range(5)]
    stream[3] = dataclasses.replace(stream[3], stamp_ns=stream[1].stamp_ns)  # a camera clock step back
    stream += [observation(i, None) for i in range(5, 8)]
    out = feed(service, [("observation", o) for o in stream])
    assert service.dropped == {"stamp_backwards": 1} and service.last_seq == 7
    (done,) = [m for _, m in out]
    assert (done.first_seq, done.last_seq, done.frames) == (0, 4, 4)


@pytest.mark.parametrize(("flag", "new"), [("--window", "--window-s"), ("--min-frames", "--min-duration-s")])
def test_the_old_frame_count_flags_fail_with_one_line_naming_the_new_ones(flag: str, new: str) -> None:
    done = subprocess.run(procmem_cmd("run", "voting", flag, "5"), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("procmem: error:") and len(done.stderr.strip().splitlines()) == 1
    assert "seconds" in done.stderr and f"give {new} SECONDS" in done.stderr


def reply_of(bus: Bus, key: str) -> Any:
    """The decoded first reply to a get on ``key`` (a round trip: earlier declarations have landed)."""
    for reply in bus._session().get(key, timeout=5.0):
        if reply.ok is not None:
            return codec.decode(reply.ok.payload.to_bytes())
    return None


@pytest.mark.slow
def test_the_voting_process_over_the_bus_publishes_each_execution_once_in_order(router, bus_cfg) -> None:  # type: ignore[no-untyped-def]
    stream = demo_stream(WATER, flip_every=7) + demo_stream(WATER[:3])
    expected = feed(VotingService(window_s=0.4, min_duration_s=0.3), stream)
    proc = subprocess.Popen(
        procmem_cmd(
            "run",
            "voting",
            "-e",
            router.endpoint,
            "--namespace",
            "test",
            "--window-s",
            "0.4",
            "--min-duration-s",
            "0.3",
        ),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with Bus(bus_cfg, "test-voting") as bus:
            assert wait_for(lambda: "voting" in bus.alive_services(0.5), 20)
            inbox = Inbox()
            ack_key = keys.ack_key("test", "voting")
            bus.subscribe([bus.key(keys.EXECUTION_STREAM), ack_key], inbox)
            assert isinstance(reply_of(bus, ack_key), messages.ReplyError)
            bus.put(bus.key("observation"), b"\x00garbage", "application/msgpack;schema=Observation/1")
            for key, msg in stream:
                bus.publish_to(bus.key(key), msg)
            got: list[tuple[str, Any]] = []
            acks: list[messages.Ack] = []
            # voting acks every message it handled, after publishing what it caused, and samples
            # reach the inbox in publication order: after the last ack every output is in
            while len(acks) < len(stream) + 1 and (item := inbox.get(timeout=30)) is not None:
                key, payload, _ = item
                validate_payload(payload)
                msg = codec.decode(payload)
                if key == ack_key:
                    acks.append(msg)
                else:
                    got.append((key.removeprefix(bus.key("")), msg))
            while (item := inbox.get(timeout=0.0)) is not None:  # anything already in (a duplicate)
                if item[0] != ack_key:
                    got.append((item[0].removeprefix(bus.key("")), codec.decode(item[1])))
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert got == expected
    assert summary(got) == ["start", *WATER, "end", "start", *WATER[:3], "end"]
    assert len(acks) == len(stream) + 1  # one per message; the garbage one is acknowledged as rejected
    assert acks[0].dropped == {"rejected:not_msgpack": 1}
    # counts start afresh with each stream (its first mark): the last one emitted its start, the
    # executions after the first and its end
    starts = [
        i for i, (_, m) in enumerate(expected) if isinstance(m, messages.DemoControl) and m.frame_seq == -1
    ]
    assert (acks[-1].frame_seq, acks[-1].controls, acks[-1].emitted) == (
        stream[-2][1].seq,
        2,
        len(expected) - starts[-1],
    )
    assert proc.returncode == 0, err
    assert "rejected" in err


def write_recording(path: Path, runs: list[tuple[Label, int]]) -> None:
    """A sim-like recording: start mark, GroundTruth per frame from (label, frames) runs, end mark."""
    from procmem.recording.writer import RecordingWriter

    objects = [
        messages.TruthObject(label=o, box=[0, 0, 4, 4], mask=b"\xff\xff", visible_fraction=1.0, held=False)
        for o in SCENE
    ]
    seq, step = 0, -1
    with RecordingWriter(path) as rec:
        rec.write_message("procmem/default/demo/control", control(0, "start", -1), log_time_ns=1)
        for label, n in runs:
            step += label is not None
            for _ in range(n):
                stamp = observation(seq, None).stamp_ns
                truth = messages.GroundTruth(
                    seq=seq,
                    stamp_ns=stamp,
                    objects=objects,
                    hand_box=[1, 1, 2, 2],
                    object=label[0] if label else None,
                    action=label[1] if label else messages.IDLE,
                    execution=step if label else -1,
                )
                rec.write_message("procmem/default/truth", truth, log_time_ns=stamp)
                seq += 1
        rec.write_message("procmem/default/demo/control", control(1, "end", seq - 1), log_time_ns=stamp + 1)


def eval_json(*args: str) -> dict[str, Any]:
    done = subprocess.run(
        procmem_cmd("eval", "executions", "--json", *args), capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return dict(json.loads(done.stdout))


@pytest.mark.slow
def test_eval_executions_scores_recordings_against_their_truth(tmp_path: Path) -> None:
    write_recording(tmp_path / "a-clean.mcap", [(None, 8), *((s, 12) for s in WATER), (None, 8)])
    # a real 2-frame execution is below the minimum: voting drops it, so the sequence is not exact
    short = [(None, 8), (WATER[0], 12), (("bottle", "tilt"), 2), (WATER[1], 12), (None, 8)]
    write_recording(tmp_path / "b-short.mcap", short)
    report = eval_json("--recordings", str(tmp_path / "*.mcap"))
    clean, blip = report["recordings"]
    assert clean["exact"] and clean["edit"] == 1.0 and clean["marks_in_order"]
    assert clean["frame_accuracy"] == 1.0
    assert [tuple(s[0]) for s in clean["truth"]] == WATER
    assert clean["executions"] == clean["truth"]
    assert not blip["exact"] and blip["edit"] == pytest.approx(2 / 3)
    assert blip["f1_counts"]["0.5"] == [2, 0, 1]
    summary = report["summary"]
    assert (summary["recordings"], summary["exact"], summary["exact_fraction"]) == (2, 1, 0.5)
    assert summary["f1@50"] == pytest.approx(2 * 6 / (2 * 6 + 0 + 1))
    flipped = eval_json("--recordings", str(tmp_path / "a-*.mcap"), "--flip", "0.1", "--seed", "3")
    assert flipped == eval_json("--recordings", str(tmp_path / "a-*.mcap"), "--flip", "0.1", "--seed", "3")
    assert flipped["summary"]["exact"] == 1 and min(flipped["recordings"][0]["vote_share"]) < 1.0
    assert 0.8 < flipped["summary"]["frame_accuracy"] < 0.97


def test_eval_executions_errors_are_one_line(tmp_path: Path) -> None:
    for args in (["--recordings", str(tmp_path / "none-*.mcap")], ["--recordings", "x", "--flip", "2"]):
        done = subprocess.run(
            procmem_cmd("eval", "executions", *args), capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 2
        assert done.stderr.startswith("procmem: error:") and len(done.stderr.strip().splitlines()) == 1
