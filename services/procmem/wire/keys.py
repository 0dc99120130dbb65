"""The key space, the message type on each key and its QoS: declared once, here.

Every key lives under ``procmem/<namespace>/``. Services never spell key strings; they name a
``Topic`` and the bus builds the key for its namespace. QoS classes:

* ``stream``: camera frames (and their ground truth). Live mode: latest-only, congestion control
  DROP and a subscriber ring of 2. Deterministic mode: BLOCK, reliable, FIFO.
* ``lossless``: everything else. Always BLOCK, reliable, FIFO, so nothing is lost.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from procmem.wire import messages

QosClass = Literal["stream", "lossless"]
QosMode = messages.QosMode

ROOT = "procmem"
DEFAULT_NAMESPACE = "default"
SERVICES: tuple[str, ...] = ("capture", "segmentation", "recognition", "voting", "memory")
"""The five pipeline processes, upstream first (capture, the source, first)."""


@dataclass(frozen=True, slots=True)
class Topic:
    """A key suffix, the message type it carries, its QoS class, who publishes and who listens."""

    suffix: str
    message: type[Any]
    qos: QosClass
    publisher: str
    subscribers: tuple[str, ...]
    description: str

    def key(self, namespace: str) -> str:
        """The full key expression for ``namespace``."""
        return f"{ROOT}/{namespace}/{self.suffix}"


FRAME = Topic("frame", messages.Frame, "stream", "capture, replay", ("segmentation",), "RGB-D frames")
TRUTH = Topic(
    "truth", messages.GroundTruth, "stream", "replay (sim recordings)", ("eval",), "renderer ground truth"
)
DEMO_CONTROL = Topic(
    "demo/control",
    messages.DemoControl,
    "lossless",
    "capture, replay, apps",
    ("voting",),
    "demonstration marks",
)
HYPOTHESES = Topic(
    "hypotheses", messages.Hypotheses, "lossless", "segmentation", ("recognition",), "plane, objects, hand"
)
OBSERVATION = Topic(
    "observation", messages.Observation, "lossless", "recognition", ("voting",), "per-frame recognition"
)
EXECUTION = Topic(
    "execution", messages.Execution, "lossless", "voting", ("memory", "apps"), "voted executions"
)
EXECUTION_DEMO = Topic(
    "execution/demo",
    messages.DemoControl,
    "lossless",
    "voting",
    ("memory",),
    "demonstration marks, in order with the executions",
)
EXECUTION_GAPS = Topic(
    "execution/gaps",
    messages.MissingFrames,
    "lossless",
    "voting",
    ("memory",),
    "a demonstration missed frames (before its end mark)",
)
TASK_RECOGNIZED = Topic(
    "task/recognized", messages.TaskRecognition, "lossless", "memory", ("apps",), "recognised task"
)
PROCEDURE_LEARNED = Topic(
    "procedure/learned", messages.ProcedureLearned, "lossless", "memory", ("apps",), "learned procedures"
)

PROCEDURE_REFUSED = Topic(
    "procedure/refused",
    messages.MissingFrames,
    "lossless",
    "memory",
    ("apps",),
    "demonstrations not learned (frames missing)",
)

TOPICS: tuple[Topic, ...] = (
    FRAME,
    TRUTH,
    DEMO_CONTROL,
    HYPOTHESES,
    OBSERVATION,
    EXECUTION,
    EXECUTION_DEMO,
    EXECUTION_GAPS,
    TASK_RECOGNIZED,
    PROCEDURE_LEARNED,
    PROCEDURE_REFUSED,
)

EXECUTION_STREAM = "execution/**"
"""What the memory subscribes to: executions and the demonstration marks voting forwards, in order."""


def ack_suffix(service: str) -> str:
    """Where ``service`` publishes its lockstep progress (``Ack``), relative to the namespace."""
    return f"ack/{service}"


def ack_key(namespace: str, service: str) -> str:
    """Where ``service`` publishes its lockstep progress (``Ack``)."""
    return f"{ROOT}/{namespace}/{ack_suffix(service)}"


def message_on(suffix: str) -> type[Any] | None:
    """The message type a key (relative to the namespace) carries: its topic's, Ack on the ack
    keys; None for keys outside the table."""
    topic = next((t for t in TOPICS if t.suffix == suffix), None)
    if topic is not None:
        return topic.message
    return messages.Ack if suffix.startswith(ack_suffix("")) else None


SCALABLE: tuple[str, ...] = ("segmentation",)
"""The services that can run as several replicas (each takes its share of the frames)."""


def replica_name(service: str, replica: int) -> str:
    """The name replica ``replica`` (1-based) of ``service`` holds its liveliness token under."""
    return f"{service}-{replica}"


def service_of(name: str) -> str:
    """The service a process name belongs to: ``segmentation-2`` -> ``segmentation``."""
    base, sep, number = name.rpartition("-")
    return base if sep and number.isdigit() and base in SCALABLE else name


def alive_key(namespace: str, service: str) -> str:
    """The liveliness token a service holds while it is ready."""
    return f"{ROOT}/{namespace}/alive/{service}"


def memory_key(namespace: str, path: str = "**") -> str:
    """The procedural-memory queryable's key space."""
    return f"{ROOT}/{namespace}/memory/{path}"


def topic_for_key(key: str) -> Topic | None:
    """The topic whose key (in any namespace) is ``key``, or None."""
    parts = key.split("/", 2)
    if len(parts) < 3 or parts[0] != ROOT:
        return None
    return next((t for t in TOPICS if t.suffix == parts[2]), None)


def downstream_first() -> tuple[str, ...]:
    """The pipeline's processes that take input, the last stage first (what lockstep waits on)."""
    return tuple(reversed(SERVICES[1:]))


def takes_marks(service: str) -> bool:
    """Whether ``service`` subscribes to demonstration marks (so its acks count them)."""
    return any(t.message is messages.DemoControl and service in t.subscribers for t in TOPICS)
