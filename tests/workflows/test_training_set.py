"""Training sets rendered from seeds: the config, the draws, the sampling, and ``procmem train --config``."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from procmem.core.sim import Simulation
from procmem.core.tasks import TASKS
from procmem.errors import ConfigError
from procmem.persistence.models import load_model
from procmem.workflows.training import sampled
from procmem.workflows.training_set import TrainingConfig
from tests.conftest import ROOT, procmem_cmd

VARIED = {
    "renders": [
        {"scenario": "random", "seeds": [5, 9], "executions": 3},
        {"scenario": "tasks", "seeds": [7, 8]},
    ],
    "vary": {
        "fps": [5, 60],
        "distractors": [0, 3],
        "drop": [0.5, 0.3],
        "jitter": [0, 0.004],
        "noise": [0.5, 1.5],
        "skin_tone": [0, 3],
        "table": [[0.2, 0.3, 0.5], [0.8, 0.8, 0.8]],
        "camera_height": [0.4, 1.0],
        "camera_pitch": [30, 55],
    },
    "sample_hz": 15,
}


def test_every_render_draws_its_conditions_from_its_seed_within_the_ranges() -> None:
    cfg = TrainingConfig.from_json(json.dumps(VARIED))
    sims = list(cfg.sim_configs())
    assert [s.scenario for s in sims] == ["random"] * 5 + [t for t in TASKS for _ in (7, 8)]
    assert sims == list(TrainingConfig.from_json(json.dumps(VARIED)).sim_configs())  # deterministic
    assert all(5 <= s.fps <= 60 and 0 <= s.distractors <= 3 and 0 <= s.drop <= 0.3 for s in sims)
    assert all(s.table in ((0.2, 0.3, 0.5), (0.8, 0.8, 0.8)) and 0 <= (s.skin_tone or 0) <= 3 for s in sims)
    assert len({s.fps for s in sims}) > 5 and any(s.drop > 0 for s in sims) and any(s.drop == 0 for s in sims)
    for s in sims[:3]:  # every drawn camera pose can see the table
        assert Simulation(s).camera.centre[2] <= 1.0


@pytest.mark.parametrize(
    "broken",
    [
        "{",
        json.dumps({"renders": [{"scenario": "juggle", "seeds": [1, 2]}]}),
        json.dumps({"renders": [{"scenario": "random", "seeds": [3, 1]}]}),
        json.dumps({"renders": [], "vary": {"fps": [1, 200]}}),
        json.dumps({"renders": [], "vary": {"table": [[2, 0, 0]]}}),
        json.dumps({"renders": [], "sample_hz": 0}),
    ],
)
def test_a_bad_config_is_a_config_error(broken: str) -> None:
    with pytest.raises(ConfigError):
        TrainingConfig.from_json(broken, "bad.json")


def test_sampling_keeps_at_most_hz_frames_per_second_of_capture_time() -> None:
    from procmem.wire.messages import Hypotheses

    def stream(fps: float, seconds: float) -> list:
        return [
            (
                Hypotheses(
                    seq=i,
                    stamp_ns=round(i * 1e9 / fps),
                    frame_id="c",
                    width=320,
                    height=240,
                    status="ok",
                    plane=None,
                    inlier_fraction=0.0,
                    objects=[],
                    hand=None,
                ),
                None,
            )  # fmt: skip
            for i in range(int(fps * seconds))
        ]

    assert sum(sampled(stream(60, 2), 15)) == 30 and sum(sampled(stream(10, 2), 15)) == 20
    assert sampled(stream(30, 1), None) == [True] * 30


@pytest.mark.slow
def test_train_from_a_config_renders_its_own_set_and_rebuilds_byte_identical(tmp_path: Path) -> None:
    config = tmp_path / "set.json"
    small = {
        "renders": [{"scenario": "random", "seeds": [41, 41], "executions": 4}],
        "vary": {"fps": [8, 12]},
    }
    config.write_text(json.dumps({**small, "classifiers": {"action_trees": 20}}))
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for out in (a, b):
        done = subprocess.run(
            procmem_cmd("train", "--config", str(config), "--out", str(out), "--json"),
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
    assert a.read_bytes() == b.read_bytes()
    report = json.loads(done.stdout)
    assert report["recordings"] == 1 and report["frames"] > 40
    model = load_model(a)
    assert json.loads(model.training_config) == json.loads(config.read_text())
    assert len(model.actions.roots_) == 20


def test_the_bundled_model_was_trained_from_the_committed_config() -> None:
    committed = (ROOT / "services/procmem/models/perception-train.json").read_text()
    model = load_model(ROOT / "services/procmem/models/perception.npz")
    assert model.training_config == committed
    assert (ROOT / "services/procmem/models/perception.npz").stat().st_size <= 5 * 2**20
    assert np.all(np.isfinite(model.objects.coef_))
