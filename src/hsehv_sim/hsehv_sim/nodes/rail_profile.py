"""rail_profile node: guide-rail deviation and car motion -> guide-shoe excitation.

Publishes ``shoe_excitation`` (hsehv_msgs/ShoeExcitation) at ``sample_rate`` simulated samples per
second, ``time_scale`` times faster than the wall clock. Service ``~/start_trip`` (std_srvs/Trigger)
starts the next trip; parameter changes are validated and apply from the next trip.
"""

from __future__ import annotations

import sys

import numpy as np
from builtin_interfaces.msg import Time
from hsehv_msgs.msg import ShoeExcitation
from rclpy.node import Node
from std_srvs.srv import Trigger

from ..car import CarParameters
from ..errors import SimulatorError
from ..excitation import shoe_excitation
from ..motion import motion_from_config
from ..rail import profile_from_config
from .entry import run
from .parameters import accepted, declare, package_defaults, rejected
from .qos import STREAM_QOS

TICK = 0.005
"""Wall period of the publishing timer [s]; each tick publishes every sample that is due."""

SPECS = {
    # name: (description, unit, low, high)
    'sample_rate': ('excitation samples per simulated second', 'Hz', 1.0, 100000.0),
    'time_scale': ('simulated seconds per wall second', '1', 0.01, 1000.0),
    'samples_per_message': ('excitation samples per published block', '', 1, 10000),
    'auto_start': ('start the first trip once `wait_for_subscribers` subscribers are matched', '', None, None),
    'wait_for_subscribers': ('subscribers of shoe_excitation to wait for before an automatic start', '', 0, 1000),
    'repeat': ('start the next trip by itself after `pause`', '', None, None),
    'pause': ('wall time between repeated trips', 's', 0.0, 3600.0),
    'shoe_l1': ('mass centre to upper shoes (must match the simulated car)', 'm', 0.01, 50.0),
    'shoe_l2': ('mass centre to lower shoes (must match the simulated car)', 'm', 0.01, 50.0),
    'profile.type': ('rail profile: sine, joints, random or survey', '', None, None),
    'profile.amplitude_left': ('left-rail amplitude A1 (sine)', 'm', -0.1, 0.1),
    'profile.amplitude_right': ('right-rail amplitude A2 (sine)', 'm', -0.1, 0.1),
    'profile.wavelength': ('rail wavelength (sine)', 'm', 0.01, 1000.0),
    'profile.step': ('joint step height, left rail (joints)', 'm', -0.1, 0.1),
    'profile.kink': ('bracket kink amplitude, left rail (joints)', 'm', -0.1, 0.1),
    'profile.rail_length': ('rail length between joints (joints)', 'm', 0.1, 100.0),
    'profile.bracket_spacing': ('bracket spacing (joints)', 'm', 0.1, 100.0),
    'profile.psd_level': ('displacement PSD at 0.2 cycles/m (random)', 'm^2/(cycle/m)', 1e-15, 1.0),
    'profile.seed': ('random seed (random)', '', 0, 2 ** 31 - 1),
    'profile.survey_path': ('CSV rail survey height,left,right (survey)', 'm', None, None),
    'motion.type': ('trip (jerk-limited, rest to rest) or constant', '', None, None),
    'motion.travel': ('travel height (trip)', 'm', 0.1, 2000.0),
    'motion.speed': ('rated speed (trip) or constant speed', 'm/s', 0.01, 30.0),
    'motion.acceleration': ('maximum acceleration (trip)', 'm/s^2', 0.01, 10.0),
    'motion.jerk': ('maximum jerk (trip)', 'm/s^3', 0.01, 50.0),
    'motion.direction': ('+1 up, -1 down', '', -1, 1),
    'motion.dwell': ('time at rest before and after the trip', 's', 0.0, 60.0),
    'motion.duration': ('length of a constant-speed run (constant)', 's', 0.01, 3600.0),
    'motion.start_height': ('mass-centre height at the start', 'm', -1000.0, 3000.0),
}


def build_trip(p: dict):
    """(profile, motion, l1, l2, dt) from a flat parameter dict; raises SimulatorError/ValueError."""
    kind = p['profile.type']
    if kind == 'sine':
        prof = {'type': 'sine', 'amplitude_left': p['profile.amplitude_left'],
                'amplitude_right': p['profile.amplitude_right'], 'wavelength': p['profile.wavelength']}
    elif kind == 'joints':
        prof = {'type': 'joints', 'step_left': p['profile.step'], 'kink_left': p['profile.kink'],
                'rail_length': p['profile.rail_length'], 'bracket_spacing': p['profile.bracket_spacing']}
    elif kind == 'random':
        prof = {'type': 'random', 'psd_level': p['profile.psd_level'], 'seed': int(p['profile.seed'])}
    elif kind == 'survey':
        if not p['profile.survey_path']:
            raise ValueError('profile.type survey needs profile.survey_path')
        prof = {'type': 'survey', 'path': p['profile.survey_path']}
    else:
        raise ValueError(f"profile.type must be sine, joints, random or survey, got {kind!r}")
    mkind = p['motion.type']
    if mkind == 'trip':
        mot = {'type': 'trip', 'travel': p['motion.travel'], 'speed': p['motion.speed'],
               'acceleration': p['motion.acceleration'], 'jerk': p['motion.jerk'],
               'direction': int(p['motion.direction']), 'dwell': p['motion.dwell'],
               'start_height': p['motion.start_height']}
    elif mkind == 'constant':
        mot = {'type': 'constant', 'speed': p['motion.speed'] * (1 if p['motion.direction'] >= 0 else -1),
               'duration': p['motion.duration'], 'start_height': p['motion.start_height']}
    else:
        raise ValueError(f"motion.type must be trip or constant, got {mkind!r}")
    profile = profile_from_config(prof)
    motion = motion_from_config(mot)
    l1, l2 = float(p['shoe_l1']), float(p['shoe_l2'])
    CarParameters(m=1.0, J=1.0, k=1.0, c=0.0, l1=l1, l2=l2).validate()
    return profile, motion, l1, l2, 1.0 / float(p['sample_rate'])


class RailProfileNode(Node):
    """Publishes the excitation of one trip after another."""

    def __init__(self):
        super().__init__('rail_profile')
        defaults = package_defaults('hsehv_sim', 'rail_profile.yaml', 'rail_profile')
        for name, (desc, unit, lo, hi) in SPECS.items():
            declare(self, name, defaults[name], desc, unit=unit, low=lo, high=hi)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.publisher = self.create_publisher(ShoeExcitation, 'shoe_excitation', STREAM_QOS)
        self.create_service(Trigger, '~/start_trip', self._on_start_trip)
        self.trip_number = 0
        self.trip = None
        self.sim_offset = 0.0  # simulated time at the start of the current trip [s]
        self.next_repeat_wall = None
        self._check_current()
        self.pending_auto_start = bool(self.get_parameter('auto_start').value)
        self.timer = self.create_timer(TICK, self._on_tick)

    def _params(self, override: dict | None = None) -> dict:
        p = {name: self.get_parameter(name).value for name in SPECS}
        p.update(override or {})
        return p

    def _check_current(self) -> None:
        build_trip(self._params())  # raises SimulatorError/ValueError with the reason

    def _on_set_parameters(self, params):
        try:
            build_trip(self._params({p.name: p.value for p in params}))
        except (SimulatorError, ValueError) as exc:
            return rejected(str(exc))
        return accepted()

    def start_trip(self) -> str:
        """Prepare the whole excitation of the next trip and start publishing it."""
        profile, motion, l1, l2, dt = build_trip(self._params())
        n = int(round(motion.duration / dt)) + 1
        t = np.arange(n) * dt
        height, speed, accel = motion.state(t)
        u, u_dot = shoe_excitation(profile, height, speed, l1, l2)
        if self.trip is not None:
            self.sim_offset += self.trip['t'][-1] + self.trip['dt']
        self.trip_number += 1
        self.trip = {'t': t, 'h': height, 'v': speed, 'a': accel, 'u': u, 'u_dot': u_dot, 'dt': dt,
                     'next': 0, 'wall0': self._wall(), 'scale': float(self.get_parameter('time_scale').value)}
        self.next_repeat_wall = None
        msg = f'trip {self.trip_number}: {n} samples, {motion.duration:.2f} s at {1 / dt:g} Hz, ' \
              f'time scale {self.trip["scale"]:g}'
        self.get_logger().info(msg)
        return msg

    def _wall(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_start_trip(self, request, response):
        if self.trip is not None and self.trip['next'] < self.trip['t'].size:
            response.success = False
            response.message = f'trip {self.trip_number} is still running ' \
                               f'({self.trip["next"]} of {self.trip["t"].size} samples sent)'
            return response
        try:
            response.message = self.start_trip()
            response.success = True
        except (SimulatorError, ValueError) as exc:
            response.success = False
            response.message = f'cannot start a trip: {exc}'
        return response

    def _on_tick(self) -> None:
        if self.pending_auto_start:
            wanted = int(self.get_parameter('wait_for_subscribers').value)
            if self.publisher.get_subscription_count() >= wanted:
                self.pending_auto_start = False
                self.start_trip()
        trip = self.trip
        if trip is None:
            return
        n = trip['t'].size
        if trip['next'] >= n:
            if self.get_parameter('repeat').value:
                if self.next_repeat_wall is None:
                    self.next_repeat_wall = self._wall() + float(self.get_parameter('pause').value)
                elif self._wall() >= self.next_repeat_wall:
                    self.start_trip()
            return
        due = (self._wall() - trip['wall0']) * trip['scale']
        block = int(self.get_parameter('samples_per_message').value)
        while trip['next'] < n:
            end = min(n, trip['next'] + block)
            if end < n and (end - 1) * trip['dt'] > due:
                break  # the block's last sample is not due yet
            self.publisher.publish(self._message(trip, trip['next'], end, n))
            trip['next'] = end

    def _message(self, trip: dict, first: int, end: int, n: int) -> ShoeExcitation:
        msg = ShoeExcitation()
        stamp = self.sim_offset + trip['t'][first]
        sec = int(stamp)
        msg.header.stamp = Time(sec=sec, nanosec=min(999_999_999, int(round((stamp - sec) * 1e9))))
        msg.header.frame_id = 'hoistway'
        msg.trip = self.trip_number
        msg.first_sequence = first
        msg.dt = trip['dt']
        part = slice(first, end)
        msg.trip_time = trip['t'][part]
        msg.car_height = trip['h'][part]
        msg.car_speed = trip['v'][part]
        msg.car_acceleration = trip['a'][part]
        msg.displacement = trip['u'][part].ravel()
        msg.velocity = trip['u_dot'][part].ravel()
        msg.trip_end = end == n
        return msg


def main(args=None) -> int:
    """Entry point of ``ros2 run hsehv_sim rail_profile``."""
    return run(RailProfileNode, 'rail_profile', args)


if __name__ == '__main__':
    sys.exit(main())
