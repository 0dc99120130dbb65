"""``procmem eval memory`` on tiny synthetic files in the CAD-120 and CaptainCook4D layouts."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

from procmem.cli.eval_memory import Episode, load_cad120, load_captaincook4d, naive_bayes, prefix_vote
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
        procmem_cmd("eval", "memory", "--json", *args), capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return dict(json.loads(done.stdout))


def test_cad120_parser_and_eval(tmp_path: Path) -> None:
    write_cad(tmp_path)
    episodes = load_cad120(tmp_path)
    cereal = next(e for e in episodes if e.task == "making_cereal")
    assert cereal.executions == [("bowl", "reaching"), ("milk", "pouring")]  # null skipped, acted-on object
    medicine = next(e for e in episodes if e.task == "taking_medicine")
    assert medicine.executions[-1] == ("none", "eating") and medicine.group == "subject1"
    report = run_eval("--dataset", "cad120", "--data", str(tmp_path))
    assert (report["episodes"], report["tasks"], report["folds"]) == (4, 2, 2)
    for method in ("memory_seed", "memory_ordered", "naive_bayes", "prefix_vote"):
        assert report["accuracy"][method] == [1.0] * 5, method


def test_captaincook4d_parser_folds_and_eval(tmp_path: Path) -> None:
    write_cc4d(tmp_path)
    episodes = load_captaincook4d(tmp_path)
    assert len(episodes) == 16 and {e.group for e in episodes} == {f"fold{i}" for i in range(4)}
    assert episodes[0].executions == [("Boil the water", "boil"), ("Pour it on the tea bag", "pour")]
    report = run_eval("--dataset", "captaincook4d", "--data", str(tmp_path))
    assert report["accuracy"]["memory_ordered"] == [1.0] * 5 and report["episodes"] == 16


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


def test_errors_are_one_line(tmp_path: Path) -> None:
    for args in (("--data", str(tmp_path / "none")), ("--data", str(tmp_path))):
        done = subprocess.run(
            procmem_cmd("eval", "memory", "--dataset", "cad120", *args),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2
        assert done.stderr.startswith("procmem: error:") and len(done.stderr.strip().splitlines()) == 1
