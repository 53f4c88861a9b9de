"""Batches of the service: accepted by ``POST /v1/batch``, kept in a store, computed by
one thread of the server process on Dask (:mod:`pkmcheck.batch`).

A batch is stored when it is accepted (its programs' text, its machines' descriptions)
and each pair's result as it finishes, so that a restarted service loses none: the
batches not finished are queued again at start-up and resume, the pairs done skipped.

The store is an interface (:class:`BatchStore`); ``PKMCHECK_BATCH_STORE`` names one by
URL. ``sqlite:///PATH`` (or a plain path) is the embedded default, stdlib ``sqlite3``
on one file; another store is a class with the same methods, named in
:data:`STORE_SCHEMES`.
"""

from __future__ import annotations

import functools
import json
import logging
import queue
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

from pkmcheck.batch.run import Job, compute, pair_key
from pkmcheck.batch.task import check_pair
from pkmcheck.errors import OptionError, PkmcheckError
from pkmcheck.kinematics import MachineDescription

__all__ = [
    "STORE_SCHEMES",
    "BatchRunner",
    "BatchStore",
    "SQLiteStore",
    "StoredBatch",
    "open_store",
]

log = logging.getLogger("pkmcheck.service")

Status = Literal["queued", "running", "done"]


@dataclass(frozen=True)
class StoredBatch:
    """A batch as the store holds it.

    Attributes
    ----------
    id
        Its identifier (in ``/v1/batch/{id}``).
    status
        ``queued``, ``running`` or ``done``.
    request
        What was accepted: ``programs`` ([{name, text}]), ``machines`` ([{name,
        argument, description}]), ``offsets`` ([[x, y, z] or null]).
    results
        The results of the pairs done, by the pair's index.
    created
        When it was accepted (Unix time, s).
    """

    id: str
    status: Status
    request: dict[str, Any]
    results: dict[int, dict[str, Any]]
    created: float

    @property
    def total(self) -> int:
        """The pairs of the batch."""
        r = self.request
        return len(r["programs"]) * len(r["machines"]) * len(r["offsets"])


class BatchStore(Protocol):
    """Where batches are kept; every method is safe to call from any thread."""

    def add(self, batch_id: str, request: dict[str, Any]) -> None:
        """Keep a batch just accepted (status ``queued``)."""

    def get(self, batch_id: str) -> StoredBatch | None:
        """The batch, with its results so far, or ``None``."""

    def set_status(self, batch_id: str, status: Status) -> None:
        """Change a batch's status."""

    def record(self, batch_id: str, index: int, result: dict[str, Any]) -> None:
        """Keep the result of a batch's pair ``index`` (once; a second is ignored)."""

    def unfinished(self) -> list[str]:
        """The batches not done, oldest first."""


class SQLiteStore:
    """A :class:`BatchStore` in one SQLite file (stdlib ``sqlite3``; one connection per
    call, so that any thread may call it; WAL, so that readers do not wait for the
    runner's writes).

    Parameters
    ----------
    path
        The database file (made, with its folder, if missing).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as db:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("CREATE TABLE IF NOT EXISTS batches (id TEXT PRIMARY KEY, "
                       "status TEXT NOT NULL, request TEXT NOT NULL, created REAL NOT NULL)")
            db.execute("CREATE TABLE IF NOT EXISTS results (batch TEXT NOT NULL, "
                       "idx INTEGER NOT NULL, result TEXT NOT NULL, PRIMARY KEY (batch, idx))")

    def _connect(self) -> closing[sqlite3.Connection]:
        # closing(): a connection's own context manager commits but does not close
        db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        return closing(db)

    def add(self, batch_id: str, request: dict[str, Any]) -> None:
        """Keep a batch just accepted (status ``queued``)."""
        with self._connect() as db:
            db.execute("INSERT INTO batches VALUES (?, 'queued', ?, ?)",
                       (batch_id, json.dumps(request), time.time()))

    def get(self, batch_id: str) -> StoredBatch | None:
        """The batch, with its results so far, or ``None``."""
        with self._connect() as db:
            row = db.execute("SELECT status, request, created FROM batches WHERE id = ?",
                             (batch_id,)).fetchone()
            if row is None:
                return None
            results = db.execute("SELECT idx, result FROM results WHERE batch = ?",
                                 (batch_id,)).fetchall()
        return StoredBatch(batch_id, row[0], json.loads(row[1]),
                           {int(i): json.loads(text) for i, text in results}, row[2])

    def set_status(self, batch_id: str, status: Status) -> None:
        """Change a batch's status."""
        with self._connect() as db:
            db.execute("UPDATE batches SET status = ? WHERE id = ?", (status, batch_id))

    def record(self, batch_id: str, index: int, result: dict[str, Any]) -> None:
        """Keep the result of a batch's pair ``index`` (once; a second is ignored)."""
        with self._connect() as db:
            db.execute("INSERT OR IGNORE INTO results VALUES (?, ?, ?)",
                       (batch_id, index, json.dumps(result)))

    def unfinished(self) -> list[str]:
        """The batches not done, oldest first."""
        with self._connect() as db:
            rows = db.execute("SELECT id FROM batches WHERE status != 'done' "
                              "ORDER BY created").fetchall()
        return [r[0] for r in rows]


#: The stores ``PKMCHECK_BATCH_STORE`` can name, by URL scheme: each builds one from the
#: rest of the URL.
STORE_SCHEMES: dict[str, Callable[[str], BatchStore]] = {
    "sqlite": lambda rest: SQLiteStore(Path(rest)),
}


def open_store(setting: str, default_dir: Path) -> BatchStore:
    """The store ``PKMCHECK_BATCH_STORE`` names.

    Parameters
    ----------
    setting
        ``SCHEME:///PATH`` (``sqlite:///var/lib/pkmcheck/batches.sqlite3``), a plain path
        (SQLite), or ``""`` for ``default_dir/batches.sqlite3``.
    default_dir
        Where the default store lives.

    Raises
    ------
    OptionError
        Naming the setting for a scheme no store has.
    """
    if not setting.strip():
        return SQLiteStore(default_dir / "batches.sqlite3")
    scheme, sep, rest = setting.partition("://")
    if not sep:
        return SQLiteStore(Path(setting))
    build = STORE_SCHEMES.get(scheme)
    if build is None:
        known = ", ".join(f"{s}:///PATH" for s in STORE_SCHEMES)
        raise OptionError("PKMCHECK_BATCH_STORE", f"no store for {scheme!r}; expected {known}")
    return build(rest)  # sqlite:///var/x.sqlite3: the path /var/x.sqlite3


def new_batch(store: BatchStore, programs: Sequence[tuple[str, str]],
              machines: Sequence[tuple[str, MachineDescription | str, MachineDescription]],
              offsets: Sequence[tuple[float, float, float] | None]) -> str:
    """Store a batch accepted; its identifier.

    Parameters
    ----------
    programs
        (name, text) of each program.
    machines
        (name, what a task checks on: a preset's name or a description, the description).
    offsets
        The G54 offsets (``None``: the machine's own).
    """
    batch_id = uuid.uuid4().hex
    store.add(batch_id, {
        "programs": [{"name": n, "text": t} for n, t in programs],
        "machines": [{"name": n, "argument": a if isinstance(a, str) else None,
                      "description": d.model_dump(mode="json")} for n, a, d in machines],
        "offsets": [list(o) if o is not None else None for o in offsets],
    })
    return batch_id


def _jobs(batch: StoredBatch) -> Iterator[Job]:
    """The pairs of a stored batch not done yet, programs outermost."""
    r = batch.request
    machines = []
    for m in r["machines"]:
        description = MachineDescription.model_validate(m["description"])
        machines.append((m["argument"] or description, description))
    offsets = [tuple(o) if o is not None else None for o in r["offsets"]]
    index = 0
    for program in r["programs"]:
        # a form's file that is not UTF-8 was read with its bytes kept (surrogateescape)
        source = program["text"].encode("utf-8", errors="surrogateescape")
        for argument, description in machines:
            for offset in offsets:
                if index not in batch.results:
                    yield Job(index, pair_key(source, program["name"], description, offset),
                              source, program["name"], argument, offset)
                index += 1


class BatchRunner:
    """The thread that computes the stored batches, one at a time, in their order.

    Parameters
    ----------
    store
        Where the batches are.
    scheduler, workers
        As :func:`pkmcheck.batch.cluster.open_client` takes them; the client is opened
        when a first batch comes and kept until :meth:`stop`.
    max_motions, max_lines
        The bounds on a program's work (``PKMCHECK_MAX_MOTIONS``, ``_MAX_LINES``).
    """

    def __init__(self, store: BatchStore, scheduler: str | None, workers: int | None, *,
                 max_motions: int | None = None, max_lines: int | None = None) -> None:
        self.store = store
        self.scheduler = scheduler
        self.workers = workers
        # the bounds of every route that interprets a program, named as the service's
        self.task = functools.partial(
            check_pair, max_motions=max_motions, max_lines=max_lines,
            bound_settings={"max_motions": "PKMCHECK_MAX_MOTIONS",
                            "max_lines": "PKMCHECK_MAX_LINES"})
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pkmcheck-batches", daemon=True)

    def start(self) -> None:
        """Queue the batches not finished (a restart resumes them) and start."""
        for batch_id in self.store.unfinished():
            self._queue.put(batch_id)
        self._thread.start()

    def submit(self, batch_id: str) -> None:
        """Queue a batch just stored."""
        self._queue.put(batch_id)

    def stop(self, timeout_s: float = 10.0) -> None:
        """Stop after the pairs in progress (their results are kept); the rest of the
        batch stays in the store and resumes at the next start."""
        self._stopping.set()
        self._queue.put(None)
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def _run(self) -> None:
        from pkmcheck.batch.cluster import open_client

        with ExitStack() as stack:
            client = None
            while not self._stopping.is_set():
                batch_id = self._queue.get()
                if batch_id is None:
                    break
                batch = self.store.get(batch_id)
                if batch is None or batch.status == "done":
                    continue
                try:
                    if client is None:
                        client = stack.enter_context(open_client(self.scheduler,
                                                                 workers=self.workers))
                    self._compute(client, batch)
                except PkmcheckError as exc:  # no cluster: the batch waits for a restart
                    log.error("batch %s: %s", batch_id, exc)
                except Exception:  # a defect: logged, the service goes on
                    log.exception("batch %s stopped", batch_id)

    def _compute(self, client: Any, batch: StoredBatch) -> None:
        self.store.set_status(batch.id, "running")
        for job, status, result, message in compute(client, _jobs(batch), task=self.task,
                                                    stop=self._stopping.is_set):
            row: dict[str, Any] = {"status": status, "ok": False, "message": message,
                                   "report": None}
            if result is not None:
                row.update(ok=result.ok, errors=result.errors, warnings=result.warnings,
                           cycle_time_s=result.cycle_time_s, margin_mm=result.margin_mm,
                           message=result.message,
                           report=json.loads(result.report_json) if result.report_json
                           else None)
            self.store.record(batch.id, job.index, row)
        if not self._stopping.is_set():
            self.store.set_status(batch.id, "done")
