"""What ``hsehv.launch.py`` starts, as plain data (no ``launch`` import), so it is tested without ROS tools.

:func:`plan` turns the launch arguments (strings, as ``ros2 launch`` hands them over) into the node
list: package, executable and parameters (YAML files and dicts). The launch file maps each entry
onto a ``launch_ros.actions.Node``; :meth:`hsehv_bringup.graph.Graph.start_spec` starts the same
entries as processes where ``launch`` is not installed.

The first trip starts only when the analyser (and, with ``record:=true``, the recorder) subscribe:
rail_profile's ``wait_for`` names their topics and subscriber counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hsehv_control.controllers import CONTROLLERS

ARGUMENTS: tuple[tuple[str, str, str], ...] = (
    ('time_scale', '1.0', 'simulated seconds per wall second (an integer or a decimal, e.g. 2 or 2.5)'),
    ('travel', '100.0', 'trip travel height [m]'),
    ('speed', '7.0', 'rated speed of the trip [m/s]'),
    ('profile', 'sine', 'rail profile: sine, joints, random or survey'),
    ('survey', '', 'rail survey CSV (height,left,right in m) for profile:=survey'),
    (
        'car',
        '',
        'car parameters file in the layout of hsehv_sim config/simulator.yaml (m, J, k, c, l1, l2, '
        'load); empty: that file. Its l1, l2 also place the shoes on rail_profile, its m, J, l2 '
        'go to the optimiser',
    ),
    ('record', 'false', 'record car/imu and car/state with the hsehv recorder'),
    ('bag', 'hsehv_recording', 'bag folder of the recorder'),
    ('wait_timeout', '30.0', 'longest wait of trip 1 for the analyser (and recorder) [s]; 0: no limit'),
    (
        'controller',
        '',
        'active guide (docs/control.md): none, skyhook, lqr, map or lqr_map starts guide_controller, '
        'designed for the car file, and sets the simulator active (lockstep); empty: the passive car',
    ),
    ('rail_map', '', 'rail map file (CSV or JSON) of controller:=map or lqr_map'),
)
"""(name, default, description) of every launch argument."""

PROFILES = ('sine', 'joints', 'random', 'survey')


class LaunchArgumentError(ValueError):
    """A launch argument is invalid; the message names it and says why."""


@dataclass(frozen=True)
class NodeSpec:
    """One node to start: ``parameters`` holds YAML file paths and dicts, applied in order."""

    package: str
    executable: str
    parameters: list[Any] = field(default_factory=list)


def _number(args: dict[str, str], name: str, low: float, high: float) -> float:
    text = str(args.get(name, '')).strip()
    try:
        value = float(text)
    except ValueError:
        raise LaunchArgumentError(f'{name}:={text!r} is not a number') from None
    if not math.isfinite(value) or not low <= value <= high:
        raise LaunchArgumentError(f'{name}:={text} is outside [{low:g}, {high:g}]')
    return value


def _flag(args: dict[str, str], name: str) -> bool:
    text = str(args.get(name, 'false')).strip().lower()
    if text in ('true', '1', 'yes', 'on'):
        return True
    if text in ('false', '0', 'no', 'off', ''):
        return False
    raise LaunchArgumentError(f'{name}:={text!r} must be true or false')


def car_values(path: str | Path) -> dict[str, float]:
    """The ``simulator: ros__parameters`` of a car file (m, J, k, c, l1, l2, load, ...)."""
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except OSError as exc:
        raise LaunchArgumentError(f'car:={path}: cannot be read ({exc.strerror})') from None
    except yaml.YAMLError:
        raise LaunchArgumentError(f'car:={path}: not a YAML file') from None
    params = data.get('simulator', {}).get('ros__parameters') if isinstance(data, dict) else None
    if not isinstance(params, dict):
        raise LaunchArgumentError(f'car:={path}: expected simulator: ros__parameters: {{m, J, k, c, l1, l2}}')
    return params


def plan(args: dict[str, str], *, default_car: str | Path) -> list[NodeSpec]:
    """The nodes of the hsehv graph for the launch ``args``; ``default_car``: the installed simulator.yaml.

    Order: simulator, (controller:=) guide_controller, analyser, recorder, optimiser, rail_profile (its
    trip 1 waits for the others).
    """
    args = {name: args.get(name, default) for name, default, _ in ARGUMENTS} | dict(args)
    time_scale = _number(args, 'time_scale', 0.01, 1000.0)
    travel = _number(args, 'travel', 0.1, 2000.0)
    speed = _number(args, 'speed', 0.01, 30.0)
    wait_timeout = _number(args, 'wait_timeout', 0.0, 86400.0)
    record = _flag(args, 'record')
    profile = str(args['profile']).strip()
    if profile not in PROFILES:
        raise LaunchArgumentError(f'profile:={profile!r} must be one of {", ".join(PROFILES)}')
    survey = str(args['survey']).strip()
    if profile == 'survey' and not survey:
        raise LaunchArgumentError('profile:=survey needs survey:=<csv file>')
    controller = str(args['controller']).strip()
    if controller and controller not in CONTROLLERS:
        raise LaunchArgumentError(f'controller:={controller!r} must be one of {", ".join(CONTROLLERS)}')
    rail_map = str(args['rail_map']).strip()
    if controller in ('map', 'lqr_map') and not rail_map:
        raise LaunchArgumentError(f'controller:={controller} needs rail_map:=<map file>')
    car_file = str(args['car']).strip()
    car = car_values(default_car) | (car_values(car_file) if car_file else {})
    for key in ('m', 'J', 'l1', 'l2'):
        if not isinstance(car.get(key), (int, float)) or isinstance(car.get(key), bool):
            raise LaunchArgumentError(f'car file: {key} must be a number, got {car.get(key)!r}')

    states = int(record) + int(bool(controller))  # the recorder and the analyser's guide count
    wait_for = ['shoe_excitation=1', f'car/imu={2 if record else 1}'] + (
        [f'car/state={states}'] if states else []
    )
    if controller:
        wait_for.append('guide/sensors=1')
    rail = {
        'time_scale': time_scale,
        'motion.travel': travel,
        'motion.speed': speed,
        'profile.type': profile,
        'shoe_l1': float(car['l1']),
        'shoe_l2': float(car['l2']),
        'wait_for': wait_for,
        'wait_timeout': wait_timeout,
    }
    if survey:
        rail['profile.survey_path'] = survey
    sim_params: list[Any] = [car_file] if car_file else []
    if controller:
        sim_params.append({'active': True})
    nodes = [NodeSpec('hsehv_sim', 'simulator', sim_params)]
    analyser = {'topic': 'car/imu'}
    topics = ['car/imu', 'car/state']
    if controller:
        design = {key: float(car.get(key, 0.0)) for key in ('m', 'J', 'k', 'c', 'l1', 'l2', 'load')}
        guide = {'controller': controller} | design | ({'rail_map': rail_map} if rail_map else {})
        nodes.append(NodeSpec('hsehv_control', 'guide_controller', [guide]))
        analyser['guide_state_topic'] = 'car/state'
        topics += ['guide/sensors', 'guide/force']
    nodes.append(NodeSpec('hsehv_analysis', 'analyser', [analyser]))
    if record:
        nodes.append(NodeSpec('hsehv_analysis', 'recorder', [{'topics': topics, 'output': str(args['bag'])}]))
    nodes.append(
        NodeSpec(
            'hsehv_opt',
            'optimiser',
            [
                {
                    'mass': float(car['m']),
                    'inertia': float(car['J']),
                    'lower_shoe_distance': float(car['l2']),
                    'speed': speed,
                }
            ],
        )
    )
    nodes.append(NodeSpec('hsehv_sim', 'rail_profile', [rail]))
    return nodes
