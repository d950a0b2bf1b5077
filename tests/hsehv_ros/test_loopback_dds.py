"""The network rule as scripts/env.sh applies it (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and, with
Fast DDS, the profile src/hsehv_ros/config/fastdds_loopback.xml), in a network namespace that also
has a second interface (10.99.0.1, IPv6 off so that the kernel itself sends nothing on it):

- nothing is sent to a non-loopback address: no packet leaves the second interface, and (where
  strace is installed) every datagram a node sends goes to 127.0.0.1;
- what the profile adds: every socket on a DDS port (the ports a node receives on) is bound to
  127.0.0.1; what remains elsewhere are rmw_fastrtps's own send sockets (ephemeral ports), at most
  one on 0.0.0.0 and one per other address (docs/setup.md, Network);
- two nodes still discover each other and exchange messages."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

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
import json, os, re, shutil, subprocess, sys, time
def ip(*args):
    subprocess.run(['ip', *args], check=True)
for conf in ('all', 'default'):
    with open(f'/proc/sys/net/ipv6/conf/{conf}/disable_ipv6', 'w') as f:
        f.write('1')
ip('link', 'set', 'lo', 'up')
ip('link', 'set', 'lo', 'multicast', 'on')
ip('link', 'add', 'hsehv0', 'type', 'veth', 'peer', 'name', 'hsehv1')
ip('addr', 'add', '10.99.0.1/24', 'dev', 'hsehv0')
ip('link', 'set', 'hsehv0', 'up')
ip('link', 'set', 'hsehv1', 'up')
def tx_packets():
    out = subprocess.run(['ip', '-s', '-j', 'link', 'show', 'hsehv0'], capture_output=True, text=True)
    return json.loads(out.stdout)[0]['stats64']['tx']['packets']
node, seconds, trace = sys.argv[1], sys.argv[2], sys.argv[3]
strace = shutil.which('strace')
tx_before = tx_packets()
procs = []
for name in ('a', 'b'):
    cmd = [sys.executable, '-c', node, name, seconds]
    if strace and name == 'a':
        cmd = [strace, '-f', '-qq', '-e', 'trace=sendto,sendmsg,sendmmsg,connect', '-o', trace, *cmd]
    procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True))
for p in procs:
    assert p.stdout.readline().strip() == 'up'
time.sleep(3.0)  # discovery has run: every transport is open

def family(pid):
    pids = [pid]
    for task in os.listdir(f'/proc/{pid}/task'):
        with open(f'/proc/{pid}/task/{task}/children') as f:
            for child in f.read().split():
                pids += family(int(child))
    return pids

def udp_sockets(top):
    inodes = set()
    for pid in family(top):  # the node, also under strace
        for fd in os.listdir(f'/proc/{pid}/fd'):
            try:
                link = os.readlink(f'/proc/{pid}/fd/{fd}')
            except OSError:
                continue
            if link.startswith('socket:['):
                inodes.add(link[8:-1])
    bound = []
    for table in ('udp', 'udp6'):
        with open(f'/proc/{top}/net/{table}') as f:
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
sent_to = None
if strace:
    with open(trace) as f:
        sent_to = sorted(set(re.findall(r'sin_addr=inet_addr\("([0-9.]+)"\)', f.read())))
with open('/proc/sys/net/ipv4/ip_local_port_range') as f:
    ephemeral = [int(v) for v in f.read().split()]
left = tx_packets() - tx_before
print(json.dumps({'sockets': sockets, 'heard': heard, 'sent_to': sent_to, 'left_on_hsehv0': left,
                  'ephemeral': ephemeral}))
"""


def run_in_namespace(env: dict[str, str], trace: Path) -> dict:
    if shutil.which('unshare') is None or shutil.which('ip') is None:
        pytest.skip('needs unshare and ip')
    if subprocess.run(['unshare', '--net', 'true'], capture_output=True, check=False).returncode != 0:
        pytest.skip('no network namespaces here (needs root)')
    out = subprocess.run(
        ['unshare', '--net', sys.executable, '-c', NAMESPACE, NODE, '10', str(trace)],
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


def split(result: dict) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """Each node's sockets on DDS ports (where it receives) and on ephemeral ports (rmw's send sockets)."""
    low, high = result['ephemeral']
    dds = {
        n: [b for b in bound if not low <= int(b.rsplit(':', 1)[1]) <= high]
        for n, bound in result['sockets'].items()
    }
    send = {
        n: [b for b in bound if low <= int(b.rsplit(':', 1)[1]) <= high]
        for n, bound in result['sockets'].items()
    }
    return dds, send


def assert_nothing_sent_off_loopback(result: dict) -> None:
    assert result['left_on_hsehv0'] == 0, result
    if result['sent_to'] is not None:  # strace installed: every destination of node a
        assert result['sent_to'] == ['127.0.0.1'], result


@pytest.mark.ros
@pytest.mark.slow
def test_under_the_rule_nothing_leaves_loopback_and_the_profile_receives_on_loopback_only(tmp_path):
    assert os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', (
        'scripts/env.sh must export LOCALHOST'
    )
    if os.environ.get('FASTDDS_DEFAULT_PROFILES_FILE') != str(PROFILE):
        pytest.fail('scripts/env.sh did not apply the loopback profile (FASTDDS_DEFAULT_PROFILES_FILE)')
    result = run_in_namespace(node_env(), tmp_path / 'strace.txt')
    assert_nothing_sent_off_loopback(result)
    dds, send = split(result)
    for name in dds:
        assert dds[name], f'node {name} has no UDP socket on a DDS port: the probe did not see its transports'
        assert all(b.startswith('127.0.0.1:') for b in dds[name]), (name, result['sockets'])
        elsewhere = [b for b in send[name] if not b.startswith('127.0.0.1:')]
        assert len([b for b in elsewhere if b.startswith('0.0.0.0:')]) <= 1, (name, result['sockets'])
        assert len([b for b in elsewhere if b.startswith('10.99.0.1:')]) <= 1, (name, result['sockets'])
    assert result['heard'] == {'a': ['a', 'b'], 'b': ['a', 'b']}, result


@pytest.mark.ros
@pytest.mark.slow
def test_without_the_profile_localhost_discovery_still_receives_on_every_interface(tmp_path):
    """The check above can fail: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone (issue 16, item 12).
    Nothing is sent elsewhere then either, but the DDS ports are bound on 0.0.0.0."""
    env = node_env(
        FASTDDS_DEFAULT_PROFILES_FILE=None,
        FASTRTPS_DEFAULT_PROFILES_FILE=None,
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
    )
    result = run_in_namespace(env, tmp_path / 'strace.txt')
    assert_nothing_sent_off_loopback(result)
    dds, _ = split(result)
    assert any(b.startswith('0.0.0.0:') for bound in dds.values() for b in bound), result['sockets']
    assert result['heard'] == {'a': ['a', 'b'], 'b': ['a', 'b']}, result
