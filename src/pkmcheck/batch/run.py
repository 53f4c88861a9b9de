"""A batch: every program × machine (× work offset) pair, one Dask task each, its row in
``DIR/results.csv`` and its report in ``DIR/reports/``.

A pair is keyed by the SHA-256 of what decides its report: the program's text and its
path as given (the path names its lines in the report), the machine description the
program is checked on (the work offset applied) and pkmcheck's version. A rerun on the
same folder skips the pairs whose key has a row already (and whose report is there): a
batch that was stopped resumes, and a changed program or machine is checked again.
Rows are appended as pairs finish, so a stopped batch loses only the pairs in progress;
at the end the table is rewritten with one row per pair of the batch, in the order of
the programs, then machines, then offsets.

A pair whose worker process dies is run again, alone (a dying worker takes along every
task it holds); if its worker dies then too it is a row ``failed`` (``worker died
twice``) and the batch goes on (:func:`compute`). A rerun tries it again.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import os
import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pkmcheck.batch.task import PairResult, check_pair
from pkmcheck.errors import ClusterError, InputFileError, OptionError

if TYPE_CHECKING:
    import distributed

    from pkmcheck.kinematics.machine import MachineDescription

__all__ = [
    "COLUMNS",
    "BatchSummary",
    "Job",
    "Machine",
    "Pair",
    "Row",
    "compute",
    "machines_of",
    "pairs_of",
    "run_batch",
]

#: The columns of ``results.csv``, in order (documented in docs/batch.md).
COLUMNS = ("program", "machine", "offset", "status", "ok", "errors", "warnings",
           "cycle_time_s", "margin_mm", "report", "message", "key")

#: Statuses whose row is final: a rerun skips the pair. ``failed`` (a worker died, or
#: the task raised) and ``unreadable`` are tried again.
_FINAL = frozenset({"valid", "not_valid", "no_motion", "refused"})

#: A task's function: :func:`~pkmcheck.batch.task.check_pair`'s signature.
Task = Callable[[bytes, str, "MachineDescription | str", "tuple[float, float, float] | None"],
                PairResult]


@dataclass(frozen=True)
class Machine:
    """A machine of the batch.

    Attributes
    ----------
    spec
        As the user named it (a preset's name or a machine file).
    description
        The description it resolves to.
    argument
        What a task checks on: the preset's name (loaded as ``pkmcheck validate`` loads
        it) or the description read from the file.
    """

    spec: str
    description: MachineDescription
    argument: MachineDescription | str


@dataclass(frozen=True)
class Pair:
    """One program on one machine at one offset.

    Attributes
    ----------
    program
        The program's path as given.
    machine
        The machine.
    offset : (3,) or None
        The G54 work offset replacing the machine's, machine coordinates, mm.
    key
        The pair's content key (hex SHA-256), or ``""`` when the program is unreadable.
    problem
        Why the program cannot be read (``""`` when it can).
    size
        The program's bytes: the largest are sent first.
    """

    program: str
    machine: Machine
    offset: tuple[float, float, float] | None
    key: str
    problem: str = ""
    size: int = 0


@dataclass(frozen=True)
class Row:
    """One row of ``results.csv`` (the fields of :data:`COLUMNS`, as text)."""

    program: str
    machine: str
    offset: str
    status: str
    ok: str
    errors: str
    warnings: str
    cycle_time_s: str
    margin_mm: str
    report: str
    message: str
    key: str


@dataclass(frozen=True)
class BatchSummary:
    """What a batch did.

    Attributes
    ----------
    rows
        One per pair, in the batch's order.
    ran
        Pairs computed by this run (the others were skipped: done before).
    skipped
        Pairs whose row was there already.
    """

    rows: tuple[Row, ...]
    ran: int
    skipped: int

    def count(self, status: str) -> int:
        """Rows of that status."""
        return sum(row.status == status for row in self.rows)

    @property
    def ok(self) -> bool:
        """Every pair is valid."""
        return all(row.ok == "true" for row in self.rows)


def offset_text(offset: Sequence[float] | None) -> str:
    """``X,Y,Z`` as the ``offset`` column writes it (``""``: the machine's own G54)."""
    return "" if offset is None else ",".join(f"{v:g}" for v in offset)


def pair_key(source: bytes, program: str, machine: MachineDescription,
             offset: Sequence[float] | None) -> str:
    """The content key of a pair (hex SHA-256): the program's text and path, the machine
    description it is checked on and pkmcheck's version."""
    from pkmcheck import __version__
    from pkmcheck.pipeline import machine_for_request

    resolved = machine_for_request(machine, offset=offset).model_dump_json()
    digest = hashlib.sha256()
    for part in (__version__.encode(), program.encode(), resolved.encode(),
                 hashlib.sha256(source).digest()):
        # each part's length first: no two different tuples hash the same bytes
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return digest.hexdigest()


def _read(program: str) -> bytes:
    from pkmcheck.inputs import read_input

    return read_input(program, "PROGRAM")


def pairs_of(programs: Sequence[str], machines: Sequence[Machine],
             offsets: Sequence[tuple[float, float, float] | None] = (None,)) -> list[Pair]:
    """Every pair of a batch, programs outermost, each program read once to be keyed.

    A program that cannot be read gives one pair per machine and offset with its
    ``problem``; a pair listed twice (the same program named twice) once.
    """
    out: list[Pair] = []
    seen: set[tuple[str, str]] = set()
    for program in programs:
        try:
            source: bytes | None = _read(program)
            problem = ""
        except InputFileError as exc:
            source, problem = None, str(exc)
        for machine in machines:
            for offset in offsets:
                key = "" if source is None else pair_key(source, program,
                                                         machine.description, offset)
                ident = (program, key) if key else (program, machine.spec + offset_text(offset))
                if ident in seen:
                    continue
                seen.add(ident)
                out.append(Pair(program, machine, offset, key, problem,
                                len(source) if source is not None else 0))
    return out


def _report_name(pair: Pair) -> str:
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(pair.program).name)
    machine = re.sub(r"[^A-Za-z0-9._-]+", "_", pair.machine.description.name)
    return f"reports/{stem}.{machine}.{pair.key[:16]}.json"


def _row(pair: Pair, status: str, result: PairResult | None = None, *, report: str = "",
         message: str = "") -> Row:
    def num(value: float | int | None, fmt: str) -> str:
        return "" if value is None else format(value, fmt)

    return Row(
        program=pair.program, machine=pair.machine.spec, offset=offset_text(pair.offset),
        status=status, ok="true" if result is not None and result.ok else "false",
        errors=num(result.errors if result else None, "d"),
        warnings=num(result.warnings if result else None, "d"),
        cycle_time_s=num(result.cycle_time_s if result else None, ".3f"),
        margin_mm=num(result.margin_mm if result else None, ".4f"),
        report=report, message=message or (result.message if result else ""), key=pair.key,
    )


def _done_rows(out: Path) -> dict[str, Row]:
    """The final rows of an earlier run, by key (a row whose report is gone is not)."""
    path = out / "results.csv"
    if not path.is_file():
        return {}
    done: dict[str, Row] = {}
    with path.open(newline="", encoding="utf-8") as file:
        for record in csv.DictReader(file):
            if tuple(record) != COLUMNS or None in record.values():
                continue  # a row cut short when a run was stopped
            row = Row(**record)
            if row.status in _FINAL and row.key and (
                not row.report or (out / row.report).is_file()
            ):
                done[row.key] = row
    return done


def _write_table(path: Path, rows: Sequence[Row]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(COLUMNS)
        writer.writerows([getattr(row, c) for c in COLUMNS] for row in rows)
    os.replace(tmp, path)  # a reader never sees half a table


#: Worker deaths a pair may be part of before it is a ``failed`` row.
DEATHS_ALLOWED = 2


def _outcome(future: distributed.Future[PairResult]) -> tuple[str, PairResult | None, str, int]:
    """A finished future's status, result, message, and the worker deaths it was part
    of (the scheduler's count: its ``allowed-failures`` + 1 when it gave up)."""
    from distributed import KilledWorker

    try:
        result: PairResult = future.result()
    except KilledWorker as exc:
        return "failed", None, "", exc.allowed_failures + 1
    except Exception as exc:  # a defect of the task: its row says it, the batch goes on
        return "failed", None, f"{type(exc).__name__}: {exc}", 0
    return result.status, result, "", 0


def _died(deaths: int) -> str:
    times = "twice" if deaths == 2 else f"{deaths} times"
    return f"worker died {times} while checking it"


def _in_flight(client: distributed.Client, timeout_s: float) -> int:
    """How many tasks to keep submitted: one per worker thread, so that a worker never
    holds a task waiting behind the one it runs (the scheduler counts every task a dying
    worker holds as one of the deaths it allows)."""
    try:
        client.wait_for_workers(1, timeout=timeout_s)
    except TimeoutError:
        raise ClusterError(str(client.scheduler_info().get("address", "")),
                           f"no worker joined within {timeout_s:g} s; start one with "
                           "'dask worker ADDRESS'") from None
    threads: dict[str, int] = client.nthreads()  # type: ignore[no-untyped-call]
    return max(1, sum(threads.values()))


@dataclass(frozen=True)
class Job:
    """One task to compute: the arguments of :func:`~pkmcheck.batch.task.check_pair`.

    Attributes
    ----------
    index
        The caller's number for it (its place in the batch).
    key
        Its content key (:func:`pair_key`): the Dask task's name.
    source, program, machine, offset
        As :func:`~pkmcheck.batch.task.check_pair` takes them.
    """

    index: int
    key: str
    source: bytes
    program: str
    machine: MachineDescription | str
    offset: tuple[float, float, float] | None


def compute(client: distributed.Client, jobs: Iterable[Job], *, task: Task = check_pair,
            timeout_s: float = 10.0, stop: Callable[[], bool] | None = None,
            ) -> Iterator[tuple[Job, str, PairResult | None, str]]:
    """Run the jobs on the client's cluster, one task each, a task per worker thread at a
    time; yield each as it finishes.

    Parameters
    ----------
    client
        A client (:func:`pkmcheck.batch.cluster.open_client`).
    jobs
        What to compute, read one at a time as room is made (a job's program is read
        only when it is sent).
    task
        What a worker runs for one job (tests put in one that kills its worker).
    timeout_s
        Longest wait for a first worker to join the scheduler, s.
    stop
        Asked after each job finishes: ``True`` cancels the rest (a service shutting down).

    Yields
    ------
    tuple
        (the job, its status, its result or ``None``, the message of a failure): the
        status of :class:`~pkmcheck.batch.task.PairResult`, or ``failed`` when its worker
        died twice or the task raised.

    Raises
    ------
    ClusterError
        If no worker joins within ``timeout_s``.
    """
    from distributed import as_completed

    waiting = iter(jobs)
    first = next(waiting, None)
    if first is None:
        return
    limit = _in_flight(client, timeout_s)
    queue = itertools.chain([first], waiting)
    running: dict[object, tuple[Job, distributed.Future[PairResult]]] = {}
    finished: Any = as_completed(loop=client.loop)  # type: ignore[no-untyped-call]
    # Worker deaths each pair was part of, and the pairs to run again. A dying worker
    # takes along every task the scheduler gave it, not only the one that killed it, so
    # a pair is run again alone, with nothing else in flight: if its worker dies then,
    # it is the one that kills workers.
    deaths: dict[str, int] = {}
    suspects: list[Job] = []

    def send(job: Job) -> None:
        attempt = deaths.get(job.key, 0)
        future = client.submit(task, job.source, job.program, job.machine, job.offset,
                               key=f"pkmcheck-pair-{job.key}-{attempt}")
        running[future.key] = job, future
        finished.add(future)

    def refill() -> None:
        if suspects:
            if not running:
                send(suspects.pop(0))
            return
        while len(running) < limit:
            job = next(queue, None)
            if job is None:
                return
            send(job)

    refill()
    try:
        for future in finished:
            job, _ = running.pop(future.key)
            status, result, message, died = _outcome(future)
            future.release()
            if died:
                deaths[job.key] = deaths.get(job.key, 0) + died
                if deaths[job.key] < DEATHS_ALLOWED:
                    suspects.append(job)
                    refill()
                    continue
                message = _died(deaths[job.key])
            yield job, status, result, message
            if stop is not None and stop():
                return
            refill()
    finally:
        if running:  # stopped early: the scheduler forgets what was left
            client.cancel([future for _, future in running.values()])  # type: ignore[no-untyped-call]


def run_batch(client: distributed.Client, pairs: Sequence[Pair], out: Path, *,
              task: Task = check_pair, progress: Callable[[int, int], None] | None = None,
              timeout_s: float = 10.0) -> BatchSummary:
    """Run every pair not done yet on the client's cluster; write the table and reports.

    Parameters
    ----------
    client
        A client (:func:`pkmcheck.batch.cluster.open_client`).
    pairs
        The batch (:func:`pairs_of`).
    out
        The folder of ``results.csv`` and ``reports/`` (made if missing).
    task
        What a worker runs for one pair (tests put in one that kills its worker).
    progress
        Called with (pairs finished, pairs in all) as pairs finish, skipped ones first.
    timeout_s
        Longest wait for a first worker to join the scheduler, s.

    Returns
    -------
    BatchSummary
        The rows, in the batch's order.

    Raises
    ------
    ClusterError
        If no worker joins within ``timeout_s``.
    OptionError
        Naming ``--out`` if the folder cannot be made.
    """
    try:
        (out / "reports").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError("--out", f"cannot make the folder {out / 'reports'}: "
                          f"{exc.strerror}") from None
    done = _done_rows(out)
    rows: dict[int, Row] = {}
    todo: list[int] = []
    for i, pair in enumerate(pairs):
        if pair.problem:
            rows[i] = _row(pair, "unreadable", message=pair.problem)
        elif pair.key in done:
            # the same key, so the same report; the names as this batch gives them (an
            # offset equal to the machine's own G54 resolves to the same machine)
            rows[i] = replace(done[pair.key], program=pair.program,
                              machine=pair.machine.spec, offset=offset_text(pair.offset))
        else:
            todo.append(i)
    # the largest programs first, the small ones filling in at the end: the batch does
    # not wait for a long pair started last on one worker while the others idle (rows
    # are written in the batch's order all the same)
    todo.sort(key=lambda i: -pairs[i].size)
    skipped = sum(pairs[i].key in done for i in rows)
    if progress is not None:
        progress(len(rows), len(pairs))
    table = out / "results.csv"
    _write_table(table, [done[k] for k in done])  # earlier rows kept, any torn row dropped
    with table.open("a", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)

        def record(i: int, row: Row) -> None:
            rows[i] = row
            writer.writerow([getattr(row, c) for c in COLUMNS])
            file.flush()
            if progress is not None:
                progress(len(rows), len(pairs))

        def jobs() -> Iterator[Job]:
            for i in todo:
                pair = pairs[i]
                try:
                    source = _read(pair.program)
                except InputFileError as exc:  # gone since it was keyed
                    record(i, _row(pair, "unreadable", message=str(exc)))
                    continue
                yield Job(i, pair.key, source, pair.program, pair.machine.argument,
                          pair.offset)

        for job, status, result, message in compute(client, jobs(), task=task,
                                                    timeout_s=timeout_s):
            pair = pairs[job.index]
            report = ""
            if result is not None and result.report_json is not None:
                report = _report_name(pair)
                (out / report).write_text(result.report_json, encoding="utf-8")
            record(job.index, _row(pair, status, result, report=report, message=message))
    ordered = tuple(rows[i] for i in range(len(pairs)))
    _write_table(table, ordered)
    return BatchSummary(ordered, ran=len(todo), skipped=skipped)


def machines_of(specs: Sequence[str]) -> list[Machine]:
    """The machines named by ``--machine`` (presets by name, files read once here).

    Raises
    ------
    MachineError, InputFileError
        For a machine that cannot be used: the whole batch is refused before it starts.
    """
    from pkmcheck.kinematics.interpreter_view import PRESET_NAMES
    from pkmcheck.kinematics.machine import load_machine

    out = []
    for spec in dict.fromkeys(specs):
        description = load_machine(spec)
        out.append(Machine(spec, description, spec if spec in PRESET_NAMES else description))
    return out

