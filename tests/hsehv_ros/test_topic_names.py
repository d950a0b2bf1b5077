"""Issue 16 item 3: a bad topic name in a start-up parameter is exit 2 with one line, for every node.

Every parameter that names a topic (the analyser's ``topic`` and ``sound_topic``, the recorder's
``topics``, the rail profile's ``wait_for`` entries) is checked by rclpy's rules before anything is
created (was: an RCLError traceback, exit 1). The simulator and the optimiser take no topic names.
"""

from __future__ import annotations

import subprocess

import pytest

from hsehv_ros.parameters import ParameterError, Spec, check, check_topic_name

CASES = [
    ('hsehv_analysis', 'analyser', 'topic:=bad topic!', 'topic'),
    ('hsehv_analysis', 'analyser', 'topic:=/car//imu', 'topic'),
    ('hsehv_analysis', 'analyser', 'sound_topic:=1sound', 'sound_topic'),
    ('hsehv_analysis', 'recorder', 'topics:=[car/imu, "bad topic!"]', 'topics'),
    ('hsehv_sim', 'rail_profile', 'wait_for:=["bad topic!=1"]', 'wait_for'),
]


@pytest.mark.ros
@pytest.mark.parametrize(('package', 'exe', 'override', 'name'), CASES)
def test_bad_topic_name_exits_2_with_one_line(
    executable, ros_env_for, tmp_path, package, exe, override, name
):
    proc = subprocess.run(
        [str(executable(package, exe)), '--ros-args', '-p', override],
        env=ros_env_for,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f'{exe}: '), proc.stderr
    assert name in lines[0] and 'not a valid topic name' in lines[0], lines[0]
    assert 'Traceback' not in out


@pytest.mark.parametrize('name', ['car/imu', '/car/imu', '~/live', '{node}/x', 'a_b/c1'])
def test_good_names_pass(name):
    assert check_topic_name(name, 'parameter topic') == name


@pytest.mark.parametrize('name', ['bad topic!', '', '1abc', '/a//b', 'a/', 'a/{nope}', 'a-b'])
def test_bad_names_one_line(name):
    with pytest.raises(ParameterError) as info:
        check_topic_name(name, 'parameter topic')
    assert '\n' not in str(info.value) and str(info.value).startswith('parameter topic: ')


def test_spec_checks_each_item_and_allows_empty():
    spec = Spec(name='topics', description='', topic=True)
    assert check(spec, 'str_list', ['a', '']) == ['a', '']
    with pytest.raises(ParameterError, match="parameter topics: 'b c'"):
        check(spec, 'str_list', ['a', 'b c'])
