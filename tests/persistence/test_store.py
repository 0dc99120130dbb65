"""MemoryStore: schema version, WAL, refusal of corrupt/foreign/newer files, replay."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from procmem.core.emart import ProceduralMemory
from procmem.core.tasks import TASKS
from procmem.errors import StoreError
from procmem.persistence.store import SCHEMA_VERSION, Demonstration, MemoryStore, procedure_row, replay


def _learn(store: MemoryStore, mem: ProceduralMemory, name: str, seq: list) -> int:  # type: ignore[type-arg]
    prior = [d.executions for d in store.demonstrations() if d.name == name]
    j = mem.consolidate([*prior, seq], name)
    store.record(Demonstration(name, seq, 7), [procedure_row(mem, j)])
    return j


def test_new_database_has_version_and_wal(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite3"
    MemoryStore(path).close()
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_replay_rebuilds_the_same_memory(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite3"
    store, mem = MemoryStore(path), ProceduralMemory()
    for name, seq in TASKS.items():
        _learn(store, mem, name, list(seq))
    noisy = [("bottle", "grasp"), ("cup", "move"), ("bottle", "tilt"), ("bottle", "put_down")]
    _learn(store, mem, "pour-bottle", noisy)
    _learn(store, mem, "pour-bottle", noisy)  # 3 demos: the noisy one now wins the vote
    store.close()
    again = MemoryStore(path)
    back = ProceduralMemory()
    by_name = replay(again, back)
    assert len(by_name["pour-bottle"]) == 3
    assert back.names_ == mem.names_ and back.recall(1) == noisy
    assert (back.f3_.weights_[0] == mem.f3_.weights_[0]).all()
    assert [p.sequence for p in again.procedures()] == [mem.recall(j) for j in range(4)]


def test_corrupt_file_is_refused_and_untouched(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite3"
    path.write_bytes(b"this is not a database" * 100)
    before = path.read_bytes()
    with pytest.raises(StoreError, match="not a usable"):
        MemoryStore(path)
    assert path.read_bytes() == before


def test_newer_version_is_refused_and_untouched(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite3"
    MemoryStore(path).close()
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    db.commit()
    db.close()
    before = path.read_bytes()
    with pytest.raises(StoreError, match="newer"):
        MemoryStore(path)
    assert path.read_bytes() == before


def test_foreign_database_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.sqlite3"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE t (x)")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="not a procmem"):
        MemoryStore(path)


def test_inconsistent_procedures_are_reported(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite3"
    store, mem = MemoryStore(path), ProceduralMemory()
    _learn(store, mem, "t", [("a", "x")])
    store.close()
    db = sqlite3.connect(path)
    db.execute('UPDATE procedures SET sequence = \'[["b", "y"]]\'')
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="do not match"):
        replay(MemoryStore(path), ProceduralMemory())


@pytest.mark.slow
def test_export_import_round_trip_through_the_cli(tmp_path: Path) -> None:
    import json
    import subprocess

    from tests.conftest import procmem_cmd

    src = tmp_path / "a.sqlite3"
    store, mem = MemoryStore(src), ProceduralMemory()
    for name, seq in TASKS.items():
        _learn(store, mem, name, list(seq))
    _learn(store, mem, "sort-toys", [("toy", "grasp")])
    store.close()
    out = tmp_path / "m.json"
    done = subprocess.run(
        procmem_cmd("memory", "export", "--db", str(src), "-o", str(out)), capture_output=True
    )
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    assert len(data["demonstrations"]) == 5 and data["schema_version"] == SCHEMA_VERSION
    dst = tmp_path / "b.sqlite3"
    done = subprocess.run(procmem_cmd("memory", "import", str(out), "--db", str(dst)), capture_output=True)
    assert done.returncode == 0, done.stderr
    back = MemoryStore(dst)
    assert back.procedures() == MemoryStore(src).procedures()
    assert replay(back, ProceduralMemory())["sort-toys"] == [list(TASKS["sort-toys"]), [("toy", "grasp")]]
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    for args in (
        ("import", str(tmp_path / "bad.json"), "--db", str(dst)),
        ("export", "--db", str(tmp_path / "no")),
    ):
        failed = subprocess.run(procmem_cmd("memory", *args), capture_output=True, text=True)
        assert failed.returncode == 2
        assert failed.stderr.startswith("procmem: error:") and len(failed.stderr.strip().splitlines()) == 1


# Issue 13, failure 6: a 0-byte file was silently re-initialised; a bad row or a dropped table gave a
# 30-40 line traceback; `memory export -o DIR` (a folder, or a missing parent) printed a traceback.


def _learned(path: Path) -> Path:
    store, mem = MemoryStore(path), ProceduralMemory()
    _learn(store, mem, "pour-bottle", list(TASKS["pour-bottle"]))
    store.close()
    return path


def test_only_a_missing_path_creates_a_database(tmp_path: Path) -> None:
    empty = tmp_path / "empty.sqlite3"
    empty.write_bytes(b"")
    with pytest.raises(StoreError, match="empty file"):
        MemoryStore(empty)
    assert empty.read_bytes() == b"" and sorted(p.name for p in tmp_path.iterdir()) == ["empty.sqlite3"]
    with pytest.raises(StoreError, match="not a file"):
        MemoryStore(tmp_path)
    with pytest.raises(StoreError, match="does not exist"):
        MemoryStore(tmp_path / "no" / "such.sqlite3")
    blank = tmp_path / "blank.sqlite3"  # an SQLite file procmem did not make (no user_version)
    sqlite3.connect(blank).execute("CREATE TABLE t (x)").connection.commit()
    with pytest.raises(StoreError, match="not a procmem"):
        MemoryStore(blank)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (
            "UPDATE demonstrations SET executions = '[[\"bottle\", ' WHERE id = 1",
            "bad row 1 in table 'demonstrations'",
        ),
        (
            "UPDATE demonstrations SET executions = '[[\"bottle\"]]' WHERE id = 1",
            "bad row 1 in table 'demonstrations'",
        ),
        ("UPDATE procedures SET sequence = 'null'", "bad row 0 in table 'procedures'"),
        ("UPDATE demonstrations SET stamp_ns = 'soon'", "bad row 1 in table 'demonstrations'"),
        ("DROP TABLE procedures", "no table 'procedures'"),
        ("ALTER TABLE demonstrations DROP COLUMN stamp_ns", "lacks column(s) stamp_ns"),
    ],
)
def test_a_damaged_database_is_refused_with_one_line(tmp_path: Path, damage: str, message: str) -> None:
    path = _learned(tmp_path / "m.sqlite3")
    db = sqlite3.connect(path)
    db.execute(damage)
    db.commit()
    db.close()
    before = path.read_bytes()
    with pytest.raises(StoreError) as err:
        MemoryStore(path)
    assert message in str(err.value) and "\n" not in str(err.value)
    assert path.read_bytes() == before


def test_memory_export_errors_are_one_line(tmp_path: Path) -> None:
    import subprocess

    from tests.conftest import procmem_cmd

    db = _learned(tmp_path / "m.sqlite3")
    for out in (tmp_path, tmp_path / "missing" / "m.json"):
        done = subprocess.run(
            procmem_cmd("memory", "export", "--db", str(db), "-o", str(out)), capture_output=True, text=True
        )
        assert done.returncode != 0
        assert done.stderr.startswith("procmem: error:") and len(done.stderr.strip().splitlines()) == 1, (
            done.stderr
        )
