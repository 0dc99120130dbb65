"""``procmem eval memory`` (and ``procmem memory tune``) on tiny synthetic files in the CAD-120,
CaptainCook4D and episodes layouts."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from procmem.cli.eval_memory import load_cad120, load_captaincook4d
from procmem.core.memory_eval import Episode, auroc, naive_bayes, prefix_vote
from procmem.core.tune import corrupt
from tests.conftest import procmem_cmd

# (activity, video, objects, segments (sub-activity, affordance per object))
CAD = [
    (
        "making_cereal",
        "v1",
        ["bowl", "milk"],
        [
            ("null", "stationary,stationary"),
            ("reaching", "reachable,stationary"),
            ("pouring", "stationary,pourable"),
        ],
    ),
    (
        "taking_medicine",
        "v2",
        ["medcine"],
        [("reaching", "reachable"), ("moving", "movable"), ("eating", "stationary")],
    ),
]


def write_cad(root: Path) -> None:
    for subject in (1, 3):
        for activity, video, objects, segments in CAD:
            folder = root / f"Subject{subject}_annotations" / activity
            folder.mkdir(parents=True)
            vid = f"{video}s{subject}"
            objs = ",".join(f"{i + 1}:{o}" for i, o in enumerate(objects))
            (folder / "activityLabel.txt").write_text(f"{vid},{activity[:6]},subject{subject},{objs},\n")
            rows = [f"{vid},{10 * i + 1},{10 * i + 10},{sub},{aff}" for i, (sub, aff) in enumerate(segments)]
            (folder / "labeling.txt").write_text("\n".join(rows) + "\n")


def write_cc4d(root: Path) -> None:
    csvs = root / "annotation_csv"
    csvs.mkdir(parents=True)
    (csvs / "activity_idx_step_idx.csv").write_text(
        '"activity_idx","activity_name","step_indices"\n"1","Tea","1,2"\n"2","Toast","3,4"\n'
    )
    (csvs / "step_idx_description.csv").write_text(
        '"step_idx","step_description"\n"1","Boil-Boil the water"\n"2","Pour-Pour it on the tea bag"\n'
        '"3","Slice-Slice the bread"\n"4","Toast-Toast it for 2 minutes"\n'
    )
    rows = ['"recording_id","activity_id","step_indices"']
    for i in range(1, 9):
        rows.append(f'"1_{i}","1","1,2"')
        rows.append(f'"2_{i}","2","{"3,4" if i % 2 else "4,3"}"')
    (csvs / "recording_id_step_idx.csv").write_text("\n".join(rows) + "\n")


def run_eval(*args: str) -> dict[str, Any]:
    done = subprocess.run(
        procmem_cmd("eval", "memory", "--json", *args), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return dict(json.loads(done.stdout))


@pytest.mark.slow
def test_cad120_parser_and_eval(tmp_path: Path) -> None:
    write_cad(tmp_path)
    episodes = load_cad120(tmp_path)
    cereal = next(e for e in episodes if e.task == "making_cereal")
    assert cereal.executions == [("bowl", "reaching"), ("milk", "pouring")]  # null skipped, acted-on object
    medicine = next(e for e in episodes if e.task == "taking_medicine")
    assert medicine.executions[-1] == ("none", "eating") and medicine.group == "subject1"
    report = run_eval("--dataset", "cad120", "--data", str(tmp_path))
    assert (report["episodes"], report["tasks"], len(report["folds"])) == (4, 2, 2)
    for method in ("memory_seed", "memory_tuned", "naive_bayes", "prefix_vote"):
        assert report["accuracy"][method] == [1.0] * 5, method
    assert set(report["noise"]) == {"0.1", "0.2"}
    assert {f["fold"] for f in report["folds"]} == {"subject1", "subject3"}
    assert set(report["folds"][0]["params"]) - {"readout"} == {
        "episodes",
        "mode",
        "alpha_f3",
        "horizon",
        "vote",
        "rho_f2_recall",
        "threshold",
        "whole_threshold",
    }


@pytest.mark.slow
def test_captaincook4d_parser_folds_and_eval(tmp_path: Path) -> None:
    write_cc4d(tmp_path)
    episodes = load_captaincook4d(tmp_path)
    assert len(episodes) == 16 and {e.group for e in episodes} == {f"fold{i}" for i in range(4)}
    assert episodes[0].executions == [("Boil the water", "boil"), ("Pour it on the tea bag", "pour")]
    report = run_eval("--dataset", "captaincook4d", "--data", str(tmp_path), "--noise", "")
    assert report["accuracy"]["memory_tuned"] == [1.0] * 5 and report["episodes"] == 16
    assert report["noise"] == {}


def test_baselines() -> None:
    train = [
        Episode("a", "g", [("x", "1"), ("y", "1")]),
        Episode("a", "g", [("x", "1"), ("z", "1")]),
        Episode("b", "g", [("x", "1"), ("y", "1"), ("w", "1")]),
    ]
    assert prefix_vote(train)([("x", "1")]) == "a"  # 2 of the 3 sharing the prefix
    assert prefix_vote(train)([("x", "1"), ("y", "1"), ("w", "1")]) == "b"
    assert naive_bayes(train)([("w", "1")]) == "b"
    assert naive_bayes(train)([("q", "9")]) == "a"  # unseen: the prior decides


@pytest.mark.slow
def test_errors_are_one_line(tmp_path: Path) -> None:
    (tmp_path / "junk.json").write_text("{not json")
    (tmp_path / "list.json").write_text('[{"task": "t"}]')
    for args in (
        ("--dataset", "cad120", "--data", str(tmp_path / "none")),
        ("--dataset", "cad120", "--data", str(tmp_path)),
        ("--dataset", "episodes", "--data", str(tmp_path / "junk.json")),
        ("--dataset", "episodes", "--data", str(tmp_path / "list.json")),
        ("--dataset", "episodes", "--data", str(tmp_path / "none.json")),
        ("--dataset", "cad120", "--data", str(tmp_path), "--noise", "x"),
        ("--dataset", "cad120", "--data", str(tmp_path), "--noise", "1.5"),
    ):
        done = subprocess.run(
            procmem_cmd("eval", "memory", *args),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2
        assert done.stderr.startswith("procmem: error:") and len(done.stderr.strip().splitlines()) == 1


TASKS = {
    "tea": ["boil", "pour", "steep"],
    "eggs": ["boil", "peel"],
    "soup": ["boil", "stir"],
    "toast": ["slice", "toast"],
}


def write_episodes(path: Path, groups: bool = True) -> None:
    """Four tasks, three of which start alike (a pot is boiled), 9 episodes each in 3 groups."""
    items = []
    for i in range(9):
        for task, steps in TASKS.items():
            item: dict[str, Any] = {
                "task": task,
                "executions": [[task if s != "boil" else "pot", s] for s in steps],
            }
            if groups:
                item["group"] = f"g{i % 3}"
            items.append(item)
    path.write_text(json.dumps(items))


@pytest.mark.slow
def test_episodes_file_nested_and_online(tmp_path: Path) -> None:
    data = tmp_path / "episodes.json"
    write_episodes(data)
    report = run_eval("--dataset", "episodes", "--data", str(data))
    assert (
        report["tasks"] == 4
        and len(report["folds"]) == 3
        and report["accuracy"]["memory_tuned"][1:] == [1.0] * 4
    )
    out = tmp_path / "curves"
    online = run_eval(
        "--dataset", "episodes", "--data", str(data), "--online", "--out", str(out), "--seed", "3"
    )
    assert online["episodes_learned"] == list(range(1, 25)) and online["seed"] == 3
    assert json.loads((out / "memory-online-episodes.json").read_text()) == online
    assert (out / "memory-online-episodes.png").read_bytes()[:4] == b"\x89PNG"
    curve = online["accuracy"]["memory_tuned"]
    assert curve[0] < 0.5 < 0.8 < curve[-1]  # one episode knows one task; k = 1 stays ambiguous


@pytest.mark.slow
def test_episodes_file_open_set_and_no_groups(tmp_path: Path) -> None:
    data = tmp_path / "episodes.json"
    write_episodes(data)
    opened = run_eval("--dataset", "episodes", "--data", str(data), "--open-set")
    assert opened["cues"] == {"unknown": 36, "known": 108}
    assert opened["auroc"]["whole"] == 1.0 and opened["accuracy"]["whole"] == 1.0
    write_episodes(data, groups=False)
    assert run_eval("--dataset", "episodes", "--data", str(data), "--noise", "")["episodes"] == 36


@pytest.mark.slow
def test_memory_tune_writes_params(tmp_path: Path) -> None:
    data, params = tmp_path / "episodes.json", tmp_path / "params.json"
    write_episodes(data)
    done = subprocess.run(
        procmem_cmd("memory", "tune", "--dataset", "episodes", "--data", str(data), "-o", str(params)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    from procmem.memory import ProceduralMemory, tune

    written = json.loads(params.read_text())
    episodes = json.loads(data.read_text())
    assert written == tune([e["executions"] for e in episodes], [e["task"] for e in episodes])
    ProceduralMemory(**written)


def test_noise_and_auroc() -> None:
    rng = np.random.default_rng(0)
    seq = [("a", "x")] * 1000
    noisy = corrupt(seq, 0.2, rng, ["a", "b"], ["x", "y"])
    assert 150 < sum(p != ("a", "x") for p in noisy) < 250 and set(noisy) <= {
        ("a", "x"),
        ("a", "y"),
        ("b", "x"),
        ("b", "y"),
    }
    assert corrupt(seq, 0.5, rng, ["a"], ["x"]) == seq  # no wrong execution to draw
    assert auroc([0.9, 0.8], [0.1, 0.2]) == 1.0 and auroc([0.5], [0.5]) == 0.5 and auroc([0.1], [0.9]) == 0.0
