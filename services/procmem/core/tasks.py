"""The paper's four tasks (Section IV-A) and vocabulary: the demo's ground truth, shared by all parts.

An execution is the (object, action) pair of the object the hand manipulates; the target
(flowers, cup, box, toaster knob) is not encoded (docs/memory.md, decision 10).
"""

from __future__ import annotations

ACTIONS: tuple[str, ...] = ("grasp", "move", "tilt", "put_down", "push_down")
"""The paper's behaviours, in its order; ``idle`` is the hand doing none of them."""
IDLE = "idle"

OBJECTS: tuple[str, ...] = (
    "watering_pot",
    "flowerpot",
    "bottle",
    "cup",
    "toy",
    "box",
    "dish",
    "bread",
    "toaster",
)
"""The paper's objects (Fig. 6), in a fixed order used for class indices."""

TASKS: dict[str, tuple[tuple[str, str], ...]] = {
    "water-flower": (
        ("watering_pot", "grasp"),
        ("watering_pot", "move"),
        ("watering_pot", "tilt"),
        ("watering_pot", "put_down"),
    ),
    "pour-bottle": (("bottle", "grasp"), ("bottle", "move"), ("bottle", "tilt"), ("bottle", "put_down")),
    "sort-toys": (("toy", "grasp"), ("toy", "move"), ("toy", "put_down")),
    "toast-bread": (("bread", "grasp"), ("bread", "move"), ("bread", "put_down"), ("toaster", "push_down")),
}
"""Each task's executions, exactly the paper's lists."""
