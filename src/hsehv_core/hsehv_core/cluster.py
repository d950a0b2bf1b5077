"""The Dask client of the commands that run on a cluster (fleet, sweep): an existing scheduler, or a
local cluster on 127.0.0.1 only, or none (this process)."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

from .cliargs import CONNECT_TIMEOUT_S


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    memory_limit: str = 'auto',
    allowed_failures: int | None = None,
    connect_timeout_s: float = CONNECT_TIMEOUT_S,
) -> Iterator[Any]:
    """A ``distributed.Client``: to ``scheduler`` (an address such as ``tcp://host:8786``, tried for
    ``connect_timeout_s``), or to a new LocalCluster of ``workers`` processes (default: the number of
    cores, one thread each) listening on 127.0.0.1 only, without a dashboard. ``workers == 0``: no
    cluster, yields None (this process). ConnectionError with one line if the scheduler is not reached."""
    if scheduler is None and workers == 0:
        yield None
        return
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f'{connect_timeout_s:g}s')
        except (OSError, TimeoutError, ValueError) as err:
            why = str(err).splitlines()[0] if str(err) else type(err).__name__
            msg = f'cannot connect to the Dask scheduler at {scheduler}: {why}'
            raise ConnectionError(msg) from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    cfg: dict[str, Any] = {'distributed.nanny.pre-spawn-environ': local_worker_environ()}
    if allowed_failures is not None:
        cfg['distributed.scheduler.allowed-failures'] = int(allowed_failures)
    with (
        dask.config.set(cfg),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host='127.0.0.1',
            dashboard_address=None,
            memory_limit=memory_limit,
            silence_logs=40,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def local_worker_environ() -> dict[str, Any]:
    """Dask's environment for new worker processes without ``MALLOC_TRIM_THRESHOLD_``.

    Dask sets it (65536) so that workers return memory to the OS; setting it also fixes glibc's mmap
    threshold, so every temporary array above 128 kB is mapped and unmapped again. The analysis and the
    simulator make many such temporaries: measured on this project's sweep, the worker used 1.4-1.9 s of
    CPU for what takes 1.0-1.1 s in a plain process, and 1.1-1.3 s without the variable. The thread
    limits (OMP_NUM_THREADS=1 ...) are kept.
    """
    import dask
    import distributed  # noqa: F401 - loads its configuration defaults

    env = dict(dask.config.get('distributed.nanny.pre-spawn-environ', default={}) or {})
    env.pop('MALLOC_TRIM_THRESHOLD_', None)
    return env
