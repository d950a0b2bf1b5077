"""Running the files (:func:`run_fleet`).

On a Dask client in batches, or in this process; each file journalled as it finishes.
"""

from __future__ import annotations

import hashlib
import json
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from hsehv_analysis.fleet.discovery import FileEntry
from hsehv_analysis.fleet.journal import FleetPlan, _file_rows, _journal_path, _row_order, plan_fleet
from hsehv_analysis.fleet.summary import FleetSummary
from hsehv_analysis.fleet.table import _jsonable, write_table
from hsehv_analysis.fleet.task import FleetOptions, analyse_file, worker_check
from hsehv_core.progress import Progress


def run_fleet(
    roots: Sequence[Path | str] | FleetPlan,
    table: Path | str | None = None,
    *,
    options: FleetOptions | None = None,
    client: Any = None,
    force: bool = False,
    retry_failed: bool = False,
    lift_level: int = 1,
    progress: bool = True,
    task: Callable[[str, FleetOptions], dict[str, Any]] | None = None,
    exclude: Iterable[Path | str] = (),
    batch: int | None = None,
) -> tuple[FleetSummary, list[dict[str, Any]]]:
    """Analyse every recording under ``roots`` into ``table``; return the summary and all table rows.

    ``roots`` may be a :class:`FleetPlan` from :func:`plan_fleet` instead (then ``table``, ``force``,
    ``retry_failed`` and ``exclude`` are the plan's). ``client``: a ``distributed.Client`` (None:
    analyse in this process, one file after the other). ``task``: the per-file function (default
    :func:`analyse_file`; the workers must be able to import it). Each finished file is appended to
    ``TABLE.journal.jsonl`` at once; the table is written at the end (also after Ctrl-C or a lost
    scheduler), then the journal is removed. ``batch``: files per cluster task (None: enough tasks
    for 8 per worker, at most :data:`MAX_BATCH` files each; Dask's cost per task is paid once per
    batch). A batch whose worker dies is retried elsewhere; one that kills workers repeatedly (or
    raises) is split into single files, so that only the file at fault is reported failed.
    """
    t0 = time.perf_counter()
    if isinstance(roots, FleetPlan):
        plan = roots
    else:
        if table is None:
            msg = 'run_fleet needs a table'
            raise ValueError(msg)
        plan = plan_fleet(roots, table, force=force, retry_failed=retry_failed, exclude=exclude)
    options = options or FleetOptions()
    task = task or analyse_file
    journal_path = _journal_path(plan.table)
    summary = FleetSummary(files=len(plan.entries), skipped=len(plan.entries) - len(plan.todo))
    new_rows: list[dict[str, Any]] = []
    bar = Progress(len(plan.todo), enabled=progress)
    with journal_path.open('a', encoding='utf-8') as journal:

        def finish(entry: FileEntry, result: dict[str, Any], killed: bool = False) -> None:
            rows = _file_rows(entry, result, lift_level)
            journal.write(
                json.dumps(
                    {'file': entry.path, 'rows': [{k: _jsonable(v) for k, v in r.items()} for r in rows]}
                )
                + '\n'
            )
            journal.flush()
            new_rows.extend(rows)
            failed = rows[0]['status'] == 'failed'
            summary.analysed += 1
            summary.failed += int(failed)
            summary.killed += int(killed)
            ok = [r for r in rows if r['status'] == 'ok']
            summary.runs += len(ok)
            summary.incomplete_runs += sum(1 for r in ok if not r['complete'])
            bar.update(failed)

        try:
            if client is None:
                for e in plan.todo:
                    finish(e, task(e.path, options))
            else:
                _run_on_cluster(client, plan.todo, options, task, finish, batch)
        except KeyboardInterrupt:
            summary.interrupted = True
        finally:
            rows = plan.kept + new_rows
            rows.sort(key=_row_order)
            write_table(rows, plan.table)
    journal_path.unlink(missing_ok=True)
    summary.failed_in_table = len({r['file'] for r in rows if r['status'] == 'failed'})
    summary.runs_in_table = sum(1 for r in rows if r['status'] == 'ok')
    summary.wall_s = time.perf_counter() - t0
    return summary, rows


MAX_BATCH = 16
"""Most files in one cluster task (see :func:`run_fleet`)."""


def _batch_size(client: Any, n_files: int) -> int:
    workers = max(1, len(client.scheduler_info().get('workers', {})))
    return max(1, min(MAX_BATCH, n_files // (8 * workers)))


def _run_batch(task: Callable[..., dict[str, Any]], paths: list[str], options: FleetOptions) -> list[Any]:
    """Run ``task`` on each file of a batch, on a worker; one result per file."""
    return [task(path, options) for path in paths]


def _run_on_cluster(
    client: Any,
    todo: list[FileEntry],
    options: FleetOptions,
    task: Callable[..., dict[str, Any]],
    finish: Callable[..., None],
    batch: int | None = None,
) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    if not todo:
        return
    size = max(1, int(batch)) if batch is not None else _batch_size(client, len(todo))
    tag = uuid.uuid4().hex[:8]
    futures: dict[str, tuple[Any, list[FileEntry]]] = {}
    done = as_completed()

    def submit(entries: list[FileEntry]) -> None:
        digest = hashlib.sha1('\0'.join(e.path for e in entries).encode()).hexdigest()[:12]
        fut = client.submit(
            _run_batch,
            task,
            [e.path for e in entries],
            options,
            key=f'hsehv-fleet-{tag}-{len(entries)}-{digest}',
            pure=False,
        )
        futures[fut.key] = (fut, entries)
        done.add(fut)

    for i in range(0, len(todo), size):
        submit(todo[i : i + size])
    for fut in done:
        entries = futures.pop(fut.key)[1]
        if fut.status == 'finished':
            for entry, result in zip(entries, fut.result()):
                finish(entry, result)
        elif fut.status == 'cancelled':
            msg = f'the cluster cancelled {entries[0].path} (scheduler lost?); the files done so far are kept'
            raise RuntimeError(msg)
        else:
            err = fut.exception()
            if len(entries) > 1:
                for entry in entries:  # find the file that kills workers (or raised): each on its own
                    submit([entry])
            elif isinstance(err, KilledWorker):
                last = getattr(err.last_worker, 'address', err.last_worker)
                msg = (
                    f'killed {err.allowed_failures + 1} workers (retried on another worker each time; '
                    f'last {last}): too big for a worker, or a crash in a library'
                )
                finish(entries[0], {'error': msg}, killed=True)
            else:
                finish(
                    entries[0],
                    {
                        'error': f'task failed on the cluster ({type(err).__name__}: '
                        f'{str(err).splitlines()[0] if str(err) else ""})'
                    },
                )
        fut.release()


def check_workers(client: Any, sample: Sequence[str]) -> list[str]:
    """Ask every worker what it runs; return warnings (workers that cannot see the files).

    Raises RuntimeError with one line when a worker cannot import hsehv_analysis.
    """
    try:
        info = client.run(worker_check, list(sample))
    except Exception as err:  # an import error on a worker comes back as anything
        msg = (
            f'the workers cannot run hsehv_analysis ({type(err).__name__}: '
            f'{str(err).splitlines()[0] if str(err) else ""}); install it on every worker (docs/fleet.md)'
        )
        raise RuntimeError(msg) from None
    if not info:
        msg = 'the cluster has no worker'
        raise RuntimeError(msg)
    return [
        f'worker {addr} cannot see {len(i["missing"])} of {len(sample)} sample files '
        f'(e.g. {i["missing"][0]}): workers need the same paths (a shared file system)'
        for addr, i in info.items()
        if i['missing']
    ]
