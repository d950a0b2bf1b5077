"""A real Dask cluster for tests: ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1.

Used by tests/hsehv_analysis/test_fleet.py and tests/hsehv_opt/test_sweep.py, which import it as
``dask_cluster`` (tests/ on sys.path). Each process is started with Popen and stopped by its own
handle. The scheduler and the workers import the packages from src/ and this module from tests/
(PYTHONPATH first), not from an older install: the scheduler unpickles the task graph, so it needs
the same modules as the client.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SRC = [REPO / 'src' / p for p in ('hsehv_core', 'hsehv_analysis', 'hsehv_sim', 'hsehv_opt')]
SRC.append(REPO / 'tests')
DASK = Path(sys.executable).parent / 'dask'


def wait_for(predicate: Any, timeout: float, what: str, interval: float = 0.1) -> Any:
    """Poll until predicate() is truthy; fail with ``what`` after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    msg = f'timed out after {timeout} s waiting for {what}'
    raise TimeoutError(msg)


class DaskCluster:
    """One scheduler and ``n`` single-threaded workers (each under a nanny that restarts it)."""

    def __init__(self, tmp: Path, n: int = 2, *, allowed_failures: int = 3, saturation: float = 1.0) -> None:
        """Start the processes; return when ``n`` workers are connected."""
        self.tmp = tmp
        self.procs: list[subprocess.Popen[bytes]] = []
        self.logs: list[Any] = []
        env = dict(os.environ)
        env['PYTHONPATH'] = os.pathsep.join([*map(str, SRC), env.get('PYTHONPATH', '')])
        # One task at a time per worker, so that a worker's death blames only the file it was running.
        env['DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION'] = str(saturation)
        env['DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES'] = str(allowed_failures)
        self.env = env
        self.client: Any = None
        try:
            self._start_all(n)
        except BaseException:
            self.stop()
            raise

    def _start_all(self, n: int) -> None:
        self.file = self.tmp / 'scheduler.json'
        self._start(
            'scheduler',
            [
                str(DASK),
                'scheduler',
                '--host',
                '127.0.0.1',
                '--port',
                '0',
                '--no-dashboard',
                '--scheduler-file',
                str(self.file),
            ],
        )
        wait_for(lambda: self.file.is_file() and self.file.stat().st_size > 0, 60, 'the scheduler file')
        self.address = json.loads(self.file.read_text())['address']
        for i in range(n):
            self._start(
                f'worker{i}',
                [
                    str(DASK),
                    'worker',
                    '--scheduler-file',
                    str(self.file),
                    '--nthreads',
                    '1',
                    '--nworkers',
                    '1',
                    '--host',
                    '127.0.0.1',
                    '--no-dashboard',
                    '--name',
                    f'w{i}',
                ],
            )
        from distributed import Client

        self.n = n
        self.client = Client(self.address, timeout='30s')
        self.wait_ready()

    def wait_ready(self, timeout: float = 120.0) -> None:
        """Wait until all ``n`` workers are connected and their nannies have finished starting (a
        worker killed before that is not restarted)."""
        self.client.wait_for_workers(self.n, timeout=timeout)

        def ready() -> bool:
            try:
                status = self.client.run(_status, nanny=True)
            except Exception:  # a nanny in the middle of a restart
                return False
            return (
                len(status) == self.n
                and all(v == 'running' for v in status.values())
                and len(self.client.scheduler_info(n_workers=-1)['workers']) == self.n
            )

        wait_for(ready, timeout, 'the workers and their nannies')

    def _start(self, name: str, cmd: list[str]) -> None:
        log = (self.tmp / f'{name}.log').open('wb')
        self.logs.append(log)
        self.procs.append(
            subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT, cwd=self.tmp)
        )

    def worker_pids(self) -> dict[str, int]:
        """Worker address -> pid of the worker process (the nanny's child)."""
        return {addr: int(pid) for addr, pid in self.client.run(os.getpid).items()}

    def __enter__(self) -> DaskCluster:
        """Context manager entry."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop everything."""
        self.stop()

    def log(self) -> str:
        """Everything the cluster processes printed."""
        return '\n'.join(p.read_text(errors='replace') for p in sorted(self.tmp.glob('*.log')))

    def stop(self) -> None:
        """Close the client, stop workers then the scheduler (SIGTERM, then SIGKILL after 20 s)."""
        if self.client is not None:
            self.client.close()
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in reversed(self.procs):
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in self.logs:
            log.close()


def _status(dask_worker: Any) -> str:
    return dask_worker.status.name


def stall_first(marker: Path, name: str, path: str, options: Any) -> dict[str, Any]:
    """Fleet task: hang on the first attempt at the file called ``name`` (after writing this process's
    pid into ``marker``; the test kills the process there), then analyse it as usual."""
    from hsehv_analysis.fleet import analyse_file

    if Path(path).name == name and not marker.exists():
        marker.write_text(str(os.getpid()))
        time.sleep(300)
    return analyse_file(path, options)


def poison(name: str, path: str, options: Any) -> dict[str, Any]:
    """Fleet task: kill the worker process on the file called ``name``, every time (like a file that
    crashes a library); analyse the others as usual."""
    from hsehv_analysis.fleet import analyse_file

    if Path(path).name == name:
        os.kill(os.getpid(), signal.SIGKILL)
    return analyse_file(path, options)


def pid_alive(pid: int) -> bool:
    """True if a process with this pid exists (and is not a zombie)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f'/proc/{pid}/stat').read_text().split()[2] != 'Z'
    except OSError:
        return False


__all__ = ['DASK', 'DaskCluster', 'pid_alive', 'poison', 'stall_first', 'wait_for']
