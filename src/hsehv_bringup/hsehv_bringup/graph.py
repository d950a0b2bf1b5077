"""Starting the hsehv nodes as separate processes from their installed executables, as a launch file
would, and stopping them so that none is left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hsehv_core.share import package_file

from .launch_plan import NodeSpec


class GraphError(RuntimeError):
    """A node could not be started or did not stop."""


def executable(package: str, name: str) -> Path:
    """Installed executable of a node, found through the ament index like ``ros2 run``."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        path = Path(get_package_prefix(package)) / 'lib' / package / name
    except PackageNotFoundError as exc:
        raise GraphError(f'package {package} is not installed (run make setup)') from exc
    if not path.is_file():
        raise GraphError(f'{package} has no executable {name} ({path})')
    return path


def config_file(package: str, name: str) -> Path:
    """A package's ``config/<name>`` (:func:`hsehv_core.share.package_file`)."""
    return package_file(package, f'config/{name}')


class NodeProcess:
    """One node process (``args[0]`` an installed executable) in its own session, its stdout and
    stderr in the file ``log``; :meth:`stop` ends it with SIGINT, then SIGKILL. The study's
    :class:`Graph` and the test fixtures both start nodes through this class.

    ``process_group``: ``None`` (default) starts it in a session of its own; ``0`` makes it the
    leader of a new process group, a group id puts it in that group, as ``ros2 launch`` (and a
    terminal's Ctrl-C) has every node of a graph in one group.
    """

    def __init__(
        self,
        name: str,
        args: Sequence[str],
        *,
        env: dict[str, str],
        log: Path,
        process_group: int | None = None,
    ) -> None:
        self.name = name
        self.log = log
        where = {'start_new_session': True} if process_group is None else {'process_group': process_group}
        with open(log, 'w') as handle:
            self.proc = subprocess.Popen(
                [str(a) for a in args],
                env=env,
                stdout=handle,
                stderr=subprocess.STDOUT,
                **where,
            )
        self.own_group = process_group in (None, 0)

    def running(self) -> bool:
        """Whether the process has not exited yet."""
        return self.proc.poll() is None

    def output(self) -> str:
        """Everything the node wrote so far."""
        return self.log.read_text()

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT to its process group (as Ctrl-C in a terminal), then SIGKILL after ``timeout`` [s];
        returns the exit code (0 for a clean stop)."""
        if self.running():
            kill = os.killpg if self.own_group else os.kill
            try:
                kill(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
            except ProcessLookupError:
                self.proc.wait(5)
        return self.proc.returncode


@dataclass
class Graph:
    """A group of node processes sharing one environment; a context manager that stops them all.

    ``one_group``: every node in one process group (the first node leads it), as ``ros2 launch``
    starts them; :meth:`signal` then sends a signal to all of them at once, as Ctrl-C in the
    terminal of a launch does. Otherwise each node has a session of its own.
    """

    log_dir: Path
    env: dict[str, str] = field(default_factory=lambda: dict(os.environ))
    nodes: list[NodeProcess] = field(default_factory=list)
    one_group: bool = False

    def start(
        self, package: str, exe: str, params_file: Path | None = None, *, _extra: Sequence[str] = (), **params
    ) -> NodeProcess:
        """Start ``exe`` of ``package`` with an optional parameter file and ``-p name:=value`` overrides
        (``a__b=1`` sets ``a.b``)."""
        args = [str(executable(package, exe)), '--ros-args']
        if params_file is not None:
            args += ['--params-file', str(params_file)]
        args += list(_extra)
        for key, value in params.items():
            args += ['-p', f'{key.replace("__", ".")}:={_ros_value(value)}']
        self.log_dir.mkdir(parents=True, exist_ok=True)
        group = None
        if self.one_group:
            group = self.nodes[0].proc.pid if self.nodes else 0
        node = NodeProcess(
            exe, args, env=self.env, log=self.log_dir / f'{exe}-{len(self.nodes)}.log', process_group=group
        )
        self.nodes.append(node)
        time.sleep(0.05)
        return node

    def start_spec(self, spec: NodeSpec, *, namespace: str = '') -> NodeProcess:
        """Start a :class:`hsehv_bringup.launch_plan.NodeSpec` as the launch file would (in
        ``namespace``, if given, as ``Node(namespace=...)`` does)."""
        files = [Path(p) for p in spec.parameters if isinstance(p, (str, Path)) and str(p)]
        values: dict = {}
        for p in spec.parameters:
            if isinstance(p, dict):
                values.update(p)
        extra = [a for f in files[1:] for a in ('--params-file', str(f))]
        if namespace:
            extra += ['-r', f'__ns:={namespace}']
        return self.start(
            spec.package,
            spec.executable,
            files[0] if files else None,
            _extra=extra,
            **{k.replace('.', '__'): v for k, v in values.items()},
        )

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the graph's process group (``one_group``), as a terminal's Ctrl-C does."""
        if not self.one_group or not self.nodes:
            raise GraphError('signal() needs a graph started with one_group=True')
        try:
            os.killpg(self.nodes[0].proc.pid, sig)
        except ProcessLookupError:
            pass  # every node has exited already

    def stop(self, node: NodeProcess, timeout: float = 10.0) -> int:
        """SIGINT to the node's process group, SIGKILL after ``timeout``; returns the exit code."""
        return node.stop(timeout)

    def stop_all(self, timeout: float = 10.0) -> list[str]:
        """Stop every node (SIGKILL after ``timeout`` [s] each); returns those that did not stop
        cleanly: a non-zero exit code, a traceback in the log, or still running."""
        stubborn = []
        for node in reversed(self.nodes):
            code = self.stop(node, timeout)
            if code != 0:
                stubborn.append(f'{node.name} (exit {code})')
            elif 'Traceback' in node.log.read_text(errors='replace'):
                stubborn.append(f'{node.name} (traceback in {node.log})')
        left = [n.name for n in self.nodes if n.running()]
        return stubborn + left

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_ros_value(v) if not isinstance(v, str) else f"'{v}'" for v in value) + ']'
    return str(value)
