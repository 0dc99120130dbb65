"""Every message procmem puts on the bus, as a typed frozen dataclass.

Each top-level message has a ``SCHEMA`` name and a ``MAJOR`` version; its Zenoh encoding is
``application/msgpack;schema=<Name>/<MAJOR>`` and its JSON Schema in ``schemas/<Name>.json`` is
generated from these classes (``procmem.wire.schema``), so code and schema cannot drift apart.
Instants are integer epoch nanoseconds (``*_ns``); lengths are metres; boxes are pixel
``[x, y, w, h]``; an execution is an ``[object, action]`` pair.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from procmem.core.tasks import ACTIONS as ACTIONS  # the vocabulary of the action fields
from procmem.core.tasks import IDLE as IDLE

ColorEncoding = Literal["rgb8", "bgr8"]
HypothesesStatus = Literal["ok", "no_plane", "no_depth", "size_mismatch"]
"""``procmem.core.segment.Status`` on the wire (kept free of numpy; a test checks they agree)."""
DemoCommand = Literal["start", "end", "reset"]
RecallMode = Literal["seed", "ordered", "prefix"]
"""``procmem.core.emart.Mode`` on the wire (a test checks they agree)."""
QosMode = Literal["live", "deterministic"]


Invariant = tuple[str, Callable[[Any], bool]]
"""A rule between fields that a JSON Schema cannot state: its text, and a check the codec runs."""

SIZE = 4096
"""Largest image side accepted, pixels: far above any RGB-D camera, small enough to bound memory."""
PATCH_BYTES = 32 * 32
"""A hypothesis' grey patch: 32x32 uint8."""


def doc(text: str, size: int | None = None, **constraints: Any) -> Any:
    """A required dataclass field with its schema description and JSON Schema constraints.

    ``size`` is the exact length of a bytes field (``x-size``; the schema gives its base64 length).
    The codec enforces every constraint when decoding (``procmem.wire.codec``).
    """
    extra = {} if size is None else {"x-size": size}
    return field(metadata={"doc": text, **constraints, **extra})


def _unit(v: list[float] | None) -> bool:
    return v is None or abs(math.hypot(*v) - 1.0) <= 0.01


NON_NEGATIVE = {"minimum": 0}
PAIR = {"minItems": 2, "maxItems": 2}
"""An execution on the wire: [object, action]."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Frame:
    """One registered RGB-D image from a camera, recording or the renderer."""

    SCHEMA: ClassVar[str] = "Frame"
    MAJOR: ClassVar[int] = 2
    """2 added ``gravity``; Frame/1 payloads still decode (``codec.UPGRADES``)."""

    seq: int = doc("frame sequence number, strictly increasing per stream", minimum=0)
    stamp_ns: int = doc("capture time, epoch nanoseconds", minimum=0)
    frame_id: str = doc("camera frame name")
    width: int = doc("image width in pixels", minimum=1, maximum=SIZE)
    height: int = doc("image height in pixels", minimum=1, maximum=SIZE)
    color_encoding: ColorEncoding = doc("layout of `color`")
    color: bytes = doc("height*width*3 bytes, row-major")
    depth: bytes = doc("height*width little-endian uint16 depth values, 0 = no return")
    depth_scale: float = doc("depth units per metre (1000 for mm, 5000 for TUM)", exclusiveMinimum=0)
    fx: float = doc("focal length x, pixels", exclusiveMinimum=0)
    fy: float = doc("focal length y, pixels", exclusiveMinimum=0)
    cx: float = doc("principal point x, pixels")
    cy: float = doc("principal point y, pixels")
    gravity: list[float] | None = doc(
        "unit vector of gravity (down) in the camera frame (x right, y down, z forward), "
        "null when the source does not know it",
        minItems=3,
        maxItems=3,
    )

    INVARIANTS: ClassVar[tuple[Invariant, ...]] = (
        ("len(color) == width * height * 3", lambda f: len(f.color) == f.width * f.height * 3),
        ("len(depth) == width * height * 2", lambda f: len(f.depth) == f.width * f.height * 2),
        ("gravity is null or a unit vector (norm 1 +- 0.01)", lambda f: _unit(f.gravity)),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class TruthObject:
    """Ground truth of one object in a rendered frame."""

    label: str = doc("object class")
    box: list[int] = doc("visible bounding box [x, y, w, h]", minItems=4, maxItems=4, items=NON_NEGATIVE)
    mask: bytes = doc("np.packbits of the h*w visible mask inside `box`, row-major")
    visible_fraction: float = doc("visible pixels / pixels without the arm", minimum=0, maximum=1)
    held: bool = doc("the hand carries this object")


@dataclass(frozen=True, slots=True, kw_only=True)
class GroundTruth:
    """What the renderer knows about a frame: the objects, the hand and the current execution."""

    SCHEMA: ClassVar[str] = "GroundTruth"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("sequence number of the frame this describes", minimum=0)
    stamp_ns: int = doc("stamp of that frame", minimum=0)
    objects: list[TruthObject] = doc("every object in view")
    hand_box: list[int] | None = doc(
        "hand and forearm box [x, y, w, h], null when out of view", minItems=4, maxItems=4, items=NON_NEGATIVE
    )
    object: str | None = doc("object acted on, null when idle")
    action: str = doc("current action, one of the ACTIONS or 'idle'", enum=[*ACTIONS, IDLE])
    execution: int = doc("index of the current execution in the demonstration, -1 when idle", minimum=-1)


@dataclass(frozen=True, slots=True, kw_only=True)
class DemoControl:
    """A demonstrator's mark: a demonstration starts or ends here, or a new task begins (reset).

    ``start``/``end`` frame a demonstration to learn; ``reset`` clears the recognition cue. A mark
    with ``frame_seq`` -1 precedes a new stream of frames (seq numbering restarts after it).
    """

    SCHEMA: ClassVar[str] = "DemoControl"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("control sequence number", minimum=0)
    stamp_ns: int = doc("time of the mark", minimum=0)
    command: DemoCommand = doc("start or end of a demonstration, or reset of the recognition cue")
    task: str = doc("the task demonstrated (the procedure's name); informational on reset")
    frame_seq: int = doc("seq of the last frame before this mark, -1 if none", minimum=-1)


@dataclass(frozen=True, slots=True, kw_only=True)
class Hypothesis:
    """One region found in a frame: an object standing on the table, or the hand."""

    box: list[int] = doc("bounding box [x, y, w, h]", minItems=4, maxItems=4, items=NON_NEGATIVE)
    area: int = doc("pixels in the region", minimum=0)
    centroid: list[float] = doc("3-D centroid [x, y, z], camera frame, metres", minItems=3, maxItems=3)
    height: float = doc("highest point above the table plane, metres")
    angle: float = doc(
        "orientation of the region's major axis in the image, degrees in [-90, 90)",
        minimum=-90,
        exclusiveMaximum=90,
    )
    patch: bytes = doc("32*32 uint8 grey patch of the box (1024 bytes), row-major", size=PATCH_BYTES)


@dataclass(frozen=True, slots=True, kw_only=True)
class Hypotheses:
    """Segmentation of one frame: the table plane, the object hypotheses and the hand."""

    SCHEMA: ClassVar[str] = "Hypotheses"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("seq of the frame", minimum=0)
    stamp_ns: int = doc("stamp of the frame", minimum=0)
    frame_id: str = doc("camera frame name")
    width: int = doc("image width", minimum=0, maximum=SIZE)
    height: int = doc("image height", minimum=0, maximum=SIZE)
    status: HypothesesStatus = doc("ok, or why nothing was segmented")
    plane: list[float] | None = doc(
        "table plane [a, b, c, d], a*x+b*y+c*z+d=0, normal to the camera", minItems=4, maxItems=4
    )
    inlier_fraction: float = doc("fraction of sampled points on the plane", minimum=0, maximum=1)
    objects: list[Hypothesis] = doc("object hypotheses, largest first")
    hand: Hypothesis | None = doc("the hand, null when no skin region was found")


@dataclass(frozen=True, slots=True, kw_only=True)
class ObjectLabel:
    """A recognised object hypothesis."""

    label: str = doc("object class")
    score: float = doc("SVM decision value of that class")
    box: list[int] = doc("bounding box [x, y, w, h]", minItems=4, maxItems=4, items=NON_NEGATIVE)


@dataclass(frozen=True, slots=True, kw_only=True)
class Observation:
    """Recognition of one frame: every object's label and what the hand is doing to which object."""

    SCHEMA: ClassVar[str] = "Observation"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("seq of the frame", minimum=0)
    stamp_ns: int = doc("stamp of the frame", minimum=0)
    frame_id: str = doc("camera frame name")
    objects: list[ObjectLabel] = doc("recognised hypotheses, in Hypotheses order")
    action: str = doc("hand action, one of the ACTIONS or 'idle'", enum=[*ACTIONS, IDLE])
    action_score: float = doc("SVM decision value of that action")
    target: int | None = doc("index in `objects` of the object acted on, null if none", minimum=0)

    INVARIANTS: ClassVar[tuple[Invariant, ...]] = (
        ("target is null or < len(objects)", lambda o: o.target is None or o.target < len(o.objects)),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Execution:
    """One thing the person did, voted over the frames it lasted: (object, action)."""

    SCHEMA: ClassVar[str] = "Execution"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("execution sequence number", minimum=0)
    stamp_ns: int = doc("stamp of the last frame", minimum=0)
    object: str = doc("object acted on")
    action: str = doc("action, one of the ACTIONS", enum=list(ACTIONS))
    first_seq: int = doc("seq of the first frame", minimum=0)
    last_seq: int = doc("seq of the last frame", minimum=0)
    first_stamp_ns: int = doc("stamp of the first frame", minimum=0)
    last_stamp_ns: int = doc("stamp of the last frame", minimum=0)
    frames: int = doc("frames voted", minimum=1)
    vote_share: float = doc("share of those frames that voted for this execution", minimum=0, maximum=1)

    INVARIANTS: ClassVar[tuple[Invariant, ...]] = (
        ("first_seq <= last_seq", lambda e: e.first_seq <= e.last_seq),
        ("first_stamp_ns <= last_stamp_ns", lambda e: e.first_stamp_ns <= e.last_stamp_ns),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Candidate:
    """A procedure ranked against a cue."""

    procedure_id: int = doc("F3 node index", minimum=0)
    name: str = doc("procedure (task) name")
    activation: float = doc("choice value T of the F3 node", minimum=0)
    match: float = doc("match value m of the F3 node", minimum=0, maximum=1)


@dataclass(frozen=True, slots=True, kw_only=True)
class TaskRecognition:
    """Which task is under way, from the executions seen so far, and what comes next."""

    SCHEMA: ClassVar[str] = "TaskRecognition"
    MAJOR: ClassVar[int] = 2
    """2 added ``known`` and the ``prefix`` mode; TaskRecognition/1 payloads still decode (known null)."""

    seq: int = doc("recognition sequence number", minimum=0)
    stamp_ns: int = doc("stamp of the execution that triggered it", minimum=0)
    mode: RecallMode = doc("recall mode used")
    cue: list[list[str]] = doc("executions seen so far, [object, action] pairs", items=PAIR)
    candidates: list[Candidate] = doc("procedures, best first")
    procedure_id: int | None = doc("best procedure, null if none matched")
    name: str | None = doc("its name")
    sequence: list[list[str]] = doc("its full recalled sequence", items=PAIR)
    remaining: list[list[str]] = doc("its recalled steps after the cue", items=PAIR)
    known: bool | None = doc(
        "the cue looks like a demonstrated task (familiarity >= the memory's threshold); false: a task never "
        "demonstrated, or no candidate; null: not assessed (TaskRecognition/1)"
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class ProcedureLearned:
    """A demonstration was stored as a procedure (new, or consolidated with earlier ones)."""

    SCHEMA: ClassVar[str] = "ProcedureLearned"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("learn event sequence number", minimum=0)
    stamp_ns: int = doc("stamp of the demonstration's end mark", minimum=0)
    procedure_id: int = doc("F3 node index", minimum=0)
    name: str = doc("procedure (task) name")
    sequence: list[list[str]] = doc("the stored sequence of [object, action] pairs", items=PAIR)
    demonstrations: int = doc("demonstrations of this name consolidated so far", minimum=1)
    created: bool = doc("a new F3 node was committed")


@dataclass(frozen=True, slots=True, kw_only=True)
class MissingFrames:
    """A demonstration missed frames beyond the tolerance: voting says so before its end mark, and
    the memory, which does not learn it, says so again as its answer to that end."""

    SCHEMA: ClassVar[str] = "MissingFrames"
    MAJOR: ClassVar[int] = 1

    seq: int = doc("sequence number of this report in the stream", minimum=0)
    stamp_ns: int = doc("stamp of the demonstration's end mark", minimum=0)
    task: str = doc("the demonstration's task (the procedure it would have taught)")
    frames: int = doc("frames missing in gaps longer than the tolerance", minimum=1)
    longest_gap_s: float = doc("the longest gap, seconds, from the stamps on either side", minimum=0)
    max_gap_s: float = doc("the tolerance voting applied, seconds", minimum=0)


@dataclass(frozen=True, slots=True, kw_only=True)
class Procedure:
    """One stored procedure, as the memory queryable returns it."""

    SCHEMA: ClassVar[str] = "Procedure"
    MAJOR: ClassVar[int] = 1

    procedure_id: int = doc("F3 node index", minimum=0)
    name: str = doc("procedure (task) name")
    sequence: list[list[str]] = doc("full sequence read out of the F3 weights, in order", items=PAIR)
    demonstrations: int = doc("demonstrations consolidated into it", minimum=0)


@dataclass(frozen=True, slots=True, kw_only=True)
class ProcedureList:
    """Every stored procedure."""

    SCHEMA: ClassVar[str] = "ProcedureList"
    MAJOR: ClassVar[int] = 1

    procedures: list[Procedure] = doc("procedures in F3 order")


@dataclass(frozen=True, slots=True, kw_only=True)
class MemoryStats:
    """Size and vocabulary of the procedural memory."""

    SCHEMA: ClassVar[str] = "MemoryStats"
    MAJOR: ClassVar[int] = 1

    procedures: int = doc("F3 nodes", minimum=0)
    executions: int = doc("F2 nodes", minimum=0)
    objects: list[str] = doc("object vocabulary (F1 object channel)")
    actions: list[str] = doc("action vocabulary (F1 behaviour channel)")
    learned: int = doc("demonstrations learned since start", minimum=0)
    recognitions: int = doc("recognitions published since start", minimum=0)


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplyError:
    """An error answered by a queryable instead of a result."""

    SCHEMA: ClassVar[str] = "ReplyError"
    MAJOR: ClassVar[int] = 1

    error: str = doc("what was wrong with the query")


@dataclass(frozen=True, slots=True, kw_only=True)
class Ack:
    """Progress of a service, for lockstep replay: all work caused by frames <= frame_seq is done."""

    SCHEMA: ClassVar[str] = "Ack"
    MAJOR: ClassVar[int] = 2
    """2 added ``stream``, ``qos`` and ``dropped``: progress is relative to a stream, losses are reported."""

    seq: int = doc("ack sequence number of this service", minimum=0)
    service: str = doc("service name")
    frame_seq: int = doc("frame watermark in the stream, -1 before its first frame", minimum=-1)
    controls: int | None = doc("DemoControl messages handled in the stream, null if the service takes none")
    emitted: int | None = doc("messages published on the execution keys in the stream (voting only)")
    stream: str | None = doc(
        "the stream and attempt this ack speaks of (`<stream>@<attempt>`), null if untagged"
    )
    qos: QosMode = doc("the service's QoS mode (live services keep every message of a lossless stream)")
    dropped: dict[str, int] = doc(
        "inputs of this stream not handled, by reason (`qos`: a live ring overflowed; "
        "`rejected:<kind>`: failed validation or handling; others are the service's own)",
        additionalProperties={"minimum": 1},
    )


TOP_LEVEL: tuple[type[Any], ...] = (
    Frame,
    GroundTruth,
    DemoControl,
    Hypotheses,
    Observation,
    Execution,
    TaskRecognition,
    ProcedureLearned,
    MissingFrames,
    Procedure,
    ProcedureList,
    MemoryStats,
    ReplyError,
    Ack,
)
"""Every message type that travels on its own (has a schema file and an encoding)."""

BY_SCHEMA: dict[str, type[Any]] = {cls.SCHEMA: cls for cls in TOP_LEVEL}

Message = Any
"""Any instance of a TOP_LEVEL class (kept loose: dataclasses share no base)."""
