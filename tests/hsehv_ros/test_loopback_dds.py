"""The loopback-only DDS profile (src/hsehv_ros/config/fastdds_loopback.xml, applied by scripts/env.sh):
in a network namespace that also has a second interface (10.99.0.1), every UDP socket of a node is
bound to 127.0.0.1, and two nodes still discover each other and exchange messages."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from conftest import REPO, discovery_range

PROFILE = REPO / 'src' / 'hsehv_ros' / 'config' / 'fastdds_loopback.xml'

NODE = r"""
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('probe_' + sys.argv[1])
got = set()
node.create_subscription(String, 'probe', lambda m: got.add(m.data), 10)
pub = node.create_publisher(String, 'probe', 10)
print('up', flush=True)
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    pub.publish(String(data=sys.argv[1]))
    rclpy.spin_once(node, timeout_sec=0.1)
print(' '.join(sorted(got)), flush=True)
"""

NAMESPACE = r"""
import json, os, subprocess, sys, time
def ip(*args):
    subprocess.run(['ip', *args], check=True)
ip('link', 'set', 'lo', 'up')
ip('link', 'set', 'lo', 'multicast', 'on')
ip('link', 'add', 'hsehv0', 'type', 'veth', 'peer', 'name', 'hsehv1')
ip('addr', 'add', '10.99.0.1/24', 'dev', 'hsehv0')
ip('link', 'set', 'hsehv0', 'up')
ip('link', 'set', 'hsehv1', 'up')
node, seconds = sys.argv[1], sys.argv[2]
procs = [subprocess.Popen([sys.executable, '-c', node, name, seconds], stdout=subprocess.PIPE, text=True)
         for name in ('a', 'b')]
for p in procs:
    assert p.stdout.readline().strip() == 'up'
time.sleep(3.0)  # discovery has run: every transport is open

def udp_sockets(pid):
    inodes = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            link = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:
            continue
        if link.startswith('socket:['):
            inodes.add(link[8:-1])
    bound = []
    for table in ('udp', 'udp6'):
        with open(f'/proc/{pid}/net/{table}') as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[9] in inodes:
                    addr, port = cols[1].split(':')
                    if table == 'udp':
                        addr = '.'.join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0))
                    bound.append(f'{addr}:{int(port, 16)}')
    return bound

sockets = {name: udp_sockets(p.pid) for name, p in zip('ab', procs)}
heard = {name: p.communicate(timeout=120)[0].split() for name, p in zip('ab', procs)}
print(json.dumps({'sockets': sockets, 'heard': heard}))
"""


def run_in_namespace(env: dict[str, str]) -> dict:
    if shutil.which('unshare') is None or shutil.which('ip') is None:
        pytest.skip('needs unshare and ip')
    if subprocess.run(['unshare', '--net', 'true'], capture_output=True, check=False).returncode != 0:
        pytest.skip('no network namespaces here (needs root)')
    out = subprocess.run(
        ['unshare', '--net', sys.executable, '-c', NAMESPACE, NODE, '8'],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def node_env(**change: str | None) -> dict[str, str]:
    env = dict(os.environ, ROS_DOMAIN_ID='42', ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range())
    for key, value in change.items():
        env.pop(key, None)
        if value is not None:
            env[key] = value
    return env


@pytest.mark.ros
@pytest.mark.slow
def test_with_the_profile_every_udp_socket_is_on_loopback_and_nodes_talk():
    if os.environ.get('FASTDDS_DEFAULT_PROFILES_FILE') != str(PROFILE):
        pytest.fail('scripts/env.sh did not apply the loopback profile (FASTDDS_DEFAULT_PROFILES_FILE)')
    result = run_in_namespace(node_env())
    for name, bound in result['sockets'].items():
        assert bound, f'node {name} has no UDP socket: the probe did not see its transports'
        assert all(b.startswith('127.0.0.1:') for b in bound), (name, bound)
    assert result['heard'] == {'a': ['a', 'b'], 'b': ['a', 'b']}, result


@pytest.mark.ros
@pytest.mark.slow
def test_without_the_profile_localhost_discovery_still_binds_every_interface():
    """The check above can fail: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone (issue 16, item 12)."""
    env = node_env(
        FASTDDS_DEFAULT_PROFILES_FILE=None,
        FASTRTPS_DEFAULT_PROFILES_FILE=None,
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
    )
    result = run_in_namespace(env)
    bound = [b for sockets in result['sockets'].values() for b in sockets]
    assert any(b.startswith(('0.0.0.0:', '10.99.0.1:')) for b in bound), bound
    assert result['heard'] == {'a': ['a', 'b'], 'b': ['a', 'b']}, result
