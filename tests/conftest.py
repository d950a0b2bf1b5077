"""Fixtures shared by all hsehv tests: ROS 2 environment and installed executables."""

from __future__ import annotations

import contextlib
import itertools
import os
import random
import time
from pathlib import Path

import pytest

from hsehv_bringup.graph import NodeProcess

REPO = Path(__file__).resolve().parents[1]
SHARED = (REPO / '..' / 'shared').resolve()


def installed_executable(package: str, executable: str) -> Path:
    """Path of an installed node executable, found through the ament index as ``ros2 run`` does."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    except ImportError:
        pytest.skip('ament_index_python not importable: source scripts/env.sh (make test does)')
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        pytest.skip(f'{package} is not built: run make setup')
    path = prefix / 'lib' / package / executable
    if not path.is_file():
        pytest.fail(f'{executable} is not installed in {path.parent}')
    return path


def discovery_range() -> str:
    """LOCALHOST: the network rule (docs/setup.md, Network), whatever else scripts/env.sh applied."""
    return 'LOCALHOST'


@pytest.fixture(scope='session')
def ros_domain() -> int:
    """A private ROS_DOMAIN_ID for this test run (also set in this process for in-process nodes)."""
    domain = int(os.environ.get('HSEHV_TEST_DOMAIN', random.randint(100, 199)))
    # pytest-xdist: each worker (gw0, gw1, ...) its own domain, so that parallel tests never see each
    # other's nodes; domains stay within Fast DDS's 0-232 (scripts/test.sh draws 100-199).
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
    domain += int(worker.removeprefix('gw') or 0)
    if not 0 <= domain <= 232:
        pytest.fail(f'ROS domain {domain} (HSEHV_TEST_DOMAIN + xdist worker) is outside 0-232')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range()
    return domain


def _node_env(ros_domain: int, folder: Path) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range()
    env['ROS_LOG_DIR'] = str(folder / 'roslog')
    env['PYTHONUNBUFFERED'] = '1'
    return env


@contextlib.contextmanager
def _node_starter(env: dict[str, str], folder: Path):
    started: list[NodeProcess] = []

    def start(package: str, executable: str, *args: str) -> NodeProcess:
        node = NodeProcess(
            executable,
            [installed_executable(package, executable), *args],
            env=env,
            log=folder / f'{executable}-{len(started)}.log',
        )
        started.append(node)
        return node

    try:
        yield start
    finally:
        for node in started:
            node.stop()


@contextlib.contextmanager
def _spun_node(ros_domain: int):
    rclpy = pytest.importorskip('rclpy')
    import threading

    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node(f'hsehv_test_{os.getpid()}_{next(_NODE_COUNT)}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()

    def spin_until(predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.02)
        return predicate()

    node.spin_until = spin_until
    try:
        yield node
    finally:
        # The spin thread ends by itself before the executor goes: an executor shut down from this
        # thread while the other waits in it wakes it on a destroyed guard condition (InvalidHandle).
        stop.set()
        thread.join(5.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


_NODE_COUNT = itertools.count()


@pytest.fixture
def ros_env_for(ros_domain, tmp_path) -> dict[str, str]:
    """Environment for node subprocesses: the private domain, loopback only, logs in tmp."""
    return _node_env(ros_domain, tmp_path)


@pytest.fixture
def start_node(ros_env_for, tmp_path):
    """Start installed node executables; every one still running is stopped after the test."""
    with _node_starter(ros_env_for, tmp_path) as start:
        yield start


@pytest.fixture(scope='module')
def module_start_node(ros_domain, tmp_path_factory):
    """:func:`start_node` for nodes that several tests of one module share (stopped after the module):
    fewer start-ups, and a node that must keep serving is shown to, across the module's tests."""
    folder = tmp_path_factory.mktemp('module_nodes')
    with _node_starter(_node_env(ros_domain, folder), folder) as start:
        yield start


@pytest.fixture
def rclpy_node(ros_domain):
    """An rclpy node in this process (private domain), spun by a background executor thread.

    ``node.spin_until(predicate, timeout)`` waits until the predicate holds (callbacks keep running).
    """
    with _spun_node(ros_domain) as node:
        yield node


@pytest.fixture(scope='module')
def module_rclpy_node(ros_domain):
    """:func:`rclpy_node` shared by the tests of one module."""
    with _spun_node(ros_domain) as node:
        yield node


@pytest.fixture
def executable():
    """``executable(package, name)``: path of an installed node executable (ament index)."""
    return installed_executable
