"""SQLite persistence of the procedural memory (standard-library sqlite3, WAL journal).

What is stored is the learning history: every demonstration, in order, with its name. The memory
is rebuilt at start-up by replaying it (the same ``consolidate`` calls the service made, so the F2/F3
weights come back bit for bit). A ``procedures`` table holds each procedure's readout as learned,
for export and as a consistency check of the replay. A demonstration and the procedure it updated
are written in one transaction, committed before ProcedureLearned goes out, so a service killed
with SIGKILL comes back with every procedure it announced.

The schema version is ``PRAGMA user_version``. Only a path where no file exists creates a new
database. A file that is empty, not SQLite, fails ``quick_check``, belongs to something else, lacks
a table or a column, holds a row that does not parse or carries a newer version is refused with a
StoreError (one line) and never written to.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from procmem.core.emart import ProceduralMemory
from procmem.errors import StoreError

SCHEMA_VERSION = 2
"""2 added ``demonstrations.origin``; a version-1 file gets the column (null) when opened."""
APPLICATION = "procmem-memory"
COLUMNS = {
    "meta": ("key", "value"),
    "demonstrations": ("id", "name", "executions", "stamp_ns"),
    "procedures": ("procedure_id", "name", "sequence", "demonstrations"),
}
"""What every version must have (checked at open, so a damaged file fails before use)."""

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE demonstrations (
    id INTEGER PRIMARY KEY, name TEXT NOT NULL, executions TEXT NOT NULL, stamp_ns INTEGER NOT NULL,
    origin TEXT UNIQUE
);
CREATE TABLE procedures (
    procedure_id INTEGER PRIMARY KEY, name TEXT NOT NULL, sequence TEXT NOT NULL,
    demonstrations INTEGER NOT NULL
);
"""

Pair = tuple[str, str]


@dataclass(frozen=True, slots=True)
class Demonstration:
    name: str
    executions: list[Pair]
    stamp_ns: int
    origin: str | None = None
    """Where it came from (stream and mark), so a stream played again is not learned twice."""


@dataclass(frozen=True, slots=True)
class ProcedureRow:
    procedure_id: int
    name: str
    sequence: list[Pair]
    demonstrations: int


def _pairs(text: str) -> list[Pair]:
    pairs = json.loads(text)
    if not isinstance(pairs, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(v, str) for v in p) for p in pairs
    ):
        raise ValueError("not a list of [object, action] pairs")
    return [(o, a) for o, a in pairs]


class MemoryStore:
    """One memory database file; opening it validates it before anything is written.

    A missing ``path`` gets a new database; anything else that is not a sound procmem memory
    database is a StoreError.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        create = not self.path.exists() and not self.path.is_symlink()
        if not create and not self.path.is_file():
            raise StoreError(f"{self.path}: is not a file (give --db a database file)")
        if not create and self.path.stat().st_size == 0:
            raise StoreError(
                f"{self.path}: empty file, not a procmem memory database (remove it to start a new memory)"
            )
        if create and not self.path.parent.is_dir():
            raise StoreError(f"{self.path}: folder {self.path.parent} does not exist")
        try:
            # mode=rw never creates a file: a path that vanished since the check is an error too
            uri = f"{self.path.resolve().as_uri()}?mode={'rwc' if create else 'rw'}"
            self._db = sqlite3.connect(uri, uri=True, isolation_level=None, check_same_thread=False)
            self._check_or_create(create)
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: not a usable procmem memory database ({exc})") from None

    def _check_or_create(self, create: bool) -> None:
        db = self._db
        version = int(db.execute("PRAGMA user_version").fetchone()[0])
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"{self.path}: memory database schema version {version} is newer than this procmem "
                f"({SCHEMA_VERSION}); upgrade procmem or use another --db"
            )
        if version == 0 and not create:
            what = "an SQLite database" if tables else "an SQLite file without tables"
            raise StoreError(f"{self.path}: {what}, but not a procmem memory database")
        if version == 0:
            db.execute("PRAGMA journal_mode = WAL")
            with self.transaction():
                for statement in filter(str.strip, _SCHEMA.split(";")):
                    db.execute(statement)
                db.execute("INSERT INTO meta VALUES ('application', ?)", (APPLICATION,))
                db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            return
        if db.execute("PRAGMA quick_check").fetchone()[0] != "ok":
            raise StoreError(f"{self.path}: memory database is corrupt (quick_check failed)")
        for table, columns in COLUMNS.items():
            have = {r[1] for r in db.execute(f"PRAGMA table_info({table})")}
            if not have:
                raise StoreError(f"{self.path}: memory database has no table {table!r} (damaged)")
            if lacking := [c for c in columns if c not in have]:
                raise StoreError(
                    f"{self.path}: table {table!r} lacks column(s) {', '.join(lacking)} (damaged)"
                )
        app = db.execute("SELECT value FROM meta WHERE key = 'application'").fetchone()
        if app is None or app[0] != APPLICATION:
            raise StoreError(f"{self.path}: not a procmem memory database")
        self.demonstrations()  # every row parses, or the file is refused now rather than mid-run
        self.procedures()
        db.execute("PRAGMA journal_mode = WAL")
        db.execute("PRAGMA synchronous = FULL")
        if version == 1:
            with self.transaction():
                db.execute("ALTER TABLE demonstrations ADD COLUMN origin TEXT")
                db.execute("CREATE UNIQUE INDEX demonstrations_origin ON demonstrations (origin)")
                db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    @contextlib.contextmanager
    def transaction(self) -> Iterator[None]:
        """BEGIN IMMEDIATE ... COMMIT (ROLLBACK on error) on the autocommit connection."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    # -- reading --------------------------------------------------------------------------------

    def demonstrations(self) -> list[Demonstration]:
        rows = self._rows("SELECT id, name, executions, stamp_ns FROM demonstrations ORDER BY id")
        return [
            self._row("demonstrations", r[0], lambda i, n, e, s: Demonstration(n, _pairs(e), s), r)
            for r in rows
        ]

    def has_origin(self, origin: str) -> bool:
        """Whether a demonstration from ``origin`` is stored already."""
        return bool(self._rows_with("SELECT 1 FROM demonstrations WHERE origin = ?", (origin,)))

    def procedures(self) -> list[ProcedureRow]:
        rows = self._rows(
            "SELECT procedure_id, name, sequence, demonstrations FROM procedures ORDER BY procedure_id"
        )
        return [
            self._row("procedures", r[0], lambda i, n, s, d: ProcedureRow(i, n, _pairs(s), d), r)
            for r in rows
        ]

    def _rows(self, query: str) -> list[tuple[Any, ...]]:
        return self._rows_with(query, ())

    def _rows_with(self, query: str, params: tuple[Any, ...]) -> list[tuple[Any, ...]]:
        try:
            return self._db.execute(query, params).fetchall()
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: cannot read the memory database ({exc})") from None

    def _row(self, table: str, ident: Any, build: Any, row: tuple[Any, ...]) -> Any:
        """One row as its dataclass; a row of the wrong types or with bad JSON is a StoreError."""
        *_, last = row
        try:
            if not (isinstance(row[0], int) and isinstance(row[1], str) and isinstance(last, int)):
                raise ValueError("a column holds a value of the wrong type")
            return build(*row)
        except (ValueError, TypeError) as exc:
            raise StoreError(f"{self.path}: bad row {ident!r} in table {table!r} ({exc})") from None

    # -- writing --------------------------------------------------------------------------------

    def record(self, demo: Demonstration, procedures: Sequence[ProcedureRow]) -> None:
        """One learned demonstration and the procedure rows it changed, in one committed transaction."""
        try:
            with self.transaction():
                self._db.execute(
                    "INSERT INTO demonstrations (name, executions, stamp_ns, origin) VALUES (?, ?, ?, ?)",
                    (demo.name, json.dumps(demo.executions), demo.stamp_ns, demo.origin),
                )
                self._put(procedures)
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: cannot write the memory database ({exc})") from None

    def _put(self, procedures: Sequence[ProcedureRow]) -> None:
        self._db.executemany(
            "INSERT OR REPLACE INTO procedures VALUES (?, ?, ?, ?)",
            [(p.procedure_id, p.name, json.dumps(p.sequence), p.demonstrations) for p in procedures],
        )

    def close(self) -> None:
        self._db.close()


def procedure_row(mem: ProceduralMemory, j: int) -> ProcedureRow:
    """The stored view of F3 node ``j``."""
    return ProcedureRow(j, mem.names_[j], mem.recall(j), mem.demonstrations_[j])


def replay(store: MemoryStore, mem: ProceduralMemory) -> dict[str, list[list[Pair]]]:
    """Rebuild ``mem`` from the stored demonstrations; returns the demonstrations by name.

    StoreError if the rebuilt procedures differ from the ones recorded (another procmem's
    learning parameters, or a hand-edited file).
    """
    by_name: dict[str, list[list[Pair]]] = {}
    for demo in store.demonstrations():
        by_name.setdefault(demo.name, []).append(demo.executions)
        mem.consolidate(by_name[demo.name], demo.name)
    rebuilt = [procedure_row(mem, j) for j in range(mem.n_procedures)]
    if rebuilt != store.procedures():
        raise StoreError(f"{store.path}: the stored procedures do not match their replayed demonstrations")
    return by_name


def export_data(store: MemoryStore) -> dict[str, Any]:
    """The whole memory as plain JSON-able data (demonstrations in order, procedures as learned)."""
    return {
        "format": APPLICATION,
        "schema_version": SCHEMA_VERSION,
        "demonstrations": [
            {"name": d.name, "executions": [list(p) for p in d.executions], "stamp_ns": d.stamp_ns}
            for d in store.demonstrations()
        ],
        "procedures": [
            {
                "procedure_id": p.procedure_id,
                "name": p.name,
                "sequence": [list(s) for s in p.sequence],
                "demonstrations": p.demonstrations,
            }
            for p in store.procedures()
        ],
    }


def import_data(store: MemoryStore, data: Any) -> int:
    """Learn exported demonstrations after the stored ones, in one transaction; returns how many.

    StoreError if ``data`` is not an export of a schema version this procmem reads.
    """
    if not isinstance(data, dict) or data.get("format") != APPLICATION:
        raise StoreError(f"not a procmem memory export (format must be {APPLICATION!r})")
    if not isinstance(data.get("schema_version"), int) or data["schema_version"] > SCHEMA_VERSION:
        raise StoreError(f"memory export schema version {data.get('schema_version')!r} is not readable here")
    try:
        demos = [
            Demonstration(str(d["name"]), [(str(o), str(a)) for o, a in d["executions"]], int(d["stamp_ns"]))
            for d in data["demonstrations"]
        ]
    except (KeyError, TypeError, ValueError) as exc:
        raise StoreError(f"bad demonstration in the memory export: {exc!r}") from None
    mem = ProceduralMemory()
    by_name = replay(store, mem)
    changed: set[int] = set()
    with store.transaction():
        for demo in filter(lambda d: d.executions, demos):
            by_name.setdefault(demo.name, []).append(demo.executions)
            changed.add(mem.consolidate(by_name[demo.name], demo.name))
            store._db.execute(
                "INSERT INTO demonstrations (name, executions, stamp_ns) VALUES (?, ?, ?)",
                (demo.name, json.dumps(demo.executions), demo.stamp_ns),
            )
        store._put([procedure_row(mem, j) for j in sorted(changed)])
    return sum(1 for d in demos if d.executions)
