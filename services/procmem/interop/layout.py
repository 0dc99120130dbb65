"""The Foxglove layout for procmem's twins, built with foxglove-sdk's ``foxglove.layouts``.

Colour with the hypotheses and labels drawn on it (synchronised to the frame by stamp); beside it
depth and the latest recognised task in full; below, the log of executions, recognised tasks,
learned procedures and demonstration marks. ``docs/foxglove-layout.json`` is this for the ``default`` namespace.
"""

from __future__ import annotations

import json

from procmem.interop import require
from procmem.interop.twins import twin_prefix

DEPTH_RANGE_MM = (0.0, 2000.0)
"""Depth shown black to white: a tabletop at arm's length (16UC1 twins are millimetres)."""


def layout_json(namespace: str) -> str:
    """The layout as indented JSON text, ready for Foxglove's "Import layout"."""
    fl = require("foxglove.layouts")
    t = twin_prefix(namespace)
    colour = fl.ImagePanel(
        title="colour, hypotheses and labels",
        config=fl.ImageConfig(
            synchronize=True,
            image_mode=fl.ImageModeConfig(
                image_topic=f"{t}/color",
                calibration_topic=f"{t}/calibration",
                annotations={
                    f"{t}/hypotheses": fl.ImageAnnotationSettings(visible=True),
                    f"{t}/labels": fl.ImageAnnotationSettings(visible=True),
                },
            ),
        ),
    )
    depth = fl.ImagePanel(
        title="depth",
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic=f"{t}/depth", min_value=DEPTH_RANGE_MM[0], max_value=DEPTH_RANGE_MM[1]
            )
        ),
    )
    log = fl.LogPanel(title="executions and tasks", config=fl.LogConfig(topic_to_render=f"{t}/log"))
    task = fl.RawMessagesPanel(
        title="recognised task",
        config=fl.RawMessagesConfig(topic_path=f"{t}/task/recognized", expansion="all"),
    )
    right = fl.SplitContainer(
        direction="column", items=[fl.SplitItem(content=depth), fl.SplitItem(content=task)]
    )
    top = fl.SplitContainer(
        direction="row", items=[fl.SplitItem(proportion=2, content=colour), fl.SplitItem(content=right)]
    )
    layout = fl.Layout(
        content=fl.SplitContainer(
            direction="column", items=[fl.SplitItem(proportion=3, content=top), fl.SplitItem(content=log)]
        )
    )
    return json.dumps(json.loads(layout.to_json()), indent=2) + "\n"
