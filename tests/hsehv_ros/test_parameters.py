"""hsehv_ros.parameters on a real rclpy node: YAML defaults, start-up checks, run-time changes."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from hsehv_ros.parameters import ParameterError, Parameters, Spec

YAML = """
demo:
  ros__parameters:
    time_scale: 1.0
    samples: 10
    mode: fast
    topics: []
    profile:
      type: sine
"""

SPECS = [
    Spec(name='time_scale', description='simulated per wall second', unit='1', low=0.01, high=1000.0),
    Spec(name='samples', description='samples per block', low=1, high=100),
    Spec(name='mode', description='speed', choices=('fast', 'slow')),
    Spec(name='topics', description='topics', kind='str_list'),
    Spec(name='profile.type', description='rail profile', choices=('sine', 'joints')),
]


@pytest.fixture
def config(tmp_path):
    path = tmp_path / 'demo.yaml'
    path.write_text(YAML)
    return str(path)


def make(config, *overrides, on_change=None):
    args = ['--ros-args'] + [a for o in overrides for a in ('-p', o)]
    context = rclpy.Context()
    rclpy.init(args=args, context=context)
    node = Node('demo', context=context)
    try:
        params = Parameters(node, SPECS, package='unused', config_file=config, on_change=on_change)
    except Exception:
        node.destroy_node()
        context.shutdown()
        raise
    return node, params, context


def close(node, context):
    node.destroy_node()
    context.shutdown()


def test_defaults_from_yaml(config):
    node, params, context = make(config)
    try:
        assert params.values == {
            'time_scale': 1.0,
            'samples': 10,
            'mode': 'fast',
            'topics': [],
            'profile.type': 'sine',
        }
    finally:
        close(node, context)


def test_a_renamed_node_keeps_its_package_defaults(config):
    """``ros2 run ... --ros-args -r __node:=left_car`` (two of one node in a graph): the defaults are
    still the executable's, from the section named after its config file."""
    context = rclpy.Context()
    rclpy.init(args=['--ros-args', '-r', '__node:=left_car', '-p', 'samples:=7'], context=context)
    node = Node('demo', context=context)
    try:
        assert node.get_name() == 'left_car'
        params = Parameters(node, SPECS, package='unused', config_file=config)
        assert params.values['samples'] == 7 and params.values['mode'] == 'fast'
    finally:
        close(node, context)


def test_integer_for_float_at_start_and_at_run_time(config):
    node, params, context = make(config, 'time_scale:=2')
    try:
        assert params['time_scale'] == 2.0 and isinstance(params['time_scale'], float)
        result = node.set_parameters([Parameter('time_scale', value=3)])[0]
        assert result.successful, result.reason
        assert params['time_scale'] == 3.0
        assert node.get_parameter('time_scale').type_ == Parameter.Type.DOUBLE
    finally:
        close(node, context)


@pytest.mark.parametrize(
    ('override', 'needle'),
    [
        ('time_scale:=0.0', 'outside'),
        ('time_scale:=fast', 'expected a number'),
        ('mode:=sometimes', 'must be one of fast, slow'),
        ('samples:=1000', 'outside'),
        ('profile.type:=wavy', 'must be one of'),
    ],
)
def test_bad_start_values_are_one_line(config, override, needle):
    with pytest.raises(ParameterError) as info:
        make(config, override)
    assert needle in str(info.value) and '\n' not in str(info.value)
    assert str(info.value).startswith('parameter ')


def test_bad_run_time_change_refused_with_reason(config):
    node, params, context = make(config)
    try:
        result = node.set_parameters([Parameter('mode', value='sometimes')])[0]
        assert not result.successful and 'must be one of' in result.reason
        assert params['mode'] == 'fast'
    finally:
        close(node, context)


def test_on_change_sees_whole_set(config):
    seen = []

    def on_change(values):
        seen.append(values)
        return 'samples must be even' if values['samples'] % 2 else None

    node, params, context = make(config, on_change=on_change)
    try:
        assert not node.set_parameters([Parameter('samples', value=11)])[0].successful
        assert node.set_parameters([Parameter('samples', value=12)])[0].successful
        assert params['samples'] == 12 and seen[-1]['mode'] == 'fast'
    finally:
        close(node, context)


def test_unknown_names_warned(config, capfd):
    node, params, context = make(config, 'time_scal:=2.0')
    close(node, context)
    err = capfd.readouterr().err
    assert 'unknown parameter time_scal ignored' in err and 'known: mode' in err
